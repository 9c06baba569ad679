//! The `polymorph` binary, run as a user runs it.

use std::path::Path;
use std::process::{Command, Output};

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_polymorph"))
}

/// The binary in the crate root without colours, for output matched as text.
pub fn plain() -> Command {
    let mut c = bin();
    c.current_dir(super::root()).env("NO_COLOR", "1");
    c
}

/// `polymorph ARGS`.
pub fn polymorph(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// `polymorph run ARGS`.
pub fn run(args: &[&str]) -> Output {
    bin()
        .arg("run")
        .args(args)
        .output()
        .expect("the binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The data rows of `dir/summary.csv`; 0 where there is none.
pub fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("summary.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}
