//! Helpers shared by the command-line tests that run `qzs` on job files they write
//! (`mod common;` in each; not every test binary uses every helper).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// The `qzs` binary of this build.
pub fn qzs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
}

/// Runs `qzs ARGS` to the end.
pub fn run(args: &[&str]) -> Output {
    qzs().args(args).output().expect("qzs runs")
}

/// Asserts exit 0, showing the exit code, stdout and stderr otherwise.
pub fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout {}\nstderr {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Writes `text` to `dir/name`; returns the path as text, for an argument.
pub fn write_job(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}
