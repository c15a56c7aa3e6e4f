//! The one progress line every long command shows on standard error (an experiment, a training
//! run, the diffusion model's training): a bar redrawn in place on a terminal at most five times
//! a second, a line every ten seconds into a pipe, nothing when quiet (`--json`).

use std::io::IsTerminal;
use std::io::Write;
use std::time::Instant;

/// A progress line: the share done as a bar and per cent, the seconds since it started, and a
/// message.
pub struct ProgressLine {
    start: Instant,
    last: Option<Instant>,
    tty: bool,
    quiet: bool,
    last_len: usize,
}

impl Default for ProgressLine {
    fn default() -> Self {
        ProgressLine::new()
    }
}

impl ProgressLine {
    pub fn new() -> ProgressLine {
        ProgressLine {
            start: Instant::now(),
            last: None,
            tty: std::io::stderr().is_terminal(),
            quiet: false,
            last_len: 0,
        }
    }

    /// A line that shows nothing (for `--json` runs, whose standard error stays clean).
    pub fn quiet() -> ProgressLine {
        ProgressLine {
            quiet: true,
            ..ProgressLine::new()
        }
    }

    /// `frac` of the work done (0 to 1), and what is happening.
    pub fn show(&mut self, frac: f64, msg: &str) {
        if self.quiet {
            return;
        }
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

    /// The last line: `msg` at 100 %, shown whenever the last one was, and the line ended.
    pub fn done(&mut self, msg: &str) {
        self.last = None;
        self.show(1.0, msg);
        if self.tty && !self.quiet {
            eprintln!();
        }
    }
}
