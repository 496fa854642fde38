//! `biped simulate` as a user runs it: the JSON report of the compass gait walking downhill
//! (every step completed, the ledger closed, a positive speed), the CSV files of `--out` with
//! their header rows, and bad arguments answered with a message and exit code 2.

mod common;
use common::biped;

#[test]
fn json_report_of_the_compass_gait() {
    let (code, out, err) = biped(&[
        "simulate",
        "--preset",
        "compass-gait",
        "--steps",
        "5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["preset"], "compass-gait");
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 5);
    for s in steps {
        for key in [
            "sequence",
            "gait",
            "step_length",
            "step_time",
            "velocity",
            "specific_resistance",
            "ledger_residual",
            "failure",
        ] {
            assert!(s.get(key).is_some(), "missing {key}");
        }
        assert!(s["failure"].is_null());
        assert!(s["velocity"].as_f64().unwrap() > 0.5);
        assert!(s["ledger_residual"].as_f64().unwrap().abs() < 1e-6);
    }
}

#[test]
fn failure_is_an_object_with_kind_and_time() {
    // A start state that falls: the stance leg far forward and rotating backward.
    let (code, out, _) = biped(&[
        "simulate",
        "--preset",
        "compass-gait",
        "--steps",
        "3",
        "--json",
        "--z",
        "0.6,-0.2,2.0,0.0",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let last = v["steps"].as_array().unwrap().last().unwrap().clone();
    assert!(last["failure"]["kind"].is_string(), "{last}");
    assert!(last["failure"]["t"].as_f64().unwrap() >= 0.0);
}

#[test]
fn out_dir_gets_trajectory_and_events_csv() {
    let dir = std::env::temp_dir().join(format!("biped-sim-out-{}", std::process::id()));
    let (code, out, err) = biped(&[
        "simulate",
        "--preset",
        "gait3",
        "--steps",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("trajectory.csv"));
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = traj.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t,step,label,x_h,y_h,theta1"),
        "{header}"
    );
    assert!(header.contains("heel1.normal"));
    assert!(lines.count() > 100);
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(events.starts_with("step,t,kind,label"));
    assert!(events.contains("touchdown heel2") || events.contains("foot-strike"));
}

#[test]
fn bad_arguments_exit_with_code_2() {
    for args in [
        vec!["simulate", "--preset", "gait9"],
        vec!["simulate", "--z", "1,2"],
        vec!["simulate", "--steps", "many"],
        vec!["simulate", "--trailing", "knee"],
        vec!["simulate", "--config", "/nonexistent.toml"],
    ] {
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(!err.is_empty());
    }
}
