//! `biped survey` (issue 13, item 3): one row per gait, variant and mass, the same bits
//! whatever the thread count, and each row saying what was searched.

mod common;
use common::biped;

use serde_json::Value;

fn run(threads: &str) -> (String, Value) {
    let args = [
        "survey",
        "--gaits",
        "5",
        "--mass",
        "4",
        "--variants",
        "paper,new-contact",
        "--flows",
        "3",
        "--candidates",
        "0",
        "--budget",
        "2",
        "--threads",
        threads,
        "--json",
    ];
    let (code, out, err) = biped(&args);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    (out, v)
}

#[test]
fn a_small_survey_is_deterministic_and_says_what_it_searched() {
    let (a, v) = run("1");
    let (b, _) = run("2");
    assert_eq!(a, b, "the same bits on 1 and 2 threads");
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (r, variant) in rows.iter().zip(["paper", "new-contact"]) {
        assert_eq!(r["gait"], 5);
        assert_eq!(r["variant"], variant);
        assert_eq!(r["sequence"], "B C D E G I J M");
        assert_eq!(r["flows"], 3);
        assert!(r["followed"].as_u64().unwrap() <= 3);
        assert_eq!(r["solves"], 0, "no candidates, no solves");
        assert_eq!(r["orbit"], false);
    }
}

#[test]
fn bad_survey_input_names_the_flag() {
    for (args, flag) in [
        (vec!["survey", "--gaits", "6"], "--gaits"),
        (vec!["survey", "--mass", "-1"], "--mass"),
        (vec!["survey", "--variants", "soft"], "--variants"),
        (vec!["survey", "--flows", "0"], "--flows"),
    ] {
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

#[test]
fn every_variant_runs() {
    let (code, out, err) = biped(&[
        "survey",
        "--gaits",
        "3",
        "--mass",
        "10",
        "--variants",
        "spring-ankle,new-contact-spring-ankle,foot-inertia,unilateral-knee,lock-angle",
        "--flows",
        "2",
        "--candidates",
        "0",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["variant"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "spring-ankle",
            "new-contact-spring-ankle",
            "foot-inertia",
            "unilateral-knee",
            "lock-angle"
        ]
    );
}

/// The heel pad's cells run in the free engine by default (`--impose-pad` imposes them), and
/// `--free-engine` runs any variant there: the unperturbed flow of the `gait5` preset walks
/// gait 5 in the paper's model (a fixed point, its heel rock unlabelled: not exactly), the
/// same bits on 1 and 2 threads.
#[test]
fn the_heel_pad_and_the_free_engine_control_run_in_the_free_engine() {
    let run = |threads: &str| {
        let (code, out, err) = biped(&[
            "survey",
            "--gaits",
            "5",
            "--mass",
            "4",
            "--variants",
            "paper,heel-pad,heel-pad-spring-ankle",
            "--free-engine",
            "--flows",
            "2",
            "--candidates",
            "1",
            "--threads",
            threads,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        out
    };
    let out = run("1");
    assert_eq!(out, run("2"), "the same bits on 1 and 2 threads");
    let v: Value = serde_json::from_str(&out).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for r in rows {
        assert_eq!(r["engine"], "free");
        assert_eq!(r["flows"], 2);
        let outcomes: u64 = r["flow_stops"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| o["flows"].as_u64().unwrap())
            .sum();
        assert_eq!(outcomes, 2, "every flow's outcome counted: {r}");
    }
    let paper = &rows[0];
    assert!(paper["followed"].as_u64().unwrap() >= 1, "{paper}");
    assert_eq!(paper["orbit"], true, "{paper}");
    assert_eq!(paper["free_exact"], false);
    assert!(paper["stable"].is_boolean());
    // Without --free-engine the paper cell is imposed (no "engine" field), the pad's is not.
    let (code, out, err) = biped(&[
        "survey",
        "--gaits",
        "5",
        "--mass",
        "4",
        "--variants",
        "paper,heel-pad",
        "--flows",
        "1",
        "--candidates",
        "0",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(v[0]["engine"].is_null());
    assert_eq!(v[1]["engine"], "free");
}

/// `--impose-pad` imposes the heel pad's cells: the unperturbed guided flow of gait 5 at 4 kg
/// goes through the pad phase (its pad contact past the swing heel's graze, its settling) to
/// the foot-strike, and the cell is the imposed survey's (no `engine` field).
#[test]
fn impose_pad_runs_the_heel_pad_cells_in_the_sequence_solver() {
    let (code, out, err) = biped(&[
        "survey",
        "--gaits",
        "5",
        "--mass",
        "4",
        "--variants",
        "heel-pad",
        "--impose-pad",
        "--flows",
        "1",
        "--candidates",
        "1",
        "--budget",
        "1",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let r = &v[0];
    assert!(r["engine"].is_null(), "{r}");
    assert_eq!(r["sequence"], "B C D E G I J M");
    assert_eq!(r["followed"], 1, "{r}");
    assert!(r["best_gap"].as_f64().unwrap().is_finite(), "{r}");
    let (code, _, err) = biped(&["survey", "--impose-pad", "--free-engine"]);
    assert_ne!(code, 0);
    assert!(err.contains("--impose-pad"), "{err}");
}

/// `--table-from` prints the table of a survey saved with `--json`, the same table the survey
/// prints without `--json`; what is not a saved survey is a usage error naming the file.
#[test]
fn a_saved_survey_prints_as_its_table() {
    let base = [
        "survey",
        "--gaits",
        "5",
        "--mass",
        "4",
        "--variants",
        "paper",
        "--flows",
        "2",
        "--candidates",
        "1",
        "--budget",
        "1",
    ];
    let (code, table, err) = biped(&base);
    assert_eq!(code, 0, "{err}");
    let mut with_json = base.to_vec();
    with_json.push("--json");
    let (code, json, err) = biped(&with_json);
    assert_eq!(code, 0, "{err}");
    let dir = std::env::temp_dir().join(format!("biped-table-from-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let saved = dir.join("survey.json");
    std::fs::write(&saved, &json).unwrap();
    let saved_s = saved.to_str().unwrap();
    let (code, again, err) = biped(&["survey", "--table-from", saved_s]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(again, table);
    assert!(table.starts_with("| gait | variant |"), "{table}");
    // Not a survey: a JSON object, and not JSON at all.
    for (text, why) in [
        ("{\"gait\": 5}", "not a JSON array"),
        ("gait 5", "not JSON"),
    ] {
        std::fs::write(&saved, text).unwrap();
        let (code, _, err) = biped(&["survey", "--table-from", saved_s]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("--table-from") && err.contains(why), "{err}");
    }
    std::fs::write(&saved, "[{\"gait\": 5, \"mass\": 4}]").unwrap();
    let (code, _, err) = biped(&["survey", "--table-from", saved_s]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("row 0 has no `variant`"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
