//! Checkpoint and resume of `basin`, `atlas` and `sweep`, and the refusals of `merge` (issue
//! 14, items 5 and 6). A run stopped part-way (the `BIPED_CHECKPOINT_STOP_AFTER` hook, or a
//! real SIGKILL) leaves its finished points in `<kind>.partial` and an `INCOMPLETE` marker,
//! no final result; `--resume` computes the rest, and the outputs are byte for byte those of
//! an uninterrupted run, also per shard and merged, whatever the thread counts.

mod common;
use common::biped;

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("biped-cli-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// Run `biped` with `BIPED_CHECKPOINT_STOP_AFTER=after`: (exit code, stderr).
fn biped_stopped(args: &[&str], after: usize) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(args)
        .env("BIPED_CHECKPOINT_STOP_AFTER", after.to_string())
        .output()
        .expect("run biped");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn run(args: &[&str]) -> String {
    let (code, out, err) = biped(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    out
}

fn with<S: AsRef<str>>(base: &[S], more: &[&str]) -> Vec<String> {
    base.iter()
        .map(|a| a.as_ref().to_string())
        .chain(more.iter().map(|a| a.to_string()))
        .collect()
}

fn refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn partial_lines(p: &Path) -> usize {
    std::fs::read_to_string(p).map_or(0, |t| t.lines().count())
}

const BASIN: [&str; 9] = [
    "basin",
    "--model",
    "simplest-walker",
    "--x",
    "0.17:0.23:9",
    "--y",
    "-0.26:-0.14:9",
    "--steps",
    "15",
];

#[test]
fn a_stopped_basin_resumes_to_the_uninterrupted_result() {
    let whole = tmp("basin-whole");
    let whole_out = run(&refs(&with(&BASIN, &["--out", &s(&whole)])));
    assert!(!whole.join("INCOMPLETE").exists());
    assert!(!whole.join("basin.partial").exists());

    // A stale, finished result of another grid in the same directory.
    let dir = tmp("basin-stopped");
    run(&refs(&with(
        &BASIN[..3],
        &[
            "--x",
            "0.18:0.2:3",
            "--y",
            "-0.2:-0.19:3",
            "--out",
            &s(&dir),
        ],
    )));
    assert!(dir.join("basin.csv").exists());

    let args = with(&BASIN, &["--out", &s(&dir), "--threads", "2"]);
    let (code, err) = biped_stopped(&refs(&args), 20);
    assert_eq!(code, 3, "{err}");
    // Marked incomplete, the stale result gone, the finished points on disk.
    assert!(dir.join("INCOMPLETE").exists());
    for f in ["basin.csv", "basin.json", "basin.png"] {
        assert!(!dir.join(f).exists(), "stale {f} left");
    }
    let partial = dir.join("basin.partial");
    let n = partial_lines(&partial);
    assert!((21..81).contains(&n), "{n} lines");
    // A torn last line, as a kill in the middle of a write leaves it.
    let mut text = std::fs::read_to_string(&partial).unwrap();
    text.push_str("57,6,3,0.2,-0.1");
    std::fs::write(&partial, text).unwrap();

    let resumed = with(&BASIN, &["--out", &s(&dir), "--threads", "1", "--resume"]);
    let out = run(&refs(&resumed));
    for f in ["basin.csv", "basin.json"] {
        assert_eq!(read(&whole.join(f)), read(&dir.join(f)), "{f}");
    }
    assert_eq!(
        out.replace(&s(&dir), "DIR"),
        whole_out.replace(&s(&whole), "DIR")
    );
    assert!(!dir.join("INCOMPLETE").exists());
    assert!(!partial.exists());
    // Resuming a finished run changes nothing.
    run(&refs(&resumed));
    assert_eq!(read(&whole.join("basin.csv")), read(&dir.join("basin.csv")));
}

#[test]
fn a_killed_basin_resumes_to_the_uninterrupted_result() {
    let base = [
        "basin",
        "--model",
        "simplest-walker",
        "--x",
        "0.17:0.23:150",
        "--y",
        "-0.26:-0.14:150",
        "--steps",
        "30",
    ];
    let whole = tmp("kill-whole");
    run(&refs(&with(
        &base,
        &["--out", &s(&whole), "--threads", "1"],
    )));
    let dir = tmp("kill-run");
    let args = with(&base, &["--out", &s(&dir), "--threads", "2"]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let partial = dir.join("basin.partial");
    let t0 = std::time::Instant::now();
    while partial_lines(&partial) < 200 && t0.elapsed().as_secs() < 60 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let _ = child.kill();
    let status = child.wait().unwrap();
    if !status.success() {
        // Killed part-way: no final result yet.
        assert!(dir.join("INCOMPLETE").exists());
        assert!(!dir.join("basin.csv").exists());
    }
    run(&refs(&with(&base, &["--out", &s(&dir), "--resume"])));
    for f in ["basin.csv", "basin.json"] {
        assert_eq!(read(&whole.join(f)), read(&dir.join(f)), "{f}");
    }
}

const ATLAS: [&str; 7] = [
    "atlas",
    "--preset",
    "compass-gait",
    "--a",
    "slope=0.045:0.06:4",
    "--b",
    "total_mass=5:15:3",
];

#[test]
fn resumed_shards_merge_to_the_unsharded_run() {
    // Atlas: shard 1/2 stopped after one row (3 points), resumed; merged with shard 2/2.
    let whole = tmp("atlas-whole");
    run(&refs(&with(&ATLAS, &["--out", &s(&whole)])));
    let s1 = tmp("atlas-s1");
    let s2 = tmp("atlas-s2");
    let a1 = with(&ATLAS, &["--shard", "1/2", "--out", &s(&s1)]);
    // One thread, so that exactly one row is written before the hook stops the run: with
    // two, the other thread's row may land in the file before the exit.
    let (code, err) = biped_stopped(&refs(&with(&a1, &["--threads", "1"])), 3);
    assert_eq!(code, 3, "{err}");
    assert_eq!(partial_lines(&s1.join("atlas.partial")), 4);
    run(&refs(&with(&a1, &["--resume", "--threads", "1"])));
    run(&refs(&with(&ATLAS, &["--shard", "2/2", "--out", &s(&s2)])));
    let merged = tmp("atlas-merged");
    run(&["merge", &s(&s1), &s(&s2), "--out", &s(&merged)]);
    // The figures too: the shards carry the unsharded run's title.
    for f in ["atlas.csv", "atlas.json", "atlas.svg", "atlas.png"] {
        assert_eq!(read(&whole.join(f)), read(&merged.join(f)), "{f}");
    }

    // Basin: three shards, each stopped and resumed.
    let whole = tmp("basin-whole-3");
    run(&refs(&with(&BASIN, &["--out", &s(&whole)])));
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("basin-s{k}"));
        let sh = format!("{k}/3");
        let a = with(&BASIN, &["--shard", &sh, "--out", &s(&d)]);
        assert_eq!(biped_stopped(&refs(&a), 5 * k).0, 3);
        run(&refs(&with(&a, &["--resume"])));
        dirs.push(s(&d));
    }
    let merged = tmp("basin-merged-3");
    run(&["merge", &dirs[2], &dirs[0], &dirs[1], "--out", &s(&merged)]);
    for f in ["basin.csv", "basin.json", "basin.svg", "basin.png"] {
        assert_eq!(read(&whole.join(f)), read(&merged.join(f)), "{f}");
    }
}

#[test]
fn a_sweep_resumes() {
    let base = [
        "sweep",
        "--preset",
        "compass-gait",
        "--a",
        "slope=0.04:0.06:5",
    ];
    let whole = tmp("sweep-whole");
    run(&refs(&with(&base, &["--out", &s(&whole)])));
    let dir = tmp("sweep-run");
    let a = with(&base, &["--out", &s(&dir)]);
    assert_eq!(biped_stopped(&refs(&a), 2).0, 3);
    assert!(dir.join("sweep.partial").exists());
    run(&refs(&with(&a, &["--resume"])));
    for f in ["sweep.csv", "sweep.json"] {
        assert_eq!(read(&whole.join(f)), read(&dir.join(f)), "{f}");
    }
    // --resume with nothing to resume starts afresh (a job array may always pass it).
    let fresh = tmp("sweep-fresh");
    run(&refs(&with(&base, &["--out", &s(&fresh), "--resume"])));
    for f in ["sweep.csv", "sweep.json"] {
        assert_eq!(read(&whole.join(f)), read(&fresh.join(f)), "{f}");
    }
}

#[test]
fn resume_refuses_another_runs_checkpoint() {
    let dir = tmp("mismatch");
    let a = with(&BASIN, &["--out", &s(&dir)]);
    assert_eq!(biped_stopped(&refs(&a), 10).0, 3);
    // Another grid, another step count, another shard: each refused, the file named.
    let mut coarser = BASIN;
    coarser[4] = "0.17:0.23:8";
    for other in [
        with(&BASIN[..8], &["16", "--out", &s(&dir), "--resume"]),
        with(&coarser, &["--out", &s(&dir), "--resume"]),
        with(&BASIN, &["--shard", "1/2", "--out", &s(&dir), "--resume"]),
    ] {
        let (code, _, err) = biped(&refs(&other));
        assert_eq!(code, 2, "{other:?}: {err}");
        assert!(err.contains("basin.partial"), "{err}");
        assert!(err.contains("another run"), "{err}");
    }
    // The checkpoint is left as it was and still resumes.
    run(&refs(&with(&a, &["--resume"])));
    // A finished result of another run is not taken for this one.
    let (code, _, err) = biped(&refs(&with(
        &BASIN[..8],
        &["16", "--out", &s(&dir), "--resume"],
    )));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("finished basin of another run"), "{err}");
}

#[test]
fn merge_refuses_what_does_not_fit() {
    let shard = |k: usize, n: usize, steps: &str, name: &str| {
        let d = tmp(name);
        let sh = format!("{k}/{n}");
        run(&refs(&with(
            &BASIN[..8],
            &[steps, "--shard", &sh, "--out", &s(&d)],
        )));
        d
    };
    let s1 = shard(1, 2, "15", "m-s1");
    let s2 = shard(2, 2, "15", "m-s2");
    let refuse = |args: &[&str], culprit: &str| {
        let (code, _, err) = biped(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(culprit), "{args:?}: `{culprit}` not in: {err}");
    };
    // --out is an input, also spelled differently.
    let other_spelling = format!(
        "{}/../{}",
        s(&s2),
        s2.file_name().unwrap().to_str().unwrap()
    );
    refuse(
        &["merge", &s(&s1), &s(&s2), "--out", &other_spelling],
        "--out",
    );
    refuse(&["merge", &s(&s1), &s(&s2), "--out", &s(&s1)], &s(&s1));
    // A missing shard, a shard given twice.
    refuse(&["merge", &s(&s1), "--out", &s(&tmp("m-o1"))], "shard 2/2");
    refuse(
        &["merge", &s(&s1), &s(&s1), "--out", &s(&tmp("m-o2"))],
        "given twice",
    );
    // A shard of another run (another step count: another specification).
    let other = shard(2, 2, "16", "m-other");
    refuse(
        &["merge", &s(&s1), &s(&other), "--out", &s(&tmp("m-o3"))],
        &s(&other),
    );
    // Basin and atlas shards mixed.
    let atlas = tmp("m-atlas");
    run(&refs(&with(
        &ATLAS,
        &["--shard", "2/2", "--out", &s(&atlas)],
    )));
    refuse(
        &["merge", &s(&s1), &s(&atlas), "--out", &s(&tmp("m-o4"))],
        &format!("{}: holds an atlas, not a basin", s(&atlas)),
    );
    // An outcome edited to nonsense; a grid point moved.
    let edited = tmp("m-edited");
    std::fs::create_dir_all(&edited).unwrap();
    for f in ["basin.json", "basin.csv"] {
        std::fs::copy(s2.join(f), edited.join(f)).unwrap();
    }
    let csv = std::fs::read_to_string(s2.join("basin.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    f[5] = "xyzzy".into();
    lines[2] = f.join(",");
    std::fs::write(edited.join("basin.csv"), lines.join("\n") + "\n").unwrap();
    refuse(
        &["merge", &s(&s1), &s(&edited), "--out", &s(&tmp("m-o5"))],
        "xyzzy",
    );
    refuse(
        &["merge", &s(&s1), &s(&edited), "--out", &s(&tmp("m-o5"))],
        &s(&edited),
    );
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    f[3] = "0.5".into();
    lines[2] = f.join(",");
    std::fs::write(edited.join("basin.csv"), lines.join("\n") + "\n").unwrap();
    refuse(
        &["merge", &s(&s1), &s(&edited), "--out", &s(&tmp("m-o6"))],
        &format!("{}: cell", s(&edited)),
    );
    // An unfinished shard.
    let unfinished = tmp("m-unfinished");
    let a = with(&BASIN, &["--shard", "2/2", "--out", &s(&unfinished)]);
    assert_eq!(biped_stopped(&refs(&a), 3).0, 3);
    refuse(
        &["merge", &s(&s1), &s(&unfinished), "--out", &s(&tmp("m-o7"))],
        &format!("{}: an unfinished run", s(&unfinished)),
    );
    // The good pair merges.
    run(&["merge", &s(&s1), &s(&s2), "--out", &s(&tmp("m-ok"))]);
}
