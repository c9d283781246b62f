//! Helpers shared by the CLI tests: run the real binary, read its output.
#![allow(dead_code)] // each test file uses a different subset

use serde_json::Value;
use std::process::{Command, Output};

/// Runs `touchdown` with `args`.
pub fn touchdown(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(args)
        .output()
        .expect("run touchdown")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// The JSON a successful run printed.
pub fn json_of(o: &Output) -> Value {
    assert!(o.status.success(), "touchdown failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("valid JSON")
}

/// Runs `touchdown` and returns the JSON it printed.
pub fn json_ok(args: &[&str]) -> Value {
    json_of(&touchdown(args))
}

/// Runs `touchdown`, expects exit status 2 and every needle in stderr.
pub fn fails(args: &[&str], needles: &[&str]) {
    let o = touchdown(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

/// The drop log shipped in `configs/logs`.
pub const SHIPPED_LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/logs/synthetic-drop.csv"
);
/// The default rig.
pub const DEFAULT_RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/rigs/default.toml"
);
