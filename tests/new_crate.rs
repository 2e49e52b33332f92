//! `flatbed new` end to end: the crate it writes builds outside this workspace and its own test
//! runs `run`, `thresholds`, `flatness`, `isolability` and a campaign in two shards merged into
//! one, on its own system, through `cli::main_with` (issue 19). The nested build shares this
//! build's target directory (the crate's release profile is flatbed's, its lock file flatbed's,
//! and it builds offline), so only the flatbed crates are compiled again, not their
//! dependencies.

mod common;

use common::TestDir;
use std::path::Path;
use std::process::Command;

#[test]
fn the_crate_flatbed_new_writes_builds_and_runs_every_command() {
    let dir = TestDir::new("new-crate").expect("scratch directory");
    let krate = dir.join("pond");
    let status = Command::new(env!("CARGO_BIN_EXE_flatbed"))
        .args(["new", "pond", krate.to_str().expect("utf-8")])
        .status()
        .expect("flatbed starts");
    assert!(status.success(), "flatbed new: {status}");
    // CARGO_TARGET_TMPDIR is `<target>/tmp`.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("the target directory");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["test", "--release", "--offline"])
        .current_dir(&krate)
        .env("CARGO_TARGET_DIR", target)
        .output()
        .expect("cargo starts");
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "cargo test in the new crate:\n{text}");
    assert!(
        text.contains("every_command_runs_on_the_system ... ok"),
        "its command test ran:\n{text}"
    );
}
