//! The compass gait (MODEL.md 9: knee-less legs, point feet, no body) walks passively down a
//! 0.0525 rad slope to a stable period-one gait: from a nearby state it takes 50 steps without
//! failure, and the step time settles (consecutive steps differ by < 1e-9 s). Each step is one
//! swing phase ended by the swing foot's return to ground level ahead of the stance foot
//! (touchdown rule `emerge`), an inelastic impact that releases the trailing foot (its impulse
//! would pull), and the leg swap.

use biped_model::Leg;
use contact_phases::{ContactKind, FootPoint, Simulator, Unilateral, WalkerConfig};

#[test]
fn walks_fifty_steps_and_settles() {
    let sim = Simulator::new(WalkerConfig::preset("compass-gait").unwrap()).unwrap();
    let mut z = sim.config().start.z.clone();
    z[0] += 0.01;
    z[2] -= 0.02;
    let start = sim.state_from_section(ContactKind::Air, &z).unwrap();
    let run = sim.simulate(&start, 50).unwrap();
    assert_eq!(run.steps.len(), 50);
    for s in &run.steps {
        assert!(s.failure.is_none(), "step {}: {:?}", s.index, s.failure);
        assert!(s.step_length.unwrap() > 0.3);
        assert_eq!(
            s.events
                .iter()
                .filter(|e| e.kind.to_string().starts_with("foot-strike"))
                .count(),
            1
        );
        // The trailing foot leaves the ground at the impact (impulse rule).
        let strike = s.events.last().unwrap();
        assert_eq!(
            strike.released,
            vec![Unilateral::Contact(Leg::One, FootPoint::Point)]
        );
    }
    let t: Vec<f64> = run.steps.iter().map(|s| s.step_time).collect();
    let d = (t[49] - t[48]).abs();
    assert!(d < 1e-9, "step time still changing by {d:e}");
    // Walking downhill: speed is positive, the gait is symmetric (theta2 = -theta1 at impact).
    let z = run.steps[49].section.clone().unwrap();
    assert!((z[0] + z[1]).abs() < 1e-8, "{z:?}");
}
