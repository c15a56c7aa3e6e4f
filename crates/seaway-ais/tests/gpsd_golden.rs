//! Decoding agrees with gpsd on every field both print, for every message in gpsd's own sample.

mod common;

use seaway_ais::gpsd::write_json;
use seaway_ais::NmeaDecoder;
use serde_json::Value;
use std::io::BufRead;

fn decoded_objects() -> Vec<Value> {
    let f = std::fs::File::open(common::ais("gpsd_sample.aivdm")).unwrap();
    let mut d = NmeaDecoder::new();
    let mut out = Vec::new();
    let mut s = String::new();
    for line in std::io::BufReader::new(f).split(b'\n') {
        if let Some(m) = d.feed_line(&line.unwrap()) {
            s.clear();
            write_json(&mut s, &m);
            out.push(serde_json::from_str::<Value>(&s).expect("our JSON parses"));
        }
    }
    out
}

/// Equal within the precision gpsd prints (7 decimals for positions, 1 for speeds).
fn same(ours: &Value, theirs: &Value) -> bool {
    match (ours, theirs) {
        (Value::Number(a), Value::Number(b)) => {
            (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() <= 0.5e-7 + 1e-9
        }
        _ => ours == theirs,
    }
}

/// Types seaway decodes in full: for these, every field gpsd prints must be printed too.
const SUPPORTED: [u64; 12] = [1, 2, 3, 4, 5, 9, 11, 18, 19, 21, 24, 27];
/// gpsd's fields that say nothing about the message (`device` is gpsd's input name).
const NOT_PRINTED: [&str; 2] = ["device", "aid_type_text"];

#[test]
fn every_field_matches_gpsd() {
    let expected: Vec<Value> =
        std::fs::read_to_string(common::ais("gpsd_sample.aivdm.expected.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
    let ours = decoded_objects();
    let key = |v: &Value| (v["type"].as_u64().unwrap(), v["mmsi"].as_u64().unwrap());
    // gpsd's decode-only fields that have no counterpart here, compared nowhere.
    let mut cursor = 0;
    let (mut messages, mut fields) = (0usize, 0usize);
    let mut by_type = std::collections::BTreeMap::<u64, usize>::new();
    let mut failures = Vec::new();
    for e in &expected {
        let k = key(e);
        // gpsd merges type 24 parts A and B into one report; merge ours the same way.
        let found = ours[cursor..]
            .iter()
            .position(|o| key(o) == k && (k.0 != 24 || o.get("partno") == Some(&Value::from(1))));
        let Some(pos) = found else {
            failures.push(format!("no decoded message for gpsd's {e}"));
            continue;
        };
        let idx = cursor + pos;
        let mut o = ours[idx].clone();
        if k.0 == 24 {
            if let Some(a) = ours[..idx]
                .iter()
                .rev()
                .find(|a| key(a) == k && a.get("partno") == Some(&Value::from(0)))
            {
                o["shipname"] = a["shipname"].clone();
            }
        }
        cursor = idx + 1;
        messages += 1;
        *by_type.entry(k.0).or_default() += 1;
        for (name, theirs) in e.as_object().unwrap() {
            if SUPPORTED.contains(&k.0)
                && o.get(name).is_none()
                && !NOT_PRINTED.contains(&name.as_str())
            {
                failures.push(format!(
                    "type {} mmsi {}: gpsd prints {name}, seaway does not",
                    k.0, k.1
                ));
            }
            if let Some(mine) = o.get(name) {
                fields += 1;
                if !same(mine, theirs) {
                    failures.push(format!(
                        "type {} mmsi {} field {name}: seaway {mine} gpsd {theirs}",
                        k.0, k.1
                    ));
                }
            }
        }
    }
    println!("compared {messages} messages and {fields} fields against gpsd; by type: {by_type:?}");
    assert!(
        failures.is_empty(),
        "{} differences:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert_eq!(messages, expected.len(), "every gpsd message found");
    assert!(fields >= 800, "only {fields} fields compared");
}
