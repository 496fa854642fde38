//! Basins are computed in parallel, yet the result must not depend on the thread count: every
//! grid point is an independent deterministic computation, collected in index order. Checked
//! on the simplest walker at gamma = 0.009 (cheap) around its fixed point. (That a basin run as
//! three shards, written, read back and merged equals the single run exactly is the CLI's
//! test, beside the file I/O: `crates/cli/src/grid_io.rs`.)

use gait_search::basin::{compute_basin, Basin, BasinSpec, CellOutcome};
use gait_search::{find_fixed_point, NewtonOptions, SimplestOptions, SimplestWalker};

fn setup() -> (SimplestWalker, Vec<f64>, BasinSpec) {
    let exact = SimplestWalker::new(0.009).unwrap();
    let fp = find_fixed_point(
        &exact,
        &SimplestWalker::asymptotic_gait(0.009),
        &NewtonOptions::default(),
    )
    .unwrap();
    let opts = SimplestOptions {
        rtol: 1e-9,
        atol: 1e-9,
        ..Default::default()
    };
    let coarse = SimplestWalker::with_options(0.009, opts).unwrap();
    let spec = BasinSpec {
        axes: [0, 1],
        lo: [fp.z[0] - 0.03, fp.z[1] - 0.06],
        hi: [fp.z[0] + 0.03, fp.z[1] + 0.06],
        n: [9, 9],
        max_steps: 25,
        tol: 1e-4,
    };
    (coarse, fp.z, spec)
}

fn run_with_threads(threads: usize) -> Basin {
    let (map, z, spec) = setup();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| compute_basin(&map, &z, &spec, None, &|_| {}).unwrap())
}

#[test]
fn one_and_two_threads_give_identical_basins() {
    let a = run_with_threads(1);
    let b = run_with_threads(2);
    assert_eq!(a.to_csv(), b.to_csv());
    // The basin is not trivial: some points converge, some fail.
    let conv = a
        .cells
        .iter()
        .filter(|c| matches!(c.outcome, CellOutcome::Converged { .. }))
        .count();
    assert!(
        conv > 0 && conv < a.cells.len(),
        "{conv} of {}",
        a.cells.len()
    );
    // The fixed point's own neighbourhood converges.
    assert!(a.converged_fraction() > 0.0);
}
