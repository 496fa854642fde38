//! The arming rule of the swing foot (MODEL.md 6). By default (`ankle-ahead`) the swing
//! foot's heel and toe are armed once its ankle passes the stance ankle, so a swing heel that
//! strikes the ground then with the knee still flexed releases the shank: a failure. Under the
//! alternative `knee-latched` rule the same contact is scuffing until the knee has latched.
//! Constructed with the M = 10 kg gait-5 schedule found at K = (72.8, 99.9)
//! (`tests/data/gait5_m10_k72.8.toml`, the `gait5` preset of an earlier version) at K_a = 71,
//! where the swing knee comes off its stop at once and never locks. A third of a second into
//! the step the swing heel grazes the ground; the impulse rule releases that contact again, so
//! it is no impact and no failure, whatever the knee does (MODEL.md 6: a new contact the
//! impulse check releases again is no impact). The heel strikes for real at 1.13 s.

use contact_phases::{Arming, FailureKind, Simulator, WalkerConfig};

fn first_step(arming: Arming) -> contact_phases::StepRecord {
    let mut cfg = WalkerConfig::from_toml_str(include_str!("data/gait5_m10_k72.8.toml")).unwrap();
    cfg.walker.ankle.k_a = 71.0;
    cfg.sim.arming = arming;
    let sim = Simulator::new(cfg).unwrap();
    sim.step(&sim.start_state().unwrap()).unwrap().0
}

#[test]
fn knee_latched_arming_turns_a_flexed_knee_strike_into_scuffing() {
    let default = first_step(Arming::AnkleAhead);
    let f = default
        .failure
        .as_ref()
        .expect("the default rule fails this step");
    assert_eq!(f.kind, FailureKind::ShankRelease, "{f:?}");
    assert!(f.t > 1.0, "the real strike, not the graze: {f:?}");
    let graze = default
        .events
        .iter()
        .find(|e| e.kind == "touchdown heel2 (released again: no impact)")
        .expect("the heel grazes the ground first");
    assert!(graze.t < 0.5, "{graze:?}");
    assert!(
        !default.events.iter().any(|e| e.kind == "knee-lock"),
        "the knee never locks"
    );
    let latched = first_step(Arming::KneeLatched);
    println!("{:?}", latched.failure);
    assert!(
        latched
            .failure
            .as_ref()
            .is_none_or(|f| f.kind != FailureKind::ShankRelease),
        "{:?}",
        latched.failure
    );
}
