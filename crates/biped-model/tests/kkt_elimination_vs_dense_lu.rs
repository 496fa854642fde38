//! The KKT solve of eq. (11) eliminates one coordinate per constraint row it can
//! (`biped_model::reduced`: the coupling's `theta3`, the knee lock's `theta2s`, a locked
//! foot's angle, the first contact's `x_h` and `y_h`) and solves the Schur complement of the
//! rows left. Here it is checked against an independent solve of the same system: the whole
//! `(n + m) x (n + m)` KKT matrix `[M_q, -Phi^T; Phi, 0]` assembled from the public mass
//! matrix, generalized forces and constraint rows, and solved by nalgebra's LU with full
//! pivoting. Every contact set of the seven-link walker's phases (and some that no phase uses:
//! the first contact on the swing leg, a height row before a fixed point, no contact at all),
//! the compass gait's stance, feet with inertia and Baumgarte gains, at 40 random states each:
//! accelerations and every named multiplier to 1e-9 relative. The tangent solves that reuse the
//! elimination's factors are checked against differences in `kkt_derivatives_vs_differences.rs`.

mod common;
use biped_model::{
    Constraint, ConstraintSet, JointTorques, Leg, ModelError, Point, Stabilization, Walker,
    WalkerParams, Workspace,
};
use common::{random_q, random_qd, rng};
use nalgebra::{DMatrix, DVector};
use rand::Rng;

/// The KKT system of eq. (11) solved densely: `(q'', F_f)`.
fn dense_kkt(
    w: &Walker,
    q: &[f64],
    qd: &[f64],
    tq: &JointTorques,
    set: &ConstraintSet,
    stab: Stabilization,
) -> (Vec<f64>, Vec<f64>) {
    let n = w.dof();
    let m = set.rows();
    let mut mass = vec![0.0; n * n];
    w.mass_matrix_into(q, &mut mass).unwrap();
    let mut f = vec![0.0; n];
    w.generalized_forces_into(q, qd, tq, &mut f).unwrap();
    let mut ws = Workspace::new();
    w.eval_constraints(set, q, qd, &mut ws).unwrap();
    let mut k = DMatrix::zeros(n + m, n + m);
    let mut rhs = DVector::zeros(n + m);
    for i in 0..n {
        for j in 0..n {
            k[(i, j)] = mass[i * n + j];
        }
        rhs[i] = f[i];
    }
    for r in 0..m {
        let phi = ws.phi_row(r);
        let phiqd: f64 = (0..n).map(|j| phi[j] * qd[j]).sum();
        for j in 0..n {
            k[(n + r, j)] = phi[j];
            k[(j, n + r)] = -phi[j];
        }
        rhs[n + r] = -ws.gamma()[r] - 2.0 * stab.alpha * phiqd - stab.beta * stab.beta * ws.xi()[r];
    }
    let x = k.full_piv_lu().solve(&rhs).expect("a regular KKT matrix");
    (x.as_slice()[..n].to_vec(), x.as_slice()[n..].to_vec())
}

fn random_torques(r: &mut impl Rng) -> JointTorques {
    JointTorques {
        hip: r.random_range(-3.0..3.0),
        ankle: [r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)],
        knee: r.random_range(-1.0..1.0),
        point_force: None,
    }
}

/// `set_of(walker, q)` at 40 random states of `w`: the elimination against the dense LU.
fn agree(
    w: &Walker,
    set_of: &dyn Fn(&Walker, &[f64]) -> ConstraintSet,
    stab: Stabilization,
    seed: u64,
) {
    let mut r = rng(seed);
    let mut ws = Workspace::new();
    for trial in 0..40 {
        let q = random_q(w, &mut r);
        let qd = random_qd(w, &mut r);
        let tq = random_torques(&mut r);
        let set = set_of(w, &q);
        w.kkt_solve_into(&q, &qd, &tq, &set, stab, &mut ws).unwrap();
        let (qdd, lambda) = dense_kkt(w, &q, &qd, &tq, &set, stab);
        let scale_a = qdd.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        let scale_f = lambda.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for (i, (a, b)) in ws.solution().iter().zip(&qdd).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * scale_a,
                "{:?} trial {trial}: q''[{i}] {a} vs dense {b}",
                set.row_names()
            );
        }
        for (name, (a, b)) in set
            .row_names()
            .iter()
            .zip(ws.multipliers().iter().zip(&lambda))
        {
            assert!(
                (a - b).abs() <= 1e-9 * scale_f,
                "trial {trial}: {name} {a} vs dense {b} (set {:?})",
                set.row_names()
            );
        }
    }
}

fn fixed(w: &Walker, q: &[f64], point: Point) -> Constraint {
    Constraint::PointFixed {
        point,
        anchor: w.position(point, q).unwrap(),
    }
}

fn height(w: &Walker, q: &[f64], point: Point) -> Constraint {
    Constraint::PointHeight {
        point,
        height: w.position(point, q).unwrap()[1],
    }
}

use Leg::{One, Two};
use Point::{Ankle, Heel, Toe};

/// A constraint set built at a configuration (anchors where the points are).
type SetAt = Box<dyn Fn(&Walker, &[f64]) -> ConstraintSet>;

/// The contact sets of the seven-link walker's phases, and some no phase uses.
fn seven_link_sets() -> Vec<SetAt> {
    let set = |w: &Walker, items: Vec<Constraint>| ConstraintSet::new(w, &items).unwrap();
    vec![
        // B: stance foot flat, knee free, swing foot locked.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    Constraint::BodyCoupling,
                    fixed(w, q, Heel(One)),
                    height(w, q, Toe(One)),
                    Constraint::FootLocked(Two),
                ],
            )
        }),
        // On the stance heel only, knee latched.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(w, q, Heel(One)),
                    Constraint::FootLocked(Two),
                ],
            )
        }),
        // On the stance toe (heel-off), knee latched.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(w, q, Toe(One)),
                    Constraint::FootLocked(Two),
                ],
            )
        }),
        // Double support: both feet flat.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(w, q, Heel(One)),
                    height(w, q, Toe(One)),
                    fixed(w, q, Heel(Two)),
                    height(w, q, Toe(Two)),
                ],
            )
        }),
        // Stance toe and the arriving heel.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(w, q, Toe(One)),
                    fixed(w, q, Heel(Two)),
                ],
            )
        }),
        // Both feet locked (rigid ankles), the first contact on leg 2, listed first.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    fixed(w, q, Heel(Two)),
                    Constraint::FootLocked(Two),
                    Constraint::KneeLock,
                    Constraint::FootLocked(One),
                    Constraint::BodyCoupling,
                ],
            )
        }),
        // A height row before a fixed point: y_h from the first, x_h from the second.
        Box::new(move |w, q| {
            set(
                w,
                vec![
                    height(w, q, Toe(One)),
                    fixed(w, q, Heel(Two)),
                    Constraint::BodyCoupling,
                ],
            )
        }),
        // In the air: no contact, nothing eliminates x_h or y_h.
        Box::new(move |w, _| {
            set(
                w,
                vec![Constraint::BodyCoupling, Constraint::FootLocked(One)],
            )
        }),
        // No constraint at all.
        Box::new(move |w, _| set(w, vec![])),
    ]
}

#[test]
fn the_elimination_solves_every_phase_set_as_a_dense_lu_does() {
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    for (i, s) in seven_link_sets().iter().enumerate() {
        agree(&w, s.as_ref(), Stabilization::default(), 100 + i as u64);
    }
}

#[test]
fn with_foot_inertia_a_flexed_lock_and_baumgarte_gains_too() {
    let mut p = WalkerParams::seven_link();
    p.foot.inertia = 2e-3;
    p.knee.lock_angle = -0.1;
    let w = Walker::new(p).unwrap();
    let stab = Stabilization {
        alpha: 7.0,
        beta: 11.0,
    };
    for (i, s) in seven_link_sets().iter().enumerate() {
        agree(&w, s.as_ref(), stab, 200 + i as u64);
    }
}

#[test]
fn the_compass_gait_stance_too() {
    let w = Walker::new(WalkerParams::compass_gait()).unwrap();
    let stance =
        |w: &Walker, q: &[f64]| ConstraintSet::new(w, &[fixed(w, q, Ankle(One))]).expect("a set");
    agree(&w, &stance, Stabilization::default(), 300);
    let both = |w: &Walker, q: &[f64]| {
        ConstraintSet::new(w, &[fixed(w, q, Ankle(One)), height(w, q, Ankle(Two))]).expect("a set")
    };
    agree(&w, &both, Stabilization::default(), 301);
}

#[test]
fn dependent_rows_are_named_whichever_row_eliminates() {
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    let mut r = rng(7);
    let q = random_q(&w, &mut r);
    let qd = random_qd(&w, &mut r);
    let mut ws = Workspace::new();
    // The same heel held twice: the second row is the dependent one.
    let twice =
        ConstraintSet::new(&w, &[fixed(&w, &q, Heel(One)), height(&w, &q, Heel(One))]).unwrap();
    let e = w.kkt_solve_into(
        &q,
        &qd,
        &JointTorques::default(),
        &twice,
        Stabilization::default(),
        &mut ws,
    );
    assert!(
        matches!(&e, Err(ModelError::SingularConstraints { row, .. }) if row == "heel1.normal"),
        "{e:?}"
    );
    // The coupling twice: its second row keeps, and is dependent on the first.
    let coupling =
        ConstraintSet::new(&w, &[Constraint::BodyCoupling, Constraint::BodyCoupling]).unwrap();
    let e = w.kkt_solve_into(
        &q,
        &qd,
        &JointTorques::default(),
        &coupling,
        Stabilization::default(),
        &mut ws,
    );
    assert!(
        matches!(&e, Err(ModelError::SingularConstraints { row, .. }) if row == "body.coupling"),
        "{e:?}"
    );
}

#[test]
fn a_set_built_for_another_walker_is_a_typed_error() {
    let seven = Walker::new(WalkerParams::seven_link()).unwrap();
    let compass = Walker::new(WalkerParams::compass_gait()).unwrap();
    let mut r = rng(8);
    let qc = random_q(&compass, &mut r);
    let set = ConstraintSet::new(&compass, &[fixed(&compass, &qc, Ankle(One))]).unwrap();
    let q = random_q(&seven, &mut r);
    let qd = random_qd(&seven, &mut r);
    let e = seven.kkt_solve_into(
        &q,
        &qd,
        &JointTorques::default(),
        &set,
        Stabilization::default(),
        &mut Workspace::new(),
    );
    assert!(
        matches!(
            e,
            Err(ModelError::DimensionMismatch {
                expected: 8,
                got: 4,
                ..
            })
        ),
        "{e:?}"
    );
}
