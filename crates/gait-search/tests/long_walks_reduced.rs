//! Long walks of the reduced step maps (issue 14). The compass gait's reduced path
//! (`CompassGait`) and the simplest walker (`SimplestWalker`) integrate angles only, each step
//! from the section with the stance foot at the origin and `t = 0`: no position or time
//! accumulates, so nothing grows with the number of steps. Checked: 20,000 steps of each from
//! its start, every step a success and the walk still on its gait at the end; 100,000 steps in
//! the `#[ignore]`d test (`cargo test --release -p gait-search --test long_walks_reduced --
//! --ignored`).

use contact_phases::WalkerConfig;
use gait_search::{CompassGait, SimplestWalker, StepMap};

fn walk(map: &dyn StepMap, start: &[f64], steps: usize) -> Vec<f64> {
    let mut z = start.to_vec();
    for k in 0..steps {
        match map.apply(&z) {
            Ok(s) => z = s.z,
            Err(e) => panic!("step {k}: {e}"),
        }
    }
    z
}

fn both(steps: usize) {
    let cfg = WalkerConfig::preset("compass-gait").unwrap();
    let compass = CompassGait::from_config(&cfg).unwrap();
    let start = compass.start().to_vec();
    let end = walk(&compass, &start, steps);
    // On the stable period-one gait: one more step returns to the same section state.
    let again = walk(&compass, &end, 1);
    let d = end
        .iter()
        .zip(&again)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        d < 1e-9,
        "compass gait still moving by {d:e} after {steps} steps"
    );

    let simplest = SimplestWalker::new(0.009).unwrap();
    let start = SimplestWalker::asymptotic_gait(0.009);
    let end = walk(&simplest, &start, steps);
    let again = walk(&simplest, &end, 1);
    let d = end
        .iter()
        .zip(&again)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        d < 1e-9,
        "simplest walker still moving by {d:e} after {steps} steps"
    );
}

#[test]
fn reduced_maps_walk_20000_steps() {
    both(20_000);
}

#[test]
#[ignore = "cargo test --release -p gait-search --test long_walks_reduced -- --ignored"]
fn reduced_maps_walk_100000_steps() {
    both(100_000);
}
