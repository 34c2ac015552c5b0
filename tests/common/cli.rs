//! Running the `rbrps` binary under test and checking what it says (SPEC §3: one JSON object on stdout with
//! `--json`; bad input is exit 2 with one line on stderr and nothing on stdout).

use serde_json::Value;
use std::process::{Command, Output};

pub fn rbrps(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rbrps")).args(args).output().expect("run rbrps")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The JSON object of a successful run.
pub fn json_of(out: &Output) -> Value {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), stderr(out));
    serde_json::from_slice(&out.stdout).expect("stdout is exactly one JSON object")
}

/// Asserts that `out` is bad input: exit status 2, nothing on stdout, one line on stderr containing every
/// needle. Returns the line.
pub fn assert_bad_input(what: &str, out: &Output, needles: &[&str]) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert!(out.stdout.is_empty(), "{what}: nothing on stdout, got {}", String::from_utf8_lossy(&out.stdout));
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
    for needle in needles {
        assert!(err.contains(needle), "{what}: '{err}' should mention '{needle}'");
    }
    err.trim_end().to_string()
}

/// Runs `args` and asserts bad input (see [`assert_bad_input`]).
pub fn bad_input(args: &[&str], needles: &[&str]) -> String {
    assert_bad_input(&format!("{args:?}"), &rbrps(args), needles)
}
