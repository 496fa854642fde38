//! First guesses for the imposed-sequence solver: from one step of the free engine, from an
//! orbit of another sequence aligned segment by segment, and the forward pass that makes a
//! rough guess continuous.

use biped_model::{Leg, RowId};
use contact_phases::impact::release_unilateral;
use contact_phases::phase_system::ARM_MARGIN;
use contact_phases::sequence::{ImpactKind, Released, SequenceSpec, Transition};
use contact_phases::{AnkleMode, ContactKind, EventKind, FullState, PaperLabel};

use super::{GuidedStop, ImposedError, ImposedWalker};
use crate::shooting::{Orbit, Segments};

/// The guided flow's scan step in a pad phase, s.
pub const PAD_SCAN_STEP: f64 = 1e-4;
/// The guided flow's longest pad phase, s.
pub const PAD_SCAN_HORIZON: f64 = 0.25;

impl ImposedWalker {
    /// Make `orbit` continuous by shooting forward: each segment's start state (after the
    /// first) becomes the state the previous segment's shot leads to, the ankle plan with it.
    /// Only the last transition (periodicity) and the guards are left unsatisfied: a guess in
    /// the manner of single shooting, from a rough multiple-shooting one.
    pub fn forward(&mut self, orbit: &mut Orbit) -> Result<(), ImposedError> {
        let dim = self.dim(0);
        for i in 0..self.spec.segments.len() - 1 {
            let end = self.shot(i, &orbit.x[i], orbit.t[i], &orbit.p, true, None)?;
            self.plan[i + 1] = end.next.hybrid.ankle;
            let mut x = vec![0.0; dim];
            self.coords(&end.next, &mut x);
            orbit.x[i + 1] = x;
        }
        Ok(())
    }

    /// A guess for this sequence from an orbit of another sequence of the same walker
    /// (`reference`, `orbit`): each segment starts from the state of a reference segment
    /// with the most similar contacts and knee, in order (an alignment by dynamic
    /// programming, the reference segments' order kept); a reference segment's duration is
    /// shared by the segments aligned to it, or added to the one before when none is; then
    /// [`ImposedWalker::forward`] makes it continuous. The free torques are `orbit`'s where
    /// the labels agree, else the configuration's.
    pub fn guess_from_reference(
        &mut self,
        reference: &SequenceSpec,
        orbit: &Orbit,
        reference_free: &[PaperLabel],
    ) -> Result<Orbit, ImposedError> {
        let (ns, nr) = (self.spec.segments.len(), reference.segments.len());
        let score = |j: usize, r: usize| -> i64 {
            let a = self.spec.segments[j].shape;
            let b = reference.segments[r].shape;
            let mut v = 0;
            for k in 0..2 {
                v += match (a.contacts[k], b.contacts[k]) {
                    (x, y) if x == y => 3,
                    (ContactKind::Air, _) | (_, ContactKind::Air) => 0,
                    _ => 1,
                };
            }
            v + i64::from(a.knee == b.knee)
        };
        // dp[j][r]: the best score of segments 0..=j with segment j on reference r.
        let mut dp = vec![vec![i64::MIN; nr]; ns];
        let mut from = vec![vec![0usize; nr]; ns];
        for (r, d) in dp[0].iter_mut().enumerate() {
            *d = score(0, r) - r as i64; // prefer starting early
        }
        for j in 1..ns {
            let mut best = (i64::MIN, 0usize);
            for r in 0..nr {
                if dp[j - 1][r] > best.0 {
                    best = (dp[j - 1][r], r);
                }
                dp[j][r] = best.0.saturating_add(score(j, r));
                from[j][r] = best.1;
            }
        }
        let mut r = (0..nr)
            .max_by_key(|&r| (dp[ns - 1][r], std::cmp::Reverse(r)))
            .unwrap_or(0);
        let mut map = vec![0usize; ns];
        for j in (0..ns).rev() {
            map[j] = r;
            r = from[j][r];
        }
        let mut t = vec![0.0; ns];
        for (rr, tr) in orbit.t.iter().enumerate().take(nr) {
            let on: Vec<usize> = (0..ns).filter(|&j| map[j] == rr).collect();
            if on.is_empty() {
                let j = (0..ns).rev().find(|&j| map[j] < rr).unwrap_or(0);
                t[j] += tr;
            } else {
                for &j in &on {
                    t[j] += tr / on.len() as f64;
                }
            }
        }
        let cfg = self.sim.config().hip_torque;
        let mut p: Vec<f64> = self
            .free
            .iter()
            .map(|l| {
                reference_free
                    .iter()
                    .position(|m| m == l)
                    .map_or(cfg.torque(Some(l.letter())), |k| orbit.p[k])
            })
            .collect();
        for path in &self.free_paths {
            p.push(crate::params::get(self.sim.config(), path)?);
        }
        let mut guess = Orbit {
            x: map.iter().map(|&r| orbit.x[r].clone()).collect(),
            t: t.iter().map(|v| v.max(1e-6)).collect(),
            p,
        };
        if self.flat() {
            // The section's modes as the free engine leaves them: the new stance foot in mode
            // 1; the new swing foot locked in the air, in mode 3 on its toe or heel (its
            // memory in x), in mode 2 if still flat.
            let swing = match self.spec.start.contacts[1] {
                ContactKind::Air => AnkleMode::Locked,
                ContactKind::Flat => AnkleMode::Stiff,
                _ => AnkleMode::HeelOff {
                    delta_off: 0.0,
                    tau_off: 0.0,
                },
            };
            self.plan[0] = [AnkleMode::Loading, swing];
        }
        self.forward(&mut guess)?;
        Ok(guess)
    }

    /// A guess for the solver from one step of the free engine from `start` (a section state
    /// of this walker): the segments' durations from the times of the step's events, their
    /// start states by shooting the imposed segments in order from `start`, and the free
    /// torques from the configuration.
    pub fn guess_from_step(&mut self, start: &FullState) -> Result<Orbit, ImposedError> {
        let (record, _) = self.sim.step(start).map_err(|_| ImposedError::Guess {
            reason: "the start state was refused",
        })?;
        if record.failure.is_some() {
            return Err(ImposedError::Guess {
                reason: "the step failed",
            });
        }
        let times: Vec<f64> = record
            .events
            .iter()
            .filter(|e| {
                e.kind.changes_constraints()
                    || matches!(e.kind, EventKind::PadContact(_)) && self.spec.has_pad()
            })
            .map(|e| e.t)
            .collect();
        let skip = usize::from(!self.spec.start_released.is_empty());
        let times = times.get(skip..).unwrap_or(&[]);
        if times.len() != self.spec.segments.len() {
            return Err(ImposedError::Guess {
                reason: "its events are not the sequence's transitions",
            });
        }
        let mut t_prev = 0.0;
        let durations: Vec<f64> = times
            .iter()
            .map(|&t| {
                let d = t - t_prev;
                t_prev = t;
                d.max(1e-9)
            })
            .collect();
        let p: Vec<f64> = {
            let s = &self.sim.config().hip_torque;
            let mut p: Vec<f64> = self
                .free
                .iter()
                .map(|l| s.torque(Some(l.letter())))
                .collect();
            for path in &self.free_paths {
                p.push(crate::params::get(self.sim.config(), path)?);
            }
            p
        };
        let dim = self.dim(0);
        let mut x0 = vec![0.0; dim];
        let mut st = start.clone();
        for r in &self.spec.start_released {
            release_unilateral(self.walker(), &mut st, (*r).into());
        }
        self.plan[0] = st.hybrid.ankle;
        self.coords(&st, &mut x0);
        let mut orbit = Orbit {
            x: vec![x0; self.spec.segments.len()],
            t: durations,
            p,
        };
        self.forward(&mut orbit)?;
        Ok(orbit)
    }

    /// A guess by the imposed sequence's own event-driven flow (a guided simulation): from
    /// `start` (a state of segment `first`'s shape, projected onto its constraints; the flow
    /// goes round the cycle from there and back to it), each
    /// segment runs until its transition's guard (the force of the released point, the height
    /// of the arriving point, the knee angle) first changes sign, located by bisection to
    /// `1e-12` s; the transition is then applied as imposed, whatever the signs the free
    /// engine's rules would see. Only periodicity is left unsatisfied: the distance between
    /// the state the last transition leads to and the start is returned with the orbit.
    /// Durations are searched in steps of `dt` up to `t_max` per segment (a pad phase's in
    /// steps of at most [`PAD_SCAN_STEP`] up to at most [`PAD_SCAN_HORIZON`]).
    pub fn guided(
        &mut self,
        start: &FullState,
        first: usize,
        p: &[f64],
        dt: f64,
        t_max: f64,
    ) -> Result<(Orbit, f64), ImposedError> {
        let no = |reason: &'static str| ImposedError::Guess { reason };
        if !(dt > 0.0 && t_max > dt) {
            return Err(no("guided flow: dt must be positive and under t_max"));
        }
        let dim = self.dim(0);
        let segs = self.spec.segments.len();
        if first >= segs {
            return Err(no("guided flow: no such first segment"));
        }
        self.plan[first] = start.hybrid.ankle;
        let mut x = vec![0.0; dim];
        self.coords(start, &mut x);
        {
            let w = self.walker();
            let mut s0 = self.state(w, first, &x)?;
            self.project(w, first, &mut s0, &mut biped_model::Workspace::new())?;
            self.coords(&s0, &mut x);
        }
        let mut orbit = Orbit {
            x: vec![x.clone(); segs],
            t: vec![0.0; segs],
            p: p.to_vec(),
        };
        let mut next = vec![0.0; dim];
        for k in 0..segs {
            let i = (first + k) % segs;
            let xi = orbit.x[i].clone();
            // The direction of the crossing: a contact force or a height falls through zero;
            // the knee angle and the knee stop's multiplier (the negative of its reaction)
            // rise through it (the shot's guards).
            let rising = match &self.spec.transitions[i] {
                Transition::Impact(imp) => imp.kind == ImpactKind::KneeLock,
                Transition::Release(set) => set.first() == Some(&Released::Knee),
                Transition::PadContact => false,
            };
            // A swing foot arriving from the air strikes only once armed (its ankle ahead of
            // the stance ankle, MODEL.md 6) and coming down (`descend`): before that, passing
            // under the ground is scuffing.
            let swing_touchdown = match &self.spec.transitions[i] {
                Transition::Impact(imp) => {
                    matches!(imp.kind, ImpactKind::Touchdown { leg: Leg::Two, .. })
                }
                Transition::PadContact => true,
                Transition::Release(_) => false,
            } && self.spec.segments[i].shape.contacts[1] == ContactKind::Air;
            let arm = ARM_MARGIN * self.walker().params().leg_length;
            let before = |(g, ahead): (f64, f64)| -> bool {
                if rising {
                    g < 0.0
                } else {
                    g > 0.0 && (!swing_touchdown || ahead >= arm)
                }
            };
            let guard = |t: f64| self.shot(i, &xi, t, p, true, None).map(|e| e.guard);
            // The arriving point of a touchdown: a crossing where its impulse would pull is a
            // graze, no impact (MODEL.md 6); the scan goes on past it.
            let arriving = match &self.spec.transitions[i] {
                Transition::Impact(imp) => match imp.kind {
                    ImpactKind::Touchdown { leg, point } => Some(point.point(leg)),
                    ImpactKind::KneeLock => None,
                },
                Transition::Release(_) | Transition::PadContact => None,
            };
            // A pad contact where the rigid heel-strike's impulse would pull is a graze too:
            // the free engine puts the heel on its pad only where it pushes.
            let pad_contact = matches!(self.spec.transitions[i], Transition::PadContact);
            let grazes = |t: f64| -> bool {
                if arriving.is_none() && !pad_contact {
                    return false;
                }
                let mut tr = super::Trace::default();
                if self.shot(i, &xi, t, p, true, Some((&mut tr, 2))).is_err() {
                    return false;
                }
                if pad_contact {
                    return tr.pad_impulse.is_some_and(|v| v < 0.0);
                }
                let Some(pt) = arriving else { return false };
                tr.impact.is_some_and(|imp| {
                    imp.impulses
                        .iter()
                        .any(|(r, v)| *r == RowId::Normal(pt) && *v < 0.0)
                })
            };
            let failed = ImposedError::Guided {
                segment: i,
                label: self.spec.segments[i].label,
                reason: GuidedStop::ShotFailed,
            };
            // One sampled flow over `t_max` (shorter if the flow fails on the way), scanned
            // for the first crossing in the guard's direction.
            // A pad phase ends where the heel's speed dips under the settling speed, a dip
            // of well under a millisecond (MODEL.md 6b variant 5): it is scanned finer, over
            // a shorter horizon.
            let (dt, t_max) = if self.spec.on_pad(i) {
                (dt.min(PAD_SCAN_STEP), t_max.min(PAD_SCAN_HORIZON))
            } else {
                (dt, t_max)
            };
            let mut horizon = t_max;
            let samples = loop {
                let n = ((horizon / dt).ceil() as usize).max(2);
                match self.guard_samples(i, &xi, horizon, p, n) {
                    Ok(v) => break v,
                    Err(_) if horizon > 4.0 * dt => horizon *= 0.5,
                    Err(_) => return Err(failed),
                }
            };
            let mut found = None;
            let mut armed = false;
            let mut ks = 1;
            while ks < samples.len() {
                let (t0, g0, a0) = samples[ks - 1];
                let (t1, g1, _) = samples[ks];
                ks += 1;
                if !(g0.is_finite() && g1.is_finite()) {
                    break;
                }
                if before((g0, a0)) {
                    armed = true;
                }
                let crossed = armed && if rising { g1 >= 0.0 } else { g1 <= 0.0 };
                if !crossed {
                    continue;
                }
                // Regula falsi (Illinois) on the bracket, to 1e-12 s.
                let (mut a, mut b, mut ga, mut gb) = (t0, t1, g0, g1);
                let mut side = 0;
                for _ in 0..100 {
                    if b - a <= 1e-12 {
                        break;
                    }
                    let mut m = (a * gb - b * ga) / (gb - ga);
                    if !(m > a && m < b) {
                        m = 0.5 * (a + b);
                    }
                    let gm = guard(m).map_err(|_| failed.clone())?;
                    if (gm < 0.0) == (ga < 0.0) {
                        a = m;
                        ga = gm;
                        if side == -1 {
                            gb *= 0.5;
                        }
                        side = -1;
                    } else {
                        b = m;
                        gb = gm;
                        if side == 1 {
                            ga *= 0.5;
                        }
                        side = 1;
                    }
                    if gm == 0.0 {
                        a = m;
                        b = m;
                    }
                }
                if grazes(b) {
                    armed = false;
                    continue;
                }
                found = Some(b);
                break;
            }
            let Some(b) = found else {
                return Err(ImposedError::Guided {
                    segment: i,
                    label: self.spec.segments[i].label,
                    reason: GuidedStop::NoCrossing,
                });
            };
            orbit.t[i] = b;
            let end = self.shot(i, &xi, b, p, true, None)?;
            self.coords(&end.next, &mut next);
            if k + 1 < segs {
                let j = (i + 1) % segs;
                self.plan[j] = end.next.hybrid.ankle;
                orbit.x[j] = next.clone();
            }
        }
        let n = 2 * self.walker().dof();
        let gap = next[..n]
            .iter()
            .zip(&orbit.x[first][..n])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        Ok((orbit, gap))
    }
}
