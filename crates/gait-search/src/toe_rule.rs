//! When a foot-strike L keeps the trailing toe on the ground (MODEL.md 6, "Impacts"): the
//! numbers behind the report's verdict on gaits 2 and 4, computed as the test
//! `contact-phases/tests/foot_strike_on_a_trailing_toe.rs` computes them.
//!
//! At L the leading foot, on its heel (phase I), slaps flat while the trailing foot stands on
//! its toe. The L impulses are linear in the pre-impact velocity, which in phase I has two
//! degrees of freedom; over every admissible direction (the leading toe coming down, the hip
//! moving forward) the trailing toe's normal impulse keeps one sign, set by the configuration:
//! positive (kept) with the trailing foot near flat, negative (released) when it is steep.
//! [`critical_angle`] finds the switch by bisection.

use biped_model::{ConstraintSet, Leg, Point, Walker, Workspace};
use contact_phases::{AnkleMode, FootContact, HybridState, KneeState};

const TOE: f64 = 0.15;
const HEEL: f64 = 0.10;

/// The configuration at L: trailing toe at `(TOE, 0)` with the trailing foot at `phi` (rad,
/// negative with the heel up), leading foot flat with its ankle at `(a2, 0)`, both knees
/// straight, the body bisecting (MODEL.md 3).
fn pose(a2: f64, phi: f64) -> [f64; 8] {
    let an1 = [TOE - TOE * phi.cos(), -TOE * phi.sin()];
    let an2 = [a2, 0.0];
    let (dx, dy) = (an2[0] - an1[0], an2[1] - an1[1]);
    let d = dx.hypot(dy);
    let h = (1.0 - d * d / 4.0).sqrt();
    let hip = [
        (an1[0] + an2[0]) / 2.0 - h * dy / d,
        (an1[1] + an2[1]) / 2.0 + h * dx / d,
    ];
    let t1 = (an1[0] - hip[0]).atan2(hip[1] - an1[1]);
    let t2 = (an2[0] - hip[0]).atan2(hip[1] - an2[1]);
    [hip[0], hip[1], t1, t2, (t1 + t2) / 2.0, t2, phi, 0.0]
}

/// An orthonormal basis of the velocities phase I allows at `q`.
fn phase_i_velocities(w: &Walker, set: &ConstraintSet, q: &[f64]) -> Option<Vec<[f64; 8]>> {
    let mut ws = Workspace::new();
    let mut basis: Vec<[f64; 8]> = Vec::new();
    for k in 0..8 {
        let mut v = [0.0; 8];
        v[k] = 1.0;
        w.project_velocities(set, q, &mut v, &mut ws).ok()?;
        for b in &basis {
            let dot: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= dot * y);
        }
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-8 {
            v.iter_mut().for_each(|x| *x /= n);
            basis.push(v);
        }
    }
    Some(basis)
}

/// Whether L keeps the trailing toe at step `a2` (l) with the trailing foot at `phi`: the
/// toe's normal impulse positive for every admissible pre-impact direction (`None`: the
/// impact cannot be set up).
pub fn keeps_toe(w: &Walker, a2: f64, phi: f64) -> Option<bool> {
    let q = pose(a2, phi);
    let toe1 = [TOE, 0.0];
    let heel2 = [a2 - HEEL, 0.0];
    let i_phase = HybridState {
        contact: [
            FootContact::Toe { at: toe1 },
            FootContact::Heel { at: heel2 },
        ],
        knee: KneeState::Latched,
        ankle: [AnkleMode::Loading; 2],
        armed: true,
    };
    let after = HybridState {
        contact: [
            FootContact::Toe { at: toe1 },
            FootContact::Flat { heel: heel2 },
        ],
        ..i_phase
    };
    let si = i_phase.constraints(w).ok()?;
    let sl = after.constraints(w).ok()?;
    let basis = phase_i_velocities(w, &si, &q)?;
    if basis.len() != 2 {
        return None;
    }
    let n_row = sl.row_names().iter().position(|n| n == "toe1.normal")?;
    let mut ws = Workspace::new();
    let mut kept = true;
    for k in 0..72 {
        let a = (k as f64 * 5.0).to_radians();
        let v: Vec<f64> = (0..8)
            .map(|i| a.cos() * basis[0][i] + a.sin() * basis[1][i])
            .collect();
        let toe2 = w.velocity(Point::Toe(Leg::Two), &q, &v).ok()?;
        if toe2[1] >= 0.0 || v[0] <= 0.0 {
            continue; // the leading toe must come down, the hip move forward
        }
        w.impact_solve_into(&q, &v, &sl, &mut ws).ok()?;
        kept &= ws.multipliers()[n_row] > 0.0;
    }
    Some(kept)
}

/// The steepest trailing-foot angle (rad, negative: heel up) at which L keeps the trailing
/// toe at step `a2` (l), by 20 bisections between -0.6 (released) and -0.15 (kept); `None`
/// if those ends do not bracket the switch.
pub fn critical_angle(w: &Walker, a2: f64) -> Option<f64> {
    let (mut lo, mut hi) = (-0.6, -0.15);
    if keeps_toe(w, a2, lo)? || !keeps_toe(w, a2, hi)? {
        return None;
    }
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if keeps_toe(w, a2, mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The switch the report quotes: 0.42 rad at a step of 0.4 l, 0.37 rad at 0.8 l (as
    /// `contact-phases/tests/foot_strike_on_a_trailing_toe.rs` finds).
    #[test]
    fn the_critical_angles_of_the_report() {
        let cfg = contact_phases::WalkerConfig::preset("gait4").unwrap();
        let w = Walker::new(cfg.walker).unwrap();
        let near = critical_angle(&w, 0.4).unwrap();
        let far = critical_angle(&w, 0.8).unwrap();
        assert_eq!(format!("{:.2} {:.2}", -near, -far), "0.42 0.37");
        assert_eq!(keeps_toe(&w, 0.6, -0.05), Some(true));
        assert_eq!(keeps_toe(&w, 0.6, -0.8), Some(false));
    }
}
