//! Impacts and releases as functions of explicit inputs (paper section 3.1, eq. 15; MODEL.md 6).
//!
//! Each function here takes the walker, a state and the rule options, and returns what happened;
//! none of them records anything: the step loop ([`crate::step`]) books the outcome (events,
//! phase entries, the energy ledger, failures). A sequence solver that imposes the phases of a
//! step calls [`resolve_impact`] with [`PostImpactSet::Imposed`] and [`crate::PhaseSystem`]
//! directly.
//!
//! # The impact rule
//! At an impact the post-impact velocities and impulses solve eq. (15),
//! `[M_q, -Phi^T; Phi, 0] [qdot^+; I_f] = [M_q qdot^-; 0]`, on the constraint set of the contacts
//! after the impact ([`biped_model::Walker::impact_solve_into`]). Under the paper's rule
//! ([`PostImpactSet::ImpulseRule`]) the unilateral constraint with the most negative normal
//! impulse (or a knee stop that would have to pull) is released and the impact solved again,
//! until no impulse is negative; if the arriving contact itself is released there was no impact
//! (a graze). The released points must not move into the ground afterwards: their normal
//! velocity into it is the outcome's `violation`.
//!
//! After every impact and release the continuous forces are checked the same way ([`settle_into`],
//! the KKT solve of eq. 11): the point with the most negative normal force is released, until
//! none is; released points must not accelerate into the ground.

use biped_model::{
    Constraint, ConstraintSet, Leg, ModelError, Point, RowId, Stabilization, Walker, Workspace,
};

use crate::config::{Arming, ArrivalAnkle, HeelStrikeKnee, HipSchedule, ImpulseRule};
use crate::hybrid::{
    contact_points, release, touch, AnkleMode, ContactKind, FootContact, FootPoint, HybridState,
    KneeState,
};
use crate::label::{PaperLabel, PhaseLabel};
use crate::metrics::energies;
use crate::phase_system::{ankle_torques, hip_torque, PadContext, ARM_MARGIN};
use crate::section::FullState;

/// A unilateral constraint that the impulse or force check may release.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unilateral {
    /// A contact point of a foot on the ground (its normal row).
    Contact(Leg, FootPoint),
    /// Leg 2's knee stop (`knee2.lock`).
    Knee,
}

impl std::fmt::Display for Unilateral {
    /// `heel1`, `toe2`, `foot1`, `knee2`: the names `simulate` prints.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unilateral::Knee => f.pad("knee2"),
            Unilateral::Contact(leg, pt) => f.pad(&pt.point(*leg).name()),
        }
    }
}

impl serde::Serialize for Unilateral {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// How the post-impact contact set is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PostImpactSet {
    /// The paper's rule: start from the given contacts and release the unilateral constraint
    /// with the most negative impulse until none is negative.
    ImpulseRule,
    /// The given contacts are the post-impact set: one solve of eq. (15), nothing released
    /// whatever the signs of the impulses (a sequence solver imposing the phases checks them).
    Imposed,
    /// MODEL.md 6b variant 6 ([`ImpulseRule::NewContact`]): only the arriving contact is
    /// checked (a negative impulse there: no impact); the persisting contacts are kept through
    /// the impulse whatever its sign, for the force check after it to release.
    NewContactOnly,
}

impl From<ImpulseRule> for PostImpactSet {
    fn from(rule: ImpulseRule) -> Self {
        match rule {
            ImpulseRule::All => PostImpactSet::ImpulseRule,
            ImpulseRule::NewContact => PostImpactSet::NewContactOnly,
        }
    }
}

/// The rule options of [`resolve_impact`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactOptions {
    /// How the post-impact set is found.
    pub post: PostImpactSet,
    /// An impulse counts as negative below `-tol_impulse`, N s.
    pub tol_impulse: f64,
    /// The contact the impact makes: if the rule releases it, there is no impact.
    pub arriving: Option<(Leg, FootPoint)>,
    /// A foot held perpendicular to its shank during the impact (a rigid arriving ankle:
    /// `sim.arrival_ankle`), if it is on the ground.
    pub rigid_ankle: Option<Leg>,
}

/// The outcome of an impact (eq. 15 and the impulse rule).
#[derive(Debug, Clone, PartialEq)]
pub struct ImpactOutcome {
    /// The hybrid state after the impact (the released contacts gone).
    pub hybrid: HybridState,
    /// `qdot^+`.
    pub qd: Vec<f64>,
    /// The impulse of each row of the post-impact constraint set, N s (N m s for joint rows).
    pub impulses: Vec<(RowId, f64)>,
    /// The unilateral constraints the rule released, in order.
    pub released: Vec<Unilateral>,
    /// The largest velocity of a released constraint into the ground (or into
    /// hyperextension), m/s or rad/s, >= 0.
    pub violation: f64,
}

/// Resolve an impact at configuration `q` with pre-impact velocity `qd` onto the contacts of
/// `h` (the contacts right after the impact, the arriving one made): eq. (15), then, under
/// [`PostImpactSet::ImpulseRule`], the paper's release rule. `Ok(None)`: the rule released the
/// arriving contact (`opts.arriving`) itself, so there was no impact.
pub fn resolve_impact(
    walker: &Walker,
    mut h: HybridState,
    q: &[f64],
    qd: &[f64],
    opts: &ImpactOptions,
    ws: &mut Workspace,
) -> Result<Option<ImpactOutcome>, ModelError> {
    let w = walker;
    let mut released = Vec::new();
    for _ in 0..8 {
        let mut set = h.constraints(w)?;
        if let Some(leg) = opts.rigid_ankle {
            if h.contact[leg.index()].on_ground() && w.coords().foot(leg).is_some() {
                let mut list = set.constraints().to_vec();
                list.push(Constraint::FootLocked(leg));
                set = ConstraintSet::new(w, &list)?;
            }
        }
        w.impact_solve_into(q, qd, &set, ws)?;
        let worst = match opts.post {
            PostImpactSet::ImpulseRule => {
                worst_unilateral(&h, &set, ws.multipliers(), opts.tol_impulse)
            }
            PostImpactSet::Imposed => None,
            PostImpactSet::NewContactOnly => opts.arriving.and_then(|(leg, pt)| {
                let r = set.row_of(RowId::Normal(pt.point(leg)))?;
                (ws.multipliers()[r] < -opts.tol_impulse).then_some(Unilateral::Contact(leg, pt))
            }),
        };
        match worst {
            Some(Unilateral::Contact(leg, pt)) if Some((leg, pt)) == opts.arriving => {
                return Ok(None);
            }
            Some(u) => {
                released.push(u);
                match u {
                    Unilateral::Knee => h.knee = KneeState::Free,
                    Unilateral::Contact(leg, pt) => {
                        let toe = w.position(Point::Toe(leg), q).unwrap_or([0.0; 2]);
                        h.contact[leg.index()] = release(h.contact[leg.index()], pt, toe);
                    }
                }
            }
            None => {
                let qd_plus = ws.solution().to_vec();
                let mut violation: f64 = 0.0;
                for u in &released {
                    violation = violation.max(release_violation(w, *u, q, qd, &qd_plus, false));
                }
                let impulses = set
                    .row_ids()
                    .iter()
                    .copied()
                    .zip(ws.multipliers().iter().copied())
                    .collect();
                return Ok(Some(ImpactOutcome {
                    hybrid: h,
                    qd: qd_plus,
                    impulses,
                    released,
                    violation,
                }));
            }
        }
    }
    Err(ModelError::SingularConstraints {
        row: "impulse rule did not settle".into(),
        value: 0.0,
    })
}

/// The unilateral constraint with the most negative normal multiplier below `-tol` (or the
/// knee stop's multiplier above `tol`: a stop that would have to pull), among those of `h` in
/// `set`, with the multipliers `lam` of `set`'s rows.
pub fn worst_unilateral(
    h: &HybridState,
    set: &ConstraintSet,
    lam: &[f64],
    tol: f64,
) -> Option<Unilateral> {
    let mut worst: Option<(Unilateral, f64)> = None;
    let mut consider = |u: Unilateral, v: f64| {
        if v < -tol && worst.is_none_or(|(_, w)| v < w) {
            worst = Some((u, v));
        }
    };
    for leg in [Leg::One, Leg::Two] {
        for &pt in contact_points(h.contact[leg.index()]) {
            if let Some(r) = set.row_of(RowId::Normal(pt.point(leg))) {
                consider(Unilateral::Contact(leg, pt), lam[r]);
            }
        }
    }
    if h.knee == KneeState::Stop {
        if let Some(r) = set.row_of(RowId::KneeLock) {
            consider(Unilateral::Knee, -lam[r]);
        }
    }
    worst.map(|(u, _)| u)
}

/// How much a released constraint moves into the ground / into hyperextension at `(q, qd)`
/// (`accel == false`: with velocity `v`; else with acceleration `v`, the convective term at
/// `qd` added); 0 if it does not.
pub fn release_violation(
    walker: &Walker,
    u: Unilateral,
    q: &[f64],
    qd: &[f64],
    v: &[f64],
    accel: bool,
) -> f64 {
    let w = walker;
    let c = w.coords();
    match u {
        Unilateral::Knee => {
            let i2s = c.theta2s.unwrap_or(c.theta2);
            (v[i2s] - v[c.theta2]).max(0.0)
        }
        Unilateral::Contact(leg, pt) => {
            let p = pt.point(leg);
            let Ok(jac) = w.jacobian(p, q) else {
                return 0.0;
            };
            let mut vn = 0.0;
            for &(i, col) in jac.columns() {
                vn += col[1] * v[i];
            }
            if accel {
                vn += w.convective(p, q, qd).map(|a| a[1]).unwrap_or(0.0);
            }
            (-vn).max(0.0)
        }
    }
}

/// The sum `kinetic + potential + knee spring` at `state`, J (NaN if it cannot be evaluated).
fn mechanical_energy(walker: &Walker, state: &FullState) -> f64 {
    let (k, p, s) = energies(walker, &state.q, &state.qd).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    k + p + s
}

/// Lock a foot that left the ground perpendicular to its shank (MODEL.md 4, item 4): its ankle
/// becomes [`AnkleMode::Locked`]. Returns the change of mechanical energy, J, if the walker has
/// that foot.
pub fn reset_foot(walker: &Walker, state: &mut FullState, leg: Leg) -> Option<f64> {
    let c = *walker.coords();
    let change = c.foot(leg).map(|f| {
        let before = mechanical_energy(walker, state);
        let s = c.shank(leg);
        let offset = walker.shank_offset(leg);
        state.q[f] = if offset != 0.0 {
            state.q[s] + offset
        } else {
            state.q[s]
        };
        state.qd[f] = state.qd[s];
        mechanical_energy(walker, state) - before
    });
    state.hybrid.ankle[leg.index()] = AnkleMode::Locked;
    change
}

/// The ankle mode of `leg` after its heel leaves the ground with the foot flat: mode 3 from
/// here (MODEL.md 4, item 3), remembering the deflection and torque at heel-off, unless the
/// mode is already heel-off or locked.
fn heel_off(walker: &Walker, leg: Leg, q: &[f64], mode: AnkleMode) -> AnkleMode {
    if matches!(mode, AnkleMode::HeelOff { .. } | AnkleMode::Locked) {
        return mode;
    }
    let a = walker.params().ankle;
    let delta = walker.ankle_deflection(leg, q).unwrap_or(0.0);
    AnkleMode::HeelOff {
        delta_off: delta,
        tau_off: mode.torque(delta, a.k_a, a.k_b),
    }
}

/// Release the unilateral constraint `u` at `state` (a contact point leaving the ground, or
/// the knee stop): the contact left, heel-off's ankle mode, and the foot reset if the foot is
/// in the air now. Returns the reset's energy change, J, if there was one.
pub fn release_unilateral(walker: &Walker, state: &mut FullState, u: Unilateral) -> Option<f64> {
    match u {
        Unilateral::Knee => {
            state.hybrid.knee = KneeState::Free;
            None
        }
        Unilateral::Contact(leg, pt) => {
            let i = leg.index();
            let old = state.hybrid.contact[i];
            let toe = walker
                .position(Point::Toe(leg), &state.q)
                .unwrap_or([f64::NAN, 0.0]);
            let new = release(old, pt, toe);
            state.hybrid.contact[i] = new;
            if matches!(old, FootContact::Flat { .. }) && pt == FootPoint::Heel {
                state.hybrid.ankle[i] = heel_off(walker, leg, &state.q, state.hybrid.ankle[i]);
            }
            if new == FootContact::Air {
                reset_foot(walker, state, leg)
            } else {
                None
            }
        }
    }
}

/// What [`settle_into`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Settled {
    /// The constraints released, in order.
    pub released: Vec<Unilateral>,
    /// The energy change of each foot reset, J, in order.
    pub foot_resets: Vec<f64>,
    /// The largest acceleration of a released constraint into the ground, if any was released.
    pub violation: Option<f64>,
}

/// The paper's force check at `state` (after an impact or a release): the KKT solve of eq. (11),
/// then the unilateral constraint with the most negative force (or a knee stop pulling) is
/// released ([`release_unilateral`]), until none is left; then how much the released ones
/// accelerate into the ground. `state` is updated in place, and `out` (cleared first) says
/// what was done, also when an error stops the check half way.
pub fn settle_into(
    walker: &Walker,
    schedule: &HipSchedule,
    state: &mut FullState,
    tol_force: f64,
    ws: &mut Workspace,
    out: &mut Settled,
) -> Result<(), ModelError> {
    settle_on_pad_into(walker, schedule, state, None, tol_force, ws, out)
}

/// [`settle_into`] with the swing heel on its pad (`pad`: its force in the KKT solve, the
/// pad phase's constraint set; MODEL.md 6b variant 5), or without (`None`: the same).
pub fn settle_on_pad_into(
    walker: &Walker,
    schedule: &HipSchedule,
    state: &mut FullState,
    pad: Option<&PadContext>,
    tol_force: f64,
    ws: &mut Workspace,
    out: &mut Settled,
) -> Result<(), ModelError> {
    let w = walker;
    out.released.clear();
    out.foot_resets.clear();
    out.violation = None;
    for _ in 0..8 {
        let h = state.hybrid;
        let hip = match pad {
            None => hip_torque(w, schedule, &h),
            Some(p) => p.hip_torque(w, schedule, &h),
        };
        let (set, tq) = match pad {
            None => (h.constraints(w)?, ankle_torques(w, &h, &state.q, hip)),
            Some(p) => (
                p.constraints(w, &h)?,
                p.torques(w, &h, &state.q, &state.qd, hip),
            ),
        };
        w.kkt_solve_into(&state.q, &state.qd, &tq, &set, Stabilization::default(), ws)?;
        match worst_unilateral(&h, &set, ws.multipliers(), tol_force) {
            Some(u) => {
                out.released.push(u);
                if let Some(e) = release_unilateral(w, state, u) {
                    out.foot_resets.push(e);
                }
            }
            None => break,
        }
    }
    if !out.released.is_empty() {
        // Complementarity: the released points must not accelerate into the ground.
        let qdd = ws.solution().to_vec();
        let mut viol: f64 = 0.0;
        for u in &out.released {
            viol = viol.max(release_violation(w, *u, &state.q, &state.qd, &qdd, true));
        }
        out.violation = Some(viol);
    }
    Ok(())
}

/// The rule options of [`touchdown`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchdownOptions {
    /// The arriving ankle during the impact (`sim.arrival_ankle`).
    pub arrival_ankle: ArrivalAnkle,
    /// The swing knee at a touchdown from the air (`sim.heel_strike_knee`).
    pub heel_strike_knee: HeelStrikeKnee,
    /// An impulse counts as negative below `-tol_impulse`, N s.
    pub tol_impulse: f64,
    /// Which contacts the impulse may release (`sim.impulse_rule`).
    pub impulse_rule: ImpulseRule,
}

/// What a touchdown of a point was.
#[derive(Debug, Clone, PartialEq)]
pub enum Touchdown {
    /// The swing foot came back to the ground not ahead of the stance ankle (the walker falling
    /// back, legs together): scuffing, not a strike. The swing foot is to be disarmed.
    Scuff,
    /// The impulse rule released the arriving contact again: a graze, no impact (MODEL.md 6).
    Graze,
    /// The swing foot struck with its knee flexed: a shank release (a failure).
    ShankRelease,
    /// An impact.
    Impact(TouchdownImpact),
}

/// An impact at a touchdown.
#[derive(Debug, Clone, PartialEq)]
pub struct TouchdownImpact {
    /// Its label (MODEL.md 6): F, G, K, L, M, or a touchdown of the point.
    pub label: PhaseLabel,
    /// The swing foot is flat (or its point is down) after it: the step ends.
    pub foot_strike: bool,
    /// The foot came from the air.
    pub from_air: bool,
    /// The kinetic energy before the impact, J.
    pub kinetic_before: f64,
    /// The impact; its hybrid state has the arriving ankle a spring (mode 1) if the foot came
    /// from the air.
    pub outcome: ImpactOutcome,
}

/// The contacts right after `pt` of `leg` touches down at `q` from `pre`, before the impulse:
/// the contact made ([`touch`], anchored on the ground under the point), the swing knee latched
/// if the swing foot arrives from the air with the knee on its stop (or, under
/// [`HeelStrikeKnee::Unilateral`], the knee on its stop or latched by C put on its unilateral
/// stop for the impulse, MODEL.md 6b variant 3), and the arriving ankle rigid or not (`arrival_ankle`, MODEL.md 6 and 6b
/// variant 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    /// The hybrid state with the new contact.
    pub hybrid: HybridState,
    /// The foot held perpendicular to its shank during the impact, if any.
    pub rigid_ankle: Option<Leg>,
    /// The swing foot arrived from the air with its knee flexed (a shank release, if the
    /// touchdown is an impact).
    pub knee_free: bool,
    /// The swing knee enters the impact on its unilateral stop (`heel_strike_knee =
    /// "unilateral"`): the impulse rule may release it (the impact flexes the knee); if the
    /// impact leaves it on its stop, [`Arrival::latch_knee`] latches it.
    pub knee_on_stop: bool,
}

impl Arrival {
    /// After the impact: a swing knee that entered it on its unilateral stop
    /// ([`Arrival::knee_on_stop`]) and was not released is latched, as under the default
    /// `latched` rule; a released one stays free. Nothing otherwise.
    pub fn latch_knee(&self, post: &mut HybridState) {
        if self.knee_on_stop && post.knee == KneeState::Stop {
            post.knee = KneeState::Latched;
        }
    }
}

/// See [`Arrival`].
pub fn arrival(
    walker: &Walker,
    pre: &HybridState,
    q: &[f64],
    leg: Leg,
    pt: FootPoint,
    arrival_ankle: ArrivalAnkle,
    heel_strike_knee: HeelStrikeKnee,
) -> Result<Arrival, ModelError> {
    let w = walker;
    let i = leg.index();
    let old = pre.contact[i];
    let at = w.position(pt.point(leg), q)?;
    let heel = w.position(Point::Heel(leg), q).unwrap_or([at[0], 0.0]);
    let from_air = old == FootContact::Air;
    let mut h = *pre;
    h.contact[i] = touch(old, pt, [at[0], 0.0], heel);
    let knees = w.coords().theta2s.is_some();
    // A touchdown with the swing knee flexed is a shank release (a failure) only if it is
    // an impact: the impulse rule may release the new contact again (a foot grazing the
    // ground), which is no impact at all (MODEL.md 6), whatever the knee does.
    let swing_arrives = leg == Leg::Two && from_air && knees;
    let knee_free = swing_arrives && h.knee == KneeState::Free;
    // The knee, latched by C or still on its stop, enters the impact latched (the default)
    // or on its unilateral stop (MODEL.md 6b variant 3).
    let knee_on_stop =
        swing_arrives && !knee_free && heel_strike_knee == HeelStrikeKnee::Unilateral;
    if knee_on_stop {
        h.knee = KneeState::Stop;
    } else if swing_arrives && h.knee == KneeState::Stop {
        h.knee = KneeState::Latched;
    }
    let other_flat = matches!(h.contact[1 - i], FootContact::Flat { .. });
    let rigid_ankle = match arrival_ankle {
        _ if !from_air => None,
        ArrivalAnkle::Rigid => Some(leg),
        ArrivalAnkle::RigidUnlessTrailingFlat if other_flat => None,
        ArrivalAnkle::RigidUnlessTrailingFlat => Some(leg),
        ArrivalAnkle::Spring => None,
    };
    Ok(Arrival {
        hybrid: h,
        rigid_ankle,
        knee_free,
        knee_on_stop,
    })
}

/// A touchdown of point `pt` of `leg` at `state` (the pre-impact state): the contact made
/// ([`touch`]), the swing knee latched if it is on its stop, the arriving ankle rigid or not
/// (`opts.arrival_ankle`), then [`resolve_impact`] under the impulse rule.
pub fn touchdown(
    walker: &Walker,
    state: &FullState,
    leg: Leg,
    pt: FootPoint,
    opts: &TouchdownOptions,
    ws: &mut Workspace,
) -> Result<Touchdown, ModelError> {
    let w = walker;
    let q = &state.q;
    let pre = state.hybrid;
    let i = leg.index();
    let old = pre.contact[i];
    let from_air = old == FootContact::Air;
    if leg == Leg::Two && from_air {
        // Armed only while the swing ankle is ahead of the stance ankle: a swing foot that
        // comes back to the ground under or behind it (the walker falling back, legs
        // together) is scuffing, not a strike.
        let ahead =
            w.position(Point::Ankle(Leg::Two), q)?[0] - w.position(Point::Ankle(Leg::One), q)?[0];
        if ahead < ARM_MARGIN * w.params().leg_length {
            return Ok(Touchdown::Scuff);
        }
    }
    let arr = arrival(
        w,
        &pre,
        q,
        leg,
        pt,
        opts.arrival_ankle,
        opts.heel_strike_knee,
    )?;
    let Arrival {
        hybrid: h,
        rigid_ankle,
        knee_free,
        ..
    } = arr;
    let kinetic_before = w.kinetic_energy(q, &state.qd)?;
    let impact = ImpactOptions {
        post: opts.impulse_rule.into(),
        tol_impulse: opts.tol_impulse,
        arriving: Some((leg, pt)),
        rigid_ankle,
    };
    let Some(mut outcome) = resolve_impact(w, h, q, &state.qd, &impact, ws)? else {
        return Ok(Touchdown::Graze);
    };
    if knee_free {
        return Ok(Touchdown::ShankRelease);
    }
    arr.latch_knee(&mut outcome.hybrid);
    let foot_strike = leg == Leg::Two
        && matches!(
            outcome.hybrid.contact[1],
            FootContact::Flat { .. } | FootContact::Point { .. }
        );
    if foot_strike
        && opts.heel_strike_knee == HeelStrikeKnee::Unilateral
        && w.coords().theta2s.is_some()
        && outcome.hybrid.knee == KneeState::Free
    {
        // A knee the heel-strike flexed and C has not latched again: the leg swap needs the
        // new stance leg rigid at its lock (on its stop or latched).
        return Ok(Touchdown::ShankRelease);
    }
    if from_air && w.coords().foot(leg).is_some() {
        // The arriving ankle was rigid for the impact; from now on it is a spring (mode 1).
        outcome.hybrid.ankle[i] = AnkleMode::Loading;
    }
    Ok(Touchdown::Impact(TouchdownImpact {
        label: impact_label(&pre, leg, pt, foot_strike),
        foot_strike,
        from_air,
        kinetic_before,
        outcome,
    }))
}

/// The state after the released constraints of an impact are let go: each contact released by
/// the rule whose foot is in the air now is reset ([`reset_foot`]); with `heel_off_modes`, a
/// flat foot (in `pre`) whose heel was released takes heel-off's ankle mode. Returns the
/// energy change of each reset, J, in order, through `resets`.
pub fn apply_released(
    walker: &Walker,
    state: &mut FullState,
    pre: &HybridState,
    released: &[Unilateral],
    heel_off_modes: bool,
    resets: &mut Vec<f64>,
) {
    for u in released {
        if let Unilateral::Contact(l, p) = *u {
            if state.hybrid.contact[l.index()] == FootContact::Air {
                if let Some(e) = reset_foot(walker, state, l) {
                    resets.push(e);
                }
            } else if heel_off_modes
                && pre.contact[l.index()].kind() == ContactKind::Flat
                && p == FootPoint::Heel
            {
                state.hybrid.ankle[l.index()] =
                    heel_off(walker, l, &state.q, state.hybrid.ankle[l.index()]);
            }
        }
    }
}

/// The leg swap at foot-strike (MODEL.md 6): leg 2 becomes the rigid stance leg, leg 1 the
/// swing leg with its knee on the stop; feet and ankle modes go with their legs. With a
/// knee-lock angle (MODEL.md 6b variant 4) both legs are bent at it: the new swing shank is at
/// the old stance thigh's angle plus the lock angle.
pub fn swap_legs(walker: &Walker, state: &mut FullState) {
    let c = *walker.coords();
    let lock = walker.params().knee.lock_angle;
    for (v, offset) in [(&mut state.q, lock), (&mut state.qd, 0.0)] {
        let (t1, t2) = (v[c.theta1], v[c.theta2]);
        v[c.theta1] = t2;
        v[c.theta2] = t1;
        if let Some(i) = c.theta2s {
            v[i] = if offset != 0.0 { t1 + offset } else { t1 };
        }
        if let (Some(a), Some(b)) = (c.theta1f, c.theta2f) {
            v.swap(a, b);
        }
    }
    let h = &mut state.hybrid;
    h.contact.swap(0, 1);
    h.ankle.swap(0, 1);
    h.knee = KneeState::Stop;
    h.armed = false;
}

/// The knee-lock impact C.
#[derive(Debug, Clone, PartialEq)]
pub struct KneeLockImpact {
    /// The kinetic energy before the impact, J.
    pub kinetic_before: f64,
    /// The impact (the knee latched).
    pub outcome: ImpactOutcome,
    /// Under [`Arming::KneeLatched`]: the swing foot is to be armed now (its ankle is already
    /// ahead of the stance ankle).
    pub arm: bool,
}

/// The knee-lock impact C at `state`: the knee latched, eq. (15) under the impulse rule `rule`
/// (under [`ImpulseRule::NewContact`] nothing is released: the latch is the new constraint and
/// it is bilateral).
pub fn knee_lock(
    walker: &Walker,
    state: &FullState,
    arming: Arming,
    tol_impulse: f64,
    rule: ImpulseRule,
    ws: &mut Workspace,
) -> Result<KneeLockImpact, ModelError> {
    let w = walker;
    let mut h = state.hybrid;
    h.knee = KneeState::Latched;
    let kinetic_before = w.kinetic_energy(&state.q, &state.qd)?;
    let opts = ImpactOptions {
        post: rule.into(),
        tol_impulse,
        arriving: None,
        rigid_ankle: None,
    };
    let outcome = resolve_impact(w, h, &state.q, &state.qd, &opts, ws)?.ok_or(
        ModelError::SingularConstraints {
            row: "knee lock".into(),
            value: 0.0,
        },
    )?;
    let mut arm = false;
    if arming == Arming::KneeLatched && !outcome.hybrid.armed {
        // Under this rule arming waits for the latch; if the ankle is already ahead, the
        // swing foot is armed now.
        let q = &state.q;
        let ahead =
            w.position(Point::Ankle(Leg::Two), q)?[0] - w.position(Point::Ankle(Leg::One), q)?[0];
        arm = ahead >= ARM_MARGIN * w.params().leg_length;
    }
    Ok(KneeLockImpact {
        kinetic_before,
        outcome,
        arm,
    })
}

/// The label of an impact (MODEL.md 6): C, F, G, K, L, M, or a descriptive one.
pub fn impact_label(pre: &HybridState, leg: Leg, pt: FootPoint, foot_strike: bool) -> PhaseLabel {
    let trailing = pre.contact[0].kind();
    let old = pre.contact[leg.index()].kind();
    if leg == Leg::Two && foot_strike && old != ContactKind::Air {
        match trailing {
            ContactKind::Flat => return PaperLabel::K.into(),
            ContactKind::Toe => return PaperLabel::L.into(),
            ContactKind::Air => return PaperLabel::M.into(),
            _ => {}
        }
    }
    if leg == Leg::Two && old == ContactKind::Air && pt == FootPoint::Heel {
        match trailing {
            ContactKind::Flat => return PaperLabel::F.into(),
            ContactKind::Toe => return PaperLabel::G.into(),
            _ => {}
        }
    }
    PhaseLabel::Touchdown(pt.point(leg))
}
