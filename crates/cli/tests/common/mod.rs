//! Shared by the CLI integration tests: run the built `biped` binary.

use std::process::Command;

/// Run `biped` with `args`: (exit code, stdout, stderr).
#[allow(dead_code)]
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

/// Run `biped` with `args`, killed after `limit`: (exit code, stdout, stderr, finished in time).
#[allow(dead_code)]
pub fn biped_within(args: &[&str], limit: std::time::Duration) -> (i32, String, String, bool) {
    use std::io::Read;
    let mut child = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run biped");
    // Drain the pipes while waiting, so a chatty child cannot block on a full pipe.
    let mut out_pipe = child.stdout.take().expect("stdout");
    let mut err_pipe = child.stderr.take().expect("stderr");
    let out_t = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out_pipe.read_to_end(&mut s);
        s
    });
    let err_t = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err_pipe.read_to_end(&mut s);
        s
    });
    let t0 = std::time::Instant::now();
    let (code, in_time) = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break (status.code().unwrap_or(-1), true);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break (-1, false);
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let out = out_t.join().unwrap_or_default();
    let err = err_t.join().unwrap_or_default();
    (
        code,
        String::from_utf8_lossy(&out).into_owned(),
        String::from_utf8_lossy(&err).into_owned(),
        in_time,
    )
}
