//! Criterion benchmarks of one step-map Jacobian `dP/dz` (`gait_search::jacobian`) by the
//! variational equations with saltation matrices against central differences (`2 dim` maps,
//! what Newton spends per iteration on a map without variational equations), with one plain
//! step for scale:
//! (a) the simplest walker of Garcia et al. (1998) at `gamma = 0.009`, rtol = atol = 1e-12,
//!     at its stable gait (2 coordinates: 4 maps by differences, one 12-dimensional
//!     integration by the variational equations);
//! (b) the compass-gait preset through its reduced path at the preset's tolerances (1e-10),
//!     at its fixed point (4 coordinates: 8 maps, one 20-dimensional integration);
//! (c) the `gait5` preset through the general engine ([`WalkerMap`], trailing foot in the
//!     air, the preset's tolerances), at its fixed point (4 coordinates: 8 maps by
//!     differences, one pass of the variational equations over the step's segments);
//! (d) the `gait3` preset likewise (its tolerances, 1e-10).
//!
//! `cargo bench --bench jacobian -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use biped::phases::WalkerConfig;
use biped::search::{
    central_differences, find_fixed_point, CompassGait, JacobianMethod, JacobianOptions,
    NewtonOptions, SimplestWalker, StepMap, WalkerMap,
};
use criterion::{criterion_group, criterion_main, Criterion};

fn group<M: StepMap>(c: &mut Criterion, name: &str, map: &M, z: &[f64]) {
    let variational = JacobianOptions {
        method: JacobianMethod::Variational,
        ..JacobianOptions::default()
    };
    let mut g = c.benchmark_group(name);
    g.bench_function("step", |b| {
        b.iter(|| map.apply(black_box(z)).expect("a step"))
    });
    g.bench_function("jacobian_variational", |b| {
        b.iter(|| {
            map.jacobian(black_box(z), &variational)
                .expect("a Jacobian")
        })
    });
    g.bench_function("jacobian_central_differences", |b| {
        b.iter(|| central_differences(map, black_box(z), 1e-6).expect("a Jacobian"))
    });
    g.finish();
}

fn bench_simplest(c: &mut Criterion) {
    let w = SimplestWalker::new(0.009).expect("valid slope");
    let fp = find_fixed_point(
        &w,
        &SimplestWalker::asymptotic_gait(0.009),
        &NewtonOptions::default(),
    )
    .expect("the stable gait");
    group(c, "jacobian_simplest_gamma0.009_tol1e-12", &w, &fp.z);
}

fn bench_compass(c: &mut Criterion) {
    let config = WalkerConfig::preset("compass-gait").expect("preset");
    let map = CompassGait::from_config(&config).expect("the reduced path");
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).expect("the gait");
    group(c, "jacobian_compass_reduced_tol1e-10", &map, &fp.z);
}

fn bench_general(c: &mut Criterion) {
    for preset in ["gait5", "gait3"] {
        let config = WalkerConfig::preset(preset).expect("preset");
        let map = WalkerMap::new(config).expect("the map");
        let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).expect("the gait");
        group(c, &format!("jacobian_{preset}_general"), &map, &fp.z);
    }
}

criterion_group!(benches, bench_simplest, bench_compass, bench_general);
criterion_main!(benches);
