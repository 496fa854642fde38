//! Criterion benchmark of the imposed-sequence solver (issue 12, item 8): one multiple-shooting
//! solve of the `gait5` preset's own sequence (as the free engine prints it at its fixed point,
//! heel-rock phases included), from the free step's guess perturbed by 1e-3 in every unknown
//! (durations by a factor 1 + 1e-3), with each segment's Jacobian columns from the
//! variational equations (`ShootingOptions::sensitivities`, the default) and from central
//! differences of shots. The Newton iterations and segment shots of a solve are printed once;
//! the same perturbed guess is solved in every timed iteration.
//!
//! `cargo bench --bench sequence_solver -- --warm-up-time 1 --measurement-time 10`

use std::hint::black_box;

use biped::phases::record::sequence_text;
use biped::phases::sequence::SequenceSpec;
use biped::phases::WalkerConfig;
use biped::search::imposed::{solve_imposed, ImposedWalker};
use biped::search::shooting::ShootingOptions;
use biped::search::{find_fixed_point, NewtonOptions, WalkerMap};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench_gait5(c: &mut Criterion) {
    let map = WalkerMap::new(WalkerConfig::preset("gait5").expect("preset")).expect("map");
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).expect("gait5");
    let sim = map.simulator().clone();
    let start = sim
        .state_from_section(map.trailing(), &fp.z)
        .expect("start");
    let (rec, _) = sim.step(&start).expect("a step");
    let text = sequence_text(&rec.phases);
    let spec = SequenceSpec::parse(&text, sim.walker()).expect("its own sequence");
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    let mut guess = model.guess_from_step(&start).expect("guess");
    for (k, x) in guess.x.iter_mut().enumerate() {
        for (j, v) in x.iter_mut().enumerate() {
            *v += 1e-3 * if (j + k) % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    for t in &mut guess.t {
        *t *= 1.0 + 1e-3;
    }
    for (name, sensitivities) in [("sensitivities", true), ("differences", false)] {
        let opts = ShootingOptions {
            sensitivities,
            ..ShootingOptions::default()
        };
        let sol = solve_imposed(&mut model, &guess, &opts).expect("valid input");
        eprintln!(
            "gait5 `{text}` ({name}): {} segments, {} unknowns, {:?} in {} iterations, {} shots, \
             residual {:e}",
            sol.orbit.x.len(),
            sol.orbit.x.iter().map(|x| x.len() + 1).sum::<usize>(),
            sol.stop,
            sol.iterations,
            sol.shots,
            sol.residual
        );
        c.bench_function(
            &format!("sequence_solve_gait5_perturbed_1e-3_{name}"),
            |b| {
                b.iter(|| solve_imposed(&mut model, black_box(&guess), &opts).expect("valid input"))
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_gait5
}
criterion_main!(benches);
