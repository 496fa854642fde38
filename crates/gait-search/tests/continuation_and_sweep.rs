//! Continuation and sweeps on the compass gait (MODEL.md 9), whose passive gait exists on a
//! range of slopes: continuing it from 0.0525 down to 0.04 rad follows one branch with no fold,
//! every point a fixed point (residual within Newton's tolerance), the step shortening as the
//! slope flattens (less energy to spend per step). (A sweep over the same slopes as three
//! shards merged gives exactly the whole sweep: `crates/cli/src/grid_io/tests.rs`, beside the
//! CSV it compares.)

use contact_phases::WalkerConfig;
use gait_search::continuation::{continue_branch, BranchEnd, ContinuationSpec};
use gait_search::{NewtonOptions, WalkerMapOptions};

fn map_opts() -> WalkerMapOptions {
    WalkerMapOptions {
        rtol: Some(1e-11),
        atol: Some(1e-11),
        ..Default::default()
    }
}

#[test]
fn compass_gait_branch_over_slope() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let spec = ContinuationSpec {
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
        map: map_opts(),
    };
    let z0 = base.start.z.clone();
    let branch = continue_branch(&base, &z0, &spec, &|_| {}).unwrap();
    assert_eq!(branch.end, BranchEnd::Reached, "{:?}", branch.end);
    assert!(branch.points.len() >= 4);
    assert!((branch.points.last().unwrap().p - 0.04).abs() < 1e-15);
    for w in branch.points.windows(2) {
        assert!(w[1].p < w[0].p);
        assert!(
            w[1].step_length < w[0].step_length,
            "shorter steps on flatter ground"
        );
        assert!(w[1].stable);
    }
}
