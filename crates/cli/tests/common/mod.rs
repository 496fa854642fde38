//! Shared by the CLI integration tests: run the built `biped` binary.

use std::process::Command;

/// Run `biped` with `args`: (exit code, stdout, stderr).
pub fn biped(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(args)
        .output()
        .expect("run biped");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
