//! Makes `cargo test` build the `executor` binary (cargo builds a package's binaries for its
//! integration tests), which the end-to-end tests in `tests/executor_cli.rs` run, and checks
//! that it starts.

use std::process::Command;

#[test]
fn the_binary_prints_its_version() {
    let o = Command::new(env!("CARGO_BIN_EXE_executor"))
        .arg("--version")
        .output()
        .expect("run executor");
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("executor "));
}
