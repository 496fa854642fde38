//! Criterion benchmarks of one step map `z -> P(z)` (`MODEL.md` section 7):
//! (a) the simplest walker of Garcia et al. (1998) at `gamma = 0.009`, rtol = atol = 1e-12,
//!     from its stable period-one gait (comparable with the SciPy outside reference
//!     `shared/peers/simplest_walker_scipy.py`, which uses the same tolerances);
//! (b) the compass gait preset at rtol = atol = 1e-9, from its fixed point: through the general
//!     engine (`WalkerMap`: KKT solves in 4 coordinates) and through its reduced-coordinate fast
//!     path (`CompassGait`: the same step map in 2 DoF, closed form);
//! (c) the seven-link preset `gait3`, one step from its preset start at its own tolerances
//!     (rtol = atol = 1e-10);
//! (d) the compass gait walking 20 s (as many steps as it takes) from its fixed point at
//!     rtol = atol = 1e-9, through both paths: the walk of the Rust peer
//!     `shared/peers/compass_gait_rust` (Drake's parameters, the same as the preset's; the peer
//!     starts off the gait at (0, 0, 0.4, -2) and converges to it).
//!
//! The fixed points are found by Newton shooting once, outside the timed loops. The number of
//! right-hand-side evaluations per step is printed (from the step records) so that the cost per
//! evaluation can be derived.
//!
//! `cargo bench --bench step_map -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use biped::phases::WalkerConfig;
use biped::search::{
    find_fixed_point, CompassGait, NewtonOptions, SimplestWalker, StepMap, WalkerMap,
    WalkerMapOptions,
};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench_simplest(c: &mut Criterion) {
    let w = SimplestWalker::new(0.009).expect("valid slope");
    let fp = find_fixed_point(
        &w,
        &SimplestWalker::asymptotic_gait(0.009),
        &NewtonOptions::default(),
    )
    .expect("the stable gait");
    eprintln!("simplest walker z* = {:?}", fp.z);
    c.bench_function("step_map_simplest_gamma0.009_tol1e-12", |b| {
        b.iter(|| w.apply(black_box(&fp.z)).expect("a step"))
    });
}

fn bench_compass(c: &mut Criterion) {
    let config = WalkerConfig::preset("compass-gait").expect("preset");
    let opts = WalkerMapOptions {
        rtol: Some(1e-9),
        atol: Some(1e-9),
        ..WalkerMapOptions::default()
    };
    let map = WalkerMap::with_options(config, opts).expect("valid configuration");
    let newton = NewtonOptions {
        tol: 1e-8,
        ..NewtonOptions::default()
    };
    let fp = find_fixed_point(&map, map.start(), &newton).expect("the compass gait");
    let rec = fp.step.record.as_ref().expect("a record");
    eprintln!(
        "compass gait z* = {:?}: {} rhs evals per step ({})",
        fp.z, rec.rhs_evals, rec.sequence
    );
    c.bench_function("step_map_compass_gait_tol1e-9", |b| {
        b.iter(|| map.apply(black_box(&fp.z)).expect("a step"))
    });
}

fn bench_compass_reduced(c: &mut Criterion) {
    let config = WalkerConfig::preset("compass-gait").expect("preset");
    let map = CompassGait::from_config(&config)
        .and_then(|m| m.with_tolerances(1e-9, 1e-9))
        .expect("the compass gait");
    let newton = NewtonOptions {
        tol: 1e-8,
        ..NewtonOptions::default()
    };
    let fp = find_fixed_point(&map, map.start(), &newton).expect("the compass gait");
    let step = map.step(&fp.z).expect("a step");
    eprintln!(
        "compass gait (reduced) z* = {:?}: {} rhs evals per step",
        fp.z, step.rhs_evals
    );
    c.bench_function("step_map_compass_gait_reduced_tol1e-9", |b| {
        b.iter(|| map.apply(black_box(&fp.z)).expect("a step"))
    });
}

fn bench_gait3(c: &mut Criterion) {
    let config = WalkerConfig::preset("gait3").expect("preset");
    let opts = WalkerMapOptions {
        rtol: None,
        atol: None,
        ..WalkerMapOptions::default()
    };
    let map = WalkerMap::with_options(config, opts).expect("valid configuration");
    let z = map.start().to_vec();
    let step = map
        .apply(&z)
        .expect("gait3 completes a step from its start");
    let rec = step.record.as_ref().expect("a record");
    eprintln!(
        "gait3: {} rhs evals per step ({})",
        rec.rhs_evals, rec.sequence
    );
    c.bench_function("step_map_gait3_preset_start", |b| {
        b.iter(|| map.apply(black_box(&z)).expect("a step"))
    });
}

/// Steps of `map` from `z` until 20 s have passed; returns the number of steps.
fn walk_20s<M: StepMap>(map: &M, z: &[f64]) -> usize {
    let (mut t, mut n, mut z) = (0.0, 0, z.to_vec());
    while t < 20.0 {
        let s = map.apply(&z).expect("a step");
        t += s.step_time;
        z = s.z;
        n += 1;
    }
    n
}

fn bench_compass_walks(c: &mut Criterion) {
    let config = WalkerConfig::preset("compass-gait").expect("preset");
    let newton = NewtonOptions {
        tol: 1e-8,
        ..NewtonOptions::default()
    };
    let reduced = CompassGait::from_config(&config)
        .and_then(|m| m.with_tolerances(1e-9, 1e-9))
        .expect("the compass gait");
    let fp = find_fixed_point(&reduced, reduced.start(), &newton).expect("the compass gait");
    eprintln!(
        "compass gait 20 s walk: {} steps",
        walk_20s(&reduced, &fp.z)
    );
    c.bench_function("walk_20s_compass_gait_reduced_tol1e-9", |b| {
        b.iter(|| walk_20s(&reduced, black_box(&fp.z)))
    });
    let opts = WalkerMapOptions {
        rtol: Some(1e-9),
        atol: Some(1e-9),
        ..WalkerMapOptions::default()
    };
    let general = WalkerMap::with_options(config, opts).expect("valid configuration");
    let fp = find_fixed_point(&general, general.start(), &newton).expect("the compass gait");
    c.bench_function("walk_20s_compass_gait_tol1e-9", |b| {
        b.iter(|| walk_20s(&general, black_box(&fp.z)))
    });
}

criterion_group!(
    benches,
    bench_simplest,
    bench_compass,
    bench_compass_reduced,
    bench_compass_walks,
    bench_gait3
);
criterion_main!(benches);
