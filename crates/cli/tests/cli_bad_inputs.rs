//! The bad inputs of issue 14, one table: each is refused with exit code 2 (1 for "no fixed
//! point found") and a message on stderr naming the culprit (the flag or field, and the value),
//! within a time bound (the inputs that used to hang or read without end are among them).

mod common;
use common::biped_within;

use std::path::PathBuf;
use std::time::Duration;

/// A scratch directory with the files the table refers to.
fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-bad-inputs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gait5 = contact_phases::WalkerConfig::preset_toml("gait5").unwrap();
    let compass = contact_phases::WalkerConfig::preset_toml("compass-gait").unwrap();
    let edit = |text: &str, key: &str, line: &str| -> String {
        let mut done = false;
        let out: Vec<String> = text
            .lines()
            .map(|l| {
                if !done && l.starts_with(&format!("{key} =")) {
                    done = true;
                    line.to_string()
                } else {
                    l.to_string()
                }
            })
            .collect();
        assert!(done, "{key} not in the preset");
        out.join("\n") + "\n"
    };
    let files = [
        (
            "chatter.toml",
            edit(gait5, "chatter_fraction", "chatter_fraction = 2.0"),
        ),
        ("rtol.toml", edit(gait5, "rtol", "rtol = 1.0")),
        ("gravity.toml", edit(gait5, "gravity", "gravity = 0")),
        ("z2.toml", edit(compass, "z", "z = [0.1, 0.2]")),
    ];
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    // Over the 1 MiB limit, and valid TOML all the way (a comment).
    let big = format!("{compass}#{}\n", "x".repeat(1 << 20));
    std::fs::write(dir.join("big.toml"), big).unwrap();
    let fifo = dir.join("fifo.toml");
    if !fifo.exists() {
        let ok = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(ok, "mkfifo");
    }
    dir
}

/// (arguments, exit code, what stderr must contain, time bound in seconds).
type Case = (Vec<String>, i32, Vec<&'static str>, u64);

#[rustfmt::skip]
fn cases(dir: &std::path::Path) -> Vec<Case> {
    let f = |name: &str| dir.join(name).display().to_string();
    let out = f("out");
    let c = |args: &[&str], code: i32, names: &[&'static str]| -> Case {
        (
            args.iter().map(|s| s.to_string()).collect(),
            code,
            names.to_vec(),
            30,
        )
    };
    let tie_bogus = "ankle.k_b = 1.8 * ankle.bogus";
    let chatter = f("chatter.toml");
    let rtol = f("rtol.toml");
    let gravity = f("gravity.toml");
    let z2 = f("z2.toml");
    let big = f("big.toml");
    let fifo = f("fifo.toml");
    let mut v: Vec<Case> = vec![
        // Flags a mode does not use.
        c(&["sweep", "--b", "ankle.k_b=10:20:2", "--out", &out], 2, &["--b", "ankle.k_b"]),
        c(&["atlas", "--section", "knee-lock", "--out", &out], 2, &["--section", "knee-lock"]),
        c(&["continue", "--to", "30", "--section", "heel-strike", "--out", &out], 2, &["--section", "heel-strike"]),
        c(&["fixed-point", "--model", "simplest-walker", "--preset", "gait5"], 2, &["--preset", "gait5"]),
        c(&["fixed-point", "--model", "simplest-walker", "--trailing", "toe"], 2, &["--trailing", "toe"]),
        c(&["fixed-point", "--model", "compass-gait", "--section", "knee-lock"], 2, &["--section", "knee-lock"]),
        c(&["fixed-point", "--preset", "gait5", "--slope", "0.01"], 2, &["--slope", "0.01"]),
        c(&["simulate", "--dt", "NaN"], 2, &["--dt", "NaN"]),
        c(&["simulate", "--dt", "0.01"], 2, &["--out"]),
        // Two axes on one field; bad sweep values and ties, before any work.
        c(&["atlas", "--a", "ankle.k_a=10:20:2", "--b", "ankle.k_a=30:40:2", "--out", &out], 2, &["--a", "--b", "ankle.k_a", "same field"]),
        c(&["sweep", "--a", "ankle.k_a=-10:-5:3", "--out", &out], 2, &["--a", "ankle.k_a", "-10", "negative"]),
        c(&["sweep", "--a", "total_mass=-1:0:2", "--out", &out], 2, &["--a", "total_mass", "-1", "positive"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--tie", tie_bogus, "--out", &out], 2, &["--tie", "ankle.bogus"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--tie", "ankle.k_b = 2 * ankle.k_b", "--out", &out], 2, &["--tie", "circular"]),
        c(&["atlas", "--a", "ankle.k_a=10:20:2", "--b", "hip_torque.a=0:1:2", "--tie", "ankle.k_b = 2 * knee.stiffness", "--tie", "knee.stiffness = 0.5 * ankle.k_b", "--out", &out], 2, &["--tie", "circular"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--tie", "ankle.k_a = 2 * ankle.k_b", "--out", &out], 2, &["--tie", "ankle.k_a", "--a"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--tie", "ankle.k_b = 2 * ankle.k_a", "--tie", "ankle.k_b = 3 * ankle.k_a", "--out", &out], 2, &["--tie", "both set", "ankle.k_b"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--tie", "garbage", "--out", &out], 2, &["--tie", "garbage"]),
        c(&["sweep", "--a", "ankle.k_z=1:2:2", "--out", &out], 2, &["--a", "ankle.k_z"]),
        c(&["atlas", "--a", "ankle.k_a=1:2:0", "--out", &out], 2, &["--a", "ankle.k_a", "N"]),
        c(&["atlas", "--a", "ankle.k_a=2:1:3", "--out", &out], 2, &["--a", "ankle.k_a", "below"]),
        c(&["atlas", "--a", "ankle.k_a=0:NaN:3", "--out", &out], 2, &["--a", "ankle.k_a", "HI"]),
        c(&["atlas", "--settle", "100000000", "--out", &out], 2, &["--settle", "100000000"]),
        c(&["continue", "--to", "30", "--tie", "ankle.k_a = 2 * ankle.k_b", "--out", &out], 2, &["--tie", "--param"]),
        // reproduce.
        c(&["reproduce", "--atlas-n", "0", "--out", &out], 2, &["--atlas-n", "0"]),
        c(&["reproduce", "--basin-n", "0", "--out", &out], 2, &["--basin-n", "0"]),
        c(&["reproduce", "--basin-steps", "0", "--out", &out], 2, &["--basin-steps", "0"]),
        c(&["reproduce", "--quick", "--basin-n", "5", "--out", &out], 2, &["--quick", "--basin-n"]),
        c(&["reproduce", "--quick", "--atlas-n", "5", "--out", &out], 2, &["--quick", "--atlas-n"]),
        c(&["reproduce", "--atlas-n", "100000", "--out", &out], 2, &["--atlas-n", "100000"]),
        // search-actuation.
        c(&["search-actuation", "--gait", "5", "--velocity", "NaN", "--out", &f("a.toml")], 2, &["--velocity", "NaN"]),
        c(&["search-actuation", "--gait", "5", "--velocity", "-1", "--out", &f("a.toml")], 2, &["--velocity", "-1"]),
        c(&["search-actuation", "--gait", "5", "--budget", "0", "--out", &f("a.toml")], 2, &["--budget", "0"]),
        c(&["search-actuation", "--gait", "5", "--stage-budget", "0", "--out", &f("a.toml")], 2, &["--stage-budget", "0"]),
        c(&["search-actuation", "--gait", "5", "--stages", "0", "--out", &f("a.toml")], 2, &["--stages", "0"]),
        c(&["search-actuation", "--gait", "9", "--out", &f("a.toml")], 2, &["--gait", "9"]),
        c(&["search-actuation", "--gait", "5", "--ka", "-1", "--out", &f("a.toml")], 2, &["--ka", "-1"]),
        c(&["search-actuation", "--gait", "5", "--sigma", "0", "--out", &f("a.toml")], 2, &["--sigma", "0"]),
        c(&["search-actuation", "--gait", "5", "--ka", "1e300", "--out", &f("a.toml")], 2, &["--ka", "1e300"]),
        c(&["search-actuation", "--gait", "5", "--mass", "1e300", "--out", &f("a.toml")], 2, &["--mass", "1e300"]),
        c(&["search-actuation", "--gait", "5", "--mass", "NaN", "--out", &f("a.toml")], 2, &["--mass", "NaN"]),
        c(&["search-actuation", "--gait", "5", "--out", dir.to_str().unwrap()], 2, &["--out", "directory"]),
        // Tolerances against what f64 can deliver.
        c(&["fixed-point", "--tol", "1e9"], 2, &["--tol", "1e9"]),
        c(&["fixed-point", "--tol", "0"], 2, &["--tol", "0"]),
        c(&["fixed-point", "--tol", "NaN"], 2, &["--tol", "NaN"]),
        c(&["fixed-point", "--rtol", "1e-30"], 2, &["--rtol", "1e-30"]),
        c(&["fixed-point", "--rtol", "0.5"], 2, &["--rtol", "0.5"]),
        c(&["basin", "--conv-tol", "1e9", "--out", &out], 2, &["--conv-tol", "1e9"]),
        c(&["basin", "--conv-tol", "0", "--out", &out], 2, &["--conv-tol", "0"]),
        c(&["basin", "--basin-rtol", "1", "--out", &out], 2, &["--basin-rtol", "1"]),
        c(&["basin", "--basin-rtol", "1e-30", "--out", &out], 2, &["--basin-rtol", "1e-30"]),
        // fixed-point guesses; no fixed point found is exit 1, also with --json.
        c(&["fixed-point", "--guess", "1,2"], 2, &["--guess", "1,2", "4 values"]),
        c(&["fixed-point", "--guess", "NaN,0,0,0"], 2, &["--guess", "NaN"]),
        c(&["fixed-point", "--preset", "compass-gait", "--trailing", "toe"], 2, &["--trailing", "toe"]),
        c(&["fixed-point", "--guess", "1e13,0,0,0"], 2, &["--guess", "1e13"]),
        c(&["simulate", "--z", "0.1,0.2,0,1e13"], 2, &["--z", "1e13"]),
        c(&["sweep", "--a", "ankle.k_a=10:20:2", "--guess", "1,2", "--out", &out], 2, &["--guess", "1,2", "4 values"]),
        c(&["continue", "--to", "30", "--guess", "1,2", "--out", &out], 2, &["--guess", "1,2", "4 values"]),
        c(&["fixed-point", "--guess", "0.5,0.5,0,0"], 1, &[]),
        c(&["fixed-point", "--guess", "0.5,0.5,0,0", "--json"], 1, &[]),
        c(&["fixed-point", "--model", "simplest-walker", "--slope", "2"], 2, &["--slope"]),
        c(&["fixed-point", "--model", "bogus"], 2, &["--model", "bogus"]),
        c(&["fixed-point", "--section", "bogus"], 2, &["--section", "bogus"]),
        c(&["fixed-point", "--jacobian", "bogus"], 2, &["--jacobian", "bogus"]),
        c(&["fixed-point", "--preset", "prototype", "--section", "knee-lock", "--jacobian", "variational"], 2, &["--jacobian variational", "differences"]),
        // continue.
        c(&["continue", "--to", "-10", "--out", &out], 2, &["--to", "-10", "ankle.k_a"]),
        c(&["continue", "--to", "NaN", "--out", &out], 2, &["--to", "NaN"]),
        c(&["continue", "--param", "ankle.bogus", "--to", "3", "--out", &out], 2, &["--param", "ankle.bogus"]),
        c(&["continue", "--to", "30", "--step", "0", "--out", &out], 2, &["--step", "0"]),
        c(&["continue", "--to", "30", "--min-step", "10", "--max-step", "1", "--out", &out], 2, &["--min-step", "--max-step"]),
        c(&["continue", "--to", "30", "--max-points", "0", "--out", &out], 2, &["--max-points", "0"]),
        // Bounded inputs: threads, output size, configuration files.
        c(&["fixed-point", "--threads", "100000"], 2, &["--threads", "100000"]),
        c(&["fixed-point", "--threads", "0"], 2, &["--threads", "0"]),
        c(&["simulate", "--out", &out, "--dt", "1e-9"], 2, &["--dt", "--steps", "rows"]),
        c(&["simulate", "--out", &out, "--dt", "1e-6"], 2, &["--dt", "--steps", "rows"]),
        c(&["simulate", "--out", &out, "--dt", "5e-7", "--steps", "1", "--config", &z2], 2, &["--dt", "5e-7", "1e-6"]),
        c(&["simulate", "--json", "--steps", "1000000000"], 2, &["--steps", "--json"]),
        c(&["simulate", "--config", "/dev/zero"], 2, &["/dev/zero", "regular file"]),
        c(&["simulate", "--config", "/dev/urandom"], 2, &["/dev/urandom", "regular file"]),
        c(&["simulate", "--config", &fifo], 2, &["fifo.toml", "regular file"]),
        c(&["simulate", "--config", &big], 2, &["big.toml", "bytes"]),
        c(&["model", "--config", &big], 2, &["big.toml", "bytes"]),
        c(&["fixed-point", "--config", "/dev/zero"], 2, &["/dev/zero"]),
        c(&["simulate", "--config", dir.to_str().unwrap()], 2, &["regular file"]),
        // Messages about the value, naming the right thing.
        c(&["simulate", "--steps", "-3"], 2, &["--steps", "-3"]),
        c(&["simulate", "--steps", "0"], 2, &["--steps", "0"]),
        c(&["basin", "--steps", "-3", "--out", &out], 2, &["--steps", "-3"]),
        c(&["simulate", "--z", "1,2"], 2, &["--z", "1,2"]),
        c(&["simulate", "--z", "0.1,NaN,0,0"], 2, &["--z", "NaN"]),
        c(&["simulate", "--trailing", "bogus"], 2, &["--trailing", "bogus"]),
        c(&["simulate", "--config", &z2], 2, &["start.z", "z2.toml"]),
        c(&["basin", "--axes", "theta1,bogus", "--out", &out], 2, &["--axes", "bogus"]),
        c(&["basin", "--axes", "theta1,theta1", "--out", &out], 2, &["--axes", "theta1"]),
        c(&["basin", "--x", "0:1:0", "--out", &out], 2, &["--x", "0:1:0"]),
        c(&["basin", "--y", "a:b", "--out", &out], 2, &["--y", "a:b"]),
        c(&["basin", "--shard", "3/2", "--out", &out], 2, &["--shard", "3/2"]),
        // Library validation of configuration fields, reported with exit 2.
        c(&["simulate", "--config", &chatter], 2, &["chatter.toml", "sim.chatter_fraction", "2"]),
        c(&["simulate", "--config", &rtol], 2, &["rtol.toml", "sim.rtol", "1"]),
        c(&["simulate", "--config", &gravity], 2, &["gravity.toml", "gravity", "0"]),
        c(&["fixed-point", "--config", &gravity], 2, &["gravity.toml", "gravity"]),
        c(&["sweep", "--config", &chatter, "--out", &out], 2, &["sim.chatter_fraction"]),
    ];
    // Output paths are checked before any work: at once, not after the search.
    let dev_null = |args: &[&str], names: &[&'static str]| -> Case {
        let mut c = c(args, 2, names);
        c.3 = 3;
        c
    };
    v.extend([
        dev_null(&["search-actuation", "--gait", "5", "--out", "/dev/null/x.toml"], &["--out", "/dev/null/x.toml"]),
        dev_null(&["basin", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
        dev_null(&["atlas", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
        dev_null(&["sweep", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
        dev_null(&["continue", "--to", "30", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
        dev_null(&["simulate", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
        dev_null(&["reproduce", "--out", "/dev/null/x"], &["--out", "/dev/null/x"]),
    ]);
    v
}

#[test]
fn every_bad_input_is_refused_naming_the_culprit() {
    let dir = scratch();
    let table = cases(&dir);
    let mut wrong = Vec::new();
    for (args, code, names, secs) in &table {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (got, _out, err, in_time) = biped_within(&a, Duration::from_secs(*secs));
        let missing: Vec<&&str> = names.iter().filter(|n| !err.contains(**n)).collect();
        if !in_time || got != *code || !missing.is_empty() {
            wrong.push(format!(
                "biped {}: exit {got} (want {code}){}, stderr missing {missing:?}:\n{err}",
                args.join(" "),
                if in_time { "" } else { ", TIMED OUT" }
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        wrong.is_empty(),
        "{} of {} bad inputs not refused as they should be:\n{}",
        wrong.len(),
        table.len(),
        wrong.join("\n")
    );
}

#[test]
fn no_fixed_point_in_json_is_exit_1_with_converged_false() {
    let (code, out, _err, in_time) = biped_within(
        &["fixed-point", "--guess", "0.5,0.5,0,0", "--json"],
        Duration::from_secs(30),
    );
    assert!(in_time);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["converged"], false);
}
