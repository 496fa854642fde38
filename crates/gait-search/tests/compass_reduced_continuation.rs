//! Continuation over any step map (issue 11, item 4): the compass gait's passive gait continued
//! in slope, from 0.0525 down to 0.04 rad, on its reduced-coordinate path
//! ([`CompassMapOptions`]: a closed-form 2-DoF Lagrangian) and on the general engine
//! ([`WalkerMapOptions`]: 4 coordinates, the stance foot held by Lagrange multipliers). One
//! model in two formulations, with the same step control: the branches take the same
//! parameter steps, and every point has the same fixed point (to 1e-9), multipliers (to 1e-6),
//! step length and step time (to 1e-9), as `compass_reduced_path` checks for a single gait.
//! The same holds for a sweep over the same slopes (the atlas code over either map).

use contact_phases::WalkerConfig;
use gait_search::atlas::{compute_atlas, AtlasSpec, Axis};
use gait_search::continuation::{continue_branch, BranchEnd, BranchPoint, ContinuationSpec};
use gait_search::summary::summarize_with;
use gait_search::{CompassMapOptions, NewtonOptions, WalkerMapOptions};

fn spec() -> ContinuationSpec {
    ContinuationSpec {
        param: "slope".into(),
        ties: vec![],
        to: 0.04,
        step: 0.004,
        min_step: 1e-5,
        max_step: 0.005,
        max_points: 50,
        newton: NewtonOptions {
            tol: 1e-10,
            ..Default::default()
        },
        map: WalkerMapOptions {
            rtol: Some(1e-12),
            atol: Some(1e-12),
            ..Default::default()
        },
    }
}

fn agree(a: &BranchPoint, b: &BranchPoint) {
    assert_eq!(a.p.to_bits(), b.p.to_bits(), "the same parameter steps");
    for (x, y) in a.z.iter().zip(&b.z) {
        assert!((x - y).abs() < 1e-9, "{:?} {:?}", a.z, b.z);
    }
    assert_eq!(a.multipliers.len(), b.multipliers.len());
    for (x, y) in a.multipliers.iter().zip(&b.multipliers) {
        assert!((x.re - y.re).hypot(x.im - y.im) < 1e-6, "{a:?} {b:?}");
    }
    assert!((a.step_length - b.step_length).abs() < 1e-9, "{a:?} {b:?}");
    assert!((a.step_time - b.step_time).abs() < 1e-9, "{a:?} {b:?}");
    assert_eq!(a.stable, b.stable);
}

#[test]
fn reduced_continuation_in_slope_agrees_with_the_general_engine() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let z0 = base.start.z.clone();
    let general = spec();
    let reduced = general.with_map(CompassMapOptions {
        rtol: Some(1e-12),
        atol: Some(1e-12),
    });
    let g = continue_branch(&base, &z0, &general, &|_| {}).unwrap();
    let r = continue_branch(&base, &z0, &reduced, &|_| {}).unwrap();
    assert_eq!(g.end, BranchEnd::Reached, "{:?}", g.end);
    assert_eq!(r.end, BranchEnd::Reached, "{:?}", r.end);
    assert!(r.points.len() >= 4);
    assert_eq!(r.points.len(), g.points.len());
    for (a, b) in r.points.iter().zip(&g.points) {
        agree(a, b);
    }
    for w in r.points.windows(2) {
        assert!(
            w[1].step_length < w[0].step_length,
            "shorter steps on flatter ground"
        );
        assert!(w[1].stable);
    }
}

#[test]
fn reduced_sweep_and_summary_agree_with_the_general_engine() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let axes = vec![Axis {
        path: "slope".into(),
        values: vec![0.045, 0.05, 0.055],
    }];
    let general = AtlasSpec {
        axes,
        ties: vec![],
        newton: NewtonOptions::default(),
        map: WalkerMapOptions::default(),
        settle_steps: 0,
    };
    let reduced = AtlasSpec {
        axes: general.axes.clone(),
        ties: vec![],
        newton: NewtonOptions::default(),
        map: CompassMapOptions::default(),
        settle_steps: 0,
    };
    let g = compute_atlas(&base, &general, None, &|_| {}).unwrap();
    let r = compute_atlas(&base, &reduced, None, &|_| {}).unwrap();
    assert_eq!(g.points.len(), 3);
    for (a, b) in r.points.iter().zip(&g.points) {
        assert!(a.found && b.found, "{a:?} {b:?}");
        for (x, y) in a.z.iter().zip(&b.z) {
            assert!((x - y).abs() < 1e-9, "{a:?} {b:?}");
        }
        assert!((a.max_multiplier - b.max_multiplier).abs() < 1e-6);
        assert!((a.velocity - b.velocity).abs() < 1e-9);
    }
    let sg = summarize_with(&WalkerMapOptions::default(), &base).unwrap();
    let sr = summarize_with(&CompassMapOptions::default(), &base).unwrap();
    assert_eq!(sg.names, sr.names);
    for (x, y) in sg.z.iter().zip(&sr.z) {
        assert!((x - y).abs() < 1e-9, "{:?} {:?}", sg.z, sr.z);
    }
    assert!((sg.max_multiplier - sr.max_multiplier).abs() < 1e-6);
    assert!(sr.stable);
}
