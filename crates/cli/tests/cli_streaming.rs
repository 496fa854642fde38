//! Streaming: `simulate` prints each step as it is computed (a table row, or a JSON line with
//! `--jsonl`, the same values as `--json`'s one object), and the long commands report progress
//! on stderr (plain lines when stderr is not a terminal).

mod common;
use common::biped;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The first `n` lines of `biped args` on stdout and how long they took; the run is then killed.
fn first_lines(args: &[&str], n: usize) -> (Vec<String>, Duration) {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("run biped");
    let out = child.stdout.take().expect("stdout");
    let mut lines = Vec::new();
    for line in BufReader::new(out).lines() {
        lines.push(line.expect("a line"));
        if lines.len() == n {
            break;
        }
    }
    let took = t0.elapsed();
    let _ = child.kill();
    let _ = child.wait();
    (lines, took)
}

#[test]
fn a_long_walk_shows_its_first_steps_at_once() {
    // 3000 steps of gait5 take minutes; the header and the first step come within seconds.
    let (lines, took) = first_lines(&["simulate", "--preset", "gait5", "--steps", "3000"], 3);
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(lines[2].trim_start().starts_with('0'), "{lines:?}");
    assert!(took < Duration::from_secs(10), "first step after {took:?}");
    let (lines, took) = first_lines(
        &[
            "simulate", "--preset", "gait5", "--steps", "3000", "--jsonl",
        ],
        1,
    );
    let v: serde_json::Value = serde_json::from_str(&lines[0]).unwrap();
    assert_eq!(v["index"], 0);
    assert!(took < Duration::from_secs(10), "first step after {took:?}");
}

#[test]
fn json_lines_are_the_steps_of_the_json_object() {
    let args = ["simulate", "--preset", "compass-gait", "--steps", "4"];
    let (code, whole, err) = biped(&[&args[..], &["--json"]].concat());
    assert_eq!(code, 0, "{err}");
    let (code, lines, err) = biped(&[&args[..], &["--jsonl"]].concat());
    assert_eq!(code, 0, "{err}");
    let whole: serde_json::Value = serde_json::from_str(whole.trim()).unwrap();
    let steps: Vec<serde_json::Value> = lines
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(steps.len(), 4);
    assert_eq!(whole["steps"].as_array().unwrap(), &steps);
}

#[test]
fn fixed_point_reports_progress_on_stderr() {
    let (code, out, err) = biped(&["fixed-point", "--preset", "compass-gait"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("fixed point"), "{out}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("fixed-point: step-map evaluation 1:")),
        "{err}"
    );
}
