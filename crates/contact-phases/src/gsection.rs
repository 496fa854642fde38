//! General Poincare sections: the minimal coordinates of any hybrid state, for the knee-lock
//! and heel-strike sections of MODEL.md 7 (the foot-strike section has its own closed-form
//! parametrization in [`crate::section`]).
//!
//! # The rule
//! **Position rows** are the constraints of the discrete state with every ground anchor free
//! in x (a contact point is only held at height 0), plus one row fixing the translation: the
//! x of leg 1's first ground point (heel of a flat or heel-borne foot, toe, or point foot; leg
//! 2's if leg 1 is in the air) is 0. **Velocity rows** are all rows of the discrete state
//! ([`HybridState::constraints`]). For each set, Gaussian elimination picks, row by row, the
//! pivot column first in the preference order `x_h, y_h, theta3, theta2s, theta1f, theta2f,
//! theta2, theta1` among those with a non-negligible entry (above 1e-8 of the row's largest):
//! the pivot columns are dependent, the others independent, so the leg angles and their rates
//! are kept as section coordinates as far as the contacts leave them free.
//! `z = (independent q, independent qdot, the mode-3 memory (delta_off, tau_off) of each ankle
//! that has it)`. The discrete part (contact kinds, knee, ankle mode kinds, arming) is the
//! section's key: a fixed point needs it to repeat.
//!
//! **Reconstruction** from `z`: the independent coordinates are set, the dependent positions
//! solved by Newton on the position rows (from a reference configuration), the anchors put
//! where the contact points are, and the dependent velocities solved from `Phi qdot = 0`.

use biped_model::{Constraint, ConstraintSet, Leg, Point, Walker, Workspace};
use nalgebra::{DMatrix, DVector};

use crate::error::{PhaseError, StartError};
use crate::hybrid::{AnkleMode, FootContact, HybridState, KneeState};
use crate::section::{solve_velocities, FullState};

/// A section state in general minimal coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralSection {
    /// The discrete part (anchors and memory values zeroed).
    pub key: HybridState,
    /// Independent position coordinates (indices into q).
    pub positions: Vec<usize>,
    /// Independent velocity coordinates (indices into qdot).
    pub velocities: Vec<usize>,
    /// The section coordinates.
    pub z: Vec<f64>,
    /// Their names.
    pub names: Vec<String>,
}

fn strip(h: &HybridState) -> HybridState {
    let mut k = *h;
    for c in k.contact.iter_mut() {
        *c = match *c {
            FootContact::Flat { .. } => FootContact::Flat { heel: [0.0; 2] },
            FootContact::Heel { .. } => FootContact::Heel { at: [0.0; 2] },
            FootContact::Toe { .. } => FootContact::Toe { at: [0.0; 2] },
            FootContact::Point { .. } => FootContact::Point { at: [0.0; 2] },
            FootContact::Air => FootContact::Air,
        };
    }
    for a in k.ankle.iter_mut() {
        if let AnkleMode::HeelOff { .. } = a {
            *a = AnkleMode::HeelOff {
                delta_off: 0.0,
                tau_off: 0.0,
            };
        }
    }
    k
}

/// The ground points of a contact, the first one being the translation reference.
fn ground_points(leg: Leg, c: FootContact) -> Vec<Point> {
    match c {
        FootContact::Flat { .. } => vec![Point::Heel(leg), Point::Toe(leg)],
        FootContact::Heel { .. } => vec![Point::Heel(leg)],
        FootContact::Toe { .. } => vec![Point::Toe(leg)],
        FootContact::Point { .. } => vec![Point::Foot(leg)],
        FootContact::Air => vec![],
    }
}

/// Position rows of a discrete state (module docs).
fn position_rows(walker: &Walker, h: &HybridState) -> Result<ConstraintSet, PhaseError> {
    let c = walker.coords();
    let mut list = Vec::new();
    if c.theta3.is_some() {
        list.push(Constraint::BodyCoupling);
    }
    if c.theta2s.is_some() && h.knee != KneeState::Free {
        list.push(Constraint::KneeLock);
    }
    let mut reference = None;
    for leg in [Leg::One, Leg::Two] {
        let contact = h.contact[leg.index()];
        if contact == FootContact::Air {
            if c.foot(leg).is_some() {
                list.push(Constraint::FootLocked(leg));
            }
            continue;
        }
        for p in ground_points(leg, contact) {
            if reference.is_none() {
                reference = Some(p);
                list.push(Constraint::PointFixed {
                    point: p,
                    anchor: [0.0, 0.0],
                });
            } else {
                list.push(Constraint::PointHeight {
                    point: p,
                    height: 0.0,
                });
            }
        }
    }
    if reference.is_none() {
        return Err(StartError::NoFootOnGround.into());
    }
    Ok(ConstraintSet::new(walker, &list)?)
}

/// Preference order of dependent coordinates.
fn preference(walker: &Walker) -> Vec<usize> {
    let c = walker.coords();
    let mut v = vec![c.x_h, c.y_h];
    v.extend(
        [c.theta3, c.theta2s, c.theta1f, c.theta2f]
            .into_iter()
            .flatten(),
    );
    v.extend([c.theta2, c.theta1]);
    v
}

/// Row-by-row elimination: `(pivot rows, pivot columns)` of the `m x n` matrix `a`.
fn pivots(a: &DMatrix<f64>, order: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut a = a.clone();
    let (m, _) = a.shape();
    let mut rows = Vec::new();
    let mut cols: Vec<usize> = Vec::new();
    for r in 0..m {
        let scale = a.row(r).iter().fold(0.0f64, |x, v| x.max(v.abs()));
        if scale == 0.0 {
            continue;
        }
        let Some(&col) = order
            .iter()
            .find(|&&j| !cols.contains(&j) && a[(r, j)].abs() > 1e-8 * scale)
        else {
            continue;
        };
        let p = a[(r, col)];
        for r2 in r + 1..m {
            let f = a[(r2, col)] / p;
            if f != 0.0 {
                let row = a.row(r).clone_owned();
                let mut target = a.row_mut(r2);
                target -= row * f;
            }
        }
        rows.push(r);
        cols.push(col);
    }
    (rows, cols)
}

fn jacobian(walker: &Walker, set: &ConstraintSet, q: &[f64]) -> Result<DMatrix<f64>, PhaseError> {
    let n = walker.dof();
    let mut ws = Workspace::new();
    walker.eval_constraints(set, q, &vec![0.0; n], &mut ws)?;
    let m = set.rows();
    let mut a = DMatrix::zeros(m, n);
    for r in 0..m {
        for (j, v) in ws.phi_row(r).iter().enumerate() {
            a[(r, j)] = *v;
        }
    }
    Ok(a)
}

/// The general section coordinates of a state.
pub fn general_section(walker: &Walker, s: &FullState) -> Result<GeneralSection, PhaseError> {
    let n = walker.dof();
    let order = preference(walker);
    let pos = position_rows(walker, &s.hybrid)?;
    let (_, dep_q) = pivots(&jacobian(walker, &pos, &s.q)?, &order);
    let vel = s.hybrid.constraints(walker)?;
    let (_, dep_v) = pivots(&jacobian(walker, &vel, &s.q)?, &order);
    let positions: Vec<usize> = (0..n).filter(|j| !dep_q.contains(j)).collect();
    let velocities: Vec<usize> = (0..n).filter(|j| !dep_v.contains(j)).collect();
    let coord = walker.coords().names();
    let mut z: Vec<f64> = positions.iter().map(|&j| s.q[j]).collect();
    let mut names: Vec<String> = positions.iter().map(|&j| coord[j].to_string()).collect();
    z.extend(velocities.iter().map(|&j| s.qd[j]));
    names.extend(velocities.iter().map(|&j| format!("d{}", coord[j])));
    for leg in [Leg::One, Leg::Two] {
        if let AnkleMode::HeelOff { delta_off, tau_off } = s.hybrid.ankle[leg.index()] {
            z.extend([delta_off, tau_off]);
            names.extend([
                format!("delta_off{}", leg.number()),
                format!("tau_off{}", leg.number()),
            ]);
        }
    }
    Ok(GeneralSection {
        key: strip(&s.hybrid),
        positions,
        velocities,
        z,
        names,
    })
}

/// Rebuild the state of section coordinates `z` of a section like `like` (its key and choice
/// of coordinates), starting Newton from `q_ref`.
pub fn general_state(
    walker: &Walker,
    like: &GeneralSection,
    z: &[f64],
    q_ref: &[f64],
) -> Result<FullState, PhaseError> {
    let n = walker.dof();
    let bad = |reason: StartError| PhaseError::InvalidStart { reason };
    if z.len() != like.z.len() || q_ref.len() != n {
        return Err(bad(StartError::GeneralSectionLength {
            got: z.len(),
            names: like.names.clone(),
        }));
    }
    if z.iter().any(|v| !v.is_finite()) {
        return Err(bad(StartError::NonFiniteSection { value: None }));
    }
    let np = like.positions.len();
    let nv = like.velocities.len();
    let mut hybrid = like.key;
    let mut k = np + nv;
    for leg in [Leg::One, Leg::Two] {
        if let AnkleMode::HeelOff { .. } = hybrid.ankle[leg.index()] {
            hybrid.ankle[leg.index()] = AnkleMode::HeelOff {
                delta_off: z[k],
                tau_off: z[k + 1],
            };
            k += 2;
        }
    }
    let mut q = q_ref.to_vec();
    for (i, &j) in like.positions.iter().enumerate() {
        q[j] = z[i];
    }
    let pos = position_rows(walker, &hybrid)?;
    let dep: Vec<usize> = (0..n).filter(|j| !like.positions.contains(j)).collect();
    let mut ws = Workspace::new();
    let zero = vec![0.0; n];
    let mut converged = false;
    for _ in 0..30 {
        walker.eval_constraints(&pos, &q, &zero, &mut ws)?;
        let xi = ws.xi().to_vec();
        let res = xi.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if res <= 1e-13 {
            converged = true;
            break;
        }
        let a = jacobian(walker, &pos, &q)?;
        let (rows, _) = pivots(&a, &preference(walker));
        if rows.len() != dep.len() {
            return Err(bad(StartError::PositionRowsUnderdetermined));
        }
        let mut j = DMatrix::zeros(rows.len(), dep.len());
        let mut b = DVector::zeros(rows.len());
        for (ri, &r) in rows.iter().enumerate() {
            for (ci, &c) in dep.iter().enumerate() {
                j[(ri, ci)] = a[(r, c)];
            }
            b[ri] = -xi[r];
        }
        let dx = j
            .lu()
            .solve(&b)
            .ok_or_else(|| bad(StartError::SingularPositionRows))?;
        for (ci, &c) in dep.iter().enumerate() {
            q[c] += dx[ci];
        }
    }
    if !converged {
        return Err(bad(StartError::NoConfiguration));
    }
    for leg in [Leg::One, Leg::Two] {
        let i = leg.index();
        let at = |p: Point| walker.position(p, &q).map(|v| [v[0], 0.0]);
        hybrid.contact[i] = match hybrid.contact[i] {
            FootContact::Flat { .. } => FootContact::Flat {
                heel: at(Point::Heel(leg))?,
            },
            FootContact::Heel { .. } => FootContact::Heel {
                at: at(Point::Heel(leg))?,
            },
            FootContact::Toe { .. } => FootContact::Toe {
                at: at(Point::Toe(leg))?,
            },
            FootContact::Point { .. } => FootContact::Point {
                at: at(Point::Foot(leg))?,
            },
            FootContact::Air => FootContact::Air,
        };
    }
    let independent: Vec<(usize, f64)> = like
        .velocities
        .iter()
        .enumerate()
        .map(|(i, &j)| (j, z[np + i]))
        .collect();
    let qd = solve_velocities(walker, &hybrid, &q, &independent)?;
    Ok(FullState {
        t: 0.0,
        q,
        qd,
        hybrid,
    })
}
