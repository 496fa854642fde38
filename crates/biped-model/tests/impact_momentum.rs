//! A fully inelastic impact (eq. 15) projects the velocity M-orthogonally onto
//! `Phi qdot = 0`: after it the constraints hold at velocity level (eq. 14, to 1e-12), and the
//! kinetic energy cannot increase (Kelvin / Carnot: the loss is `0.5 (qd- - qd+)^T M (qd- - qd+)`).
//! With a single contact point, every other constraint being internal (body coupling, knee
//! lock, a foot locked to its shank), the only external impulse acts at that point, so the
//! angular momentum of the point masses about it is conserved, to 1e-12.

mod common;
use approx::assert_abs_diff_eq;
use biped_model::{Constraint, ConstraintSet, Leg, Point, Walker, WalkerParams, Workspace};
use common::*;

fn check_impact(w: &Walker, set: &ConstraintSet, q: &[f64], qd: &[f64], pivot: Option<Point>) {
    let n = w.dof();
    let mut ws = Workspace::new();
    w.impact_solve_into(q, qd, set, &mut ws).unwrap();
    let qdp = ws.solution().to_vec();
    let res = w.constraint_residual(set, q, &qdp, &mut ws).unwrap();
    let vscale = max_abs(qd);
    assert!(
        res.velocity <= 1e-12 * vscale,
        "Phi qd+ = {:e}",
        res.velocity
    );
    let ke_minus = w.kinetic_energy(q, qd).unwrap();
    let ke_plus = w.kinetic_energy(q, &qdp).unwrap();
    assert!(
        ke_plus <= ke_minus * (1.0 + 1e-14),
        "{ke_plus} > {ke_minus}"
    );
    // Carnot: the loss equals the kinetic energy of the velocity jump.
    let jump: Vec<f64> = (0..n).map(|k| qd[k] - qdp[k]).collect();
    let ke_jump = w.kinetic_energy(q, &jump).unwrap();
    assert_abs_diff_eq!(ke_minus - ke_plus, ke_jump, epsilon = 1e-12 * ke_minus);
    if let Some(p) = pivot {
        let o = w.position(p, q).unwrap();
        let h_minus = w.angular_momentum_about(q, qd, o).unwrap();
        let h_plus = w.angular_momentum_about(q, &qdp, o).unwrap();
        let scale = h_minus.abs().max(ke_minus.sqrt());
        assert!(
            (h_minus - h_plus).abs() <= 1e-12 * scale,
            "{h_minus} vs {h_plus}"
        );
    }
}

#[test]
fn heel_strike_with_the_stance_foot_flat() {
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    let mut r = rng(21);
    for _ in 0..100 {
        let q = random_q(&w, &mut r);
        let qd = random_qd(&w, &mut r);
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
                    height: w.position(Point::Toe(Leg::One), &q).unwrap()[1],
                },
                Constraint::FootLocked(Leg::Two),
                Constraint::PointFixed {
                    point: Point::Heel(Leg::Two),
                    anchor: w.position(Point::Heel(Leg::Two), &q).unwrap(),
                },
            ],
        )
        .unwrap();
        check_impact(&w, &set, &q, &qd, None);
    }
}

#[test]
fn single_point_impact_conserves_angular_momentum_about_it() {
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    let mut r = rng(22);
    for _ in 0..100 {
        let q = random_q(&w, &mut r);
        let qd = random_qd(&w, &mut r);
        let set = ConstraintSet::new(
            &w,
            &[
                Constraint::BodyCoupling,
                Constraint::KneeLock,
                Constraint::FootLocked(Leg::One),
                Constraint::FootLocked(Leg::Two),
                Constraint::PointFixed {
                    point: Point::Heel(Leg::Two),
                    anchor: w.position(Point::Heel(Leg::Two), &q).unwrap(),
                },
            ],
        )
        .unwrap();
        check_impact(&w, &set, &q, &qd, Some(Point::Heel(Leg::Two)));
    }
}

#[test]
fn compass_gait_foot_strike_conserves_angular_momentum_about_the_new_contact() {
    let w = Walker::new(WalkerParams::compass_gait()).unwrap();
    let mut r = rng(23);
    for _ in 0..100 {
        let q = random_q(&w, &mut r);
        let qd = random_qd(&w, &mut r);
        let set = ConstraintSet::new(
            &w,
            &[Constraint::PointFixed {
                point: Point::Foot(Leg::Two),
                anchor: w.position(Point::Foot(Leg::Two), &q).unwrap(),
            }],
        )
        .unwrap();
        check_impact(&w, &set, &q, &qd, Some(Point::Foot(Leg::Two)));
    }
}
