//! `dP/dz` of the general engine's foot-strike map ([`WalkerMap`]) by the variational
//! equations with saltation matrices, in one pass (issue #15; the method is in
//! [`crate::jacobian`], the engine's pieces in `contact_phases::reset_jacobian` and
//! `contact_phases::variational`):
//!
//! 1. the section's parametrisation `x0 = s(z)` ([`contact_phases::state_from_section`]) and
//!    its exact Jacobian: the positions are closed-form in the leg angles; the dependent
//!    velocities solve `Phi_dep qdot_dep = -Phi_ind qdot_ind`, so `d qdot_dep = -Phi_dep^-1
//!    (Phi_ind d qdot_ind + K dq)` with `K = d(Phi qdot)/dq` (a point row's `d(T_p qdot)/dq_j =
//!    -rho_j qdot_j`, joint rows constant);
//! 2. the step's initial force check (its releases change no `x` but a foot left in the air,
//!    which is reset);
//! 3. the segments of the step chained, each phase's variational equations and the saltation
//!    at its crossing, with the heel-off constants carried
//!    (`contact_phases::variational::step_sensitivity`, the anchors moving with the state:
//!    the section puts the stance foot at the origin whatever `z`, and every contact made later
//!    is anchored where its point arrives);
//! 4. the section's coordinates of the state reached (after the leg swap): rows `theta1,
//!    theta2, dtheta1, dtheta2`.
//!
//! Only the section with the trailing foot in the air (the `gait3`/`gait5`/`prototype`
//! pattern `B C D E G I J M`, and the compass gait) for now: the toe and flat sections carry
//! the trailing ankle's memory `(delta_off2, tau_off2)` in `z`, which this does not yet
//! differentiate; they, and heel-pad walkers, are [`JacobianError::NoVariational`].
//!
//! The map's value `P(z)` returned is the chain's own end (integrated with each phase's
//! solver started afresh, as the variational solver is); it agrees with [`StepMap::apply`]'s
//! to the integrator's accuracy (1e-11 at `1e-10`), not bit for bit.

use biped_model::{Leg, ModelError, Point, RowId, Walker, Workspace};
use contact_phases::reset_jacobian::{foot_reset_jacobian, settled_start, ResetJacobianError};
use contact_phases::variational::{step_sensitivity, Anchors};
use contact_phases::{
    section::solve_velocities, ContactKind, FootContact, FullState, HybridState, Simulator,
};
use nalgebra::DMatrix;

use crate::foot_strike_map::WalkerMap;
use crate::jacobian::{JacobianError, Linearization};
use crate::map::{check_section, MapFailure, StepMap};

fn model(e: impl std::fmt::Display) -> MapFailure {
    MapFailure::StepFailed {
        kind: contact_phases::FailureKind::Numerical,
        t: 0.0,
        detail: e.to_string(),
    }
}

fn reset_failure(e: ResetJacobianError) -> MapFailure {
    use contact_phases::reset_jacobian::EventError;
    match e {
        ResetJacobianError::Event(EventError::Failure { kind, detail }) => MapFailure::StepFailed {
            kind,
            t: f64::NAN,
            detail,
        },
        other => model(other),
    }
}

/// `K = d(Phi(q) qdot)/dq` (`m x n`) of the constraint set of `hybrid` at `(q, qdot)`.
fn velocity_rows_dq(
    w: &Walker,
    hybrid: &HybridState,
    q: &[f64],
    qd: &[f64],
) -> Result<DMatrix<f64>, ModelError> {
    let set = hybrid.constraints(w)?;
    let n = w.dof();
    let mut k = DMatrix::zeros(set.rows(), n);
    for (r, id) in set.row_ids().iter().enumerate() {
        let (p, comp): (Point, usize) = match *id {
            RowId::Tangential(p) => (p, 0),
            RowId::Normal(p) => (p, 1),
            _ => continue,
        };
        let jac = w.jacobian(p, q)?;
        for &(j, c) in jac.columns() {
            // Columns of the angles are `J R c`: d(J R c)/dq_j = -R c = (-c_y, c_x).
            if j >= 2 && j < n {
                k[(r, j)] += if comp == 0 { -c[1] } else { c[0] } * qd[j];
            }
        }
    }
    Ok(k)
}

/// `ds/dz` (`2n x 4`) of the trailing-air section at `z`, the state `s(z)` given.
fn section_jacobian(w: &Walker, state: &FullState) -> Result<DMatrix<f64>, MapFailure> {
    let p = w.params();
    let c = *w.coords();
    let n = w.dof();
    let (th1, lock) = (state.q[c.theta1], p.knee.lock_angle);
    let (lt, ls, l) = (p.thigh.length, p.shank.length, p.leg_length);
    let mut dq = DMatrix::zeros(n, 2);
    if lock != 0.0 {
        dq[(c.x_h, 0)] = -(lt * th1.cos() + ls * (th1 + lock).cos());
        dq[(c.y_h, 0)] = -(lt * th1.sin() + ls * (th1 + lock).sin());
    } else {
        dq[(c.x_h, 0)] = -l * th1.cos();
        dq[(c.y_h, 0)] = -l * th1.sin();
    }
    dq[(c.theta1, 0)] = 1.0;
    dq[(c.theta2, 1)] = 1.0;
    if let Some(i) = c.theta3 {
        dq[(i, 0)] = 0.5;
        dq[(i, 1)] = 0.5;
    }
    if let Some(i) = c.theta2s {
        dq[(i, 1)] = 1.0;
    }
    if let Some(i) = c.theta2f {
        dq[(i, 1)] = 1.0;
    }
    // Velocities: linear in the independent rates; through q by K.
    let set = state.hybrid.constraints(w).map_err(model)?;
    let m = set.rows();
    let ind = [c.theta1, c.theta2];
    let dep: Vec<usize> = (0..n).filter(|i| !ind.contains(i)).collect();
    if dep.len() != m {
        return Err(model(
            "the section's velocity rows do not match its coordinates",
        ));
    }
    let mut ws = Workspace::new();
    w.eval_constraints(&set, &state.q, &vec![0.0; n], &mut ws)
        .map_err(model)?;
    let mut a = DMatrix::zeros(m, m);
    for r in 0..m {
        for (kk, &j) in dep.iter().enumerate() {
            a[(r, kk)] = ws.phi_row(r)[j];
        }
    }
    let lu = a.lu();
    let kq = velocity_rows_dq(w, &state.hybrid, &state.q, &state.qd).map_err(model)?;
    let rhs_q = -(&kq * &dq);
    let dep_q = lu
        .solve(&rhs_q)
        .ok_or_else(|| model("singular section velocity rows"))?;
    let mut phi = DMatrix::zeros(2 * n, 4);
    phi.view_mut((0, 0), (n, 2)).copy_from(&dq);
    for (kk, &j) in dep.iter().enumerate() {
        phi[(n + j, 0)] = dep_q[(kk, 0)];
        phi[(n + j, 1)] = dep_q[(kk, 1)];
    }
    for (col, &i) in ind.iter().enumerate() {
        let unit: Vec<(usize, f64)> = ind
            .iter()
            .map(|&j| (j, if j == i { 1.0 } else { 0.0 }))
            .collect();
        let v = solve_velocities(w, &state.hybrid, &state.q, &unit).map_err(model)?;
        for (row, val) in v.iter().enumerate() {
            phi[(n + row, 2 + col)] = *val;
        }
    }
    Ok(phi)
}

fn ankle_x(w: &Walker, leg: Leg, q: &[f64]) -> f64 {
    w.position(Point::Ankle(leg), q)
        .map(|p| p[0])
        .unwrap_or(f64::NAN)
}

impl WalkerMap {
    /// The step from `z` with `dP/dz` by the variational equations and saltation matrices
    /// (the [module docs](crate::walker_variational)). [`JacobianError::NoVariational`] for a
    /// section other than the trailing foot in the air, or a walker with a heel pad.
    pub fn variational_linearization(&self, z: &[f64]) -> Result<Linearization, JacobianError> {
        let sim: &Simulator = self.simulator();
        if self.trailing() != ContactKind::Air || sim.config().sim.heel_pad.is_some() {
            return Err(JacobianError::NoVariational);
        }
        let failed = |failure| JacobianError::StepFailed {
            column: None,
            z: z.to_vec(),
            failure,
        };
        check_section(z, self.dim()).map_err(failed)?;
        let w = sim.walker();
        let n = w.dof();
        let state = sim.state_from_section(ContactKind::Air, z).map_err(|e| {
            failed(MapFailure::InvalidState {
                reason: e.to_string(),
            })
        })?;
        let mut phi0 = section_jacobian(w, &state).map_err(failed)?;
        let start = settled_start(sim, &state)
            .map_err(|e| failed(reset_failure(ResetJacobianError::Event(e))))?;
        for leg in [Leg::One, Leg::Two] {
            let i = leg.index();
            if start.hybrid.contact[i] == FootContact::Air
                && state.hybrid.contact[i] != FootContact::Air
            {
                phi0 = foot_reset_jacobian(w, leg) * phi0;
            }
        }
        let sens = step_sensitivity(sim, &start, &phi0, Anchors::Consistent)
            .map_err(|e| failed(reset_failure(e)))?;
        let end = &sens.end;
        if end.hybrid.contact[1].kind() != ContactKind::Air {
            return Err(failed(MapFailure::SectionChanged {
                expected: "trailing air".into(),
                reached: format!("trailing {}", end.hybrid.contact[1].kind().name()),
            }));
        }
        let c = *w.coords();
        let rows = [c.theta1, c.theta2, n + c.theta1, n + c.theta2];
        let mut jac = DMatrix::zeros(4, 4);
        for (i, &r) in rows.iter().enumerate() {
            for j in 0..4 {
                jac[(i, j)] = sens.state[(r, j)];
            }
        }
        let z_next = vec![
            end.q[c.theta1],
            end.q[c.theta2],
            end.qd[c.theta1],
            end.qd[c.theta2],
        ];
        let unswapped = sens
            .segments
            .last()
            .map(|s| s.event.outcome.unswapped.q.clone())
            .unwrap_or_else(|| end.q.clone());
        let step_length = (ankle_x(w, Leg::Two, &unswapped) - ankle_x(w, Leg::One, &start.q))
            / w.params().leg_length;
        if jac.iter().any(|v| !v.is_finite()) {
            return Err(failed(model("non-finite variational Jacobian")));
        }
        Ok(Linearization::variational(
            &z_next,
            end.t - state.t,
            step_length,
            jac,
        ))
    }
}
