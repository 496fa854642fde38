//! Standing still on both flat feet with the swing knee latched, the seven-link walker has no
//! degree of freedom left (8 coordinates, 8 independent constraint rows): the KKT solve
//! (eq. 11) must give zero accelerations, and the ground forces must carry the weight exactly:
//! the normal forces sum to `W cos gamma` and the tangential ones to `-W sin gamma` on a slope
//! `gamma` (W the total weight), to 1e-12 relative.

mod common;
use approx::assert_abs_diff_eq;
use biped_model::{Constraint, ConstraintSet, JointTorques, Leg, Point, Walker, WalkerParams};
use common::max_abs;

fn standing(slope: f64, spread: f64) {
    let mut p = WalkerParams::seven_link();
    p.slope = slope;
    let w = Walker::new(p).unwrap();
    let c = *w.coords();
    let l = w.params().leg_length;
    let mut q = vec![0.0; w.dof()];
    q[c.theta1] = spread;
    q[c.theta2] = -spread;
    q[c.theta2s.unwrap()] = -spread;
    q[c.theta3.unwrap()] = 0.0;
    q[c.x_h] = -l * spread.sin();
    q[c.y_h] = l * spread.cos();
    let set = ConstraintSet::new(
        &w,
        &[
            Constraint::BodyCoupling,
            Constraint::KneeLock,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: w.position(Point::Heel(Leg::One), &q).unwrap(),
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::One),
                height: 0.0,
            },
            Constraint::PointFixed {
                point: Point::Heel(Leg::Two),
                anchor: w.position(Point::Heel(Leg::Two), &q).unwrap(),
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::Two),
                height: 0.0,
            },
        ],
    )
    .unwrap();
    let qd = vec![0.0; w.dof()];
    let sol = w
        .kkt_solve(&q, &qd, &JointTorques::default(), &set)
        .unwrap();
    assert!(max_abs(&sol.qdd) <= 1e-12, "no motion: {:?}", sol.qdd);
    let weight = w.params().total_point_mass() * w.params().gravity;
    let sum = |suffix: &str| -> f64 {
        sol.multipliers
            .iter()
            .filter(|(n, _)| {
                n.ends_with(suffix) && !n.starts_with("body") && !n.starts_with("knee")
            })
            .map(|(_, f)| f)
            .sum()
    };
    let normal = sum(".normal");
    let tangential = sum(".tangential");
    assert!(
        (normal - weight * slope.cos()).abs() <= 1e-12 * weight,
        "normal {normal} vs {}",
        weight * slope.cos()
    );
    assert_abs_diff_eq!(tangential, -weight * slope.sin(), epsilon = 1e-12 * weight);
}

#[test]
fn ground_forces_carry_the_weight_on_level_ground() {
    standing(0.0, 0.2);
    standing(0.0, 0.05);
}

#[test]
fn ground_forces_carry_the_weight_on_a_slope() {
    standing(0.05, 0.25);
}
