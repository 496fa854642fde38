//! First guesses for the imposed-sequence solver: from one step of the free engine, from an
//! orbit of another sequence aligned segment by segment, and the forward pass that makes a
//! rough guess continuous.

use contact_phases::impact::release_unilateral;
use contact_phases::sequence::SequenceSpec;
use contact_phases::{AnkleMode, ContactKind, FullState, PaperLabel};

use super::{unilateral, ImposedError, ImposedWalker};
use crate::shooting::{Orbit, Segments};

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
            .filter(|e| e.kind.changes_constraints())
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
            release_unilateral(self.walker(), &mut st, unilateral(*r));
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
}
