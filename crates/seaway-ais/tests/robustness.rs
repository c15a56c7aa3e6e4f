//! Bad input never panics and never stops an import: arbitrary bytes, mangled real sentences,
//! truncated files, wrong columns, garbage lines.

mod common;

use proptest::prelude::*;
use seaway_ais::import::{import, ImportConfig, ImportError};
use seaway_ais::{NmeaDecoder, Reject};
use std::io::Write;

fn real_sentences() -> Vec<Vec<u8>> {
    std::fs::read(common::ais("dma_stream_2010-06-11.nmea"))
        .unwrap()
        .split(|&c| c == b'\n')
        .take(400)
        .map(|l| l.to_vec())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(lines in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..200), 0..40)) {
        let mut d = NmeaDecoder::new();
        for l in &lines {
            let _ = d.feed_line(l);
        }
        let s = d.finish();
        prop_assert_eq!(s.lines, lines.len() as u64);
    }

    #[test]
    fn mangled_sentences_never_panic(
        start in 0usize..380,
        edits in prop::collection::vec((0usize..90, any::<u8>(), 0u8..4), 1..8),
    ) {
        let real = real_sentences();
        let mut d = NmeaDecoder::new();
        for (k, line) in real[start..start + 20].iter().enumerate() {
            let mut l = line.clone();
            for (pos, byte, op) in &edits {
                if l.is_empty() { break; }
                let p = (pos + k) % l.len();
                match op {
                    0 => l[p] = *byte,              // replace
                    1 => l.truncate(p),             // truncate
                    2 => l.insert(p, *byte),        // insert
                    _ => { l.remove(p); }           // delete
                }
            }
            let _ = d.feed_line(&l);
        }
        let s = d.finish();
        prop_assert_eq!(s.lines, 20);
    }

    #[test]
    fn valid_armouring_of_any_length_decodes_or_is_rejected_by_name(payload in "[0-9:;<=>?@A-W`a-w]{0,80}", fill in 0u8..6) {
        let body = format!("AIVDM,1,1,,A,{payload},{fill}");
        let cs = body.bytes().fold(0u8, |a, c| a ^ c);
        let line = format!("!{body}*{cs:02X}");
        let mut d = NmeaDecoder::new();
        let got = d.feed_line(line.as_bytes());
        let s = d.finish();
        let rejected: u64 = Reject::ALL.iter().map(|r| s.rejected(*r)).sum();
        prop_assert_eq!(u64::from(got.is_some()) + rejected, 1);
    }
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("seaway-robust-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn truncated_gzip_and_garbage_are_counted_not_fatal() {
    let dir = tmpdir("trunc");
    let whole = std::fs::read(common::ais("northsea_2022-11-01_0935-1035.csv.gz")).unwrap();
    std::fs::write(dir.join("cut.csv.gz"), &whole[..whole.len() / 2]).unwrap();
    let mut garbage = std::fs::File::create(dir.join("noise.nmea")).unwrap();
    writeln!(garbage, "!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4A").unwrap();
    writeln!(garbage, "this is not NMEA").unwrap();
    writeln!(garbage, "!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*00").unwrap();
    writeln!(garbage, "!AIVDM,1,1,,A,15RTgt0PAso;90TKcj").unwrap();
    garbage.write_all(&[0xff, 0xfe, 0x00, b'\n']).unwrap();
    std::fs::write(dir.join("wrong.csv"), "colour,size\nred,3\n").unwrap();
    std::fs::write(
        dir.join("short_rows.csv"),
        "mmsi,time,lat,lon\n1,2024-02-08T00:00:00Z,5.5\n1,2024-02-08T00:01:00Z,5.5,80.0\n",
    )
    .unwrap();
    let (_, s) = import(std::slice::from_ref(&dir), &ImportConfig::default()).unwrap();
    assert_eq!(s.rejected["truncated_input"], 1, "{:?}", s.rejected);
    assert_eq!(s.rejected["csv_unmapped_file"], 1);
    assert_eq!(s.rejected["bad_checksum"], 1);
    assert_eq!(s.rejected["not_nmea"], 2);
    assert_eq!(s.rejected["missing_checksum"], 1);
    assert_eq!(s.rejected["no_timestamp"], 1);
    assert_eq!(s.rejected["csv_malformed"], 1);
    let cut = s
        .files
        .iter()
        .find(|f| f.path.ends_with("cut.csv.gz"))
        .unwrap();
    assert!(cut.lines > 10_000 && cut.error.is_some(), "{cut:?}");
    let wrong = s
        .files
        .iter()
        .find(|f| f.path.ends_with("wrong.csv"))
        .unwrap();
    assert!(wrong
        .error
        .as_deref()
        .unwrap()
        .contains("no column for time, mmsi, lat, lon"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_missing_input_is_an_error_naming_it() {
    let e = import(&["/nonexistent/ais.nmea".into()], &ImportConfig::default()).unwrap_err();
    assert!(matches!(e, ImportError::Input { .. }));
    assert!(e.to_string().contains("/nonexistent/ais.nmea"), "{e}");
}
