//! What every CLI test needs: run the binary, read its JSON.

#![allow(dead_code)]

use serde_json::Value;
use std::process::{Command, Output};

pub fn seaway(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_seaway"))
        .args(args)
        .output()
        .expect("runs")
}

/// The command's stdout as JSON, after checking it succeeded (its stderr in the failure).
pub fn ok_json(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

/// Runs a command that must fail with exit code 1 (an error, not a panic); its stderr.
pub fn refused(args: &[&str]) -> String {
    let o = seaway(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    err
}
