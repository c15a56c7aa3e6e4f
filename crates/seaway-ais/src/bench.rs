//! Decoding throughput on one core: the figure behind `seaway ais bench`.

use crate::gpsd::write_json;
use crate::nmea::{Decoded, NmeaDecoder};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct DecodeBench {
    pub file_bytes: u64,
    pub lines: u64,
    /// VDM/VDO sentences in one pass over the file.
    pub sentences: u64,
    pub messages: u64,
    pub passes: u64,
    pub seconds: f64,
    pub sentences_per_s: f64,
    pub messages_per_s: f64,
    pub mb_per_s: f64,
}

/// Decodes `data` (a whole NMEA file in memory) repeatedly for at least `min_seconds` on the
/// calling thread. Each pass frames lines, checks checksums, reassembles fragments and decodes
/// every message in full; nothing is printed.
pub fn bench_decode(data: &[u8], min_seconds: f64) -> DecodeBench {
    bench_decode_and_json(data, min_seconds, false).0
}

/// Decoding alone, and decoding with every message also written as a gpsd JSON line into a
/// 64 KiB buffer emptied when full (what `seaway ais decode` does, with a discarded output):
/// passes of the two alternate, each timed on its own, for at least `min_seconds` each, so
/// both meet the same machine (a shared machine's speed drifts).
pub fn bench_decode_and_json(
    data: &[u8],
    min_seconds: f64,
    json: bool,
) -> (DecodeBench, Option<DecodeBench>) {
    let lines: Vec<&[u8]> = data
        .split(|&c| c == b'\n')
        .filter(|l| !l.is_empty())
        .collect();
    let mut sink = 0u64;
    let mut buf = String::with_capacity(1 << 17);
    let (mut plain, mut with_json) = (Timed::default(), Timed::default());
    loop {
        plain.pass(&lines, &mut |m| {
            sink = sink.wrapping_add(u64::from(m.message.header().mmsi));
        });
        if json {
            with_json.pass(&lines, &mut |m| {
                write_json(&mut buf, m);
                if buf.len() >= 1 << 16 {
                    sink = sink.wrapping_add(buf.len() as u64);
                    buf.clear();
                }
            });
        }
        if plain.seconds >= min_seconds && (!json || with_json.seconds >= min_seconds) {
            break;
        }
    }
    std::hint::black_box((sink, buf));
    let report = |t: &Timed| DecodeBench {
        file_bytes: data.len() as u64,
        lines: lines.len() as u64,
        sentences: t.sentences,
        messages: t.messages,
        passes: t.passes,
        seconds: t.seconds,
        sentences_per_s: (t.sentences * t.passes) as f64 / t.seconds,
        messages_per_s: (t.messages * t.passes) as f64 / t.seconds,
        mb_per_s: (data.len() as u64 * t.passes) as f64 / t.seconds / 1e6,
    };
    (report(&plain), json.then(|| report(&with_json)))
}

/// Passes over a file and the time they took.
#[derive(Default)]
struct Timed {
    passes: u64,
    seconds: f64,
    sentences: u64,
    messages: u64,
}

impl Timed {
    /// One pass of the decoder over `lines`, handing each message to `on_message`.
    fn pass(&mut self, lines: &[&[u8]], on_message: &mut dyn FnMut(&Decoded)) {
        let start = Instant::now();
        let mut d = NmeaDecoder::new();
        for l in lines {
            if let Some(m) = d.feed_line(l) {
                on_message(&m);
            }
        }
        let s = d.finish();
        self.seconds += start.elapsed().as_secs_f64();
        self.sentences = s.sentences();
        self.messages = s.messages();
        self.passes += 1;
    }
}
