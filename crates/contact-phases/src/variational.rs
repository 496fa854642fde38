//! The variational equations of one phase of the general engine and the sensitivity of a
//! segment's post-event state to its start (issue #15; the method is in `gait-search`'s
//! `jacobian` module, the reset Jacobians and guard gradients in [`crate::reset_jacobian`]).
//!
//! A segment is one phase integrated from its start `x0 = (q, qdot)` to its first terminal
//! guard crossing at `T(x0)`, then the step loop's handling of that crossing
//! ([`crate::reset_jacobian::apply_event`]). [`VariationalPhase`] carries `Phi = dx/dz` (`k` columns)
//! with the phase's state, `Phi' = A_xx Phi` (`A_xx` the `(q, qdot)` block of
//! [`PhaseSystem::rhs_jacobian`]: the work integrals never feed back), with the same guards.
//! [`variational_solver`] gives the sensitivities no weight in the error control, so the
//! step sizes are the plain phase's. At the crossing (`x-`, `Phi-`)
//!
//! `dT/dz = -g_x Phi- / (g_x f-)`, `dx+/dz = R_x (Phi- + f- dT/dz) = S Phi- + f+ dT/dz`,
//!
//! with `S = R_x + (f+ - R_x f-) g_x / (g_x f-)` ([`saltation`]).
//!
//! # The heel-off constants
//! A heel-off from ankle mode 2 sets the constant `c = tau_off + K_a delta_off` of the heel-off
//! mode's law `tau = c - K_a delta` from the state at the release
//! ([`crate::reset_jacobian`]): the phases after it depend on the state at an earlier event.
//! The sensitivities therefore carry `xi = (q, qdot, c_1, c_2)` ([`HEEL_OFF_ROWS`]): `c' = 0`
//! in a phase, its column in the flow is `dq''/dc = dq''/dtau_a` (the torque input of the KKT
//! derivatives), in a force guard's gradient `dF/dc`; at an event `c+` is the heel-off's
//! `dc/dx-` where one is set and `c-` otherwise (the legs exchanged at the swap). Without
//! them the chain of `gait5`'s step is off by 5e-3 (relative) from central differences; with
//! them, 7e-8.
//!
//! # Segments that start on a guard
//! A swing heel that grazes the ground (the impulse rule releases it again: no impact) ends a
//! segment with the identity reset and starts the next one on that guard. Such a segment has
//! no derivative of its own (its start is on the guard surface), but in the chain its event is
//! transparent (`R = I`, `f+ = f-`, so `S = I`): [`step_sensitivity`] chains through it.

use integrators::{
    Advance, Dop853, Dop853Options, Dopri5, Dopri5Options, Guard, Method, Solver, SolverOptions,
    Stepper, System, Tolerance,
};
use nalgebra::DMatrix;

use biped_model::{
    KktDerivatives, KktTangent, Leg, ModelError, Stabilization, TorqueInput, Workspace,
    TORQUE_INPUTS,
};

use crate::error::StepError;
use crate::hybrid::AnkleMode;
use crate::phase_system::{hip_torque, GuardKind, PhaseSystem, WORK_INTEGRALS};
use crate::reset_jacobian::{
    event_jacobian, guard_gradient, phase_velocity, saltation, EventJacobian, EventOutcome,
    ResetJacobianError,
};
use crate::section::FullState;
use crate::sim::{Simulator, MAX_INTEGRATOR_STEPS};
use crate::step::event_map::EventError;

/// Columns of the sensitivity solved together ([`VariationalPhase`]'s tangent solves).
const CHUNK: usize = 8;

/// Sensitivity rows beyond `x = (q, qdot)`: the heel-off constants `c_1`, `c_2` of the two
/// ankles ([`crate::reset_jacobian`]'s module docs), constant within a phase.
pub const HEEL_OFF_ROWS: usize = 2;

/// A phase system augmented with its variational equation: the phase's state (dimension
/// `dim`, [`System::dim`] of the phase) followed by `k` columns of `Phi = d xi/dz`, `xi = (q,
/// qdot, c_1, c_2)` (length `2n + 2` each, the heel-off constants last), `Phi_x' = A_xx Phi_x +
/// B Phi_c`, `Phi_c' = 0`, `B = dq''/dc` (the ankle torque's input, for a foot in its heel-off
/// mode). The guards are the phase's.
pub struct VariationalPhase<'a> {
    inner: PhaseSystem<'a>,
    dim: usize,
    /// `2n + HEEL_OFF_ROWS`.
    m: usize,
    k: usize,
    /// Tangent accelerations of one chunk of columns (scratch).
    dqdd: Vec<f64>,
    /// Which ankles are in their heel-off mode (their `c` enters the vector field).
    heel_off: [bool; 2],
    error: Option<ModelError>,
}

/// `dq''/dc_l` (row `i < n`, column `l`) and `dF_r/dc_l` (row `r`, column `l`).
type HeelOffInputs = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// `dq''/dc_l` (rows `i < n`, column `l`) and `dF_r/dc_l` (rows of the phase's constraint set)
/// at `x`: the ankle torque inputs of the feet in their heel-off mode (`dtau/dc = 1`).
fn heel_off_inputs(
    sys: &PhaseSystem<'_>,
    heel_off: [bool; 2],
    x: &[f64],
) -> Result<HeelOffInputs, ModelError> {
    let w = sys.walker();
    let n = w.dof();
    let mut dqdd = vec![[0.0; 2]; n];
    let mut dlam = vec![[0.0; 2]; sys.constraints().rows()];
    if !heel_off.iter().any(|b| *b) {
        return Ok((dqdd, dlam));
    }
    let (q, qd) = (&x[..n], &x[n..2 * n]);
    let mut ws = Workspace::new();
    let mut kd = KktDerivatives::new();
    w.kkt_derivatives_into(
        q,
        qd,
        &sys.torques(q),
        sys.constraints(),
        Stabilization::default(),
        &mut ws,
        &mut kd,
    )?;
    for leg in [Leg::One, Leg::Two] {
        let l = leg.index();
        if heel_off[l] {
            let u = TorqueInput::Ankle(leg).index();
            for (i, row) in dqdd.iter_mut().enumerate() {
                row[l] = kd.dqdd_du(i)[u];
            }
            for (r, row) in dlam.iter_mut().enumerate() {
                row[l] = kd.dlambda_du(r)[u];
            }
        }
    }
    Ok((dqdd, dlam))
}

fn heel_off_modes(h: &crate::hybrid::HybridState) -> [bool; 2] {
    [0, 1].map(|i| matches!(h.ankle[i], AnkleMode::HeelOff { .. }))
}

impl<'a> VariationalPhase<'a> {
    /// `inner` with `k` sensitivity columns.
    pub fn new(inner: PhaseSystem<'a>, k: usize) -> Self {
        let dim = inner.dim();
        let m = 2 * inner.walker().dof() + HEEL_OFF_ROWS;
        let heel_off = heel_off_modes(inner.hybrid());
        VariationalPhase {
            inner,
            dim,
            m,
            k,
            dqdd: Vec::new(),
            heel_off,
            error: None,
        }
    }

    /// The phase system.
    pub fn phase(&self) -> &PhaseSystem<'a> {
        &self.inner
    }

    /// The phase system, mutably.
    pub fn phase_mut(&mut self) -> &mut PhaseSystem<'a> {
        &mut self.inner
    }

    /// The phase's dimension `dim` (the augmented state starts with it).
    pub fn phase_dim(&self) -> usize {
        self.dim
    }

    /// `Phi' = A_xx Phi_x + B Phi_c` column by column, as Jacobian-vector products: for each
    /// column `(dq, dqdot, dc)` the torque inputs' change `du` (the ankle laws' slopes, the
    /// heel-off constants, a heel pad's force through the heel's height and velocity: the
    /// chain rule of [`PhaseSystem::rhs_jacobian`] applied to the column) and one tangent solve
    /// with the factors of the phase's own KKT solve at `ys`
    /// ([`biped_model::Walker::kkt_tangents_into`]), so `A` is never formed. `ys` must be the
    /// state the phase's right-hand side was just evaluated at.
    fn tangent_flow(
        &mut self,
        ys: &[f64],
        phi: &[f64],
        dphi: &mut [f64],
    ) -> Result<(), ModelError> {
        let m = self.m;
        let mx = m - HEEL_OFF_ROWS;
        let n = mx / 2;
        let sys = &self.inner;
        let w = sys.walker();
        let c = *w.coords();
        let params = w.params();
        let h = sys.hybrid();
        let (q, qd) = (&ys[..n], &ys[n..mx]);
        let mut slope = [None; 2];
        for leg in [Leg::One, Leg::Two] {
            if let Some(f) = c.foot(leg) {
                let s = h.ankle[leg.index()].slope(params.ankle.k_a, params.ankle.k_b);
                slope[leg.index()] = Some((f, c.shank(leg), s));
            }
        }
        let pad = match sys.pad() {
            Some(ctx) => {
                let heel = crate::phase_jacobian::heel_kinematics(w, q, qd)?;
                let (_, df) = ctx.pad.force_derivatives(heel.y, heel.v);
                Some((heel, df))
            }
            None => None,
        };
        let (ws, tq) = sys.last_solve();
        self.dqdd.resize(CHUNK * n, 0.0);
        for (ci, chunk) in phi.chunks(CHUNK * m).enumerate() {
            let mut tangents = [KktTangent {
                dq: &[],
                dqd: &[],
                du: [0.0; TORQUE_INPUTS],
            }; CHUNK];
            for (t, col) in tangents.iter_mut().zip(chunk.chunks_exact(m)) {
                t.dq = &col[..n];
                t.dqd = &col[n..mx];
                for leg in [Leg::One, Leg::Two] {
                    let l = leg.index();
                    if let Some((f, s, k)) = slope[l] {
                        let mut du = k * (col[f] - col[s]);
                        if self.heel_off[l] {
                            du += col[mx + l];
                        }
                        t.du[TorqueInput::Ankle(leg).index()] = du;
                    }
                }
                if let Some((heel, df)) = &pad {
                    let dot = |g: &[f64]| -> f64 {
                        g[..mx].iter().zip(&col[..mx]).map(|(a, b)| a * b).sum()
                    };
                    let (dy, dvx, dvy) = (dot(&heel.dy), dot(&heel.dv[0]), dot(&heel.dv[1]));
                    for (k, input) in [TorqueInput::PointForceX, TorqueInput::PointForceY]
                        .into_iter()
                        .enumerate()
                    {
                        t.du[input.index()] = df[k][0] * dy + df[k][1] * dvx + df[k][2] * dvy;
                    }
                }
            }
            let kc = chunk.len() / m;
            w.kkt_tangent_accelerations_into(
                q,
                qd,
                tq,
                sys.constraints(),
                Stabilization::default(),
                ws,
                &tangents[..kc],
                &mut self.dqdd[..kc * n],
            )?;
            for (i, col) in chunk.chunks_exact(m).enumerate() {
                let j = ci * CHUNK + i;
                let dcol = &mut dphi[j * m..(j + 1) * m];
                dcol[..n].copy_from_slice(&col[n..mx]);
                dcol[n..mx].copy_from_slice(&self.dqdd[i * n..(i + 1) * n]);
                dcol[mx..].iter_mut().for_each(|v| *v = 0.0);
            }
        }
        Ok(())
    }

    /// The error that made the right-hand side non-finite, if any (the phase's or the
    /// Jacobian's).
    pub fn take_error(&mut self) -> Option<ModelError> {
        self.error.take().or_else(|| self.inner.take_error())
    }
}

impl System for VariationalPhase<'_> {
    fn dim(&self) -> usize {
        self.dim + self.m * self.k
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let (dim, m) = (self.dim, self.m);
        let (ys, phi) = y.split_at(dim);
        let (dys, dphi) = dy.split_at_mut(dim);
        self.inner.rhs(t, ys, dys);
        if let Err(e) = self.tangent_flow(ys, phi, dphi) {
            self.error = Some(e);
            dphi.iter_mut().for_each(|v| *v = f64::NAN);
        }
        debug_assert_eq!(dphi.len(), m * self.k);
    }

    fn guards(&self) -> &[Guard] {
        self.inner.guards()
    }

    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.inner.eval_guards(t, &y[..self.dim], g)
    }

    fn eval_sampled_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.inner.eval_sampled_guards(t, &y[..self.dim], g)
    }
}

/// Absolute tolerance of the sensitivity components: so large that their error contributes
/// nothing to the error norm.
const UNCONTROLLED: f64 = 1e100;

/// A solver for a [`VariationalPhase`] of phase dimension `dim` and total dimension `total`,
/// the sensitivities excluded from error control: the phase's tolerances scaled by
/// `sqrt(dim / total)` so that the phase's components have exactly the error norm (hence the
/// step sizes) of the plain phase under `base` (Hairer's norm is a root mean square over all
/// components). [`Method::Rk4`] has no error control and is built as `base` says.
pub fn variational_solver(
    base: &SolverOptions,
    dim: usize,
    total: usize,
) -> Result<Solver, integrators::Error> {
    let c = (dim as f64 / total.max(1) as f64).sqrt();
    let tol = |v: f64, rest: f64| {
        let mut t = vec![v * c; dim];
        t.resize(total, rest);
        Tolerance::PerComponent(t)
    };
    Ok(match base.method {
        Method::Rk4 => Solver::new(base)?,
        Method::Dopri5 => Solver::Dopri5(Dopri5::new(Dopri5Options {
            rtol: tol(base.rtol, 0.0),
            atol: tol(base.atol, UNCONTROLLED),
            h_max: base.h_max,
            fixed_step: base.fixed_step,
            max_steps: base.max_steps,
            events: base.events,
            ..Dopri5Options::default()
        })?),
        Method::Dop853 => Solver::Dop853(Dop853::new(Dop853Options {
            rtol: tol(base.rtol, 0.0),
            atol: tol(base.atol, UNCONTROLLED),
            h_max: base.h_max,
            fixed_step: base.fixed_step,
            max_steps: base.max_steps,
            events: base.events,
            ..Dop853Options::default()
        })?),
    })
}

/// Which reset Jacobian a segment's sensitivity uses ([`crate::reset_jacobian`]'s module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchors {
    /// The contacts' anchors held fixed ([`EventJacobian::rx`], the projection's Jacobian
    /// included): the derivative with respect to an arbitrary perturbation of the start.
    Fixed,
    /// The anchors moving with the state ([`EventJacobian::rx_consistent`]): for perturbations
    /// consistent with the constraints, as in the step map.
    Consistent,
}

/// The sensitivity of one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSensitivity {
    /// The state at the crossing, as integrated.
    pub pre: FullState,
    /// The guard that fired.
    pub kind: GuardKind,
    /// `Phi- = dxi-/dz` at the crossing (`(2n + 2) x k`, `xi = (q, qdot, c_1, c_2)`), at the
    /// fixed time of the crossing.
    pub phi_minus: DMatrix<f64>,
    /// The event's reset Jacobian.
    pub event: EventJacobian,
    /// The guard's gradient `g_xi` at `x-` (`2n + 2`).
    pub guard: Vec<f64>,
    /// `f- = (qdot, q'', 0, 0)` of the phase at `x-`.
    pub f_minus: Vec<f64>,
    /// `f+` at `x+` of the phase that follows (the first phase of the next step at a
    /// foot-strike, without that step's initial force check).
    pub f_plus: Vec<f64>,
    /// The saltation matrix `S` (`(2n + 2) x (2n + 2)`) with the reset Jacobian `anchors` asks
    /// for, extended to the heel-off constants.
    pub saltation: DMatrix<f64>,
    /// `dT/dz` (`1 x k`).
    pub time: DMatrix<f64>,
    /// `dxi+/dz` (`(2n + 2) x k`).
    pub state: DMatrix<f64>,
}

impl SegmentSensitivity {
    /// What the step loop did at the crossing.
    pub fn outcome(&self) -> &EventOutcome {
        &self.event.outcome
    }
}

/// The phase system of `state`'s hybrid state, as the step loop builds it, after checking
/// the state's dimensions.
fn phase_of<'s>(
    sim: &'s Simulator,
    state: &FullState,
) -> Result<PhaseSystem<'s>, ResetJacobianError> {
    let w = sim.walker();
    let n = w.dof();
    if state.q.len() != n || state.qd.len() != n {
        return Err(ResetJacobianError::Dimension {
            what: "start state",
            expected: n,
            got: state.q.len().min(state.qd.len()),
        });
    }
    let hip = hip_torque(w, &sim.config().hip_torque, &state.hybrid);
    Ok(PhaseSystem::new(
        w,
        &state.hybrid,
        hip,
        &sim.phase_options(),
    )?)
}

fn integration_failure(detail: &str) -> ResetJacobianError {
    ResetJacobianError::Event(EventError::Failure {
        kind: crate::record::FailureKind::Numerical,
        detail: detail.into(),
    })
}

/// The phase of `start`'s hybrid state integrated from `start` to its first terminal
/// crossing with `phi0 = dxi0/dz` (`(2n + 2) x k`, or `2n x k` with the heel-off constants
/// independent of `z`) carried along, and the crossing handled as the
/// step loop does: the post-event state and its sensitivity `dx+/dz` (no heel pad).
pub fn segment_sensitivity(
    sim: &Simulator,
    start: &FullState,
    phi0: &DMatrix<f64>,
    anchors: Anchors,
) -> Result<SegmentSensitivity, ResetJacobianError> {
    if sim.config().sim.heel_pad.is_some() {
        return Err(ResetJacobianError::Unsupported("a walker with a heel pad"));
    }
    let w = sim.walker();
    let n = w.dof();
    let m = 2 * n;
    let me = m + HEEL_OFF_ROWS;
    // `Phi0` of `x` only: the heel-off constants independent of `z`.
    let phi0 = match phi0.nrows() {
        r if r == me => phi0.clone(),
        r if r == m => phi0.clone().resize_vertically(me, 0.0),
        r => {
            return Err(ResetJacobianError::Dimension {
                what: "Phi0 rows",
                expected: me,
                got: r,
            })
        }
    };
    let k = phi0.ncols();
    let sys = phase_of(sim, start)?;
    let mut vp = VariationalPhase::new(sys, k);
    let dim = vp.phase_dim();
    let total = vp.dim();
    let mut y = Vec::with_capacity(total);
    y.extend_from_slice(&start.q);
    y.extend_from_slice(&start.qd);
    y.extend(std::iter::repeat_n(0.0, WORK_INTEGRALS));
    y.resize(dim, 0.0);
    for j in 0..k {
        y.extend(phi0.column(j).iter());
    }
    let base = SolverOptions {
        max_steps: 4 * MAX_INTEGRATOR_STEPS,
        ..SolverOptions::from(&sim.config().sim)
    };
    let mut solver = variational_solver(&base, dim, total)
        .map_err(StepError::from)
        .map_err(EventError::from)?;
    let model_error = |vp: &mut VariationalPhase<'_>, e: integrators::Error| {
        vp.take_error()
            .map_or_else(|| StepError::from(e), StepError::from)
    };
    if let Err(e) = solver.reset(&mut vp, start.t, &y) {
        return Err(EventError::Step(model_error(&mut vp, e)).into());
    }
    let t_max = start.t + sim.config().sim.max_step_time;
    let e = match solver.advance(&mut vp, t_max, &mut ()) {
        Ok(Advance::Event(e)) => e,
        Ok(_) => return Err(integration_failure("no terminal crossing in the segment")),
        Err(e) => return Err(EventError::Step(model_error(&mut vp, e)).into()),
    };
    let kind = vp
        .phase()
        .guard_kinds()
        .get(e.guard)
        .copied()
        .ok_or_else(|| integration_failure("an event of no guard"))?;
    let ye = solver.y();
    let pre = FullState {
        t: solver.t(),
        q: ye[..n].to_vec(),
        qd: ye[n..m].to_vec(),
        hybrid: start.hybrid,
    };
    let phi_minus = DMatrix::from_column_slice(me, k, &ye[dim..]);
    let event = event_jacobian(sim, &pre, kind)?;
    let x_minus: Vec<f64> = ye[..m].to_vec();
    let mut guard = guard_gradient(vp.phase(), kind, &x_minus)?;
    let (_, dlam) = heel_off_inputs(vp.phase(), heel_off_modes(&start.hybrid), &x_minus)?;
    let force_row = match kind {
        GuardKind::Release { row, .. } | GuardKind::KneeRelease { row } => dlam.get(row).copied(),
        _ => None,
    };
    guard.extend(force_row.unwrap_or([0.0; 2]));
    let mut f_minus = phase_velocity(vp.phase_mut(), &x_minus)?;
    f_minus.extend([0.0; HEEL_OFF_ROWS]);
    let post = &event.outcome.state;
    let mut next = phase_of(sim, post)?;
    let x_plus: Vec<f64> = post.q.iter().chain(&post.qd).copied().collect();
    let mut f_plus = phase_velocity(&mut next, &x_plus)?;
    f_plus.extend([0.0; HEEL_OFF_ROWS]);
    let (rx, rows) = match anchors {
        Anchors::Fixed => (&event.rx, &event.heel_off),
        Anchors::Consistent => (&event.rx_consistent, &event.heel_off_consistent),
    };
    // The reset of xi = (x, c): x+ independent of c; each c+ set by this event's heel-off or
    // carried (with the legs at a swap).
    let mut r = DMatrix::zeros(me, me);
    r.view_mut((0, 0), (m, m)).copy_from(rx);
    for l in 0..HEEL_OFF_ROWS {
        match &rows[l] {
            Some(row) => {
                for (col, v) in row.iter().enumerate().take(m) {
                    r[(m + l, col)] = *v;
                }
            }
            None => {
                let src = if event.outcome.ended { 1 - l } else { l };
                r[(m + l, m + src)] = 1.0;
            }
        }
    }
    let (dt, s) = saltation(&r, &guard, &f_minus, &f_plus)?;
    let time = DMatrix::from_row_slice(1, me, &dt) * &phi_minus;
    // R (Phi- + f- dT/dz) (= S Phi- + f+ dT/dz).
    let fm = DMatrix::from_column_slice(me, 1, &f_minus);
    let state = &r * (&phi_minus + &fm * &time);
    if state.iter().chain(time.iter()).any(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: "segment sensitivity",
        }
        .into());
    }
    Ok(SegmentSensitivity {
        pre,
        kind,
        phi_minus,
        event,
        guard,
        f_minus,
        f_plus,
        saltation: s,
        time,
        state,
    })
}

/// The plain segment (no sensitivities): the phase of `start` integrated to its first
/// terminal crossing by the engine's solver options, and the step loop's handling of it.
/// What [`segment_sensitivity`] differentiates.
pub fn segment(
    sim: &Simulator,
    start: &FullState,
) -> Result<(FullState, GuardKind, EventOutcome), ResetJacobianError> {
    let w = sim.walker();
    let n = w.dof();
    let mut sys = phase_of(sim, start)?;
    let mut y = Vec::with_capacity(sys.dim());
    y.extend_from_slice(&start.q);
    y.extend_from_slice(&start.qd);
    y.resize(sys.dim(), 0.0);
    let base = SolverOptions {
        max_steps: 4 * MAX_INTEGRATOR_STEPS,
        ..SolverOptions::from(&sim.config().sim)
    };
    let mut solver = Solver::new(&base)
        .map_err(StepError::from)
        .map_err(EventError::from)?;
    solver
        .reset(&mut sys, start.t, &y)
        .map_err(StepError::from)
        .map_err(EventError::from)?;
    let t_max = start.t + sim.config().sim.max_step_time;
    let e = match solver.advance(&mut sys, t_max, &mut ()) {
        Ok(Advance::Event(e)) => e,
        Ok(_) => return Err(integration_failure("no terminal crossing in the segment")),
        Err(e) => return Err(EventError::Step(StepError::from(e)).into()),
    };
    let kind = sys
        .guard_kinds()
        .get(e.guard)
        .copied()
        .ok_or_else(|| integration_failure("an event of no guard"))?;
    let ye = solver.y();
    let pre = FullState {
        t: solver.t(),
        q: ye[..n].to_vec(),
        qd: ye[n..2 * n].to_vec(),
        hybrid: start.hybrid,
    };
    let out = crate::reset_jacobian::apply_event(sim, &pre, kind)?;
    Ok((pre, kind, out))
}

/// The sensitivity of the rest of a step: the segments from `start` chained
/// ([`segment_sensitivity`], each segment's `dx+/dz` the next one's `Phi0`) up to the
/// foot-strike and its leg swap.
#[derive(Debug, Clone, PartialEq)]
pub struct StepSensitivity {
    /// The segments, in order.
    pub segments: Vec<SegmentSensitivity>,
    /// The state after the foot-strike and the leg swap.
    pub end: FullState,
    /// `d xi_end / dz` (`(2n + 2) x k`; the first `2n` rows are `d (q, qdot) / dz`).
    pub state: DMatrix<f64>,
    /// `d t_end / dz` (`1 x k`): the step time's sensitivity.
    pub time: DMatrix<f64>,
}

/// The segments of a step from `start` (a state right after an event, or a step's start after
/// its initial force check) chained up to the foot-strike, `phi0 = d start / dz`; at most
/// `sim.max_events` segments.
pub fn step_sensitivity(
    sim: &Simulator,
    start: &FullState,
    phi0: &DMatrix<f64>,
    anchors: Anchors,
) -> Result<StepSensitivity, ResetJacobianError> {
    let mut segments: Vec<SegmentSensitivity> = Vec::new();
    let mut cur = start.clone();
    let mut phi = phi0.clone();
    let mut time = DMatrix::zeros(1, phi0.ncols());
    for _ in 0..sim.config().sim.max_events {
        let s = segment_sensitivity(sim, &cur, &phi, anchors)?;
        phi = s.state.clone();
        time += &s.time;
        cur = s.event.outcome.state.clone();
        let ended = s.event.outcome.ended;
        segments.push(s);
        if ended {
            return Ok(StepSensitivity {
                segments,
                end: cur,
                state: phi,
                time,
            });
        }
    }
    Err(ResetJacobianError::Event(EventError::Failure {
        kind: crate::record::FailureKind::TooManyEvents,
        detail: format!(
            "more than {} events in one step",
            sim.config().sim.max_events
        ),
    }))
}

/// The plain counterpart of [`step_sensitivity`]: the segments from `start` up to the
/// foot-strike ([`segment`]); the state after the leg swap and the kinds of the crossings.
pub fn step_segments(
    sim: &Simulator,
    start: &FullState,
) -> Result<(FullState, Vec<GuardKind>), ResetJacobianError> {
    let mut cur = start.clone();
    let mut kinds = Vec::new();
    for _ in 0..sim.config().sim.max_events {
        let (_, kind, out) = segment(sim, &cur)?;
        kinds.push(kind);
        cur = out.state;
        if out.ended {
            return Ok((cur, kinds));
        }
    }
    Err(ResetJacobianError::Event(EventError::Failure {
        kind: crate::record::FailureKind::TooManyEvents,
        detail: format!(
            "more than {} events in one step",
            sim.config().sim.max_events
        ),
    }))
}
