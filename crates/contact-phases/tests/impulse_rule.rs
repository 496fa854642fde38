//! The paper's impulse rule (section 3.1): at an impact every contact whose impulse would pull
//! (a negative normal impulse) is released and the impact solved again. Constructed here: the
//! leading heel strikes (phase F) while the trailing foot is flat and the walker rolls forward;
//! solved with every contact held (with `biped-model` directly) the trailing heel's impulse is
//! tensile, so the simulator must release that heel, leave the trailing foot on its toe, and
//! no remaining impulse may be negative.

use biped_model::{Constraint, ConstraintSet, Leg, Point, RowId};
use contact_phases::section::solve_velocities;
use contact_phases::{
    AnkleMode, FootContact, FullState, HybridState, KneeState, Simulator, WalkerConfig,
};
use contact_phases::{FootPoint, PaperLabel, Unilateral};

mod common;
use common::theta2_for_heel_height;

#[test]
fn tensile_trailing_heel_impulse_releases_the_heel() {
    let mut cfg = WalkerConfig::preset("gait2").unwrap();
    cfg.hip_torque = Default::default();
    // No ankle springs: the flat trailing foot then bears weight on heel and toe before the
    // strike (a spring would lift the dorsiflexed heel already), so only the impact can
    // release the heel.
    cfg.walker.ankle.k_a = 0.0;
    cfg.walker.ankle.k_b = 0.0;
    let sim = Simulator::new(cfg).unwrap();
    let w = sim.walker();
    let c = *w.coords();
    let heel = w.params().foot.heel;
    let th1 = -0.28;
    let th2 = theta2_for_heel_height(th1, 2e-5, heel);
    let mut q = vec![0.0; w.dof()];
    // Trailing ankle at the origin, trailing foot flat, knee latched, swing foot locked.
    q[c.x_h] = -th1.sin();
    q[c.y_h] = th1.cos();
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    q[c.theta3.unwrap()] = 0.5 * (th1 + th2);
    q[c.theta2s.unwrap()] = th2;
    q[c.theta2f.unwrap()] = th2;
    let hybrid = HybridState {
        contact: [FootContact::Flat { heel: [-heel, 0.0] }, FootContact::Air],
        knee: KneeState::Latched,
        ankle: [AnkleMode::Loading, AnkleMode::Locked],
        armed: true,
    };
    let qd = solve_velocities(w, &hybrid, &q, &[(c.theta1, -1.2), (c.theta2, -1.2)]).unwrap();
    // Independent check of the precondition, one instant later (at the strike itself).
    let dt = 2e-5 / 0.3;
    let q_hit: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + dt * b).collect();
    let heel2 = w.position(Point::Heel(Leg::Two), &q_hit).unwrap();
    let set = ConstraintSet::new(
        w,
        &[
            Constraint::BodyCoupling,
            Constraint::KneeLock,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: [-heel, 0.0],
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::One),
                height: 0.0,
            },
            Constraint::FootLocked(Leg::Two),
            Constraint::PointFixed {
                point: Point::Heel(Leg::Two),
                anchor: heel2,
            },
        ],
    )
    .unwrap();
    let all_held = w.impact_solve(&q_hit, &qd, &set).unwrap();
    let heel1 = all_held
        .impulses
        .iter()
        .find(|(n, _)| n == "heel1.normal")
        .unwrap()
        .1;
    assert!(
        heel1 < 0.0,
        "precondition: tensile trailing heel impulse, got {heel1}"
    );

    let start = FullState {
        t: 0.0,
        q,
        qd,
        hybrid,
    };
    let (rec, _) = sim.step(&start).unwrap();
    let strike = rec
        .events
        .iter()
        .find(|e| e.kind == "touchdown heel2")
        .expect("the leading heel strikes");
    assert_eq!(strike.label, Some(PaperLabel::F.into()));
    assert!(
        strike
            .released
            .contains(&Unilateral::Contact(Leg::One, FootPoint::Heel)),
        "{strike:?}"
    );
    assert!(strike
        .impulses
        .iter()
        .all(|(n, v)| *n != RowId::Normal(Point::Heel(Leg::One)) || *v >= 0.0));
    for (name, v) in &strike.impulses {
        if matches!(name, RowId::Normal(_)) {
            assert!(*v >= -1e-9, "{name} = {v}");
        }
    }
    assert!(
        rec.sequence.contains("F I")
            || rec.sequence.contains("F *")
            || rec.sequence.contains("F J"),
        "after F the trailing foot is no longer flat: {}",
        rec.sequence
    );
}
