//! Foot scuffing (paper section 2.1; MODEL.md 6): right after foot-strike the new swing foot,
//! locked perpendicular to its backward-leaning shank, has its toe under the ground. Before the
//! swing ankle passes the stance ankle that is scuffing, allowed and reported (its depth), not a
//! strike: no touchdown of the swing foot may be recorded before the arming event.

use contact_phases::{ContactKind, Simulator, WalkerConfig};

#[test]
fn swing_toe_under_the_ground_before_arming_is_scuffing() {
    let sim = Simulator::new(WalkerConfig::preset("gait3").unwrap()).unwrap();
    let z = [0.12975, -0.33025, -0.48198, 1.08987];
    let start = sim.state_from_section(ContactKind::Air, &z).unwrap();
    let w = sim.walker();
    let toe2 = w
        .position(biped_model::Point::Toe(biped_model::Leg::Two), &start.q)
        .unwrap();
    assert!(
        toe2[1] < -1e-3,
        "the constructed swing toe starts under the ground: {toe2:?}"
    );
    let (rec, _) = sim.step(&start).unwrap();
    let arm = rec
        .events
        .iter()
        .position(|e| e.kind == "arm")
        .expect("the swing ankle passes the stance ankle");
    for e in &rec.events[..arm] {
        let kind = e.kind.to_string();
        assert!(
            !(kind.contains("heel2") || kind.contains("toe2")),
            "a swing-foot touchdown before arming: {e:?}"
        );
    }
    assert!(
        rec.max_scuff_depth >= -toe2[1] * 0.999,
        "depth {}",
        rec.max_scuff_depth
    );
}
