//! Decoding throughput on one core: the figure behind `seaway ais bench`.

use crate::nmea::NmeaDecoder;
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
    let lines: Vec<&[u8]> = data
        .split(|&c| c == b'\n')
        .filter(|l| !l.is_empty())
        .collect();
    let mut passes = 0u64;
    let mut sentences;
    let mut messages;
    let mut sink = 0u64;
    let start = Instant::now();
    loop {
        let mut d = NmeaDecoder::new();
        for l in &lines {
            if let Some(m) = d.feed_line(l) {
                sink = sink.wrapping_add(u64::from(m.message.header().mmsi));
            }
        }
        let s = d.finish();
        sentences = s.sentences();
        messages = s.messages();
        passes += 1;
        if start.elapsed().as_secs_f64() >= min_seconds {
            break;
        }
    }
    std::hint::black_box(sink);
    let seconds = start.elapsed().as_secs_f64();
    DecodeBench {
        file_bytes: data.len() as u64,
        lines: lines.len() as u64,
        sentences,
        messages,
        passes,
        seconds,
        sentences_per_s: (sentences * passes) as f64 / seconds,
        messages_per_s: (messages * passes) as f64 / seconds,
        mb_per_s: (data.len() as u64 * passes) as f64 / seconds / 1e6,
    }
}
