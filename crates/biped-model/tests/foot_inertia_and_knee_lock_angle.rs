//! MODEL.md 6b variants 2 and 4 in the mechanics.
//!
//! Variant 2, a foot with its own rotational inertia `I_f` about its CoM (`foot.inertia`):
//! - `0.5 qdot^T M_q qdot` is the kinetic energy computed independently, each point mass's
//!   velocity by central differences of its position along `qdot` plus `0.5 I_f dtheta_f^2`
//!   for each foot, to 1e-8 (the differences' truncation);
//! - `M_q` differs from the point-mass walker's by exactly `I_f` on the two foot-angle
//!   diagonal entries, and `F_q` not at all (a constant inertia in the plane has no
//!   convective or gravity term);
//! - an impact at a single contact point conserves the angular momentum about that point
//!   only with the feet's `I_f dtheta_f` counted (to 1e-12; without it, not to 1e-6).
//!
//! Variant 4, the knee-lock angle `kappa_lock` (`knee.lock_angle`): the stance leg's shank
//! is at `theta1 + kappa_lock` (its knee-to-ankle vector), `knee2.lock` holds
//! `kappa = kappa_lock`, a foot locked to its shank holds `theta_f = theta_s`, and the
//! stance ankle's Jacobian is still exact (central differences, 1e-8).
//!
//! Both are refused out of their domain with a typed error naming the field.

mod common;
use biped_model::{
    Constraint, ConstraintSet, JointTorques, Leg, ModelError, Point, Walker, WalkerParams,
    Workspace,
};
use common::*;

fn with_inertia(i: f64) -> Walker {
    let mut p = WalkerParams::seven_link();
    p.foot.inertia = i;
    Walker::new(p).unwrap()
}

#[test]
fn foot_inertia_enters_the_mass_matrix_as_the_kinetic_energy_says() {
    let inertia = 2e-3; // kg m^2: a 0.355 kg, 0.25 m rod has 1.8e-3 about its centre
    let w = with_inertia(inertia);
    let w0 = with_inertia(0.0);
    let c = *w.coords();
    let (f1, f2) = (c.theta1f.unwrap(), c.theta2f.unwrap());
    let n = w.dof();
    let mut r = rng(61);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let q = random_q(&w, &mut r);
        let qd = random_qd(&w, &mut r);
        let m = w.mass_matrix(&q).unwrap();
        let m0 = w0.mass_matrix(&q).unwrap();
        for i in 0..n {
            for j in 0..n {
                let extra = if i == j && (i == f1 || i == f2) {
                    inertia
                } else {
                    0.0
                };
                assert_eq!(m[(i, j)], m0[(i, j)] + extra, "M[{i}][{j}]");
            }
        }
        // The kinetic energy from positions alone (central differences along qdot).
        let h = 1e-6;
        let qp: Vec<f64> = (0..n).map(|k| q[k] + h * qd[k]).collect();
        let qm: Vec<f64> = (0..n).map(|k| q[k] - h * qd[k]).collect();
        let mut ke = 0.5 * inertia * (qd[f1] * qd[f1] + qd[f2] * qd[f2]);
        for pm in w.point_masses() {
            let (a, b) = (
                w.position(pm.point, &qp).unwrap(),
                w.position(pm.point, &qm).unwrap(),
            );
            let v = [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)];
            ke += 0.5 * pm.mass * (v[0] * v[0] + v[1] * v[1]);
        }
        let v = nalgebra::DVector::from_column_slice(&qd);
        let quad = 0.5 * (v.transpose() * &m * &v)[(0, 0)];
        worst = worst.max((quad - ke).abs() / ke);
        let direct = w.kinetic_energy(&q, &qd).unwrap();
        assert!((direct - quad).abs() <= 1e-13 * quad, "{direct} vs {quad}");
        // No new generalized force.
        let tq = JointTorques::default();
        let (mut f, mut f0) = (vec![0.0; n], vec![0.0; n]);
        w.generalized_forces_into(&q, &qd, &tq, &mut f).unwrap();
        w0.generalized_forces_into(&q, &qd, &tq, &mut f0).unwrap();
        assert_eq!(f, f0);
    }
    println!("kinetic energy: quadratic form vs differences, worst relative {worst:e}");
    assert!(worst <= 1e-8, "{worst:e}");
}

#[test]
fn a_single_point_impact_conserves_angular_momentum_with_the_feet_spin() {
    let w = with_inertia(0.05);
    let w0 = with_inertia(0.0);
    let mut r = rng(62);
    let mut missing: f64 = 0.0;
    for _ in 0..50 {
        let q = random_q(&w, &mut r);
        let qd = random_qd(&w, &mut r);
        let heel = w.position(Point::Heel(Leg::Two), &q).unwrap();
        let set = ConstraintSet::new(
            &w,
            &[
                Constraint::BodyCoupling,
                Constraint::KneeLock,
                Constraint::FootLocked(Leg::One),
                Constraint::PointFixed {
                    point: Point::Heel(Leg::Two),
                    anchor: heel,
                },
            ],
        )
        .unwrap();
        let mut ws = Workspace::new();
        w.impact_solve_into(&q, &qd, &set, &mut ws).unwrap();
        let qdp = ws.solution().to_vec();
        let (hm, hp) = (
            w.angular_momentum_about(&q, &qd, heel).unwrap(),
            w.angular_momentum_about(&q, &qdp, heel).unwrap(),
        );
        let scale = hm.abs().max(w.kinetic_energy(&q, &qd).unwrap().sqrt());
        assert!((hm - hp).abs() <= 1e-12 * scale, "{hm} vs {hp}");
        // The point masses alone (w0 has the same point masses) do not conserve it.
        let (pm, pp) = (
            w0.angular_momentum_about(&q, &qd, heel).unwrap(),
            w0.angular_momentum_about(&q, &qdp, heel).unwrap(),
        );
        missing = missing.max((pm - pp).abs() / scale);
        // Kelvin: no energy gained.
        assert!(w.kinetic_energy(&q, &qdp).unwrap() <= w.kinetic_energy(&q, &qd).unwrap());
    }
    println!("angular momentum of the point masses alone changes by up to {missing:e} of scale");
    assert!(missing > 1e-6);
}

#[test]
fn the_stance_leg_is_bent_at_the_knee_lock_angle() {
    let lock = -0.1;
    let mut p = WalkerParams::seven_link();
    p.knee.lock_angle = lock;
    let w = Walker::new(p.clone()).unwrap();
    let c = *w.coords();
    let n = w.dof();
    let mut r = rng(63);
    for _ in 0..50 {
        let q = random_q(&w, &mut r);
        let th1 = q[c.theta1];
        let knee = w.position(Point::Knee(Leg::One), &q).unwrap();
        let ankle = w.position(Point::Ankle(Leg::One), &q).unwrap();
        let hip = w.position(Point::Hip, &q).unwrap();
        let ls = p.shank.length;
        let lt = p.thigh.length;
        let want = [ls * (th1 + lock).sin(), -ls * (th1 + lock).cos()];
        assert!((ankle[0] - knee[0] - want[0]).abs() < 1e-14);
        assert!((ankle[1] - knee[1] - want[1]).abs() < 1e-14);
        assert!((knee[0] - hip[0] - lt * th1.sin()).abs() < 1e-14);
        // Leg 2 (its shank a coordinate) is not bent by it.
        let k2 = w.position(Point::Knee(Leg::Two), &q).unwrap();
        let a2 = w.position(Point::Ankle(Leg::Two), &q).unwrap();
        let th2s = q[c.theta2s.unwrap()];
        assert!((a2[0] - k2[0] - ls * th2s.sin()).abs() < 1e-14);
        // Deflection, foot lock and knee lock measure from the bent shank and the lock.
        let d1 = w.ankle_deflection(Leg::One, &q).unwrap();
        assert_eq!(d1, q[c.theta1f.unwrap()] - th1 - lock);
        let set = ConstraintSet::new(
            &w,
            &[Constraint::KneeLock, Constraint::FootLocked(Leg::One)],
        )
        .unwrap();
        let mut ws = Workspace::new();
        w.eval_constraints(&set, &q, &vec![0.0; n], &mut ws)
            .unwrap();
        assert_eq!(ws.xi()[0], q[c.theta2s.unwrap()] - q[c.theta2] - lock);
        assert_eq!(ws.xi()[1], d1);
        // The bent ankle's Jacobian against central differences.
        let jac = w.jacobian(Point::Ankle(Leg::One), &q).unwrap();
        let mut dense = vec![0.0; 2 * n];
        jac.to_dense(n, &mut dense);
        for k in 0..n {
            let h = 1e-6;
            let mut a = q.clone();
            let mut b = q.clone();
            a[k] += h;
            b[k] -= h;
            let (pa, pb) = (
                w.position(Point::Ankle(Leg::One), &a).unwrap(),
                w.position(Point::Ankle(Leg::One), &b).unwrap(),
            );
            for d in 0..2 {
                let fd = (pa[d] - pb[d]) / (2.0 * h);
                assert!((fd - dense[d * n + k]).abs() < 1e-8, "d{d}/dq{k}");
            }
        }
    }
}

#[test]
fn out_of_domain_inertia_and_lock_angle_are_refused_by_name() {
    let refused = |edit: &dyn Fn(&mut WalkerParams), field: &str| {
        let mut p = WalkerParams::seven_link();
        edit(&mut p);
        match p.validate() {
            Err(ModelError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
        assert!(Walker::new(p).is_err());
    };
    refused(&|p| p.foot.inertia = -1e-3, "foot.inertia");
    refused(&|p| p.foot.inertia = f64::NAN, "foot.inertia");
    refused(&|p| p.foot.inertia = 2.0, "foot.inertia");
    refused(&|p| p.knee.lock_angle = 0.05, "knee.lock_angle");
    refused(&|p| p.knee.lock_angle = -0.6, "knee.lock_angle");
    refused(&|p| p.knee.lock_angle = f64::INFINITY, "knee.lock_angle");
    let mut cg = WalkerParams::compass_gait();
    cg.foot.inertia = 1e-3;
    assert!(matches!(
        cg.validate(),
        Err(ModelError::InvalidParameter {
            field: "foot.inertia",
            ..
        })
    ));
    let mut cg = WalkerParams::compass_gait();
    cg.knee.lock_angle = -0.1;
    assert!(matches!(
        cg.validate(),
        Err(ModelError::InvalidParameter {
            field: "knee.lock_angle",
            ..
        })
    ));
    // Absent from a TOML file, both are 0 (today's walker); present, they are read.
    let mut text = WalkerParams::seven_link().to_toml_string().unwrap();
    text = text
        .replace("inertia = 0.0\n", "")
        .replace("lock_angle = 0.0\n", "");
    assert!(!text.contains("inertia") && !text.contains("lock_angle"));
    assert_eq!(
        WalkerParams::from_toml_str(&text).unwrap(),
        WalkerParams::seven_link()
    );
    let bent = text.replace("rest_angle = 0.0", "rest_angle = 0.0\nlock_angle = -0.05");
    assert_eq!(
        WalkerParams::from_toml_str(&bent).unwrap().knee.lock_angle,
        -0.05
    );
}
