//! Shared helpers for the integration tests: where the real data lives.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data` beside the repository (CI lays it there), or `$SEAWAY_SHARED_DATA`.
pub fn shared_data() -> PathBuf {
    let dir = std::env::var_os("SEAWAY_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    assert!(
        dir.is_dir(),
        "the real data set is missing: expected {} (or set SEAWAY_SHARED_DATA)",
        dir.display()
    );
    dir
}

pub fn ais(name: &str) -> PathBuf {
    shared_data().join("ais").join(name)
}
