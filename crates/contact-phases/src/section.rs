//! The foot-strike Poincare section (MODEL.md 7): the state just after foot-strike and the leg
//! swap, in minimal coordinates.
//!
//! # The rule
//! At the section the new stance foot (leg 1) is flat with its ankle at the origin (point
//! feet: the foot at the origin), the swing knee is on its stop (`theta2s = theta2`), the body
//! bisects the legs. What is left depends on the trailing foot (leg 2):
//!
//! | trailing | `z` | dependent positions | velocity degrees of freedom |
//! |---|---|---|---|
//! | `air` | `theta1, theta2, dtheta1, dtheta2` | `theta2f = theta2` | 2 |
//! | `toe` | `theta1, theta2, dtheta1, delta_off2, tau_off2` | `theta2f` from toe height 0 | 1 |
//! | `flat` | `theta1` (+ `delta_off2, tau_off2` in mode 3) | `theta2 = -theta1`, `theta2f = 0` | 0 |
//!
//! The independent angles are the leg angles, in the order `theta1, theta2`, and their rates as
//! far as the contacts leave them free (the columns of `Phi` left over by the dependent
//! coordinates `x_h, y_h, theta3, theta2s, theta1f, theta2f` are those of `theta1, theta2`;
//! with the trailing toe fixed, `dtheta2` is dependent as well). `delta_off2, tau_off2` are
//! the trailing ankle's mode-3 memory (MODEL.md 4, item 3): part of the state of the hybrid
//! system. Dependent velocities solve `Phi_dep qdot_dep = -Phi_ind qdot_ind`.
//!
//! With a knee-lock angle `kappa_lock` (MODEL.md 6b, variant 4) both legs are bent at it: the
//! stance shank is at `theta1 + kappa_lock`, the swing knee on its stop has
//! `theta2s = theta2 + kappa_lock`, and a flat trailing foot has
//! `theta2 = -theta1 - 2 phi`, `phi = atan2(l_s sin kappa_lock, l_t + l_s cos kappa_lock)` (both
//! ankles at height 0: `l_t cos th + l_s cos(th + kappa_lock) = R cos(th + phi)`).

use biped_model::{FeetKind, Leg, Point, Walker};
use nalgebra::{DMatrix, DVector};

use crate::error::{PhaseError, StartError};
use crate::hybrid::{AnkleMode, ContactKind, FootContact, HybridState, KneeState};

/// A full hybrid state: time, coordinates, velocities and the discrete part.
#[derive(Debug, Clone, PartialEq)]
pub struct FullState {
    /// Time, s.
    pub t: f64,
    /// Generalized coordinates.
    pub q: Vec<f64>,
    /// Generalized velocities.
    pub qd: Vec<f64>,
    /// The discrete state.
    pub hybrid: HybridState,
}

/// Names of the section coordinates for a trailing contact (and whether the trailing ankle
/// carries mode-3 memory, for a flat trailing foot).
pub fn section_names(trailing: ContactKind, memory: bool) -> Vec<&'static str> {
    match trailing {
        ContactKind::Toe => vec!["theta1", "theta2", "dtheta1", "delta_off2", "tau_off2"],
        ContactKind::Flat if memory => vec!["theta1", "delta_off2", "tau_off2"],
        ContactKind::Flat => vec!["theta1"],
        _ => vec!["theta1", "theta2", "dtheta1", "dtheta2"],
    }
}

/// Whether a section state of `len` coordinates with this trailing contact carries the
/// trailing ankle's mode-3 memory ([`section_names`]: only a flat trailing foot can, and then
/// it has the memory's two coordinates more).
pub fn has_memory(trailing: ContactKind, len: usize) -> bool {
    trailing == ContactKind::Flat && len == section_names(ContactKind::Flat, true).len()
}

fn bad(reason: StartError) -> PhaseError {
    PhaseError::InvalidStart { reason }
}

/// The largest magnitude of a section coordinate or a generalized velocity accepted as a
/// starting state (rad, rad/s, l/s): far beyond any walker's, and small enough that the
/// integrator's step control keeps a step's work bounded (at 1e13 rad/s it crawls).
pub const MAX_STATE_VALUE: f64 = 1e6;

/// Build the full state at the section from `z` (stance ankle at the origin, `t = 0`).
pub fn state_from_section(
    walker: &Walker,
    trailing: ContactKind,
    z: &[f64],
) -> Result<FullState, PhaseError> {
    let p = walker.params();
    let c = *walker.coords();
    let flat_feet = p.topology.feet == FeetKind::Flat;
    let memory = trailing == ContactKind::Flat && z.len() == 3;
    let names = section_names(trailing, memory);
    if z.len() != names.len() {
        return Err(bad(StartError::SectionLength {
            got: z.len(),
            trailing,
            names,
        }));
    }
    if let Some(v) = z.iter().find(|v| !v.is_finite()) {
        return Err(bad(StartError::NonFiniteSection { value: Some(*v) }));
    }
    if let Some((i, v)) = z
        .iter()
        .enumerate()
        .find(|(_, v)| v.abs() > MAX_STATE_VALUE)
    {
        return Err(bad(StartError::SectionTooLarge {
            index: i,
            value: *v,
        }));
    }
    if !flat_feet && trailing != ContactKind::Air {
        return Err(bad(StartError::PointFeetTrailing));
    }
    let l = p.leg_length;
    let lock = p.knee.lock_angle;
    let (lt, ls) = (p.thigh.length, p.shank.length);
    // Hip height over an ankle on the ground of a leg at thigh angle `th`, bent at the lock.
    let height = |th: f64| lt * th.cos() + ls * (th + lock).cos();
    let th1 = z[0];
    let th2 = match trailing {
        ContactKind::Flat if lock != 0.0 => {
            -th1 - 2.0 * (ls * lock.sin()).atan2(lt + ls * lock.cos())
        }
        ContactKind::Flat => -th1,
        _ => z[1],
    };
    let n = walker.dof();
    let mut q = vec![0.0; n];
    if lock != 0.0 {
        q[c.x_h] = -(lt * th1.sin() + ls * (th1 + lock).sin());
        q[c.y_h] = height(th1);
    } else {
        q[c.x_h] = -l * th1.sin();
        q[c.y_h] = l * th1.cos();
    }
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    if let Some(i) = c.theta3 {
        q[i] = 0.5 * (th1 + th2);
    }
    // The swing shank's angle: its knee on the stop, at the lock angle.
    let th2s = if lock != 0.0 { th2 + lock } else { th2 };
    if let Some(i) = c.theta2s {
        q[i] = th2s;
    }
    if let Some(i) = c.theta1f {
        q[i] = 0.0;
    }
    let mut ankle2 = AnkleMode::Locked;
    if let Some(i) = c.theta2f {
        q[i] = match trailing {
            ContactKind::Air => th2s,
            ContactKind::Flat => 0.0,
            _ => {
                // toe2 at height 0: y_ankle2 + l_ft sin(theta2f) = 0.
                let ya = if lock != 0.0 {
                    height(th1) - height(th2)
                } else {
                    l * (th1.cos() - th2.cos())
                };
                let s = -ya / p.foot.toe;
                if s.abs() > 1.0 {
                    return Err(bad(StartError::ToeCannotReach { ankle_height: ya }));
                }
                s.asin()
            }
        };
        if trailing == ContactKind::Toe || memory {
            let (d, t) = if trailing == ContactKind::Toe {
                (z[3], z[4])
            } else {
                (z[1], z[2])
            };
            ankle2 = AnkleMode::HeelOff {
                delta_off: d,
                tau_off: t,
            };
        } else if trailing == ContactKind::Flat {
            ankle2 = if q[i] - th2s > 0.0 {
                AnkleMode::Stiff
            } else {
                AnkleMode::Loading
            };
        }
    }
    let stance = if flat_feet {
        FootContact::Flat {
            heel: [-p.foot.heel, 0.0],
        }
    } else {
        FootContact::Point { at: [0.0, 0.0] }
    };
    let trailing_contact = match trailing {
        ContactKind::Air => FootContact::Air,
        ContactKind::Toe => FootContact::Toe {
            at: [walker.position(Point::Toe(Leg::Two), &q)?[0], 0.0],
        },
        _ => FootContact::Flat {
            heel: [walker.position(Point::Heel(Leg::Two), &q)?[0], 0.0],
        },
    };
    let hybrid = HybridState {
        contact: [stance, trailing_contact],
        knee: KneeState::Stop,
        ankle: [
            if flat_feet {
                AnkleMode::Loading
            } else {
                AnkleMode::Locked
            },
            ankle2,
        ],
        armed: false,
    };
    // Velocities: independent rates from z, dependent ones from Phi qdot = 0.
    let independent: Vec<(usize, f64)> = match trailing {
        ContactKind::Air => vec![(c.theta1, z[2]), (c.theta2, z[3])],
        ContactKind::Toe => vec![(c.theta1, z[2])],
        _ => vec![],
    };
    let qd = solve_velocities(walker, &hybrid, &q, &independent)?;
    Ok(FullState {
        t: 0.0,
        q,
        qd,
        hybrid,
    })
}

/// Velocities with the given independent components, satisfying `Phi qdot = 0` for the
/// constraints of `hybrid`.
pub fn solve_velocities(
    walker: &Walker,
    hybrid: &HybridState,
    q: &[f64],
    independent: &[(usize, f64)],
) -> Result<Vec<f64>, PhaseError> {
    let n = walker.dof();
    let set = hybrid.constraints(walker)?;
    let m = set.rows();
    let dep: Vec<usize> = (0..n)
        .filter(|i| !independent.iter().any(|(j, _)| j == i))
        .collect();
    if dep.len() != m {
        return Err(bad(StartError::VelocityCount {
            dependent: dep.len(),
            rows: m,
        }));
    }
    let mut ws = biped_model::Workspace::new();
    let zero = vec![0.0; n];
    walker.eval_constraints(&set, q, &zero, &mut ws)?;
    let mut a = DMatrix::zeros(m, m);
    let mut b = DVector::zeros(m);
    for r in 0..m {
        let row = ws.phi_row(r);
        for (k, &j) in dep.iter().enumerate() {
            a[(r, k)] = row[j];
        }
        b[r] = -independent.iter().map(|&(j, v)| row[j] * v).sum::<f64>();
    }
    let x = a
        .lu()
        .solve(&b)
        .ok_or_else(|| bad(StartError::SingularVelocityRows))?;
    let mut qd = vec![0.0; n];
    for &(j, v) in independent {
        qd[j] = v;
    }
    for (k, &j) in dep.iter().enumerate() {
        qd[j] = x[k];
    }
    Ok(qd)
}

/// The section coordinates of a state at the section (after the leg swap), with the trailing
/// contact kind. Translation along the ground does not matter.
pub fn section_from_state(walker: &Walker, s: &FullState) -> (ContactKind, Vec<f64>) {
    let c = walker.coords();
    let (th1, th2) = (s.q[c.theta1], s.q[c.theta2]);
    let (w1, w2) = (s.qd[c.theta1], s.qd[c.theta2]);
    let trailing = s.hybrid.contact[1].kind();
    let memory = match s.hybrid.ankle[1] {
        AnkleMode::HeelOff { delta_off, tau_off } => Some((delta_off, tau_off)),
        _ => None,
    };
    let z = match trailing {
        ContactKind::Toe => {
            let (d, t) = memory.unwrap_or((0.0, 0.0));
            vec![th1, th2, w1, d, t]
        }
        ContactKind::Flat => match memory {
            Some((d, t)) => vec![th1, d, t],
            None => vec![th1],
        },
        _ => vec![th1, th2, w1, w2],
    };
    (trailing, z)
}
