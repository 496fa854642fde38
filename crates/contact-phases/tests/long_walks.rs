//! Long walks never fail numerically (issue 14). Before the fix, the gait5 preset walked 7416
//! steps and then failed with "projection onto the constraints did not converge: residual
//! 1.8e-12": the stance ankle's x grew without bound and the projection's absolute tolerance
//! (1e-12) met rounding at |x| ~ 5000 l. `Simulator::simulate` now re-originates the state at
//! every section (stance ankle at x = 0) and keeps the walked distance on the side.
//!
//! The walks run in chunks (`simulate` from the previous chunk's `final_state`, which is
//! reported in the starting frame, far from the origin), so the records held stay bounded and
//! the continuation from a far state is exercised as well. Every step must end without a
//! failure, and the distance (the hip's x in `final_state`) must equal the sum of the step
//! lengths: the accumulated offset is the walked distance.
//!
//! CI runs 20,000 steps of each (the compass gait failed the same way at step 7646): 6 s and
//! 46-54 s in release mode on the shared 2-core development machine. The 100,000-step walks
//! of both presets (10 minutes there) are `#[ignore]`d:
//! `cargo test --release -p contact-phases --test long_walks -- --ignored`.

use contact_phases::{Simulator, WalkerConfig};

/// Walk `steps` steps of `preset` from its start, in chunks; returns the distance walked, l.
fn walk(preset: &str, steps: usize) -> f64 {
    let sim = Simulator::new(WalkerConfig::preset(preset).unwrap()).unwrap();
    let l = sim.walker().params().leg_length;
    let x_h = sim.walker().coords().x_h;
    let mut state = sim.start_state().unwrap();
    let x_start = state.q[x_h];
    let mut done = 0;
    let mut lengths = 0.0;
    while done < steps {
        let chunk = (steps - done).min(2000);
        let run = sim.simulate(&state, chunk).unwrap();
        for s in &run.steps {
            assert!(
                s.failure.is_none(),
                "{preset}: step {} failed: {:?}",
                done + s.index,
                s.failure
            );
            lengths += s.step_length.unwrap();
        }
        assert_eq!(run.steps.len(), chunk, "{preset}");
        done += chunk;
        state = run.final_state.unwrap();
    }
    let distance = (state.q[x_h] - x_start) / l;
    // The hip is over the stance foot give or take a fraction of a step; the sum of the step
    // lengths rounds at ~1e-16 per step.
    assert!(
        (distance - lengths).abs() < 1.0,
        "{preset}: hip moved {distance} l, steps add to {lengths} l"
    );
    distance
}

#[test]
fn compass_gait_walks_20000_steps() {
    let d = walk("compass-gait", 20_000);
    assert!(d > 20_000.0 * 0.3, "{d}");
}

#[test]
fn gait5_walks_20000_steps() {
    let d = walk("gait5", 20_000);
    assert!(d > 20_000.0 * 0.3, "{d}");
}

#[test]
#[ignore = "minutes: cargo test --release -p contact-phases --test long_walks -- --ignored"]
fn gait5_and_compass_gait_walk_100000_steps() {
    walk("compass-gait", 100_000);
    walk("gait5", 100_000);
}

/// The dense samples are in the frame of the start, as before the re-origination: the hip's x
/// never jumps back at a step's end, and it ends where `final_state` says.
#[test]
fn samples_report_absolute_positions() {
    let mut cfg = WalkerConfig::preset("gait5").unwrap();
    cfg.sim.sample_dt = 0.01;
    let sim = Simulator::new(cfg).unwrap();
    let x_h = sim.walker().coords().x_h;
    let l = sim.walker().params().leg_length;
    let run = sim.simulate(&sim.start_state().unwrap(), 4).unwrap();
    assert_eq!(run.steps.len(), 4);
    let total: f64 = run.steps.iter().map(|s| s.step_length.unwrap()).sum();
    let xs: Vec<f64> = run.samples.iter().map(|s| s.q[x_h]).collect();
    assert!(run.samples.iter().any(|s| s.step == 3));
    for w in xs.windows(2) {
        // 10 ms at under 1 m/s: a jump of a step length would be ~0.5 m.
        assert!((w[1] - w[0]).abs() < 0.05, "{} -> {}", w[0], w[1]);
    }
    let last = *xs.last().unwrap();
    assert!(last > 0.9 * total * l, "{last} vs {} m walked", total * l);
    let end = run.final_state.unwrap().q[x_h];
    assert!((end - last).abs() < 0.05, "{end} vs {last}");
}
