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
