//! Shared helpers for the integration tests: where the real data lives.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository's `data/` (real public data sets, see its README), or `$SEAWAY_DATA`.
pub fn data_dir() -> PathBuf {
    let dir = std::env::var_os("SEAWAY_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data"));
    assert!(
        dir.is_dir(),
        "the real data set is missing: expected {} (or set SEAWAY_DATA)",
        dir.display()
    );
    dir
}

pub fn ais(name: &str) -> PathBuf {
    data_dir().join("ais").join(name)
}
