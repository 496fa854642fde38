//! `biped gait`: a gait by its imposed phase sequence (issue 12, item 7). The walking presets'
//! own sequences give their orbits, admissible, checked by the free engine and with their
//! multipliers; `--out` writes a configuration that `fixed-point` reads back to the same gait;
//! bad input exits 2 naming the flag or the label.

mod common;
use common::biped;

use serde_json::Value;

const GAIT5: &str = "*[Heel,Air,stop] *[Heel,Air,free] *touchdown(toe1) B C D E G I J M";

fn json(args: &[&str]) -> Value {
    let (code, out, err) = biped(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

#[test]
fn the_gait5_preset_by_its_sequence() {
    let v = json(&["gait", "--preset", "gait5", "--sequence", GAIT5, "--json"]);
    assert_eq!(v["converged"], true);
    assert_eq!(v["sequence"], GAIT5);
    assert!(v["margin"].as_f64().unwrap() > 0.0, "{v}");
    assert!(!v["binding"].as_str().unwrap().is_empty());
    // The free engine follows the sequence back to the section state.
    assert_eq!(v["check"]["sequence"], GAIT5);
    assert!(v["check"]["max_state_diff"].as_f64().unwrap() < 1e-8, "{v}");
    // Its multipliers, as fixed-point gives them.
    let fp = json(&["fixed-point", "--preset", "gait5", "--json"]);
    let m = v["multipliers"].as_array().unwrap();
    let n = fp["multipliers"].as_array().unwrap();
    assert_eq!(m.len(), n.len());
    assert_eq!(v["stable"], fp["stable"]);
    for (name, x) in fp["fixed_point"].as_object().unwrap() {
        let y = v["fixed_point"][name].as_f64().unwrap();
        assert!((x.as_f64().unwrap() - y).abs() < 1e-8, "{name}: {x} vs {y}");
    }
    let (l, t) = (
        v["step_length"].as_f64().unwrap(),
        v["step_time"].as_f64().unwrap(),
    );
    assert!((v["velocity"].as_f64().unwrap() - l / t).abs() < 1e-12);
    assert!((l - fp["step_length"].as_f64().unwrap()).abs() < 1e-8);
    assert!(v["specific_resistance"].as_f64().unwrap() > 0.0);
}

/// `--scuff-depth`: the gait-5 orbit's swing toe passes under the ground in `D` (the margin
/// ignores it by default, as the free engine allows it); allowed only 5 mm, that scuff binds,
/// by the depth the free engine reports for the same step less 5 mm.
#[test]
fn a_scuff_deeper_than_allowed_binds_the_margin() {
    let v = json(&[
        "gait",
        "--preset",
        "gait5",
        "--sequence",
        GAIT5,
        "--scuff-depth",
        "0.005",
        "--json",
    ]);
    assert_eq!(v["converged"], true);
    assert_eq!(v["binding"], "D: toe2 scuff", "{v}");
    let margin = v["margin"].as_f64().unwrap();
    let sim = json(&["simulate", "--preset", "gait5", "--steps", "1", "--json"]);
    let depth = sim["steps"][0]["max_scuff_depth"].as_f64().unwrap();
    assert!(depth > 0.005, "{depth}");
    // Over the leg length (1 l): 5 mm less the free engine's depth, to the sampling of both.
    assert!(
        (margin - (0.005 - depth)).abs() < 1e-4,
        "{margin} vs {depth}"
    );
    let (code, _, err) = biped(&[
        "gait",
        "--preset",
        "gait5",
        "--sequence",
        GAIT5,
        "--scuff-depth",
        "-1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--scuff-depth"), "{err}");
}

#[test]
fn the_compass_gait_by_its_sequence_and_out_writes_a_runnable_configuration() {
    let dir = std::env::temp_dir().join(format!("biped-cli-gait-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("compass.toml");
    let out_s = out.to_str().unwrap();
    let v = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--json",
        "--out",
        out_s,
    ]);
    assert_eq!(v["converged"], true);
    assert_eq!(v["stable"], true);
    let fp = json(&["fixed-point", "--config", out_s, "--json"]);
    for (name, x) in v["fixed_point"].as_object().unwrap() {
        let y = fp["fixed_point"][name].as_f64().unwrap();
        assert!((x.as_f64().unwrap() - y).abs() < 1e-8, "{name}: {x} vs {y}");
    }
    // A target and a free torque: 2% faster.
    let v0 = v["velocity"].as_f64().unwrap();
    let target = format!("velocity={}", 1.02 * v0);
    let w = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--free",
        "hip_torque.b=-1:1",
        "--target",
        &target,
        "--json",
    ]);
    assert_eq!(w["converged"], true);
    assert!(
        (w["velocity"].as_f64().unwrap() - 1.02 * v0).abs() < 1e-9,
        "{w}"
    );
    assert!(w["free"]["hip_torque.b"].as_f64().unwrap() != 0.0);
    // A configuration path free, the step time imposed: the slope that gives it.
    let t0 = v["step_time"].as_f64().unwrap();
    let target = format!("step_time={}", 1.01 * t0);
    let w = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--free",
        "walker.slope=0.01:0.2",
        "--target",
        &target,
        "--json",
    ]);
    assert_eq!(w["converged"], true);
    assert!(
        (w["step_time"].as_f64().unwrap() - 1.01 * t0).abs() < 1e-9,
        "{w}"
    );
    assert!(w["check"]["max_state_diff"].as_f64().unwrap() < 1e-8, "{w}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_target_keeps_the_free_bounds_and_the_margin_search_keeps_the_target() {
    const SEQ: &str = "*[Point,Air,none] *touchdown(foot2)";
    let v = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        SEQ,
        "--json",
    ]);
    let v0 = v["velocity"].as_f64().unwrap();
    let target = 1.1 * v0;
    let t = format!("velocity={target}");
    // 10% faster needs a hip torque of some tenths of a N m: with the torque held within
    // +/-0.01 N m the march stops at the bounds' edge, naming the torque, and says how far
    // it came.
    let edge =
        std::env::temp_dir().join(format!("biped-cli-gait-edge-{}.toml", std::process::id()));
    let edge_s = edge.to_str().unwrap();
    let (code, out, err) = biped(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        SEQ,
        "--free",
        "hip_torque.b=-0.01:0.01",
        "--target",
        &t,
        "--json",
        "--out",
        edge_s,
    ]);
    assert_eq!(code, 1, "{out} {err}");
    let w: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(w["converged"], false);
    let reason = w["reason"].as_str().unwrap();
    assert!(
        reason.contains("hip_torque.b would leave -0.01:0.01"),
        "{reason}"
    );
    let reached = &w["reached"];
    let (f, v) = (
        reached["fraction"].as_f64().unwrap(),
        reached["targets"]["velocity"].as_f64().unwrap(),
    );
    assert!(f > 0.0 && f < 1.0, "{w}");
    assert!(v > v0 && v < target, "{w}");
    let b = reached["free"]["hip_torque.b"].as_f64().unwrap();
    assert!(b.abs() <= 0.01, "{w}");
    // --out wrote that last orbit: its configuration's own orbit walks at that velocity.
    let e = json(&["gait", "--config", edge_s, "--sequence", SEQ, "--json"]);
    assert!(
        (e["velocity"].as_f64().unwrap() - v).abs() < 1e-8,
        "{e} vs {v}"
    );
    let _ = std::fs::remove_file(&edge);
    // The torque solved for the target, the slope searched for the margin: the velocity
    // stays, the margin is no worse than the target solve's alone.
    let free = "hip_torque.b=-1:1,walker.slope=0.03:0.09";
    let plain = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        SEQ,
        "--free",
        free,
        "--target",
        &t,
        "--json",
    ]);
    let best = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        SEQ,
        "--free",
        free,
        "--target",
        &t,
        "--maximize-margin",
        "--budget",
        "4",
        "--json",
    ]);
    for w in [&plain, &best] {
        assert_eq!(w["converged"], true, "{w}");
        assert!(
            (w["velocity"].as_f64().unwrap() - target).abs() < 1e-9,
            "{w}"
        );
        let b = w["free"]["hip_torque.b"].as_f64().unwrap();
        let slope = w["free"]["walker.slope"].as_f64().unwrap();
        assert!(
            (-1.0..=1.0).contains(&b) && (0.03..=0.09).contains(&slope),
            "{w}"
        );
    }
    assert!(
        best["margin"].as_f64().unwrap() >= plain["margin"].as_f64().unwrap(),
        "{plain} {best}"
    );
}

#[test]
fn bad_input_exits_2_naming_the_flag_or_the_label() {
    for (args, needle) in [
        (vec!["--sequence", "B C Q"], "`Q`"),
        (vec!["--sequence", ""], "empty"),
        (vec!["--sequence", "B C D F H"], "foot-strike"),
        (
            vec!["--sequence", GAIT5, "--free", "walker.bogus=1:2"],
            "--free walker.bogus",
        ),
        (
            vec!["--sequence", GAIT5, "--free", "hip_torque.b=2:1"],
            "--free hip_torque.b",
        ),
        (
            vec!["--sequence", GAIT5, "--free", "hip_torque.c=0:1"],
            "--free hip_torque.c",
        ),
        (
            vec!["--sequence", GAIT5, "--target", "speed=1"],
            "--target speed",
        ),
        (
            vec!["--sequence", GAIT5, "--target", "velocity=-1"],
            "--target velocity",
        ),
        (
            vec![
                "--sequence",
                GAIT5,
                "--target",
                "velocity=1",
                "--target",
                "velocity=2",
            ],
            "twice",
        ),
    ] {
        let mut all = vec!["gait", "--preset", "gait5"];
        all.extend(args.iter().copied());
        let (code, _, err) = biped(&all);
        assert_eq!(code, 2, "{all:?}: {err}");
        assert!(err.contains(needle), "{all:?}: {err}");
    }
}

#[test]
fn continue_along_an_imposed_sequence_monitors_the_margin() {
    let dir = std::env::temp_dir().join(format!("biped-cli-gait-cont-{}", std::process::id()));
    let out = dir.to_str().unwrap();
    let v = json(&[
        "continue",
        "--preset",
        "compass-gait",
        "--param",
        "walker.slope",
        "--to",
        "0.06",
        "--step",
        "0.002",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--out",
        out,
        "--json",
    ]);
    assert_eq!(v["end"]["end"], "reached", "{v}");
    let points = v["points"].as_array().unwrap();
    assert!(points.len() >= 3);
    assert!(points.iter().all(|p| p["margin"].as_f64().unwrap() > 0.0));
    let last = points.last().unwrap()["value"].as_f64().unwrap();
    assert!((last - 0.06).abs() < 1e-12);
    assert!(dir.join("margin_branch.csv").exists());
    // The walker of the reduced path has no sequence to impose.
    let (code, _, err) = biped(&[
        "continue",
        "--model",
        "compass-gait",
        "--to",
        "0.06",
        "--param",
        "walker.slope",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--out",
        out,
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--sequence"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_orbit_whose_swing_leg_passes_the_fall_angle_fails_its_margin_there() {
    // The compass gait at 0.58 l/s needs a hip torque of about 7.5 N m: the imposed orbit
    // closes, but its swing leg passes the fall angle. The margin checks each leg's angle
    // against `sim.fall_angle` (the free engine's fall), so the margin is negative there and
    // names it; before it did, the margin was positive and only the free engine's check
    // (`check.failure`, "fall at ...") caught it.
    let v = json(&[
        "gait",
        "--preset",
        "compass-gait",
        "--sequence",
        "*[Point,Air,none] *touchdown(foot2)",
        "--free",
        "hip_torque.b=-20:20",
        "--target",
        "velocity=0.58",
        "--json",
    ]);
    assert_eq!(v["converged"], true);
    assert!(v["margin"].as_f64().unwrap() < 0.0, "{v}");
    assert!(
        v["binding"].as_str().unwrap_or("").ends_with("leg2 angle"),
        "{v}"
    );
    // No free-engine check for an orbit that is not admissible.
    assert!(v["check"].is_null(), "{v}");
    // The gait5 preset's own orbit: walked, no failure.
    let w = json(&["gait", "--preset", "gait5", "--sequence", GAIT5, "--json"]);
    assert!(w["check"]["failure"].is_null(), "{w}");
}
