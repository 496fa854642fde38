//! The imposed segments' Jacobians from the variational equations
//! (`Segments::shoot_jacobian` of `ImposedWalker`: the flow by Jacobian-vector products of the
//! KKT solve and saltation at the ankle switches, the projections and the transition by
//! differences) against central differences of whole shots, step 1e-6, on every segment of
//! the walking presets' own sequences at their solved orbits; and the sequence solver with
//! and without them reaching the same orbit.

use contact_phases::record::sequence_text;
use contact_phases::sequence::SequenceSpec;
use contact_phases::WalkerConfig;
use gait_search::imposed::{solve_imposed, ImposedWalker};
use gait_search::shooting::{Orbit, Segments, ShootingOptions};
use gait_search::{find_fixed_point, NewtonOptions, WalkerMap};

fn case(preset: &str) -> (ImposedWalker, Orbit) {
    let map = WalkerMap::new(WalkerConfig::preset(preset).unwrap()).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    let sim = map.simulator().clone();
    let start = sim.state_from_section(map.trailing(), &fp.z).unwrap();
    let (rec, _) = sim.step(&start).unwrap();
    let spec = SequenceSpec::parse(&sequence_text(&rec.phases), sim.walker()).unwrap();
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    let guess = model.guess_from_step(&start).unwrap();
    (model, guess)
}

/// Central differences of segment `i`'s shot in `(x, t)`: `(dim(i+1) + 1) x (dim(i) + 1)`,
/// row-major.
fn differences(model: &ImposedWalker, o: &Orbit, i: usize) -> Vec<f64> {
    let ni = model.dim(i);
    let nr = model.dim((i + 1) % model.count()) + 1;
    let mut d = vec![0.0; nr * (ni + 1)];
    for b in 0..=ni {
        let u0 = if b < ni { o.x[i][b] } else { o.t[i] };
        let mut h = 1e-6 * u0.abs().max(1.0);
        if b == ni {
            h = h.min(0.5 * u0);
        }
        let at = |s: f64| {
            let (mut x, mut t) = (o.x[i].clone(), o.t[i]);
            if b < ni {
                x[b] += s * h;
            } else {
                t += s * h;
            }
            let mut next = vec![0.0; nr - 1];
            let g = model.shoot(i, &x, t, &o.p, &mut next).unwrap();
            next.push(g);
            next
        };
        let (p, m) = (at(1.0), at(-1.0));
        for a in 0..nr {
            d[a * (ni + 1) + b] = (p[a] - m[a]) / (2.0 * h);
        }
    }
    d
}

#[test]
fn segment_jacobians_agree_with_differences_of_shots() {
    for preset in ["gait5", "prototype", "compass-gait"] {
        let (mut model, guess) = case(preset);
        let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
        assert!(sol.converged(), "{preset}: {:?}", sol.stop);
        let o = &sol.orbit;
        for i in 0..model.count() {
            let ni = model.dim(i);
            let nr = model.dim((i + 1) % model.count()) + 1;
            let mut own = vec![0.0; nr * (ni + 1)];
            model
                .shoot_jacobian(i, &o.x[i], o.t[i], &o.p, &mut own)
                .expect("the imposed walker has sensitivities")
                .unwrap();
            let d = differences(&model, o, i);
            let scale = d.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            let worst = own
                .iter()
                .zip(&d)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!("{preset} segment {i}: |J - J_cd| = {worst:.2e} (of {scale:.2e})");
            assert!(
                worst <= 1e-8 * scale,
                "{preset} segment {i}: {worst:e} of {scale:e}"
            );
        }
    }
}

#[test]
fn the_solver_reaches_the_same_orbit_with_and_without_them() {
    let (mut model, mut guess) = case("gait5");
    for (k, x) in guess.x.iter_mut().enumerate() {
        for (j, v) in x.iter_mut().enumerate() {
            *v += 1e-3 * if (j + k) % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    let solve = |model: &mut ImposedWalker, sensitivities| {
        let opts = ShootingOptions {
            sensitivities,
            ..ShootingOptions::default()
        };
        solve_imposed(model, &guess, &opts).unwrap()
    };
    let with = solve(&mut model, true);
    let without = solve(&mut model, false);
    assert!(with.converged() && without.converged());
    eprintln!(
        "with: {} iterations, {} shots; without: {} iterations, {} shots",
        with.iterations, with.shots, without.iterations, without.shots
    );
    assert!(with.shots * 5 < without.shots);
    let gap = with
        .orbit
        .x
        .iter()
        .flatten()
        .chain(&with.orbit.t)
        .zip(without.orbit.x.iter().flatten().chain(&without.orbit.t))
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(gap < 1e-9, "{gap:e}");
}
