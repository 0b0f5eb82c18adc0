//! Running the real binary from the repository root (shared by the
//! end-to-end tests that need nothing else).

use serde_json::Value;
use std::process::{Command, Output};

/// `impedancegpt ARGS…` in the repository root.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Its stdout as one JSON document, after a successful run.
#[allow(dead_code)]
pub fn json(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is one JSON document")
}
