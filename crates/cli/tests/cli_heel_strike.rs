//! `biped heel-strike` as a user runs it, on a small grid (three steps, the model's own foot
//! pitch, 1 degree): the files it writes, the sector table's summary as the library measures
//! it (MODEL.md 6b; the library's test `heel_strike_sectors` asserts the standard grid), the
//! trailing heel's held impulse 1.5 times the toe's in every sample, and bad input refused
//! with exit code 2.

mod common;
use common::biped;

fn out_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-heel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn a_small_grid_writes_the_sectors_and_the_samples() {
    let dir = out_dir("small");
    let d = dir.to_str().unwrap();
    let (code, out, err) = biped(&[
        "heel-strike",
        "--steps",
        "0.3:0.8:3",
        "--pitch",
        "0",
        "--dphi",
        "1",
        "--sample-dphi",
        "10",
        "--out",
        d,
    ]);
    assert_eq!(code, 0, "{err}");
    println!("{out}");
    assert!(out.contains("closed-form check (sectors_exact): 6 of 6 configurations agree"));
    assert!(out.contains("rigid ankle, pitch +0.000: descending F H at 3 of 3 steps"));
    assert!(out.contains("spring ankle, pitch +0.000: descending F H at 0 of 3 steps"));
    for f in [
        "sectors.csv",
        "heel_strike.csv",
        "heel_sectors.png",
        "heel_sectors.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let mut rd = csv::Reader::from_path(dir.join("heel_strike.csv")).unwrap();
    let head = rd.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (h1, t1, oc) = (
        col("held_heel1_normal"),
        col("held_toe1_normal"),
        col("outcome"),
    );
    let mut rows = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let heel: f64 = rec[h1].parse().unwrap();
        let toe: f64 = rec[t1].parse().unwrap();
        assert!(
            (heel - 1.5 * toe).abs() <= 1e-9 * heel.abs().max(1e-12),
            "{rec:?}"
        );
        assert!(["F H", "F I", "graze"].contains(&&rec[oc]), "{rec:?}");
        rows += 1;
    }
    assert_eq!(rows, 3 * 2 * 36);
    let sectors = std::fs::read_to_string(dir.join("sectors.csv")).unwrap();
    assert!(sectors
        .lines()
        .any(|l| l.contains(",rigid,") && l.contains(",F H,true")));
    assert!(!sectors
        .lines()
        .any(|l| l.contains(",spring,") && l.contains(",F H,true")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_refused() {
    let dir = out_dir("bad");
    let d = dir.to_str().unwrap();
    for args in [
        vec!["heel-strike", "--dphi", "0", "--out", d],
        vec!["heel-strike", "--dphi", "120", "--out", d],
        vec!["heel-strike", "--steps", "0.9:0.2", "--out", d],
        vec!["heel-strike", "--steps", "0:0.5:3", "--out", d],
        vec!["heel-strike", "--preset", "compass-gait", "--out", d],
    ] {
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(!err.is_empty(), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
