//! The absolute hip work `E_hip = integral |tau_h (dtheta2 - dtheta1)| dt` of eq. (16), summed
//! by the step loop over the pieces between sign changes of the hip's relative rate (the
//! non-terminal `HipRateSign` crossings), checked against the same step at a much tighter
//! tolerance: a second, independent computation of the same integral.
//!
//! Integrating `|power|` as an ODE component instead, the kink at each sign change left an
//! error of 4e-8 relative in the `gait3` preset's first step at rtol 1e-10 (E_hip
//! 1.42213424323 J against 1.42213418259 J at rtol 1e-13), so this test fails on that scheme.

use contact_phases::{Simulator, WalkerConfig};

/// `(e_hip, w_hip)` of each of the first `steps` steps of `preset` at rtol = atol = `tol`.
fn hip_works(preset: &str, tol: f64, steps: usize) -> Vec<(f64, f64)> {
    let mut config = WalkerConfig::preset(preset).unwrap();
    config.sim.rtol = tol;
    config.sim.atol = tol;
    let sim = Simulator::new(config).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), steps).unwrap();
    run.steps
        .iter()
        .map(|s| (s.e_hip, s.ledger.w_hip))
        .collect()
}

#[test]
fn absolute_hip_work_converges_with_the_tolerance() {
    let mut compared = 0;
    for g in [1, 3, 5] {
        let preset = format!("gait{g}");
        let loose = hip_works(&preset, 1e-10, 2);
        let tight = hip_works(&preset, 1e-13, 2);
        for (i, ((e, w), (e_ref, _))) in loose.iter().zip(&tight).enumerate() {
            // The absolute work bounds the signed one.
            assert!(*e >= w.abs() - 1e-12, "{preset} step {i}: {e} < |{w}|");
            let rel = (e - e_ref).abs() / e_ref.abs().max(1e-12);
            assert!(
                rel <= 1e-9,
                "{preset} step {i}: E_hip {e} at rtol 1e-10, {e_ref} at 1e-13 ({rel:e})"
            );
            compared += 1;
        }
    }
    assert!(compared >= 3, "at least one step of each preset compared");
}

#[test]
fn a_passive_walker_does_no_hip_work() {
    for (e, w) in hip_works("compass-gait", 1e-10, 3) {
        assert_eq!((e, w), (0.0, 0.0));
    }
}
