//! General section coordinates (MODEL.md 7, the rule of `gsection`): at the knee-lock and
//! heel-strike sections of the prototype gait, the state rebuilt from its own section
//! coordinates is the state itself (up to a translation along the ground), to rounding; the
//! coordinates keep the leg angles and rates that the contacts leave free; and the knee-lock
//! crossing found by `step_to` is the impact C (knee latched), the heel-strike one F or G.

use contact_phases::{general_section, general_state, SectionEvent, Simulator, WalkerConfig};

#[test]
fn rebuilt_states_equal_the_originals() {
    let sim = Simulator::new(WalkerConfig::preset("prototype").unwrap()).unwrap();
    let w = sim.walker();
    let start = sim.start_state().unwrap();
    for (event, labels) in [
        (SectionEvent::KneeLock, vec!["C"]),
        (SectionEvent::HeelStrike, vec!["F", "G"]),
    ] {
        let (records, state) = sim.step_to(&start, event).unwrap();
        let state = state.expect("the section is reached");
        let stopped = records.last().unwrap().stopped_at.unwrap().to_string();
        assert!(
            labels.contains(&stopped.as_str()),
            "{event:?} stopped at {stopped}"
        );
        let g = general_section(w, &state).unwrap();
        assert!(g.names.iter().any(|n| n == "theta1") && g.names.iter().any(|n| n == "dtheta1"));
        let rebuilt = general_state(w, &g, &g.z, &state.q).unwrap();
        let dx = state.q[0] - rebuilt.q[0];
        for k in 0..w.dof() {
            let shift = if k == 0 { dx } else { 0.0 };
            assert!(
                (rebuilt.q[k] + shift - state.q[k]).abs() < 1e-12,
                "{event:?} q[{k}]"
            );
            assert!(
                (rebuilt.qd[k] - state.qd[k]).abs() < 1e-9,
                "{event:?} qd[{k}]: {} vs {}",
                rebuilt.qd[k],
                state.qd[k]
            );
        }
        assert_eq!(general_section(w, &rebuilt).unwrap().key, g.key);
    }
}
