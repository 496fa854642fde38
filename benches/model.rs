//! Criterion benchmarks of the mechanics core: one KKT solve (eq. 11, assembly included) of the
//! seven-link walker in phase B (stance foot flat, knee free, swing foot locked), and one
//! impact solve (eq. 15) at heel-strike F.
//!
//! `cargo bench --bench model`

use biped::model::{
    Constraint, ConstraintSet, JointTorques, Leg, Point, Stabilization, Walker, WalkerParams,
    Workspace,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn state(w: &Walker) -> (Vec<f64>, Vec<f64>) {
    let c = *w.coords();
    let mut q = vec![0.0; w.dof()];
    let (th1, th2): (f64, f64) = (0.13, -0.33);
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    q[c.theta3.unwrap()] = 0.5 * (th1 + th2);
    q[c.theta2s.unwrap()] = th2 - 0.2;
    q[c.theta1f.unwrap()] = 0.0;
    q[c.theta2f.unwrap()] = th2 - 0.2;
    q[c.x_h] = -th1.sin();
    q[c.y_h] = th1.cos();
    let mut qd = vec![0.0; w.dof()];
    qd[c.theta1] = -0.48;
    qd[c.theta2] = 1.09;
    qd[c.theta3.unwrap()] = 0.5 * (-0.48 + 1.09);
    qd[c.theta2s.unwrap()] = 1.5;
    qd[c.theta2f.unwrap()] = 1.5;
    qd[c.x_h] = -0.48 * th1.cos();
    qd[c.y_h] = -0.48 * th1.sin();
    (q, qd)
}

fn bench(crit: &mut Criterion) {
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    let (q, qd) = state(&w);
    let heel1 = w.position(Point::Heel(Leg::One), &q).unwrap();
    let phase_b = ConstraintSet::new(
        &w,
        &[
            Constraint::BodyCoupling,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: heel1,
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::One),
                height: 0.0,
            },
            Constraint::FootLocked(Leg::Two),
        ],
    )
    .unwrap();
    let torques = JointTorques {
        hip: -0.04,
        ankle: [-5.0, 0.0],
        knee: 0.0,
        point_force: None,
    };
    let mut ws = Workspace::new();
    crit.bench_function("kkt_solve_phase_b", |b| {
        b.iter(|| {
            w.kkt_solve_into(
                black_box(&q),
                black_box(&qd),
                &torques,
                &phase_b,
                Stabilization::default(),
                &mut ws,
            )
            .unwrap();
            black_box(ws.solution()[0])
        })
    });
    let heel2 = w.position(Point::Heel(Leg::Two), &q).unwrap();
    let strike = ConstraintSet::new(
        &w,
        &[
            Constraint::BodyCoupling,
            Constraint::KneeLock,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: heel1,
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
    crit.bench_function("impact_solve_heel_strike", |b| {
        b.iter(|| {
            w.impact_solve_into(black_box(&q), black_box(&qd), &strike, &mut ws)
                .unwrap();
            black_box(ws.solution()[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
