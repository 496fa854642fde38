//! The analysis commands as a user runs them: `biped fixed-point --json` for the simplest
//! walker (Garcia et al. 1998: theta* = 0.2003109, step length 2 sin(theta*)) and the
//! compass gait (stable, seconds and metres), a basin written to CSV/PNG/SVG, and a basin
//! run as two shards that `biped merge` joins into exactly the unsharded CSV.

mod common;
use common::biped;

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("biped-cli-search-{}-{name}", std::process::id()))
}

#[test]
fn fixed_point_json_of_the_simplest_walker() {
    let (code, out, err) = biped(&[
        "fixed-point",
        "--model",
        "simplest-walker",
        "--slope",
        "0.009",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for key in [
        "model",
        "converged",
        "fixed_point",
        "multipliers",
        "max_multiplier",
        "stable",
        "gait",
        "sequence",
        "step_length",
        "step_time",
        "velocity",
        "specific_resistance",
        "newton",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["converged"], true);
    let th = v["fixed_point"]["theta"].as_f64().unwrap();
    assert!((th - 0.2003109).abs() < 1e-7);
    assert!((v["fixed_point"]["dtheta"].as_f64().unwrap() + 0.1998325).abs() < 1e-7);
    assert!((v["step_length"].as_f64().unwrap() - 2.0 * th.sin()).abs() < 1e-12);
    assert_eq!(v["stable"], true);
    assert!(v["newton"]["iterations"].as_u64().unwrap() >= 1);
    assert!(v["newton"]["residuals"].as_array().unwrap().len() >= 2);
    assert_eq!(v["newton"]["jacobian"], "variational");
}

#[test]
fn fixed_point_jacobian_choice_gives_the_same_multipliers() {
    // The simplest walker's multipliers by the variational equations and by central
    // differences agree to the differences' h^2 truncation (~4e-8 in dP/dz).
    let run = |method: &str| {
        let (code, out, err) = biped(&[
            "fixed-point",
            "--model",
            "simplest-walker",
            "--slope",
            "0.009",
            "--json",
            "--jacobian",
            method,
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["newton"]["jacobian"], method);
        let m = v["multipliers"][0].as_array().unwrap().clone();
        (m[0].as_f64().unwrap(), m[1].as_f64().unwrap())
    };
    let (a, b) = (run("variational"), run("differences"));
    assert!(
        (a.0 - b.0).abs() < 1e-7 && (a.1 - b.1).abs() < 1e-7,
        "{a:?} {b:?}"
    );
    assert!((a.0 - -0.190099841).abs() < 1e-9 && (a.1 - 0.557598777).abs() < 1e-9);
}

#[test]
fn fixed_point_json_of_the_compass_gait() {
    let (code, out, _) = biped(&["fixed-point", "--preset", "compass-gait", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["stable"], true);
    assert!(v["max_multiplier"].as_f64().unwrap() < 1.0);
    assert_eq!(v["multipliers"].as_array().unwrap().len(), 4);
    assert!((v["step_time"].as_f64().unwrap() - 0.7345).abs() < 1e-3);

    // The reduced-coordinate fast path finds the same gait; a seven-link preset is refused
    // with exit code 2 and the field that rules it out.
    let (code, out2, err) = biped(&["fixed-point", "--model", "compass-gait", "--json"]);
    assert_eq!(code, 0, "{err}");
    let w: serde_json::Value = serde_json::from_str(out2.trim()).unwrap();
    assert_eq!(w["stable"], true);
    for k in ["theta1", "theta2", "dtheta1", "dtheta2"] {
        let (a, b) = (v["fixed_point"][k].as_f64(), w["fixed_point"][k].as_f64());
        assert!((a.unwrap() - b.unwrap()).abs() < 1e-9, "{k}: {a:?} {b:?}");
    }
    let (code, _, err) = biped(&[
        "fixed-point",
        "--model",
        "compass-gait",
        "--preset",
        "gait3",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("walker.topology.knees"), "{err}");
}

#[test]
fn basin_shards_merge_to_the_whole() {
    let common = [
        "basin",
        "--model",
        "simplest-walker",
        "--x",
        "0.17:0.23:7",
        "--y",
        "-0.26:-0.14:7",
        "--steps",
        "15",
    ];
    let whole = tmp("whole");
    let mut args: Vec<&str> = common.to_vec();
    let w = whole.to_str().unwrap().to_string();
    args.extend(["--out", &w]);
    let (code, out, err) = biped(&args);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("converged fraction"));
    for f in ["basin.csv", "basin.json", "basin.png", "basin.svg"] {
        assert!(whole.join(f).exists(), "{f}");
    }
    let mut dirs = Vec::new();
    for k in 1..=2 {
        let d = tmp(&format!("s{k}")).to_str().unwrap().to_string();
        let sh = format!("{k}/2");
        let mut a: Vec<&str> = common.to_vec();
        a.extend(["--out", &d, "--shard", &sh]);
        assert_eq!(biped(&a).0, 0);
        dirs.push(d);
    }
    let merged = tmp("merged").to_str().unwrap().to_string();
    let (code, _, err) = biped(&["merge", &dirs[0], &dirs[1], "--out", &merged]);
    assert_eq!(code, 0, "{err}");
    let a = std::fs::read_to_string(whole.join("basin.csv")).unwrap();
    let b = std::fs::read_to_string(std::path::Path::new(&merged).join("basin.csv")).unwrap();
    assert_eq!(a, b);
    let (code, _, _) = biped(&["merge", &dirs[0], "--out", &merged]);
    assert_eq!(code, 2, "a missing shard is refused");
}

#[test]
fn bad_search_arguments_exit_with_code_2() {
    for args in [
        vec!["fixed-point", "--model", "nine-link"],
        vec!["basin", "--model", "simplest-walker", "--shard", "3/2"],
        vec!["atlas", "--a", "ankle.k_z=1:2:2"],
        vec!["continue", "--to", "x"],
    ] {
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
    }
}

#[test]
fn fixed_point_at_the_knee_lock_section() {
    let (code, out, err) = biped(&[
        "fixed-point",
        "--preset",
        "prototype",
        "--section",
        "knee-lock",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["converged"], true);
    assert_eq!(v["gait"], "5");
    // The same gait as at the foot-strike section: the same period and dominant multiplier.
    assert!((v["step_time"].as_f64().unwrap() - 1.3303).abs() < 1e-3);
    assert!((v["max_multiplier"].as_f64().unwrap() - 0.7423).abs() < 1e-3);
    let (code, _, _) = biped(&["fixed-point", "--section", "mid-swing"]);
    assert_eq!(code, 2);
}

/// `continue --model compass-gait` (issue 11, item 4): the reduced compass path continued in
/// slope gives the branch that `--preset compass-gait` gives through the general engine (the
/// same parameter steps, fixed points to 1e-9); `search-actuation --model` is refused with
/// exit code 2, naming the flag: the reference walkers are passive.
#[test]
fn continue_on_the_reduced_compass_path_agrees_with_the_general_engine() {
    let run = |model: &[&str], name: &str| {
        let out = tmp(name);
        let o = out.to_str().unwrap().to_string();
        let mut args = vec![
            "continue", "--param", "slope", "--to", "0.045", "--step", "0.004",
        ];
        args.extend([
            "--min-step",
            "1e-5",
            "--max-step",
            "0.005",
            "--json",
            "--out",
            &o,
        ]);
        args.extend(model);
        let (code, text, err) = biped(&args);
        assert_eq!(code, 0, "{err}");
        assert!(out.join("branch.csv").is_file());
        let _ = std::fs::remove_dir_all(&out);
        serde_json::from_str::<serde_json::Value>(text.trim()).unwrap()
    };
    let general = run(&["--preset", "compass-gait"], "cont-general");
    let reduced = run(&["--model", "compass-gait"], "cont-reduced");
    assert_eq!(general["end"]["end"], "reached");
    assert_eq!(reduced["end"]["end"], "reached");
    let (g, r) = (
        general["points"].as_array().unwrap(),
        reduced["points"].as_array().unwrap(),
    );
    assert!(g.len() >= 3);
    assert_eq!(g.len(), r.len());
    for (a, b) in g.iter().zip(r) {
        assert_eq!(a["p"], b["p"]);
        for (x, y) in a["z"]
            .as_array()
            .unwrap()
            .iter()
            .zip(b["z"].as_array().unwrap())
        {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() < 1e-9, "{a} {b}");
        }
    }
    let (code, _, err) = biped(&[
        "search-actuation",
        "--model",
        "compass-gait",
        "--gait",
        "5",
        "--out",
        "x.toml",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--model compass-gait") && err.contains("passive"),
        "{err}"
    );
}

#[test]
fn atlas_branch_follows_the_gait_and_refuses_what_it_cannot_do() {
    let dir = tmp("atlas-branch");
    let d = dir.to_str().unwrap();
    let (code, out, err) = biped(&[
        "atlas",
        "--model",
        "compass-gait",
        "--branch",
        "--a",
        "slope=-0.01:0.08:10",
        "--b",
        "walker.hip_mass=0.3:0.7:5",
        "--out",
        d,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["points"], 50);
    let found = v["found"].as_u64().unwrap();
    assert!((30..50).contains(&found), "{v}");
    // The CSV says how each node was found: the start, or from a neighbour.
    let csv = std::fs::read_to_string(dir.join("atlas.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.ends_with(",start")).count(), 1);
    assert!(csv
        .lines()
        .any(|l| l.ends_with(",row above") || l.ends_with(",row below")));
    assert!(dir.join("atlas.png").exists());
    // One axis, or shards: refused.
    for extra in [vec!["--b", "none"], vec!["--shard", "1/2"]] {
        let mut args = vec!["atlas", "--model", "compass-gait", "--branch", "--out", d];
        args.extend(extra);
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("--branch"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
