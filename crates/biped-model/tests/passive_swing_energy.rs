//! A passive single-support swing of the seven-link walker: stance foot flat on the ground
//! (heel fixed, toe at height 0), swing knee free, swing foot locked to its shank, a linear
//! spring `tau = -K delta` at the stance ankle, no hip torque, no damping. Nothing does work but
//! conservative forces, so `E = T + V + knee spring + 0.5 K delta^2` is a constant of the
//! motion; the accelerations come from the KKT solve (eq. 11), integrated by Dormand-Prince at
//! rtol = atol = 1e-12 for 3 s. A wrong mass matrix, convective term, generalized force or
//! multiplier sign would break the conservation; the constraint rows must stay satisfied
//! (acceleration-level constraints without stabilization, so drift is the integrator's).
//! Requirements: relative energy drift <= 1e-9, constraint residual <= 1e-10.

use biped_model::{
    Constraint, ConstraintSet, JointTorques, Leg, Point, Stabilization, Walker, WalkerParams,
    Workspace,
};
use integrators::{Dopri5, Stepper, System};

const K: f64 = 200.0;

struct Swing {
    walker: Walker,
    set: ConstraintSet,
    ws: Workspace,
}

impl Swing {
    fn torques(&self, q: &[f64]) -> JointTorques {
        let delta = self.walker.ankle_deflection(Leg::One, q).unwrap();
        JointTorques {
            hip: 0.0,
            ankle: [-K * delta, 0.0],
            knee: 0.0,
            point_force: None,
        }
    }
    fn energy(&self, y: &[f64]) -> f64 {
        let n = self.walker.dof();
        let (q, qd) = (&y[..n], &y[n..]);
        let delta = self.walker.ankle_deflection(Leg::One, q).unwrap();
        self.walker.kinetic_energy(q, qd).unwrap()
            + self.walker.potential_energy(q).unwrap()
            + self.walker.knee_spring_energy(q).unwrap()
            + 0.5 * K * delta * delta
    }
}

impl System for Swing {
    fn dim(&self) -> usize {
        2 * self.walker.dof()
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.walker.dof();
        let tq = self.torques(&y[..n]);
        self.walker
            .kkt_solve_into(
                &y[..n],
                &y[n..],
                &tq,
                &self.set,
                Stabilization::default(),
                &mut self.ws,
            )
            .unwrap();
        dy[..n].copy_from_slice(&y[n..]);
        dy[n..].copy_from_slice(self.ws.solution());
    }
}

#[test]
fn passive_swing_conserves_energy_and_constraints() {
    let walker = Walker::new(WalkerParams::seven_link()).unwrap();
    let c = *walker.coords();
    let p = walker.params().clone();
    let (th1, th2, th2s) = (0.1f64, -0.25f64, -0.45f64);
    let mut q = vec![0.0; walker.dof()];
    q[c.x_h] = -th1.sin();
    q[c.y_h] = th1.cos();
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    q[c.theta3.unwrap()] = 0.5 * (th1 + th2);
    q[c.theta2s.unwrap()] = th2s;
    q[c.theta2f.unwrap()] = th2s;
    let set = ConstraintSet::new(
        &walker,
        &[
            Constraint::BodyCoupling,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: [-p.foot.heel, 0.0],
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::One),
                height: 0.0,
            },
            Constraint::FootLocked(Leg::Two),
        ],
    )
    .unwrap();
    let mut ws = Workspace::new();
    let mut qd = vec![0.3, 0.0, -0.3, 1.5, 0.0, 2.5, 0.0, 0.0];
    walker
        .project_positions(&set, &mut q, 1e-14, 20, &mut ws)
        .unwrap();
    walker
        .project_velocities(&set, &q, &mut qd, &mut ws)
        .unwrap();
    let mut sys = Swing {
        walker,
        set,
        ws: Workspace::new(),
    };
    let y0: Vec<f64> = q.iter().chain(&qd).copied().collect();
    let e0 = sys.energy(&y0);
    let mut solver = Dopri5::with_tolerances(1e-12, 1e-12).unwrap();
    solver.init(&mut sys, 0.0, &y0).unwrap();
    let n = sys.walker.dof();
    let mut worst_drift: f64 = 0.0;
    let mut worst_res: f64 = 0.0;
    let mut t_next = 0.1;
    while t_next <= 3.0 + 1e-12 {
        let out = solver.integrate(&mut sys, t_next).unwrap();
        let e = sys.energy(&out.y);
        worst_drift = worst_drift.max(((e - e0) / e0).abs());
        let mut ws = Workspace::new();
        let res = sys
            .walker
            .constraint_residual(&sys.set, &out.y[..n], &out.y[n..], &mut ws)
            .unwrap();
        worst_res = worst_res.max(res.position).max(res.velocity);
        t_next += 0.1;
    }
    eprintln!(
        "drift {worst_drift:e} residual {worst_res:e} steps {}",
        solver.stats().accepted
    );
    // The motion is not trivial: the knee swings through a large angle.
    assert!(solver.stats().accepted > 100);
    assert!(worst_drift <= 1e-9, "relative energy drift {worst_drift:e}");
    assert!(worst_res <= 1e-10, "constraint residual {worst_res:e}");
}
