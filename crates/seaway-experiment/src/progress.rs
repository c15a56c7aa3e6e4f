//! The one progress line of a whole experiment: a bar redrawn in place on a terminal, a line
//! every ten seconds into a pipe.

use std::io::IsTerminal;
use std::io::Write;
use std::time::Instant;

/// One overall progress line for the whole experiment.
pub(crate) struct Overall {
    pub(crate) start: Instant,
    pub(crate) last: Option<Instant>,
    pub(crate) tty: bool,
    pub(crate) last_len: usize,
}

impl Overall {
    pub(crate) fn new() -> Overall {
        Overall {
            start: Instant::now(),
            last: None,
            tty: std::io::stderr().is_terminal(),
            last_len: 0,
        }
    }

    pub(crate) fn show(&mut self, frac: f64, msg: &str) {
        // A pipe gets a line every 10 s; a terminal one line redrawn at most 5 times a second.
        let every = if self.tty { 0.2 } else { 10.0 };
        if self.last.is_some_and(|t| t.elapsed().as_secs_f64() < every) {
            return;
        }
        self.last = Some(Instant::now());
        let width = 24usize;
        let done = ((frac.clamp(0.0, 1.0)) * width as f64) as usize;
        let line = format!(
            "[{}{}] {:3.0} %  {:>5.0} s  {msg}",
            "#".repeat(done),
            "-".repeat(width - done),
            frac.clamp(0.0, 1.0) * 100.0,
            self.start.elapsed().as_secs_f64()
        );
        let mut e = std::io::stderr();
        if self.tty {
            let pad = self.last_len.saturating_sub(line.chars().count());
            let _ = write!(e, "\r{line}{}", " ".repeat(pad));
            self.last_len = line.chars().count();
        } else {
            let _ = writeln!(e, "{line}");
        }
    }

    pub(crate) fn done(&mut self, msg: &str) {
        self.last = None;
        self.show(1.0, msg);
        if self.tty {
            eprintln!();
        }
    }
}
