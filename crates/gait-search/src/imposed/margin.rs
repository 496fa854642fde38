//! The admissibility margin of an imposed orbit (issue 12, item 3): how far every unilateral
//! condition the imposed sequence takes for granted is from failing, the worst of them, and
//! which it is (the binding constraint).
//!
//! Along each segment, sampled at `T k / N`:
//! - the normal force of every active contact point (it must push), over `M g`;
//! - the knee stop's reaction while the knee is on its stop (it must push the shank into the
//!   stop: the negative of the `knee2.lock` multiplier), over `M g l`;
//! - the free knee's flexion (the angle `theta2 - theta2s`, the knee must not hyperextend);
//! - the height of the free end of a foot on its heel or its toe, over `l`;
//! - each leg's angle inside the fall angle (`sim.fall_angle - |theta|`, rad), where the free
//!   engine's step ends as a fall.
//!
//! A quantity that the segment's own guard brings to zero at its end (a release, a
//! touchdown, the knee lock) is divided by `min(1, (T - t)/tau)`, with the time scale
//! `tau = 0.1 sqrt(l/g)`. One let go at the segment's start is divided by a power of
//! `min(1, t/tau)`, the order in which it leaves: 1 when let go in an impulse (it leaves with
//! a velocity), 2 when let go by the force check (its force was negative: it leaves with an
//! acceleration), 3 when its own force fell smoothly through zero (the guard of a release: it
//! leaves with a jerk). The orders follow from complementarity: a normal force `F(t)` that
//! falls through zero linearly, `F ~ -F' t`, leaves behind a free point whose normal
//! acceleration is continuous at the release and so grows from zero like `t`: its height grows
//! like `t^3`; a force found negative (the force check) means a nonzero acceleration at once
//! (`t^2`); an impulse, a nonzero velocity (`t`). So a margin does not vanish merely because the sequence says the
//! quantity vanishes there: near that end it is the rate at which the quantity crosses, and
//! its sign says whether it crosses in the stated direction.
//!
//! A foot in the air may scuff (MODEL.md 6): the free engine lets the swing foot pass under
//! the ground before it is armed, when it was under the ground at arming, and after a
//! touchdown that the impulse rule released again (a graze), and it gives a trailing foot in
//! the air no touchdown at all. So the heights of a foot in the air are not margins; its
//! deepest scuff is reported, and counts against [`MarginOptions::scuff_depth`] if one is
//! given. Whether a touchdown holds is the sign of that impact's impulse.

//! At each impact: the normal impulse of every unilateral contact of the post-impact set
//! (and of a knee left on its stop), over `M sqrt(g l)` (`M sqrt(g l) l`); the velocity
//! with which each constraint let go in the impulse leaves (away from the ground, or into
//! flexion), over `sqrt(g l)`; and, since the paper's rule lets a constraint go only if its
//! impulse pulls in the solve that still holds it, the negative of that impulse, in the
//! sequence's order of release (the first in the solve with all of them held, the next with
//! the first let go, ...), over `M sqrt(g l)`. For a single release the last two say the
//! same: the dropped row's velocity is `-I_r / (A^-1)_rr` (`A = Phi M^-1 Phi^T` of the set
//! that holds it, `(A^-1)_rr > 0`). For two or more they do not, and neither checks that the
//! rule would release them in that order (it lets go the most negative first): a positive
//! margin there is confirmed by the free engine's step.
//!
//! With a heel pad (MODEL.md 6b variant 5, a pad phase in the sequence): at the pad contact,
//! the swing heel's impulse in the rigid heel-strike the pad replaces (the free engine puts
//! the heel on its pad only where it pushes; else the touchdown is a graze), over
//! `M sqrt(g l)`; during the pad phase, the heel's depth in its pad over `l` (it must stay
//! loaded until it settles) and the height of the swing toe. The hand-over to the rigid contact
//! releases nothing by impulse (it resolves only the velocity left when the heel settled, at
//! most the pad's `settle_speed`): what it lets go, the force check after it does, so its
//! conditions are the next segment's forces, not impulses.
//!
//! The minimum is located on the samples and refined by a parabola through the smallest and
//! its neighbours.

use std::fmt;

use biped_model::{Leg, ModelError, Point, RowId, Walker};
use contact_phases::hybrid::contact_points;
use contact_phases::impact::Unilateral;
use contact_phases::sequence::{ImpactKind, Released, Transition};
use contact_phases::{ContactKind, FootPoint, FullState, ImpulseRule, KneeState, PhaseLabel};

use super::{ImposedError, ImposedWalker, Trace};
use crate::shooting::Orbit;

/// Options of [`ImposedWalker::margins`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginOptions {
    /// Samples per segment.
    pub samples: usize,
    /// How deep a foot in the air may scuff, m (infinite: any depth, as the free engine
    /// allows it and reports it).
    pub scuff_depth: f64,
}

impl Default for MarginOptions {
    fn default() -> Self {
        MarginOptions {
            samples: 64,
            scuff_depth: f64::INFINITY,
        }
    }
}

/// A condition of the margin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// The normal force of a contact point.
    Force(Point),
    /// The knee stop's reaction.
    KneeReaction,
    /// The free knee's flexion.
    KneeFlexion,
    /// The height of a point not in contact.
    Height(Point),
    /// A foot in the air's scuff depth, within the allowed depth.
    Scuff(Point),
    /// The normal impulse of a contact point.
    Impulse(Point),
    /// The knee stop's impulse.
    KneeImpulse,
    /// The velocity with which a constraint let go in an impulse leaves.
    Separation(Point),
    /// The velocity with which the knee let go in an impulse flexes.
    KneeSeparation,
    /// The impulse of a contact point let go in an impact, in the solve that still holds it
    /// (the paper's rule lets it go only if it pulls there).
    ReleaseImpulse(Point),
    /// The knee stop's impulse in the solve that still holds it, when an impact lets it go.
    KneeReleaseImpulse,
    /// How deep the swing heel is in its pad during a pad phase (it must stay loaded until
    /// it settles; back at 0 it has left the pad).
    PadDepth(Point),
    /// How far a leg's angle is inside the fall angle (`sim.fall_angle`), rad: the free
    /// engine ends the step as a fall where it leaves `[-fall_angle, fall_angle]`.
    LegAngle(Leg),
}

impl fmt::Display for Quantity {
    /// `heel1 force`, `knee2 reaction`, `toe2 height`, `heel2 impulse`, ...
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Quantity::Force(p) => write!(f, "{} force", p.name()),
            Quantity::KneeReaction => write!(f, "knee2 reaction"),
            Quantity::KneeFlexion => write!(f, "knee2 flexion"),
            Quantity::Height(p) => write!(f, "{} height", p.name()),
            Quantity::Scuff(p) => write!(f, "{} scuff", p.name()),
            Quantity::Impulse(p) => write!(f, "{} impulse", p.name()),
            Quantity::KneeImpulse => write!(f, "knee2 impulse"),
            Quantity::Separation(p) => write!(f, "{} separation", p.name()),
            Quantity::KneeSeparation => write!(f, "knee2 separation"),
            Quantity::ReleaseImpulse(p) => write!(f, "{} release impulse", p.name()),
            Quantity::KneeReleaseImpulse => write!(f, "knee2 release impulse"),
            Quantity::PadDepth(p) => write!(f, "{} pad depth", p.name()),
            Quantity::LegAngle(leg) => write!(f, "leg{} angle", leg.number()),
        }
    }
}

/// The worst value of one condition in one segment or impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginEntry {
    /// The segment (for an impact: the segment it ends).
    pub segment: usize,
    /// The label of the segment or the impact.
    pub label: PhaseLabel,
    /// The condition.
    pub quantity: Quantity,
    /// Its worst (smallest) scaled value: negative where it fails.
    pub value: f64,
    /// Time since the step's start where it is worst, s.
    pub t: f64,
}

impl fmt::Display for MarginEntry {
    /// `F: heel1 impulse`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.label, self.quantity)
    }
}

/// The admissibility margin of an orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct Margins {
    /// The smallest scaled value: positive when every condition holds.
    pub margin: f64,
    /// The condition where it is smallest.
    pub binding: MarginEntry,
    /// The worst value of every condition in every segment and impact, in order.
    pub entries: Vec<MarginEntry>,
    /// The deepest scuff of a foot in the air, m (0 if none scuffs).
    pub scuff_depth: f64,
}

/// How a quantity is normalised at a segment's ends: the power of `t/tau` (0 to 3) and
/// whether it is divided by `(T - t)/tau`.
#[derive(Debug, Clone, Copy, Default)]
struct Ends {
    start: i32,
    end: bool,
}

impl Ends {
    /// The divisor at time `t` of a segment of duration `tt`, time scale `tau`.
    fn factor(&self, t: f64, tt: f64, tau: f64) -> f64 {
        let mut f = (t / tau).min(1.0).powi(self.start);
        if self.end {
            f *= ((tt - t) / tau).min(1.0);
        }
        f
    }
    /// Whether sample `k` of `0..=n` is used.
    fn uses(&self, k: usize, n: usize) -> bool {
        !(self.start > 0 && k == 0 || self.end && k == n)
    }
}

/// The minimum of uniformly spaced samples `(t, v)`, refined by a parabola.
fn located_min(vals: &[(f64, f64)]) -> Option<(f64, f64)> {
    let (k, &(t, v)) = vals
        .iter()
        .enumerate()
        .filter(|(_, (_, v))| v.is_finite())
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    if k == 0 || k + 1 >= vals.len() {
        return Some((t, v));
    }
    let (t0, v0) = vals[k - 1];
    let (t2, v2) = vals[k + 1];
    let curv = v0 - 2.0 * v + v2;
    let convex = curv > 0.0 && v0.is_finite() && v2.is_finite();
    if !convex {
        return Some((t, v));
    }
    let shift = 0.5 * (v0 - v2) / curv; // in units of the spacing
    let h = 0.5 * (t2 - t0);
    Some((t + shift * h, v - 0.125 * (v2 - v0) * (v2 - v0) / curv))
}

/// The signed normal velocity of point `p` (positive: away from the ground).
fn normal_velocity(w: &Walker, p: Point, s: &FullState) -> Result<f64, ModelError> {
    let jac = w.jacobian(p, &s.q)?;
    Ok(jac.columns().iter().map(|&(i, col)| col[1] * s.qd[i]).sum())
}

impl ImposedWalker {
    /// The admissibility margin of `orbit` (see the module docs).
    pub fn margins(&self, orbit: &Orbit, opts: &MarginOptions) -> Result<Margins, ImposedError> {
        let simc = self.sim_at(&orbit.p)?;
        let w = simc.walker();
        let prm = w.params();
        let (m, g, l) = (prm.total_mass, prm.gravity, prm.leg_length);
        let n = opts.samples.max(2);
        let schedule = self.schedule(&orbit.p);
        let fall = simc.phase_options().fall_angle;
        let segs = self.spec.segments.len();
        let mut entries = Vec::new();
        let mut scuff: f64 = 0.0;
        let mut t0 = 0.0;
        let tau = 0.1 * (l / g).sqrt();
        let new_contact = self.simulator().config().sim.impulse_rule == ImpulseRule::NewContact;
        for i in 0..segs {
            let mut trace = Trace::default();
            self.shot(
                i,
                &orbit.x[i],
                orbit.t[i],
                &orbit.p,
                true,
                Some((&mut trace, n)),
            )?;
            let seg = self.spec.segments[i];
            let tt = orbit.t[i];
            // What the segment's guard brings to zero at its end.
            let mut end_q: Vec<Quantity> = Vec::new();
            match &self.spec.transitions[i] {
                Transition::Release(set) => {
                    for r in set {
                        end_q.push(match *r {
                            Released::Point(leg, pt) => Quantity::Force(pt.point(leg)),
                            Released::Knee => Quantity::KneeReaction,
                        });
                    }
                }
                // A pad phase ends when the heel has settled: nothing falls to zero.
                Transition::Impact(_) if self.spec.on_pad(i) => {}
                Transition::Impact(imp) => end_q.push(match imp.kind {
                    ImpactKind::KneeLock => Quantity::KneeFlexion,
                    ImpactKind::Touchdown { leg, point } => Quantity::Height(point.point(leg)),
                }),
                Transition::PadContact => end_q.push(Quantity::Height(Point::Heel(Leg::Two))),
            }
            // What was let go at its start, and how.
            // What was let go at its start, and the order in which it leaves.
            let start_set: Vec<(Released, i32)> = if i == 0 {
                self.spec.start_released.iter().map(|r| (*r, 2)).collect()
            } else {
                match &self.spec.transitions[i - 1] {
                    Transition::Release(set) => set
                        .iter()
                        .enumerate()
                        .map(|(k, r)| (*r, if k == 0 { 3 } else { 2 }))
                        .collect(),
                    // Let go in the impulse (order 1), or under the new-contact rule and at a
                    // pad's hand-over by the force check right after it (order 2).
                    Transition::Impact(imp) => {
                        let order = if new_contact || self.spec.on_pad(i - 1) {
                            2
                        } else {
                            1
                        };
                        imp.released.iter().map(|r| (*r, order)).collect()
                    }
                    Transition::PadContact => Vec::new(),
                }
            };
            let pad = self.spec.on_pad(i);
            let heel2 = Point::Heel(Leg::Two);
            // The heel enters its pad with a velocity: its depth grows like t.
            let pad_start = pad.then_some((Quantity::PadDepth(heel2), 1));
            let start_q: Vec<(Quantity, i32)> = start_set
                .iter()
                .map(|&(r, order)| {
                    let q = match r {
                        Released::Point(leg, pt) => Quantity::Height(pt.point(leg)),
                        Released::Knee => Quantity::KneeFlexion,
                    };
                    (q, order)
                })
                .chain(pad_start)
                .collect();
            let ends = |q: Quantity| Ends {
                start: start_q
                    .iter()
                    .find(|(k, _)| *k == q)
                    .map_or(0, |(_, order)| *order),
                end: end_q.contains(&q),
            };
            // Sampled conditions.
            let mut series: Vec<(Quantity, Vec<(f64, f64)>)> = Vec::new();
            let mut push =
                |q: Quantity, t: f64, v: f64| match series.iter_mut().find(|(k, _)| *k == q) {
                    Some((_, vals)) => vals.push((t, v)),
                    None => series.push((q, vec![(t, v)])),
                };
            let ns = trace.samples.len() - 1;
            for (k, (t, st)) in trace.samples.iter().enumerate() {
                let mut sys = self.system(&simc, i, &st.hybrid, &schedule)?;
                let y: Vec<f64> = st.q.iter().chain(&st.qd).copied().collect();
                sys.solve_at(&y)?;
                let lam = sys.multipliers().to_vec();
                let set = sys.constraints();
                let mut record = |q: Quantity, raw: f64| {
                    let e = ends(q);
                    if e.uses(k, ns) {
                        push(q, t0 + t, raw / e.factor(*t, tt, tau));
                    }
                };
                for leg in [Leg::One, Leg::Two] {
                    for &pt in contact_points(st.hybrid.contact[leg.index()]) {
                        let p = pt.point(leg);
                        if let Some(r) = set.row_of(RowId::Normal(p)) {
                            record(Quantity::Force(p), lam[r] / (m * g));
                        }
                    }
                }
                let c = w.coords();
                for leg in [Leg::One, Leg::Two] {
                    record(Quantity::LegAngle(leg), fall - st.q[c.thigh(leg)].abs());
                }
                if let Some(i2s) = c.theta2s {
                    match st.hybrid.knee {
                        KneeState::Stop => {
                            if let Some(r) = set.row_of(RowId::KneeLock) {
                                record(Quantity::KneeReaction, -lam[r] / (m * g * l));
                            }
                        }
                        KneeState::Free => {
                            let lock = w.params().knee.lock_angle;
                            // lock - kappa, as theta2 - (theta2s - lock) (exactly the
                            // straight knee's theta2 - theta2s when the lock angle is 0).
                            record(Quantity::KneeFlexion, st.q[c.theta2] - (st.q[i2s] - lock))
                        }
                        KneeState::Latched => {}
                    }
                }
                // Free foot points.
                for leg in [Leg::One, Leg::Two] {
                    let contact = seg.shape.contacts[leg.index()];
                    let free: &[FootPoint] = match (contact, c.foot(leg).is_some()) {
                        (ContactKind::Air, true) => &[FootPoint::Heel, FootPoint::Toe],
                        (ContactKind::Air, false) => &[FootPoint::Point],
                        (ContactKind::Heel, _) => &[FootPoint::Toe],
                        (ContactKind::Toe, _) => &[FootPoint::Heel],
                        _ => &[],
                    };
                    for &pt in free {
                        let p = pt.point(leg);
                        let h = w.position(p, &st.q)?[1];
                        if pad && p == heel2 {
                            record(Quantity::PadDepth(p), -h / l);
                        } else if pad && leg == Leg::Two {
                            // On its pad the heel holds the foot: its toe must stay up.
                            record(Quantity::Height(p), h / l);
                        } else if contact == ContactKind::Air {
                            scuff = scuff.max(-h);
                            if opts.scuff_depth.is_finite() {
                                record(Quantity::Scuff(p), (h + opts.scuff_depth) / l);
                            }
                        } else {
                            record(Quantity::Height(p), h / l);
                        }
                    }
                }
            }
            for (q, vals) in series {
                if let Some((t, v)) = located_min(&vals) {
                    entries.push(MarginEntry {
                        segment: i,
                        label: seg.label,
                        quantity: q,
                        value: v,
                        t,
                    });
                }
            }
            // A pad contact: the rigid heel-strike it replaces must not be a graze.
            if let (Transition::PadContact, Some(v)) =
                (&self.spec.transitions[i], trace.pad_impulse)
            {
                let ps = (g * l).sqrt();
                entries.push(MarginEntry {
                    segment: i,
                    label: self.spec.segments[(i + 1) % segs].label,
                    quantity: Quantity::Impulse(heel2),
                    value: v / (m * ps),
                    t: t0 + tt,
                });
            }
            // The impact at the end (not a pad's hand-over: it releases nothing by impulse,
            // and the force check after it is the next segment's forces).
            if let (Transition::Impact(imp), Some(traced), false) = (
                &self.spec.transitions[i],
                &trace.impact,
                self.spec.on_pad(i),
            ) {
                let (impulses, post, released) = (&traced.impulses, &traced.post, &traced.released);
                let at = t0 + tt;
                let mut imp_entry = |q: Quantity, v: f64| {
                    entries.push(MarginEntry {
                        segment: i,
                        label: imp.label,
                        quantity: q,
                        value: v,
                        t: at,
                    })
                };
                let ps = (g * l).sqrt();
                // Under the new-contact rule only the arriving contact's sign counts (none at
                // a knee lock).
                let arriving = match imp.kind {
                    ImpactKind::Touchdown { leg, point } => Some(point.point(leg)),
                    ImpactKind::KneeLock => None,
                };
                for leg in [Leg::One, Leg::Two] {
                    for &pt in contact_points(post.hybrid.contact[leg.index()]) {
                        let p = pt.point(leg);
                        if new_contact && arriving != Some(p) {
                            continue;
                        }
                        if let Some((_, v)) = impulses.iter().find(|(r, _)| *r == RowId::Normal(p))
                        {
                            imp_entry(Quantity::Impulse(p), v / (m * ps));
                        }
                    }
                }
                if post.hybrid.knee == KneeState::Stop
                    && w.coords().theta2s.is_some()
                    && !new_contact
                {
                    if let Some((_, v)) = impulses.iter().find(|(r, _)| *r == RowId::KneeLock) {
                        imp_entry(Quantity::KneeImpulse, -v / (m * ps * l));
                    }
                }
                for &(u, v) in &traced.held {
                    match u {
                        Unilateral::Contact(leg, pt) => {
                            imp_entry(Quantity::ReleaseImpulse(pt.point(leg)), -v / (m * ps))
                        }
                        Unilateral::Knee => {
                            imp_entry(Quantity::KneeReleaseImpulse, -v / (m * ps * l))
                        }
                    }
                }
                for u in released {
                    match *u {
                        Unilateral::Contact(leg, pt) => {
                            let p = pt.point(leg);
                            imp_entry(Quantity::Separation(p), normal_velocity(w, p, post)? / ps);
                        }
                        Unilateral::Knee => {
                            let c = w.coords();
                            let i2s = c.theta2s.unwrap_or(c.theta2);
                            imp_entry(
                                Quantity::KneeSeparation,
                                (post.qd[c.theta2] - post.qd[i2s]) / (g / l).sqrt(),
                            );
                        }
                    }
                }
            }
            t0 += tt;
        }
        let binding = *entries
            .iter()
            .min_by(|a, b| a.value.total_cmp(&b.value))
            .ok_or(ImposedError::Guess {
                reason: "the orbit has no unilateral condition to check",
            })?;
        Ok(Margins {
            margin: binding.value,
            binding,
            entries,
            scuff_depth: scuff,
        })
    }
}
