//! Any bytes as a CSV export: errors are fine, panics are not.
#![no_main]

use libfuzzer_sys::fuzz_target;
use seaway_ais::csv_input::{read_csv, ColumnMap};

fuzz_target!(|data: &[u8]| {
    let _ = read_csv(data, &ColumnMap::default(), |_| {}, |_, _| {});
});
