//! Configuration fields out of their domain are refused by validation, with a typed error that
//! names the field; and `Simulator::walk`, step after step, is `Simulator::simulate`.

use contact_phases::{PhaseError, Simulator, WalkerConfig};

fn refused(edit: impl Fn(&mut WalkerConfig), field: &str) {
    let mut c = WalkerConfig::preset("gait5").unwrap();
    edit(&mut c);
    match c.validate() {
        Err(PhaseError::Invalid { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{field}: expected an Invalid error, got {other:?}"),
    }
    // The same through TOML.
    let text = c.to_toml_string().unwrap();
    let err = WalkerConfig::from_toml_str(&text).unwrap_err();
    assert!(err.to_string().contains(field), "{field}: {err}");
}

#[test]
fn out_of_domain_fields_are_refused_by_name() {
    refused(|c| c.sim.chatter_fraction = 2.0, "sim.chatter_fraction");
    refused(|c| c.sim.chatter_fraction = 1.0, "sim.chatter_fraction");
    refused(|c| c.sim.rtol = 1.0, "sim.rtol");
    refused(|c| c.sim.rtol = 1e-30, "sim.rtol");
    refused(|c| c.sim.atol = 0.5, "sim.atol");
    refused(|c| c.walker.gravity = 0.0, "walker.gravity");
    refused(|c| c.sim.max_step = 1e-12, "sim.max_step");
    refused(|c| c.sim.max_step_time = 1e6, "sim.max_step_time");
    refused(|c| c.sim.sample_dt = 1e-9, "sim.sample_dt");
    refused(|c| c.sim.stop_energy = 5.0, "sim.stop_energy");
    refused(|c| c.sim.fall_angle = 10.0, "sim.fall_angle");
    refused(|c| c.sim.max_events = 10_000_000, "sim.max_events");
    // Consistent with each other: a step may not need over 1e5 integrator steps by max_step.
    refused(
        |c| {
            c.sim.max_step_time = 100.0;
            c.sim.max_step = 1e-4;
        },
        "sim.max_step",
    );
}

#[test]
fn absurd_start_states_are_refused() {
    let mut c = WalkerConfig::preset("gait5").unwrap();
    c.start.z[3] = 1e13;
    let e = c.validate().unwrap_err();
    assert!(matches!(e, PhaseError::InvalidStart { .. }), "{e:?}");
    assert!(e.to_string().contains("start.z[3]"), "{e}");
    let sim = Simulator::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let e = sim
        .state_from_section(c.start.trailing, &c.start.z)
        .unwrap_err();
    assert!(e.to_string().contains("z[3]"), "{e}");
}

#[test]
fn springs_beyond_any_walker_are_refused() {
    // A knee spring of 1e308 N m/rad made the explicit integrator crawl for hours.
    for (field, edit) in [
        (
            "knee.stiffness",
            (|c: &mut WalkerConfig| c.walker.knee.stiffness = 1e308) as fn(&mut WalkerConfig),
        ),
        ("ankle.k_a", |c: &mut WalkerConfig| c.walker.ankle.k_a = 1e8),
        ("ankle.damping", |c: &mut WalkerConfig| {
            c.walker.ankle.damping = 1e8
        }),
    ] {
        let mut c = WalkerConfig::preset("gait5").unwrap();
        edit(&mut c);
        let e = c.validate().unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
}

#[test]
fn the_limits_themselves_are_accepted() {
    let mut c = WalkerConfig::preset("gait5").unwrap();
    c.sim.rtol = contact_phases::MIN_TOL;
    c.sim.atol = contact_phases::MAX_TOL;
    c.sim.chatter_fraction = 0.5;
    c.validate().unwrap();
}

#[test]
fn a_walk_step_after_step_is_simulate() {
    for preset in ["compass-gait", "gait5"] {
        let mut c = WalkerConfig::preset(preset).unwrap();
        c.sim.sample_dt = 0.01;
        let sim = Simulator::new(c).unwrap();
        let start = sim.start_state().unwrap();
        let whole = sim.simulate(&start, 3).unwrap();
        let mut walk = sim.walk(&start).unwrap();
        let mut all = Vec::new();
        for k in 0..3 {
            let mut samples = Vec::new();
            let rec = walk.next_step(&mut samples).unwrap();
            assert_eq!(rec, whole.steps[k], "{preset} step {k}");
            all.extend(samples);
        }
        assert_eq!(all, whole.samples, "{preset}");
        assert_eq!(walk.final_state(), whole.final_state.as_ref(), "{preset}");
        assert_eq!(walk.steps_taken(), 3);
    }
}
