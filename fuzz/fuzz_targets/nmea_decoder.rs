//! Any bytes, split into lines, through the NMEA decoder and the gpsd JSON writer: nothing may
//! panic, and every line must be accounted for.
#![no_main]

use libfuzzer_sys::fuzz_target;
use seaway_ais::gpsd::write_json;
use seaway_ais::NmeaDecoder;

fuzz_target!(|data: &[u8]| {
    let mut d = NmeaDecoder::new();
    let mut out = String::new();
    let mut n = 0;
    for line in data.split(|&c| c == b'\n') {
        n += 1;
        if let Some(m) = d.feed_line(line) {
            out.clear();
            write_json(&mut out, &m);
        }
    }
    assert_eq!(d.finish().lines, n);
});
