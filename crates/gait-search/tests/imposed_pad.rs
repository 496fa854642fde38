//! The imposed-sequence solver with a compliant heel pad (MODEL.md 6b variant 5): the
//! heel-strike becomes a pad phase of its own (`SequenceSpec::with_heel_pad`), and the orbit
//! solved by multiple shooting must be the fixed point that Newton finds on the free engine's
//! step map with the same pad, to 1e-8; the free engine's step from it must walk the same
//! sequence; the admissibility margin must hold, with the pad's own conditions among its
//! entries.

mod common;

use common::{case_from, comes_back, distance, perturb_starts, Case};
use contact_phases::sequence::Transition;
use contact_phases::{ArrivalAnkle, HeelPad, WalkerConfig};
use gait_search::imposed::{solve_imposed, ImposedWalker, MarginOptions, Quantity};
use gait_search::shooting::{Orbit, ShootingOptions};

/// The gait5 preset with a pad at the heel-strike (the survey's `heel-pad` variant: a rigid
/// arriving ankle, k = 1e6 N/m^1.5, c = 150 s/m, mu = 1): its free fixed point, and the
/// sequence the free engine walks from it imposed, with the guess from that free step.
fn pad_case() -> (ImposedWalker, Orbit, Vec<f64>, String) {
    let mut cfg = WalkerConfig::preset("gait5").unwrap();
    cfg.sim.heel_pad = Some(HeelPad::new(1e6, 150.0, 1.0));
    cfg.sim.arrival_ankle = ArrivalAnkle::Rigid;
    let Case {
        model,
        guess,
        z,
        text,
        start,
    } = case_from(cfg, "gait5 with a pad");
    let (rec, _) = model.simulator().step(&start).unwrap();
    assert!(
        rec.events
            .iter()
            .any(|e| e.kind.to_string().starts_with("pad-contact")),
        "the free step puts the heel on its pad: {text}"
    );
    (model, guess, z, text)
}

#[test]
fn the_pad_gait5_imposed_comes_back_to_the_free_fixed_point() {
    let (mut model, guess, z, text) = pad_case();
    let spec = model.spec().clone();
    assert!(spec.has_pad(), "{text}");
    assert_eq!(spec.text(), text, "the pad phase prints as its heel-strike");
    for perturb in [0.0, 1e-4] {
        let mut g = guess.clone();
        perturb_starts(&mut g, perturb);
        comes_back(
            &mut model,
            &g,
            &z,
            &text,
            &format!("perturbed by {perturb:e}"),
        );
    }
}

#[test]
fn the_pad_orbits_margin_holds_and_checks_the_pad() {
    let (mut model, guess, _, text) = pad_case();
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(sol.converged());
    let m = model
        .margins(&sol.orbit, &MarginOptions::default())
        .unwrap();
    for e in &m.entries {
        eprintln!("    {e}: {:.5} at t = {:.4}", e.value, e.t);
    }
    eprintln!("`{text}`: margin {:.4} at {}", m.margin, m.binding);
    let pad_segment = (0..model.spec().segments.len())
        .find(|&i| model.spec().on_pad(i))
        .unwrap();
    let has = |q: Quantity| {
        m.entries
            .iter()
            .any(|e| e.quantity == q && e.segment + 1 >= pad_segment && e.segment <= pad_segment)
    };
    let heel2 = biped_model::Point::Heel(biped_model::Leg::Two);
    assert!(
        has(Quantity::PadDepth(heel2)),
        "the heel's depth in its pad"
    );
    assert!(
        has(Quantity::Impulse(heel2)),
        "the rigid heel-strike's impulse"
    );
    assert!(
        matches!(
            model.spec().transitions[pad_segment - 1],
            Transition::PadContact
        ),
        "a pad contact leads into the pad phase"
    );
    // The hand-over releases nothing by impulse: no impulse condition there.
    assert!(
        !m.entries.iter().any(|e| e.segment == pad_segment
            && matches!(
                e.quantity,
                Quantity::Impulse(_) | Quantity::ReleaseImpulse(_)
            )),
        "the hand-over's impulses are not conditions"
    );
    assert!(m.margin > 0.0, "{} = {}", m.binding, m.margin);
}

/// The guided flow (each segment to its guard's first crossing) from the free fixed point is
/// the free step: the pad contact skips the grazes before it, as the free engine does, and the
/// pad phase's end (a dip of the heel's speed) is found at the survey's scan step.
#[test]
fn the_guided_flow_with_a_pad_is_the_free_step() {
    let (mut model, guess, _, _) = pad_case();
    let start = model.segment_start(&guess, 0).unwrap();
    let (orbit, gap) = model.guided(&start, 0, &guess.p, 0.01, 2.0).unwrap();
    let dt = distance(&orbit.t, &guess.t);
    eprintln!("gap {gap:e}, durations within {dt:e} s of the free step's");
    assert!(dt < 1e-8, "{:?} vs {:?}", orbit.t, guess.t);
    assert!(gap < 1e-8, "gap {gap:e}");
}

/// The sensitivities of the pad phase's shot (variational equations through the pad's force,
/// the hand-over by differences) and of the shot that ends in the pad contact agree with
/// central differences of whole shots, to 1e-6 of the largest entry.
#[test]
fn the_pad_shots_sensitivities_agree_with_differences() {
    use gait_search::shooting::Segments;
    let (mut model, guess, _, _) = pad_case();
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let orbit = sol.orbit;
    let pad = (0..model.spec().segments.len())
        .find(|&i| model.spec().on_pad(i))
        .unwrap();
    for i in [pad - 1, pad] {
        let (x, t) = (&orbit.x[i], orbit.t[i]);
        let rows = model.dim((i + 1) % orbit.x.len()) + 1;
        let cols = x.len() + 1;
        let mut jac = vec![0.0; rows * cols];
        model
            .shoot_jacobian(i, x, t, &orbit.p, &mut jac)
            .expect("the imposed walker has sensitivities")
            .unwrap();
        let shot = |x: &[f64], t: f64| {
            let mut next = vec![0.0; rows - 1];
            let g = model.shoot(i, x, t, &orbit.p, &mut next).unwrap();
            next.push(g);
            next
        };
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for c in 0..cols {
            // The pad's friction law turns over within its slip speed (1e-4 m/s): differences
            // of larger steps see its curvature (1e-6 gives 3e-4 here, 1e-5 gives 9e-3).
            let h = 1e-7;
            let (plus, minus) = if c < x.len() {
                let (mut a, mut b) = (x.clone(), x.clone());
                a[c] += h;
                b[c] -= h;
                (shot(&a, t), shot(&b, t))
            } else {
                (shot(x, t + h), shot(x, t - h))
            };
            for r in 0..rows {
                let d = (plus[r] - minus[r]) / (2.0 * h);
                worst = worst.max((d - jac[r * cols + c]).abs());
                scale = scale.max(d.abs());
            }
        }
        eprintln!("segment {i}: |J - differences| = {worst:e} (largest entry {scale:e})");
        assert!(worst < 1e-6 * scale.max(1.0), "segment {i}: {worst:e}");
    }
}
