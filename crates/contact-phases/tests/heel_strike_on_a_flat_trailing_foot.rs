//! Why a heel-strike F is never followed by H in this model (MODEL.md 6, "Impacts").
//!
//! At a heel-strike with the trailing foot still flat, a rigid arriving ankle (MODEL.md's
//! choice) closes the loop ground - trailing ankle - hip - arriving heel into a rigid triangle:
//! flat foot 3 rows, arriving heel 2, ankle lock 1, body coupling 1, knee latch 1 = 8 rows on
//! the 8 coordinates. Keeping every contact would stop the walker dead, which takes a pulling
//! impulse at the trailing foot (the walker's angular momentum about the arriving heel is
//! clockwise), so the impulse rule releases the trailing heel: F is followed by I, not H.
//! With the arriving ankle a spring for that impact (`sim.arrival_ankle`), the light foot
//! takes the impulse and spins, the arriving heel's own impulse pulls, and the rule releases
//! the heel again: no impact at all. Either way the paper's `D F H` (gaits 1, 2, 3) cannot
//! occur. The case: the `gait3` preset with the swing leg braked in D (d = -2 N m), which
//! makes the swing heel strike before the stance heel lifts.

use contact_phases::PaperLabel;
use contact_phases::{ArrivalAnkle, Simulator, WalkerConfig};

fn first_step(arrival: ArrivalAnkle) -> contact_phases::StepRecord {
    let mut cfg = WalkerConfig::preset("gait3").unwrap();
    cfg.hip_torque.d = -2.0;
    cfg.sim.arrival_ankle = arrival;
    let sim = Simulator::new(cfg).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), 1).unwrap();
    run.steps.into_iter().next().unwrap()
}

#[test]
fn a_rigid_arriving_ankle_releases_the_flat_trailing_heel() {
    let rec = first_step(ArrivalAnkle::Rigid);
    println!("{}", rec.sequence);
    assert!(rec.gait.sequence.contains("D F I"), "{}", rec.gait.sequence);
    assert!(!rec.gait.sequence.contains('H'), "{}", rec.gait.sequence);
    let f = rec
        .events
        .iter()
        .find(|e| e.label == Some(PaperLabel::F.into()))
        .expect("a heel-strike F");
    println!("F: {:?} released {:?}", f.impulses, f.released);
    assert!(
        f.released.iter().any(|r| r.to_string().contains("heel1")),
        "{f:?}"
    );
}

#[test]
fn a_spring_arriving_ankle_lets_the_heel_bounce_off() {
    for arrival in [ArrivalAnkle::RigidUnlessTrailingFlat, ArrivalAnkle::Spring] {
        let rec = first_step(arrival);
        println!("{arrival:?}: {}", rec.sequence);
        assert!(!rec.gait.sequence.contains('F'), "{}", rec.gait.sequence);
        assert!(
            rec.events
                .iter()
                .any(|e| e.kind == "touchdown heel2 (released again: no impact)"),
            "{:?}",
            rec.events.iter().map(|e| &e.kind).collect::<Vec<_>>()
        );
    }
}
