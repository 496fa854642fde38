//! A heel-strike on a flat trailing foot, swept over every direction of the arriving heel's
//! velocity (paper eq. 15 with the impulse rule; MODEL.md 6 "Impacts" and 6b).
//!
//! # The structural fact (MODEL.md 6b)
//! Before the impact every constraint row is satisfied except the new heel's, so eq. (15),
//! `[M, -Phi^T; Phi, 0] [qdot^+; I] = [M qdot^-; 0]`, has impulses linear in `qdot^-`; and in the
//! pre-impact phase D (below) `qdot^-` is fixed by the heel's velocity alone. So every impulse
//! is linear in the swing heel's velocity, and the outcome (F H, F I, no impact) depends only
//! on the configuration and the *direction* `phi` of that velocity: speed, torques (no input of
//! eq. 15), stiffness (no impulsive spring torque) and the scale of M do not enter.
//!
//! # The pre-impact state ([`pre_impact_state`])
//! Phase D of MODEL.md 6: leg 1 (trailing, stance) `Flat` with its ankle at the origin and its
//! foot level; leg 2 (swing, arriving) in the `Air` with its knee `Latched` at the knee-lock
//! angle `kappa0` (`knee.rest_angle`); the upper body on the bisecting coupling
//! `theta3 = (theta1 + theta2) / 2`. A [`Configuration`] is
//! - `step`: the horizontal distance from the trailing ankle to the arriving ankle,
//!   `x_ankle2 - x_ankle1`, in units of the leg length `l` (the ankles, not the heels);
//! - `pitch`: the arriving foot's angle to its shank's perpendicular, `theta2f - theta2s`, rad.
//!   `0` is the model's own arriving foot (locked perpendicular to the shank in the air);
//!   positive raises the toe further. A nonzero pitch is outside what phase D reaches (its
//!   `ankle2.lock` row holds the perpendicular); it enters eq. (15) only through the geometry,
//!   as if the foot had been locked at that angle.
//!
//! The swing heel is exactly on the ground. With the legs rigid (knee latched) the two
//! conditions `y_heel2 = 0` and `x_ankle2 - x_ankle1 = step * l` fix both leg angles: at a given
//! pitch the stance-leg angle `theta1` and hip height `l cos theta1` follow from the step, so
//! the family is two-dimensional, (step, pitch), and [`Pose`] reports the angles it gives.
//!
//! The velocities: the six rows of D (flat foot 3, coupling 1, knee latch 1, foot lock 1) on
//! the eight coordinates leave two velocity degrees of freedom, `(theta1dot, theta2dot)`, and
//! the heel's velocity is a linear map of them, invertible unless trailing ankle, hip and
//! arriving heel are collinear. So `qdot^-` is the unique D velocity whose heel velocity is
//! `speed (cos phi, sin phi)`: no further choice is made. `phi` is measured from the walking
//! direction `+x`, counterclockwise; only a descending heel (`sin phi < 0`) is a real
//! touchdown, the rising half is swept and labelled all the same ([`Sector::descending`]).
//!
//! # The classification ([`classify`])
//! [`crate::impact::touchdown`] itself, for the arriving ankle [`ArrivalAnkle`] `Rigid` or
//! `Spring`; the outcome is read off the trailing foot's contact after the impulse rule
//! ([`Outcome`]). Besides, the impulses with every contact held (the rule's first solve,
//! [`crate::PostImpactSet::Imposed`]) are kept: by moment balance about the trailing ankle
//! (the foot is at rest before and after, its ankle a spring with no impulsive torque, the
//! ankle on the sole line) `l_fh I_heel1 = l_ft I_toe1`, so `I_heel1 / I_toe1 = l_ft / l_fh`
//! (1.5 for Table I's foot).
//!
//! # The sectors ([`sectors_by_bisection`], [`sectors_exact`])
//! The outcome over `phi in [0, 360)` degrees is a set of sectors. Sampled on a grid of step
//! `dphi` with boundaries refined by bisection, a sector narrower than `dphi` lying between two
//! samples of one outcome is missed. [`sectors_exact`] uses the linearity instead: each impulse
//! of each contact set the rule can visit is `a cos phi + b sin phi`, so the outcome can only
//! change where one of them, or the difference of two (the rule releases the most negative),
//! is zero; classifying between consecutive such angles finds every sector.

use biped_model::{Leg, ModelError, Point, RowId, Walker, Workspace};
use thiserror::Error;

use crate::config::{ArrivalAnkle, HeelStrikeKnee, ImpulseRule};
use crate::error::PhaseError;
use crate::hybrid::{AnkleMode, ContactKind, FootContact, FootPoint, HybridState, KneeState};
use crate::impact::{
    arrival, resolve_impact, touchdown, ImpactOptions, PostImpactSet, Touchdown, TouchdownOptions,
};
use crate::section::{solve_velocities, FullState};

/// Why a heel-strike state cannot be built or classified.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HeelStrikeError {
    /// From the mechanics crate.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// From the phase machinery (the pre-impact velocities).
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// The walker has no knees or no flat feet (the sweep needs the seven-link topology's
    /// heel, knee latch and foot angles).
    #[error("the heel-strike sweep needs knees and flat feet (the seven-link topology)")]
    Topology,
    /// An input is out of its domain.
    #[error("invalid {what} = {value}: {why}")]
    Invalid {
        /// The input.
        what: &'static str,
        /// Its value.
        value: f64,
        /// Why.
        why: &'static str,
    },
    /// No leg angles put the heel on the ground at this step and pitch.
    #[error("no pose with the swing heel on the ground at step {step} l, pitch {pitch} rad (Newton residual {residual:e})")]
    NoPose {
        /// Step length, l.
        step: f64,
        /// Pitch, rad.
        pitch: f64,
        /// Largest residual reached, m.
        residual: f64,
    },
    /// The heel velocity does not fix the pre-impact velocity (trailing ankle, hip and heel
    /// collinear).
    #[error("the heel velocity does not determine qdot at this pose (determinant {det:e})")]
    Singular {
        /// The determinant of the map `(theta1dot, theta2dot) -> heel velocity`.
        det: f64,
    },
}

/// One configuration of the family (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Configuration {
    /// `x_ankle2 - x_ankle1`, in units of the leg length.
    pub step: f64,
    /// `theta2f - theta2s`, rad (0: the foot perpendicular to the shank).
    pub pitch: f64,
}

/// The pose of a [`Configuration`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// The configuration.
    pub config: Configuration,
    /// The generalized coordinates.
    pub q: Vec<f64>,
    /// Phase D with the trailing foot flat at the origin.
    pub hybrid: HybridState,
    /// The stance (trailing) leg angle, rad (negative: the hip ahead of the trailing ankle).
    pub theta1: f64,
    /// The swing leg's thigh angle, rad.
    pub theta2: f64,
    /// The hip height, m.
    pub hip_height: f64,
    /// The arriving heel's `x`, m (the trailing ankle is at 0).
    pub heel2_x: f64,
    /// The arriving toe's height, m (negative: the toe under the ground).
    pub toe2_height: f64,
}

fn angles(walker: &Walker) -> Result<(usize, usize, usize), HeelStrikeError> {
    let c = walker.coords();
    match (c.theta2s, c.theta1f, c.theta2f) {
        (Some(s), Some(f1), Some(f2)) => Ok((s, f1, f2)),
        _ => Err(HeelStrikeError::Topology),
    }
}

fn coordinates(walker: &Walker, th1: f64, th2: f64, pitch: f64) -> Result<Vec<f64>, ModelError> {
    let c = walker.coords();
    let mut q = vec![0.0; walker.dof()];
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    if let Some(i) = c.theta3 {
        q[i] = 0.5 * (th1 + th2);
    }
    let shank = th2 + walker.params().knee.rest_angle;
    if let Some(i) = c.theta2s {
        q[i] = shank;
    }
    if let Some(i) = c.theta2f {
        q[i] = shank + pitch;
    }
    if let Some(i) = c.theta1f {
        q[i] = 0.0;
    }
    let a1 = walker.position(Point::Ankle(Leg::One), &q)?;
    q[c.x_h] = -a1[0];
    q[c.y_h] = -a1[1];
    Ok(q)
}

/// The pose of `config`: both leg angles by Newton's method on `y_heel2 = 0`,
/// `x_ankle2 = step * l`, from the symmetric guess `theta2 = -theta1 = asin(step / 2)`.
pub fn pose(walker: &Walker, config: Configuration) -> Result<Pose, HeelStrikeError> {
    angles(walker)?;
    let l = walker.params().leg_length;
    let Configuration { step, pitch } = config;
    if !(step.is_finite() && step > 0.0 && step < 1.9) {
        return Err(HeelStrikeError::Invalid {
            what: "step",
            value: step,
            why: "the step length must be in (0, 1.9) l",
        });
    }
    if !(pitch.is_finite() && pitch.abs() < 1.5) {
        return Err(HeelStrikeError::Invalid {
            what: "pitch",
            value: pitch,
            why: "the pitch must be within 1.5 rad of the perpendicular",
        });
    }
    let residual = |t: [f64; 2]| -> Result<[f64; 2], ModelError> {
        let q = coordinates(walker, t[0], t[1], pitch)?;
        let heel = walker.position(Point::Heel(Leg::Two), &q)?;
        let ankle = walker.position(Point::Ankle(Leg::Two), &q)?;
        Ok([heel[1], ankle[0] - step * l])
    };
    let half = (0.5 * step).asin();
    let mut t = [-half, half];
    let mut r = residual(t)?;
    let h = 1e-7;
    for _ in 0..60 {
        if r[0].abs().max(r[1].abs()) < 1e-14 * l {
            break;
        }
        let mut jac = [[0.0; 2]; 2];
        for k in 0..2 {
            let (mut tp, mut tm) = (t, t);
            tp[k] += h;
            tm[k] -= h;
            let (rp, rm) = (residual(tp)?, residual(tm)?);
            for i in 0..2 {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if det.abs() < 1e-300 || !det.is_finite() {
            break;
        }
        let d0 = (r[0] * jac[1][1] - r[1] * jac[0][1]) / det;
        let d1 = (jac[0][0] * r[1] - jac[1][0] * r[0]) / det;
        t = [t[0] - d0, t[1] - d1];
        r = residual(t)?;
    }
    let res = r[0].abs().max(r[1].abs());
    let legal = t[0].abs() < 1.5 && t[1].abs() < 1.5 && t[1] > t[0];
    if !res.is_finite() || res >= 1e-12 * l || !legal {
        return Err(HeelStrikeError::NoPose {
            step,
            pitch,
            residual: res,
        });
    }
    let q = coordinates(walker, t[0], t[1], pitch)?;
    let heel1 = walker.position(Point::Heel(Leg::One), &q)?;
    let hybrid = HybridState {
        contact: [FootContact::Flat { heel: heel1 }, FootContact::Air],
        knee: KneeState::Latched,
        ankle: [AnkleMode::Loading, AnkleMode::Locked],
        armed: true,
    };
    let hip = walker.position(Point::Hip, &q)?;
    let heel2 = walker.position(Point::Heel(Leg::Two), &q)?;
    let toe2 = walker.position(Point::Toe(Leg::Two), &q)?;
    Ok(Pose {
        config,
        theta1: t[0],
        theta2: t[1],
        hip_height: hip[1],
        heel2_x: heel2[0],
        toe2_height: toe2[1],
        q,
        hybrid,
    })
}

/// The two D velocities whose heel velocities are `(1, 0)` and `(0, 1)` m/s: every pre-impact
/// velocity of the sweep is `speed (cos phi basis[0] + sin phi basis[1])`.
pub fn velocity_basis(walker: &Walker, pose: &Pose) -> Result<[Vec<f64>; 2], HeelStrikeError> {
    let c = walker.coords();
    let a = solve_velocities(
        walker,
        &pose.hybrid,
        &pose.q,
        &[(c.theta1, 1.0), (c.theta2, 0.0)],
    )?;
    let b = solve_velocities(
        walker,
        &pose.hybrid,
        &pose.q,
        &[(c.theta1, 0.0), (c.theta2, 1.0)],
    )?;
    let u = walker.velocity(Point::Heel(Leg::Two), &pose.q, &a)?;
    let v = walker.velocity(Point::Heel(Leg::Two), &pose.q, &b)?;
    // [u v] [alpha; beta] = e_k.
    let det = u[0] * v[1] - v[0] * u[1];
    let scale = (u[0].hypot(u[1]) * v[0].hypot(v[1])).max(f64::MIN_POSITIVE);
    if !det.is_finite() || det.abs() <= 1e-9 * scale {
        return Err(HeelStrikeError::Singular { det });
    }
    let combine = |alpha: f64, beta: f64| -> Vec<f64> {
        a.iter()
            .zip(&b)
            .map(|(x, y)| alpha * x + beta * y)
            .collect()
    };
    Ok([
        combine(v[1] / det, -u[1] / det),
        combine(-v[0] / det, u[0] / det),
    ])
}

/// The pre-impact velocity at direction `phi_deg` (degrees) and heel speed `speed` (m/s).
pub fn velocity(basis: &[Vec<f64>; 2], phi_deg: f64, speed: f64) -> Vec<f64> {
    let (s, c) = phi_deg.to_radians().sin_cos();
    basis[0]
        .iter()
        .zip(&basis[1])
        .map(|(x, y)| speed * (c * x + s * y))
        .collect()
}

/// The pre-impact state of `config` with heel velocity `speed (cos phi, sin phi)`.
pub fn pre_impact_state(
    walker: &Walker,
    config: Configuration,
    phi_deg: f64,
    speed: f64,
) -> Result<FullState, HeelStrikeError> {
    let p = pose(walker, config)?;
    let basis = velocity_basis(walker, &p)?;
    Ok(FullState {
        t: 0.0,
        qd: velocity(&basis, phi_deg, speed),
        q: p.q,
        hybrid: p.hybrid,
    })
}

/// What the heel-strike does, by the trailing foot's contact after the impulse rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Outcome {
    /// F H: the trailing foot stays flat, nothing released.
    FH,
    /// F I: the trailing heel released, the trailing toe kept.
    FI,
    /// F with the trailing toe released, the trailing heel kept (no paper label).
    FTrailingHeel,
    /// F J: both trailing points released.
    FJ,
    /// No impact: the rule released the arriving heel itself (a graze, MODEL.md 6).
    Graze,
    /// `touchdown` called it scuffing (the swing ankle not ahead of the stance ankle).
    Scuff,
    /// `touchdown` called it a shank release (cannot occur here: the knee is latched).
    ShankRelease,
}

impl Outcome {
    /// Short text: `F H`, `F I`, `F heel1`, `F J`, `graze`, `scuff`, `shank`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::FH => "F H",
            Outcome::FI => "F I",
            Outcome::FTrailingHeel => "F heel1",
            Outcome::FJ => "F J",
            Outcome::Graze => "graze",
            Outcome::Scuff => "scuff",
            Outcome::ShankRelease => "shank",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// The normal impulses of the three ground points, N s (0 for a point not held).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Normals {
    /// Trailing heel.
    pub heel1: f64,
    /// Trailing toe.
    pub toe1: f64,
    /// Arriving heel.
    pub heel2: f64,
}

impl Normals {
    fn from(list: &[(RowId, f64)]) -> Normals {
        let get = |p: Point| {
            list.iter()
                .find(|(r, _)| *r == RowId::Normal(p))
                .map_or(0.0, |x| x.1)
        };
        Normals {
            heel1: get(Point::Heel(Leg::One)),
            toe1: get(Point::Toe(Leg::One)),
            heel2: get(Point::Heel(Leg::Two)),
        }
    }
}

/// One classified heel-strike.
#[derive(Debug, Clone, PartialEq)]
pub struct Strike {
    /// The outcome.
    pub outcome: Outcome,
    /// Every impulse of the impact after the rule (empty without an impact), by row.
    pub impulses: Vec<(RowId, f64)>,
    /// The final normal impulses.
    pub normals: Normals,
    /// Every impulse with all three ground contacts held (the rule's first solve), by row.
    pub held: Vec<(RowId, f64)>,
    /// Its normal impulses.
    pub held_normals: Normals,
}

/// Classify the touchdown of the arriving heel at `state` (a [`pre_impact_state`]) with the
/// engine's [`touchdown`], and solve eq. (15) once with every contact held.
pub fn classify(
    walker: &Walker,
    state: &FullState,
    ankle: ArrivalAnkle,
    tol_impulse: f64,
    ws: &mut Workspace,
) -> Result<Strike, HeelStrikeError> {
    // The paper's impulse rule: the sectors are what it decides (under the new-contact rule
    // every touchdown that is not a graze keeps the trailing foot).
    let opts = TouchdownOptions {
        arrival_ankle: ankle,
        tol_impulse,
        impulse_rule: ImpulseRule::All,
        heel_strike_knee: HeelStrikeKnee::Latched,
    };
    let td = touchdown(walker, state, Leg::Two, FootPoint::Heel, &opts, ws)?;
    let (outcome, impulses) = match td {
        Touchdown::Graze => (Outcome::Graze, Vec::new()),
        Touchdown::Scuff => (Outcome::Scuff, Vec::new()),
        Touchdown::ShankRelease => (Outcome::ShankRelease, Vec::new()),
        Touchdown::Impact(hit) => {
            let o = match hit.outcome.hybrid.contact[0].kind() {
                ContactKind::Flat => Outcome::FH,
                ContactKind::Toe => Outcome::FI,
                ContactKind::Heel => Outcome::FTrailingHeel,
                _ => Outcome::FJ,
            };
            (o, hit.outcome.impulses)
        }
    };
    let held = held_impulses(walker, state, ankle, &state.hybrid, ws)?;
    Ok(Strike {
        outcome,
        normals: Normals::from(&impulses),
        impulses,
        held_normals: Normals::from(&held),
        held,
    })
}

/// Eq. (15) on the contacts right after the touchdown ([`arrival`]) with the trailing foot's
/// contact replaced by `trailing.contact[0]`, nothing released.
fn held_impulses(
    walker: &Walker,
    state: &FullState,
    ankle: ArrivalAnkle,
    trailing: &HybridState,
    ws: &mut Workspace,
) -> Result<Vec<(RowId, f64)>, HeelStrikeError> {
    let arr = arrival(
        walker,
        &state.hybrid,
        &state.q,
        Leg::Two,
        FootPoint::Heel,
        ankle,
        HeelStrikeKnee::Latched,
    )?;
    let mut h = arr.hybrid;
    h.contact[0] = trailing.contact[0];
    let opts = ImpactOptions {
        post: PostImpactSet::Imposed,
        tol_impulse: 0.0,
        arriving: Some((Leg::Two, FootPoint::Heel)),
        rigid_ankle: arr.rigid_ankle,
    };
    let out = resolve_impact(walker, h, &state.q, &state.qd, &opts, ws)?;
    Ok(out.map(|o| o.impulses).unwrap_or_default())
}

/// A range of heel directions with one outcome.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sector {
    /// Start, degrees (inclusive).
    pub from: f64,
    /// End, degrees.
    pub to: f64,
    /// The outcome inside.
    #[serde(serialize_with = "as_text")]
    pub outcome: Outcome,
    /// The heel descends inside (`sin phi < 0`): a real touchdown. Every sector lies in one
    /// half: the sectors are split at 180 degrees.
    pub descending: bool,
}

fn as_text<S: serde::Serializer>(o: &Outcome, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(o)
}

impl Sector {
    /// Its width, degrees.
    pub fn width(&self) -> f64 {
        self.to - self.from
    }
}

/// The classifier of one (configuration, arriving ankle): the pose, its velocity basis, the
/// options.
#[derive(Debug, Clone)]
pub struct Scene<'w> {
    walker: &'w Walker,
    /// The pose.
    pub pose: Pose,
    basis: [Vec<f64>; 2],
    /// The arriving ankle.
    pub ankle: ArrivalAnkle,
    /// The heel speed, m/s.
    pub speed: f64,
    /// The impulse rule's tolerance, N s.
    pub tol_impulse: f64,
}

impl<'w> Scene<'w> {
    /// The scene of `config` with the arriving ankle `ankle`, heel speed `speed` (m/s) and the
    /// impulse rule's tolerance `tol_impulse` (N s).
    pub fn new(
        walker: &'w Walker,
        config: Configuration,
        ankle: ArrivalAnkle,
        speed: f64,
        tol_impulse: f64,
    ) -> Result<Self, HeelStrikeError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(HeelStrikeError::Invalid {
                what: "speed",
                value: speed,
                why: "the heel speed must be positive",
            });
        }
        if !(tol_impulse.is_finite() && tol_impulse >= 0.0) {
            return Err(HeelStrikeError::Invalid {
                what: "tol_impulse",
                value: tol_impulse,
                why: "the impulse tolerance must be >= 0",
            });
        }
        let pose = pose(walker, config)?;
        let basis = velocity_basis(walker, &pose)?;
        Ok(Scene {
            walker,
            pose,
            basis,
            ankle,
            speed,
            tol_impulse,
        })
    }

    /// The pre-impact state at `phi_deg`.
    pub fn state(&self, phi_deg: f64) -> FullState {
        FullState {
            t: 0.0,
            q: self.pose.q.clone(),
            qd: velocity(&self.basis, phi_deg, self.speed),
            hybrid: self.pose.hybrid,
        }
    }

    /// The strike at `phi_deg`.
    pub fn strike(&self, phi_deg: f64, ws: &mut Workspace) -> Result<Strike, HeelStrikeError> {
        classify(
            self.walker,
            &self.state(phi_deg),
            self.ankle,
            self.tol_impulse,
            ws,
        )
    }

    /// The outcome at `phi_deg` (the touchdown alone, without the held solve).
    pub fn outcome(&self, phi_deg: f64, ws: &mut Workspace) -> Result<Outcome, HeelStrikeError> {
        let opts = TouchdownOptions {
            arrival_ankle: self.ankle,
            tol_impulse: self.tol_impulse,
            impulse_rule: ImpulseRule::All,
            heel_strike_knee: HeelStrikeKnee::Latched,
        };
        let state = self.state(phi_deg);
        Ok(
            match touchdown(self.walker, &state, Leg::Two, FootPoint::Heel, &opts, ws)? {
                Touchdown::Graze => Outcome::Graze,
                Touchdown::Scuff => Outcome::Scuff,
                Touchdown::ShankRelease => Outcome::ShankRelease,
                Touchdown::Impact(hit) => match hit.outcome.hybrid.contact[0].kind() {
                    ContactKind::Flat => Outcome::FH,
                    ContactKind::Toe => Outcome::FI,
                    ContactKind::Heel => Outcome::FTrailingHeel,
                    _ => Outcome::FJ,
                },
            },
        )
    }
}

/// Sectors from a list of `(angle, outcome from it on)` change points in increasing order, the
/// first at 0; split at 180 degrees into the rising and the descending half.
fn sectors_from(changes: &[(f64, Outcome)]) -> Vec<Sector> {
    let mut changes = changes.to_vec();
    if let Some(k) = changes.iter().rposition(|c| c.0 <= 180.0) {
        if changes[k].0 < 180.0 {
            let o = changes[k].1;
            changes.insert(k + 1, (180.0, o));
        }
    }
    let mut out: Vec<Sector> = Vec::new();
    for (k, &(from, outcome)) in changes.iter().enumerate() {
        let to = changes.get(k + 1).map_or(360.0, |c| c.0);
        if to <= from {
            continue;
        }
        let descending = 0.5 * (from + to) > 180.0;
        match out.last_mut() {
            Some(last) if last.outcome == outcome && last.descending == descending => {
                last.to = to;
            }
            _ => out.push(Sector {
                from,
                to,
                outcome,
                descending,
            }),
        }
    }
    out
}

/// The sectors of `scene` from samples every `dphi_deg` degrees (from 0), each change between
/// neighbouring samples located by bisection to `tol_deg`. A sector narrower than `dphi_deg`
/// between two samples of one outcome is not seen (see [`sectors_exact`]).
pub fn sectors_by_bisection(
    scene: &Scene,
    dphi_deg: f64,
    tol_deg: f64,
    ws: &mut Workspace,
) -> Result<Vec<Sector>, HeelStrikeError> {
    if !(dphi_deg.is_finite() && dphi_deg > 0.0 && dphi_deg <= 90.0) {
        return Err(HeelStrikeError::Invalid {
            what: "dphi",
            value: dphi_deg,
            why: "the direction step must be in (0, 90] degrees",
        });
    }
    if !(tol_deg.is_finite() && tol_deg > 0.0) {
        return Err(HeelStrikeError::Invalid {
            what: "tol",
            value: tol_deg,
            why: "the bisection tolerance must be positive",
        });
    }
    let n = (360.0 / dphi_deg).ceil() as usize;
    let mut grid: Vec<f64> = (0..n).map(|k| k as f64 * dphi_deg).collect();
    grid.push(360.0);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let mut changes = vec![(0.0, scene.outcome(0.0, ws)?)];
    let mut prev = (0.0, changes[0].1);
    for &phi in &grid[1..] {
        let o = scene.outcome(phi, ws)?;
        if o != prev.1 {
            let (mut a, mut b) = (prev.0, phi);
            let mut ob = o;
            while b - a > tol_deg {
                let m = 0.5 * (a + b);
                let om = scene.outcome(m, ws)?;
                if om == prev.1 {
                    a = m;
                } else {
                    b = m;
                    ob = om;
                }
            }
            changes.push((b, ob));
            if ob != o {
                // A third outcome between the samples: locate the change to `o` as well.
                let (mut a2, mut b2) = (b, phi);
                while b2 - a2 > tol_deg {
                    let m = 0.5 * (a2 + b2);
                    if scene.outcome(m, ws)? == o {
                        b2 = m;
                    } else {
                        a2 = m;
                    }
                }
                changes.push((b2, o));
            }
        }
        prev = (phi, o);
    }
    changes.retain(|c| c.0 < 360.0);
    changes.sort_by(|x, y| x.0.total_cmp(&y.0));
    Ok(sectors_from(&changes))
}

/// Candidate angles of [`sectors_exact`] closer than this are one, degrees.
pub const MERGE_DEG: f64 = 1e-9;

/// Every angle in `[0, 360)` where a sinusoid `a cos phi + b sin phi` is zero, degrees.
fn zeros(a: f64, b: f64, out: &mut Vec<f64>) {
    if a == 0.0 && b == 0.0 {
        return;
    }
    let z = (-a).atan2(b).to_degrees().rem_euclid(180.0);
    out.push(z);
    out.push(z + 180.0);
}

/// The sectors of `scene`, all of them: the outcome can only change where an impulse of a
/// contact set the rule can visit, or the difference of two such impulses, changes sign; each
/// is `a cos phi + b sin phi` (the structural fact), so those angles are found in closed form
/// from solves at 0 and 90 degrees, and the outcome is classified by [`touchdown`] between
/// consecutive ones (and at 180 degrees, where the rising and descending halves meet). Returns
/// the sectors and the candidate angles.
pub fn sectors_exact(
    scene: &Scene,
    ws: &mut Workspace,
) -> Result<(Vec<Sector>, Vec<f64>), HeelStrikeError> {
    let w = scene.walker;
    let q = &scene.pose.q;
    let toe1 = w.position(Point::Toe(Leg::One), q)?;
    let heel1 = w.position(Point::Heel(Leg::One), q)?;
    let trailing = [
        scene.pose.hybrid.contact[0],
        FootContact::Toe { at: [toe1[0], 0.0] },
        FootContact::Heel {
            at: [heel1[0], 0.0],
        },
        FootContact::Air,
    ];
    let mut cands = vec![0.0, 180.0];
    for c in trailing {
        let mut h = scene.pose.hybrid;
        h.contact[0] = c;
        let at = |phi: f64, ws: &mut Workspace| -> Result<Normals, HeelStrikeError> {
            Ok(Normals::from(&held_impulses(
                w,
                &scene.state(phi),
                scene.ankle,
                &h,
                ws,
            )?))
        };
        let (n0, n90) = (at(0.0, ws)?, at(90.0, ws)?);
        let held: Vec<[f64; 2]> = [
            (c.kind() == ContactKind::Flat || c.kind() == ContactKind::Heel)
                .then_some([n0.heel1, n90.heel1]),
            (c.kind() == ContactKind::Flat || c.kind() == ContactKind::Toe)
                .then_some([n0.toe1, n90.toe1]),
            Some([n0.heel2, n90.heel2]),
        ]
        .into_iter()
        .flatten()
        .collect();
        for (i, x) in held.iter().enumerate() {
            zeros(x[0], x[1], &mut cands);
            for y in &held[i + 1..] {
                zeros(x[0] - y[0], x[1] - y[1], &mut cands);
            }
        }
    }
    cands.sort_by(f64::total_cmp);
    // One zero found twice (the trailing heel's and toe's held impulses are proportional, see
    // the module docs) differs in the last bits: angles closer than `MERGE_DEG` are one.
    cands.dedup_by(|b, a| *b - *a < MERGE_DEG);
    let mut changes = Vec::with_capacity(cands.len());
    for (k, &from) in cands.iter().enumerate() {
        let to = cands.get(k + 1).copied().unwrap_or(360.0);
        changes.push((from, scene.outcome(0.5 * (from + to), ws)?));
    }
    Ok((sectors_from(&changes), cands))
}

/// The sectors of one configuration and arriving ankle.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigSectors {
    /// The pose.
    pub pose: Pose,
    /// The arriving ankle.
    pub ankle: ArrivalAnkle,
    /// The sectors over `[0, 360)` degrees, in order.
    pub sectors: Vec<Sector>,
}

impl ConfigSectors {
    /// The total width of the descending directions with `outcome`, degrees.
    pub fn descending_width(&self, outcome: Outcome) -> f64 {
        self.sectors
            .iter()
            .filter(|s| s.descending && s.outcome == outcome)
            .fold(0.0, |sum, s| sum + s.width())
    }
}

/// What [`sweep`] sweeps.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// Step lengths, l.
    pub steps: Vec<f64>,
    /// Pitches, rad.
    pub pitches: Vec<f64>,
    /// Arriving ankles.
    pub ankles: Vec<ArrivalAnkle>,
    /// The direction step, degrees.
    pub dphi_deg: f64,
    /// The bisection tolerance, degrees.
    pub tol_deg: f64,
    /// The heel speed, m/s (does not matter: the structural fact).
    pub speed: f64,
    /// The impulse rule's tolerance, N s.
    pub tol_impulse: f64,
}

impl SweepSpec {
    /// The default grid: 15 steps 0.2..0.9 l, pitches -0.1, 0, 0.2, 0.4 rad, both arriving
    /// ankles, 0.25 degrees, bisection to 1e-9 degrees, 1 m/s, the rule's 1e-9 N s.
    pub fn standard() -> Self {
        SweepSpec {
            steps: (0..15).map(|k| 0.2 + 0.05 * k as f64).collect(),
            pitches: vec![-0.1, 0.0, 0.2, 0.4],
            ankles: vec![ArrivalAnkle::Rigid, ArrivalAnkle::Spring],
            dphi_deg: 0.25,
            tol_deg: 1e-9,
            speed: 1.0,
            tol_impulse: 1e-9,
        }
    }
}

/// One sweep: the sectors of every (step, pitch, ankle) of `spec`, by bisection
/// ([`sectors_by_bisection`]); configurations without a pose are an error.
pub fn sweep(walker: &Walker, spec: &SweepSpec) -> Result<Vec<ConfigSectors>, HeelStrikeError> {
    let mut out = Vec::new();
    let mut ws = Workspace::new();
    for &step in &spec.steps {
        for &pitch in &spec.pitches {
            for &ankle in &spec.ankles {
                let scene = Scene::new(
                    walker,
                    Configuration { step, pitch },
                    ankle,
                    spec.speed,
                    spec.tol_impulse,
                )?;
                let sectors = sectors_by_bisection(&scene, spec.dphi_deg, spec.tol_deg, &mut ws)?;
                out.push(ConfigSectors {
                    pose: scene.pose,
                    ankle,
                    sectors,
                });
            }
        }
    }
    Ok(out)
}
