//! The derivatives of an imposed segment's shot with respect to its start `x` and duration
//! `t` (issue #15, item 2: the sequence solver's Jacobian), with the flow's part from the
//! variational equations instead of differences of whole shots.
//!
//! A shot is `shot(x, t) = E(Flow_t(S(x)), x)` ([`ImposedWalker::shot`]):
//! - `S`: the start state of `x` projected onto the segment's constraints, with the heel-off
//!   constants `c_l = tau_off + K_a delta_off` of its ankle law (`xi0 = (q, qdot, c_1, c_2)`);
//! - `Flow_t`: the segment's phase flow for `t`, the ankle's switch to mode 2 its only event;
//! - `E`: the end projection, the transition's guard and the transition itself (impact,
//!   releases, foot resets, the leg swap), to the next segment's coordinates and the guard.
//!   It depends on `x` besides the flow's end: the contacts are anchored where `x` puts them,
//!   and a heel-off mode keeps the memory of `x`.
//!
//! So `d shot / dx = E_y Phi(t) + E_x` and `d shot / dt = E_y f(y(t))`, with `Phi = d xi /
//! dx` carried along the flow by the variational equations of each phase
//! ([`VariationalPhase`]: Jacobian-vector products of the KKT solve, with the shot's own
//! guards, [`Flow`]), and the saltation matrix `I + (f+ - f-) g_x / (g_x f-)` at each ankle
//! switch (the reset is the identity; the vector field changes with the mode). `S` and `E`
//! are algebraic and cheap (projections, one
//! impact solve, no integration): their Jacobians `dS/dx`, `E_y`, `E_x` are central
//! differences of step [`FD_STEP`]. `E` depends on the positions and the heel-off memory of
//! `x` only (the anchors and the ankle law), not on its velocities: those columns of `E_x` are
//! zero.
//!
//! Cost: one variational flow with `dim(x)` columns, `2 (2n + n + 4)` evaluations of `E`
//! (flat feet; `2 (2n + n)` without) and `2 dim(x)` of `S`, against `2 (dim(x) + 1)` shots
//! for differences of whole shots.

use contact_phases::reset_jacobian::{guard_gradient, phase_velocity, saltation};
use contact_phases::variational::{variational_solver, VariationalPhase, HEEL_OFF_ROWS};
use contact_phases::{AnkleMode, FullState, GuardKind, Simulator};
use integrators::{Advance, SolverOptions, Stepper};
use nalgebra::DMatrix;

use biped_model::Walker;

use super::{Flow, ImposedError, ImposedWalker};
use crate::shooting::Segments;

/// Relative step of the differences of the algebraic parts `S` and `E`: `h = FD_STEP max(1,
/// |v|)`.
pub const FD_STEP: f64 = 1e-6;

/// The heel-off constants `c_l = tau_off + K_a delta_off` of the ankles in their heel-off mode
/// (0 otherwise).
fn heel_off_constants(w: &Walker, s: &FullState) -> [f64; HEEL_OFF_ROWS] {
    let k_a = w.params().ankle.k_a;
    s.hybrid.ankle.map(|m| match m {
        AnkleMode::HeelOff { delta_off, tau_off } => tau_off + k_a * delta_off,
        _ => 0.0,
    })
}

/// Central differences of `f` at `v` along the coordinates `cols` (the other columns zero):
/// `rows x v.len()`.
fn differences(
    v: &[f64],
    cols: impl Iterator<Item = usize>,
    rows: usize,
    mut f: impl FnMut(&[f64]) -> Result<Vec<f64>, ImposedError>,
) -> Result<DMatrix<f64>, ImposedError> {
    let mut d = DMatrix::zeros(rows, v.len());
    let mut u = v.to_vec();
    for j in cols {
        let h = FD_STEP * v[j].abs().max(1.0);
        u[j] = v[j] + h;
        let plus = f(&u)?;
        u[j] = v[j] - h;
        let minus = f(&u)?;
        u[j] = v[j];
        for r in 0..rows.min(plus.len()).min(minus.len()) {
            d[(r, j)] = (plus[r] - minus[r]) / (2.0 * h);
        }
    }
    Ok(d)
}

impl ImposedWalker {
    /// `d (next, guard) / d (x, t)` of segment `i`'s shot ([`ImposedWalker::shot`], with the
    /// step's start releases as the solver shoots it): `(dim(i + 1) + 1) x (dim(i) + 1)`, the
    /// next segment's coordinates then the guard, by `x` then `t` (the [module
    /// docs](self)).
    pub(crate) fn shot_jacobian(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
    ) -> Result<DMatrix<f64>, ImposedError> {
        let simc = self.sim_at(p)?;
        let sim: &Simulator = &simc;
        let w = sim.walker();
        let n = w.dof();
        let dx = x.len();
        let me = 2 * n + HEEL_OFF_ROWS;
        // S: x -> xi0.
        let xi_of = |x: &[f64]| -> Result<Vec<f64>, ImposedError> {
            let s = self.start_state(w, i, x)?;
            let mut v = s.q.clone();
            v.extend_from_slice(&s.qd);
            v.extend(heel_off_constants(w, &s));
            Ok(v)
        };
        let phi0 = differences(x, 0..dx, me, xi_of)?;
        let s0 = self.start_state(w, i, x)?;
        let (s_end, phi, f_end) = self.flow_sensitivity(sim, i, s0, t, p, &phi0)?;
        // E: (y_end, x) -> (next, guard), the flow's ankle modes kept (a heel-off mode with
        // the memory of x).
        let rows = self.dim((i + 1) % self.spec.segments.len()) + 1;
        let e_of = |y: &[f64], x: &[f64]| -> Result<Vec<f64>, ImposedError> {
            let hx = self.state(w, i, x)?.hybrid;
            let mut s = s_end.clone();
            s.hybrid.contact = hx.contact;
            for l in 0..2 {
                if matches!(s.hybrid.ankle[l], AnkleMode::HeelOff { .. }) {
                    s.hybrid.ankle[l] = hx.ankle[l];
                }
            }
            s.q.copy_from_slice(&y[..n]);
            s.qd.copy_from_slice(&y[n..2 * n]);
            let end = self.finish(sim, i, s, t, p, true, None)?;
            let mut out = vec![0.0; rows];
            self.coords(&end.next, &mut out[..rows - 1]);
            out[rows - 1] = end.guard;
            Ok(out)
        };
        let y_end: Vec<f64> = s_end.q.iter().chain(&s_end.qd).copied().collect();
        let e_y = differences(&y_end, 0..2 * n, rows, |y| e_of(y, x))?;
        let e_x = differences(x, (0..n).chain(2 * n..dx), rows, |xx| e_of(&y_end, xx))?;
        let mut jac = DMatrix::zeros(rows, dx + 1);
        let flow_x = phi.rows(0, 2 * n);
        jac.columns_mut(0, dx).copy_from(&(&e_y * flow_x + e_x));
        let f = DMatrix::from_column_slice(2 * n, 1, &f_end[..2 * n]);
        jac.column_mut(dx).copy_from(&(&e_y * f));
        if jac.iter().all(|v| v.is_finite()) {
            Ok(jac)
        } else {
            Err(biped_model::ModelError::NonFinite {
                what: "imposed shot Jacobian",
            }
            .into())
        }
    }

    /// Segment `i`'s flow from `s` for `t` ([`ImposedWalker::flow`]) with `Phi = d xi / dz`
    /// carried (`phi0` at the start, `(2n + 2) x k`) and the saltation matrix at each ankle
    /// switch: the state reached, `Phi(t)` and the vector field `f = (qdot, q'', 0, 0)` there.
    fn flow_sensitivity(
        &self,
        sim: &Simulator,
        i: usize,
        mut s: FullState,
        t: f64,
        p: &[f64],
        phi0: &DMatrix<f64>,
    ) -> Result<(FullState, DMatrix<f64>, Vec<f64>), ImposedError> {
        let w = sim.walker();
        let n = w.dof();
        let me = 2 * n + HEEL_OFF_ROWS;
        let k = phi0.ncols();
        let schedule = self.schedule(p);
        let base = SolverOptions::from(&sim.config().sim);
        // The phase state: (q, qdot) and the work integrals (one more in a pad phase).
        let dim = integrators::System::dim(&self.system(sim, i, &s.hybrid, &schedule)?);
        let total = dim + me * k;
        let mut solver = variational_solver(&base, dim, total)?;
        let mut phi = phi0.clone();
        let mut now = 0.0;
        let mut y = vec![0.0; total];
        let with_zeros = |v: Vec<f64>| {
            let mut v = v;
            v.extend([0.0; HEEL_OFF_ROWS]);
            v
        };
        // Each pass integrates one mode of the ankles, to `t` or to the next switch.
        for _ in 0..8 {
            let sys = self.system(sim, i, &s.hybrid, &schedule)?;
            let mut vf = Flow::new(VariationalPhase::new(sys, k));
            if vf.sys.phase_dim() != dim {
                return Err(biped_model::ModelError::DimensionMismatch {
                    what: "imposed segment's phase state",
                    expected: dim,
                    got: vf.sys.phase_dim(),
                }
                .into());
            }
            y.iter_mut().for_each(|v| *v = 0.0);
            y[..n].copy_from_slice(&s.q);
            y[n..2 * n].copy_from_slice(&s.qd);
            y[dim..].copy_from_slice(phi.as_slice());
            let integ =
                |e: integrators::Error, vf: &mut Flow<VariationalPhase<'_>>| -> ImposedError {
                    vf.sys.take_error().map_or(e.into(), Into::into)
                };
            if let Err(e) = solver.reset(&mut vf, now, &y) {
                return Err(integ(e, &mut vf));
            }
            let adv = match solver.advance(&mut vf, t, &mut ()) {
                Ok(a) => a,
                Err(e) => return Err(integ(e, &mut vf)),
            };
            let ye = solver.y();
            s.q.copy_from_slice(&ye[..n]);
            s.qd.copy_from_slice(&ye[n..2 * n]);
            phi.as_mut_slice().copy_from_slice(&ye[dim..]);
            let xm: Vec<f64> = ye[..2 * n].to_vec();
            match adv {
                Advance::StopTime => {
                    let f = with_zeros(phase_velocity(vf.sys.phase_mut(), &xm)?);
                    return Ok((s, phi, f));
                }
                Advance::Interrupted => return Err(ImposedError::Interrupted { segment: i }),
                Advance::Event(e) => {
                    now = solver.t();
                    let kind = vf.kind(e.guard);
                    let GuardKind::AnkleSwitch { leg } = kind else {
                        continue;
                    };
                    let g = with_zeros(guard_gradient(vf.sys.phase(), kind, &xm)?);
                    let fm = with_zeros(phase_velocity(vf.sys.phase_mut(), &xm)?);
                    s.hybrid.ankle[leg.index()] = AnkleMode::Stiff;
                    let mut next = self.system(sim, i, &s.hybrid, &schedule)?;
                    let fp = with_zeros(phase_velocity(&mut next, &xm)?);
                    let (_, salt) = saltation(&DMatrix::identity(me, me), &g, &fm, &fp)?;
                    phi = salt * phi;
                }
            }
        }
        Err(ImposedError::Interrupted { segment: i })
    }
}
