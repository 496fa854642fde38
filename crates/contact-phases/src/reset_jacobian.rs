//! The event (reset) Jacobians `R_x` and guard gradients `g_x` of the general engine, for the
//! saltation matrices `S = R_x + (f+ - R_x f-) g_x / (g_x f-)` of issue #15 (the method is in
//! `gait-search`'s `jacobian` module). Exact: built from
//! [`Walker::impact_derivatives_into`] and [`Walker::kkt_derivatives_into`] and the chain rule,
//! no finite differences.
//!
//! # The reset of one event
//! At a terminal guard crossing the step loop ([`crate::step`], reproduced as a function by
//! [`apply_event`]) maps the integrated state `x- = (q, qdot)` to `x+` by
//!
//! 1. the projection onto the phase's constraints, `q* = proj(q)` (Newton on `xi(q) = 0`,
//!    M-orthogonal steps) and `qdot* = V(q*, qdot)` (the M-orthogonal velocity projection, an
//!    impact solve on the same set). At a `q` on the manifold `dq*/dq = P = I - M^-1 Phi^T
//!    (Phi M^-1 Phi^T)^-1 Phi` (the off-manifold correction is of the size of the residual,
//!    the integrator's drift), which is also `dV/dqdot`; `dqdot*/dq = dV/dq P`;
//! 2. the event's own map at `x* = (q*, qdot*)`:
//!    - a release (a contact point, the knee stop), arming, an ankle-mode switch: the identity
//!      on `x` (the discrete state changes);
//!    - an impact (a touchdown: heel-strike F/G, foot-strike K/L/M, the toe of a heel contact;
//!      the knee lock C): `q+ = q*`, `qdot+ = I(q*, qdot*)`, eq. (15) on the post-impact
//!      constraint set (the impulse rule's releases done, a rigid arriving ankle's
//!      `FootLocked` row included), with `dI/dq` and `dI/dqdot-` of
//!      [`Walker::impact_derivatives_into`];
//! 3. the foot reset of every foot the event (or the force check after it) put in the air,
//!    `q_f = q_s + offset`, `qdot_f = qdot_s` (linear);
//! 4. at foot-strike, the leg swap `(theta1, theta2, theta2s) <- (theta2, theta1, theta1 +
//!    lock)`, the feet exchanged (linear).
//!
//! `R_x` is the product of these (step 1 last). [`EventJacobian::rx`] has the anchors of the
//! contacts held fixed, as a difference quotient of [`apply_event`] sees them.
//!
//! In the step map the anchors move with the state: a contact's anchor is where its point was
//! when the contact was made (or, for the stance foot, where the section puts it), so a
//! perturbation of the flow that satisfies the linearised constraints of the perturbed anchors
//! ("consistent") is left unchanged by the projection, whose Jacobian on it is the identity
//! (the normal part `P` removes is exactly the anchors' shift). The variational chain uses
//! [`EventJacobian::rx_consistent`], steps 2 to 4 only: the exact `A` of the phases
//! ([`PhaseSystem::rhs_jacobian`], no Baumgarte terms) keeps a consistent perturbation
//! consistent.
//!
//! # State-dependent discrete data
//! A flat foot's heel-off from ankle mode 2 sets the heel-off mode's torque law `tau = c -
//! K_a delta` with `c = tau_off + K_a delta_off = (K_a - K_b) delta(q)` at heel-off
//! ([`crate::AnkleMode::HeelOff`]; from mode 1 `c = 0`): the following phases' vector field
//! depends on `x-` through `c`. [`EventJacobian::heel_off`] is `dc/dx-` (the variational chain
//! carries `c` as a state with `c' = 0`).
//!
//! # Guards
//! [`guard_gradient`]: a release guard is a normal force (or the knee stop's reaction), row
//! `r` of the KKT multipliers, `g_x = dF_r/dx|_u + dF_r/du du/dx` (the ankle laws' slopes as
//! in [`PhaseSystem::rhs_jacobian`]); a touchdown guard a point's height (row y of `T_p`);
//! the knee lock `theta2s - theta2 - lock`; arming the ankles' x distance; the ankle switch the
//! deflection; a fall a leg angle; the hip-rate sign `dtheta2 - dtheta1`.

use biped_model::{
    Constraint, ConstraintSet, ImpactDerivatives, KktDerivatives, Leg, ModelError, Point,
    Stabilization, TorqueInput, Walker, Workspace, MAX_DOF, TORQUE_INPUTS,
};
use nalgebra::DMatrix;

use crate::hybrid::{AnkleMode, FootContact};
use crate::impact::{arrival, touchdown, Touchdown, TouchdownOptions};
use crate::phase_system::{GuardKind, PhaseSystem};
use crate::section::FullState;
use crate::sim::Simulator;
pub use crate::step::event_map::{
    apply_event, crossings, settled_start, Crossing, EventError, EventOutcome,
};

/// Why a reset Jacobian, guard gradient or saltation matrix could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResetJacobianError {
    /// From the mechanics (a singular constraint set, dimensions, a non-finite value).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The step loop's handling of the event failed or is a failure of the walker.
    #[error(transparent)]
    Event(#[from] EventError),
    /// The event or guard has no Jacobian here (a failure guard, the heel pad).
    #[error("no reset Jacobian for {0}")]
    Unsupported(&'static str),
    /// The trajectory grazes the guard: `g_x f- = 0` (to `rate`), no event-time derivative.
    #[error("the trajectory grazes the guard (g_x f- = {rate:e})")]
    Grazing {
        /// `g_x f-`.
        rate: f64,
    },
    /// A vector or matrix of the wrong size.
    #[error("{what}: expected {expected}, got {got}")]
    Dimension {
        /// Which.
        what: &'static str,
        /// The size wanted.
        expected: usize,
        /// The size given.
        got: usize,
    },
}

fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), ResetJacobianError> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(ResetJacobianError::Dimension {
            what,
            expected,
            got: v.len(),
        })
    }
}

/// `[[I, 0], [dI/dq, dI/dqdot-]]` (`2n x 2n`) of the impact solve on `set` at `(q, qd)`.
fn impact_block(
    w: &Walker,
    set: &ConstraintSet,
    q: &[f64],
    qd: &[f64],
    ws: &mut Workspace,
) -> Result<(DMatrix<f64>, Vec<f64>), ModelError> {
    let n = w.dof();
    let mut d = ImpactDerivatives::new();
    w.impact_derivatives_into(q, qd, set, ws, &mut d)?;
    let mut j = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        j[(i, i)] = 1.0;
        let row = d.dqd_plus_dx(i);
        for (k, v) in row.iter().enumerate() {
            j[(n + i, k)] = *v;
        }
    }
    Ok((j, d.qd_plus().to_vec()))
}

/// The Jacobian (`2n x 2n`) of the impact solve of eq. (15) on `set` at `(q, qdot^-)`, as a
/// map of `x = (q, qdot)`: `q` unchanged, `qdot^+ = I(q, qdot^-)`.
pub fn impact_jacobian(
    walker: &Walker,
    set: &ConstraintSet,
    q: &[f64],
    qd: &[f64],
    ws: &mut Workspace,
) -> Result<DMatrix<f64>, ModelError> {
    Ok(impact_block(walker, set, q, qd, ws)?.0)
}

/// The projection of a state onto a phase's constraints, with its Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct Projected {
    /// `d(q*, qdot*)/d(q, qdot)` (`2n x 2n`, the anchors held fixed).
    pub jacobian: DMatrix<f64>,
    /// `q*`.
    pub q: Vec<f64>,
    /// `qdot*`.
    pub qd: Vec<f64>,
}

/// The projection the step loop applies at every event ([`Walker::project_positions`] to
/// `1e-12`, then [`Walker::project_velocities`]) onto `set` at `(q, qd)`, with its Jacobian
/// (the anchors held fixed; see the [module docs](self)).
pub fn projection_jacobian(
    walker: &Walker,
    set: &ConstraintSet,
    q: &[f64],
    qd: &[f64],
    ws: &mut Workspace,
) -> Result<Projected, ResetJacobianError> {
    let w = walker;
    let n = w.dof();
    check_len("q", q, n)?;
    check_len("qdot", qd, n)?;
    let mut qs = q.to_vec();
    w.project_positions(set, &mut qs, 1e-12, 10, ws)?;
    // V(q*, qdot): dV/dq at q*, dV/dqdot = P (the M-orthogonal projector at q*).
    let (v, qds) = impact_block(w, set, &qs, qd, ws)?;
    let p = v.view((n, n), (n, n)).into_owned();
    let mut j = DMatrix::zeros(2 * n, 2 * n);
    j.view_mut((0, 0), (n, n)).copy_from(&p);
    let dvdq = v.view((n, 0), (n, n)).into_owned();
    j.view_mut((n, 0), (n, n)).copy_from(&(dvdq * &p));
    j.view_mut((n, n), (n, n)).copy_from(&p);
    Ok(Projected {
        jacobian: j,
        q: qs,
        qd: qds,
    })
}

/// The foot reset of `leg` ([`crate::impact::reset_foot`]: `q_f = q_s + offset`, `qdot_f =
/// qdot_s`) as a linear map of `x` (`2n x 2n`); the identity for a walker without that foot.
pub fn foot_reset_jacobian(walker: &Walker, leg: Leg) -> DMatrix<f64> {
    let n = walker.dof();
    let c = walker.coords();
    let mut j = DMatrix::identity(2 * n, 2 * n);
    if let Some(f) = c.foot(leg) {
        let s = c.shank(leg);
        for base in [0, n] {
            j[(base + f, base + f)] = 0.0;
            j[(base + f, base + s)] = 1.0;
        }
    }
    j
}

/// The leg swap at foot-strike ([`crate::impact::swap_legs`]) as a linear map of `x`
/// (`2n x 2n`; the lock angle is a constant offset).
pub fn swap_jacobian(walker: &Walker) -> DMatrix<f64> {
    let n = walker.dof();
    let c = walker.coords();
    let mut j = DMatrix::identity(2 * n, 2 * n);
    for base in [0, n] {
        let (t1, t2) = (base + c.theta1, base + c.theta2);
        j[(t1, t1)] = 0.0;
        j[(t2, t2)] = 0.0;
        j[(t1, t2)] = 1.0;
        j[(t2, t1)] = 1.0;
        if let Some(i) = c.theta2s {
            j[(base + i, base + i)] = 0.0;
            j[(base + i, t1)] = 1.0;
        }
        if let (Some(a), Some(b)) = (c.theta1f, c.theta2f) {
            let (a, b) = (base + a, base + b);
            j[(a, a)] = 0.0;
            j[(b, b)] = 0.0;
            j[(a, b)] = 1.0;
            j[(b, a)] = 1.0;
        }
    }
    j
}

/// The reset Jacobian of one event of the step loop.
#[derive(Debug, Clone, PartialEq)]
pub struct EventJacobian {
    /// What the step loop does at the event ([`apply_event`]).
    pub outcome: EventOutcome,
    /// `R_x = dx+/dx-` (`2n x 2n`, `x = (q, qdot)`), the projection included, the anchors of
    /// the contacts held fixed: the derivative of [`apply_event`]'s `state`.
    pub rx: DMatrix<f64>,
    /// `R_x` on perturbations consistent with the constraints (the projection's Jacobian
    /// the identity there; [module docs](self)): what the variational chain uses.
    pub rx_consistent: DMatrix<f64>,
    /// For each leg (in the post-event labelling, after a leg swap) whose heel-off ankle mode
    /// this event set: `dc/dx-` (`2n`, the projection included) of the mode's constant `c =
    /// tau_off + K_a delta_off`.
    pub heel_off: [Option<Vec<f64>>; 2],
    /// [`EventJacobian::heel_off`] on consistent perturbations (the projection left out).
    pub heel_off_consistent: [Option<Vec<f64>>; 2],
}

/// The reset Jacobian of the step loop's handling of a terminal crossing of `kind` at the
/// integrated state `pre` (no heel pad): see the [module docs](self).
pub fn event_jacobian(
    sim: &Simulator,
    pre: &FullState,
    kind: GuardKind,
) -> Result<EventJacobian, ResetJacobianError> {
    let w = sim.walker();
    let n = w.dof();
    check_len("q", &pre.q, n)?;
    check_len("qdot", &pre.qd, n)?;
    match kind {
        GuardKind::PadSettled | GuardKind::PadLeft => {
            return Err(ResetJacobianError::Unsupported("a heel-pad event"))
        }
        GuardKind::Fall { .. } | GuardKind::Stopped => {
            return Err(ResetJacobianError::Unsupported("a failure guard"))
        }
        _ => {}
    }
    let outcome = apply_event(sim, pre, kind)?;
    let mut ws = Workspace::new();
    let set = pre.hybrid.constraints(w)?;
    let Projected {
        jacobian: proj,
        q: qs,
        qd: qds,
    } = projection_jacobian(w, &set, &pre.q, &pre.qd, &mut ws)?;
    let star = FullState {
        t: pre.t,
        q: qs.clone(),
        qd: qds.clone(),
        hybrid: pre.hybrid,
    };
    let o = sim.config().sim;
    let mut core = match kind {
        GuardKind::KneeLock => {
            let lock = crate::impact::knee_lock(
                w,
                &star,
                o.arming,
                sim.tol_impulse,
                o.impulse_rule,
                &mut ws,
            )?;
            let post = lock.outcome.hybrid.constraints(w)?;
            impact_jacobian(w, &post, &qs, &qds, &mut ws)?
        }
        GuardKind::Touchdown { leg, point } => {
            let opts = TouchdownOptions {
                arrival_ankle: o.arrival_ankle,
                heel_strike_knee: o.heel_strike_knee,
                tol_impulse: sim.tol_impulse,
                impulse_rule: o.impulse_rule,
            };
            match touchdown(w, &star, leg, point, &opts, &mut ws)? {
                Touchdown::Impact(hit) => {
                    let arr = arrival(
                        w,
                        &pre.hybrid,
                        &qs,
                        leg,
                        point,
                        o.arrival_ankle,
                        o.heel_strike_knee,
                    )?;
                    let h = hit.outcome.hybrid;
                    let mut post = h.constraints(w)?;
                    if let Some(l) = arr.rigid_ankle {
                        if h.contact[l.index()].on_ground() && w.coords().foot(l).is_some() {
                            let mut list = post.constraints().to_vec();
                            list.push(Constraint::FootLocked(l));
                            post = ConstraintSet::new(w, &list)?;
                        }
                    }
                    impact_jacobian(w, &post, &qs, &qds, &mut ws)?
                }
                Touchdown::Scuff | Touchdown::Graze => DMatrix::identity(2 * n, 2 * n),
                Touchdown::ShankRelease => {
                    return Err(ResetJacobianError::Unsupported("a shank release"))
                }
            }
        }
        _ => DMatrix::identity(2 * n, 2 * n),
    };
    let after = &outcome.unswapped.hybrid;
    for leg in [Leg::One, Leg::Two] {
        let i = leg.index();
        if after.contact[i] == FootContact::Air && pre.hybrid.contact[i] != FootContact::Air {
            core = foot_reset_jacobian(w, leg) * core;
        }
    }
    let mut heel_off = [None, None];
    let mut heel_off_consistent = [None, None];
    let c = *w.coords();
    let a = w.params().ankle;
    for leg in [Leg::One, Leg::Two] {
        let i = leg.index();
        let new = matches!(after.ankle[i], AnkleMode::HeelOff { .. })
            && !matches!(pre.hybrid.ankle[i], AnkleMode::HeelOff { .. });
        if let (true, Some(f)) = (new, c.foot(leg)) {
            // c = tau(delta) + K_a delta in the mode before heel-off, delta at q*.
            let k = pre.hybrid.ankle[i].slope(a.k_a, a.k_b) + a.k_a;
            let s = c.shank(leg);
            let mut row = vec![0.0; 2 * n];
            for (col, v) in row.iter_mut().enumerate() {
                *v = k * (proj[(f, col)] - proj[(s, col)]);
            }
            let at = if outcome.ended { 1 - i } else { i };
            heel_off[at] = Some(row);
            let mut row = vec![0.0; 2 * n];
            row[f] += k;
            row[s] -= k;
            heel_off_consistent[at] = Some(row);
        }
    }
    if outcome.ended {
        core = swap_jacobian(w) * core;
    }
    let rx = &core * &proj;
    if rx.iter().chain(core.iter()).any(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "reset Jacobian",
        }
        .into());
    }
    Ok(EventJacobian {
        outcome,
        rx,
        rx_consistent: core,
        heel_off,
        heel_off_consistent,
    })
}

/// The gradient `g_x` (`2n`, `x = (q, qdot)`) of the guard of `kind` of the phase `sys` at
/// `x` (see the [module docs](self)).
pub fn guard_gradient(
    sys: &PhaseSystem<'_>,
    kind: GuardKind,
    x: &[f64],
) -> Result<Vec<f64>, ResetJacobianError> {
    let w = sys.walker();
    let n = w.dof();
    check_len("x", x, 2 * n)?;
    let (q, qd) = (&x[..n], &x[n..]);
    let c = *w.coords();
    let mut g = vec![0.0; 2 * n];
    let point_row = |g: &mut Vec<f64>, p: Point, k: usize, sign: f64| -> Result<(), ModelError> {
        let jac = w.jacobian(p, q)?;
        for &(j, col) in jac.columns() {
            if let Some(v) = g.get_mut(j) {
                *v += sign * col[k];
            }
        }
        Ok(())
    };
    match kind {
        GuardKind::Release { row, .. } | GuardKind::KneeRelease { row } => {
            if sys.pad().is_some() {
                return Err(ResetJacobianError::Unsupported(
                    "a force guard on the heel pad",
                ));
            }
            let tq = sys.torques(q);
            let h = sys.hybrid();
            let a = w.params().ankle;
            let mut du = [[0.0; 2 * MAX_DOF]; TORQUE_INPUTS];
            for leg in [Leg::One, Leg::Two] {
                if let Some(f) = c.foot(leg) {
                    let s = h.ankle[leg.index()].slope(a.k_a, a.k_b);
                    let r = &mut du[TorqueInput::Ankle(leg).index()];
                    r[f] += s;
                    r[c.shank(leg)] -= s;
                }
            }
            let mut ws = Workspace::new();
            let mut kd = KktDerivatives::new();
            w.kkt_derivatives_into(
                q,
                qd,
                &tq,
                sys.constraints(),
                Stabilization::default(),
                &mut ws,
                &mut kd,
            )?;
            if row >= kd.rows() {
                return Err(ResetJacobianError::Dimension {
                    what: "guard row",
                    expected: kd.rows(),
                    got: row,
                });
            }
            g.copy_from_slice(kd.dlambda_dx(row));
            for (k, dk) in kd.dlambda_du(row).iter().enumerate() {
                for (col, v) in g.iter_mut().enumerate() {
                    *v += dk * du[k][col];
                }
            }
        }
        GuardKind::KneeLock => {
            g[c.theta2s.unwrap_or(c.theta2)] += 1.0;
            g[c.theta2] -= 1.0;
        }
        GuardKind::Touchdown { leg, point } => point_row(&mut g, point.point(leg), 1, 1.0)?,
        GuardKind::Arm => {
            point_row(&mut g, Point::Ankle(Leg::Two), 0, 1.0)?;
            point_row(&mut g, Point::Ankle(Leg::One), 0, -1.0)?;
        }
        GuardKind::AnkleSwitch { leg } => {
            let f = c.foot(leg).ok_or(ResetJacobianError::Unsupported(
                "an ankle switch without a foot",
            ))?;
            g[f] += 1.0;
            g[c.shank(leg)] -= 1.0;
        }
        GuardKind::Fall { leg, .. } => g[c.thigh(leg)] = 1.0,
        GuardKind::HipRateSign => {
            g[n + c.theta2] += 1.0;
            g[n + c.theta1] -= 1.0;
        }
        GuardKind::Stopped => return Err(ResetJacobianError::Unsupported("the stop guard")),
        GuardKind::PadSettled | GuardKind::PadLeft => {
            return Err(ResetJacobianError::Unsupported("a heel-pad guard"))
        }
    }
    if g.iter().all(|v| v.is_finite()) {
        Ok(g)
    } else {
        Err(ModelError::NonFinite {
            what: "guard gradient",
        }
        .into())
    }
}

/// The phase's vector field on `x = (q, qdot)` at `x`: `(qdot, q'')` (`2n`).
pub fn phase_velocity(
    sys: &mut PhaseSystem<'_>,
    x: &[f64],
) -> Result<Vec<f64>, ResetJacobianError> {
    let n = sys.walker().dof();
    check_len("x", x, 2 * n)?;
    let dim = integrators::System::dim(sys);
    let mut y = vec![0.0; dim];
    y[..2 * n].copy_from_slice(x);
    sys.solve_at(&y)?;
    let mut f = x[n..].to_vec();
    f.extend_from_slice(sys.accelerations());
    Ok(f)
}

/// The event-time sensitivity row `dT/dx- = -g_x / (g_x f-)` and the saltation matrix `S =
/// R_x + (f+ - R_x f-) g_x / (g_x f-)` (`2n x 2n`) from the reset Jacobian `rx`, the guard
/// gradient `gx` and the vector fields before (`f_minus`, at `x-`) and after (`f_plus`, at
/// `x+`) the event. [`ResetJacobianError::Grazing`] if `|g_x f-|` is below `1e-14 |g_x|
/// |f-|`.
pub fn saltation(
    rx: &DMatrix<f64>,
    gx: &[f64],
    f_minus: &[f64],
    f_plus: &[f64],
) -> Result<(Vec<f64>, DMatrix<f64>), ResetJacobianError> {
    let m = gx.len();
    if rx.nrows() != f_plus.len() || rx.ncols() != m {
        return Err(ResetJacobianError::Dimension {
            what: "reset Jacobian",
            expected: m,
            got: rx.ncols(),
        });
    }
    check_len("f-", f_minus, m)?;
    let rate: f64 = gx.iter().zip(f_minus).map(|(a, b)| a * b).sum();
    let scale = gx.iter().map(|v| v * v).sum::<f64>().sqrt()
        * f_minus.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !rate.is_finite() || rate.abs() <= 1e-14 * scale {
        return Err(ResetJacobianError::Grazing { rate });
    }
    let dt: Vec<f64> = gx.iter().map(|v| -v / rate).collect();
    let fm = nalgebra::DVector::from_column_slice(f_minus);
    let jump = nalgebra::DVector::from_column_slice(f_plus) - rx * fm;
    let mut s = rx.clone();
    for i in 0..s.nrows() {
        for j in 0..m {
            s[(i, j)] -= jump[i] * dt[j];
        }
    }
    Ok((dt, s))
}
