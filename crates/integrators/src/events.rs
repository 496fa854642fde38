//! Event tolerances and the bracketing root finder used to locate guard crossings.

use crate::state::{check_guards, Core};
use crate::{Error, Event, System};

/// Upper bound on root-finder iterations. With the bisection safeguard the bracket at least
/// halves every two iterations, so 300 iterations shrink any bracket by `2^-150`, far below the
/// resolution of `f64`; the cap only guarantees termination for pathological guards.
const MAX_ITER: usize = 300;

/// Event options, shared by every method ([`Rk4Options::events`](crate::Rk4Options::events),
/// [`Dopri5Options::events`](crate::Dopri5Options::events),
/// [`Dop853Options::events`](crate::Dop853Options::events), [`SolverOptions::events`](crate::SolverOptions::events)):
/// how precisely a guard crossing is located, the restart window, and interior guard samples
/// (crate docs, "Event semantics" and "Restarts").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOptions {
    /// Relative event time tolerance (default `1e-13`).
    pub tol_rel: f64,
    /// Absolute event time tolerance (default `1e-13`); the tolerance at `t` is
    /// `max(tol_abs, tol_rel * |t|)`, i.e. `1e-13 * max(1, |t|)` by default.
    pub tol_abs: f64,
    /// Length of the restart window in units of the event time tolerance (default `100`).
    pub restart_factor: f64,
    /// Interior points of each accepted step at which the guards are also evaluated, on the
    /// step's dense output (default `0`: guard signs are compared at the step ends only, as
    /// in Hairer's codes). With `k > 0` a guard that crosses zero and comes back within one
    /// step (two crossings, equal signs at both ends) is still located, provided the samples
    /// split the step finely enough to see it; the first admitted crossing of each guard in
    /// the step is the one located. Costs `k` guard evaluations per step (and, for DOP853
    /// without `dense_output`, the three extra stages of the interpolant). At most 1000.
    pub samples: usize,
}

impl Default for EventOptions {
    fn default() -> Self {
        Self {
            tol_rel: 1e-13,
            tol_abs: 1e-13,
            restart_factor: 100.0,
            samples: 0,
        }
    }
}

impl EventOptions {
    /// Largest accepted [`EventOptions::samples`].
    pub const MAX_SAMPLES: usize = 1000;

    /// Checks every field: tolerances finite and `>= 0`, the restart factor finite and
    /// `>= 0`, at most [`EventOptions::MAX_SAMPLES`] samples. The error names the option
    /// (`event_tol_rel`, `event_tol_abs`, `event_restart_factor`, `event_samples`).
    pub fn validate(&self) -> Result<(), Error> {
        check_tol("event_tol_rel", self.tol_rel)?;
        check_tol("event_tol_abs", self.tol_abs)?;
        if !(self.restart_factor.is_finite() && self.restart_factor >= 0.0) {
            return Err(Error::InvalidOption {
                name: "event_restart_factor",
                value: self.restart_factor,
                reason: "must be finite and >= 0",
            });
        }
        if self.samples > Self::MAX_SAMPLES {
            return Err(Error::InvalidOption {
                name: "event_samples",
                value: self.samples as f64,
                reason: "must be <= 1000",
            });
        }
        Ok(())
    }

    /// Time tolerance at `t`: `max(tol_abs, tol_rel * |t|)` (defaults: `1e-13 * max(1, |t|)`).
    pub(crate) fn tol(&self, t: f64) -> f64 {
        self.tol_abs.max(self.tol_rel * t.abs())
    }

    /// Length of the restart window after `init`/`reset` at `t`.
    pub(crate) fn window(&self, t: f64) -> f64 {
        self.restart_factor * self.tol(t)
    }
}

/// Validates a tolerance: finite and non-negative.
pub(crate) fn check_tol(name: &'static str, value: f64) -> Result<(), Error> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidTolerance {
            name,
            value,
            reason: "must be finite and non-negative",
        })
    }
}

/// Sign of a guard value as -1, 0, +1 (0 only for an exact zero).
pub(crate) fn sgn(g: f64) -> i8 {
    if g > 0.0 {
        1
    } else if g < 0.0 {
        -1
    } else {
        0
    }
}

/// Locates a crossing of `phi` in `[a, b]`, where `phi(a) = fa > 0 >= fb = phi(b)`.
///
/// Anderson–Björck regula falsi with a bisection safeguard: the bracket `[a, b]` always keeps
/// `phi(a) > 0 >= phi(b)`; whenever an iteration fails to halve it the next one bisects (so it
/// at least halves every two iterations) and trial points stay strictly inside, so the loop
/// terminates. Returns the
/// **right** end `b` once `b - a <= tol` (or a point where `phi` is exactly zero), i.e. a time
/// at which the guard has already crossed. If `fa <= 0` the crossing is at `a` itself.
pub(crate) fn find_crossing<F>(
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    tol: f64,
    mut phi: F,
) -> Result<f64, Error>
where
    F: FnMut(f64) -> Result<f64, Error>,
{
    // NaN-safe: anything but a strictly positive left value means "already crossed at a".
    if fa.is_nan() || fa <= 0.0 {
        return Ok(a);
    }
    if fb.is_nan() || fb > 0.0 || b <= a {
        return Ok(b);
    }
    let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
    // +1: the last iteration replaced `a`; -1: it replaced `b`; 0: none yet.
    let mut side = 0i8;
    let mut bisect = false;
    for _ in 0..MAX_ITER {
        let width = b - a;
        let tol_eff = tol
            .max(4.0 * f64::EPSILON * a.abs().max(b.abs()))
            .max(f64::MIN_POSITIVE);
        if width <= tol_eff {
            break;
        }
        let mid = a + 0.5 * width;
        let mut t = if bisect {
            mid
        } else {
            // Secant through (a, fa) and (b, fb); fa - fb >= fa > 0.
            a + fa * (width / (fa - fb))
        };
        // Trial points stay this far inside the bracket. Small against `tol`, so that when the
        // secant lands (almost) on the root the next trial ends the search just past it: the
        // returned right end is typically within `tol/64` of the crossing, not `tol/2`.
        let margin = (tol_eff / 64.0).max(2.0 * f64::EPSILON * a.abs().max(b.abs()));
        t = t.max(a + margin).min(b - margin);
        if !(t > a && t < b) {
            t = mid;
            if !(t > a && t < b) {
                break; // a and b are adjacent floats
            }
        }
        let ft = phi(t)?;
        if ft == 0.0 {
            return Ok(t);
        }
        if ft > 0.0 {
            if side == 1 {
                // `b` retained twice: Anderson–Björck scaling of fb.
                let m = 1.0 - ft / fa;
                fb *= if m > 0.0 { m } else { 0.5 };
            }
            a = t;
            fa = ft;
            side = 1;
        } else {
            if side == -1 {
                let m = 1.0 - ft / fb;
                fa *= if m > 0.0 { m } else { 0.5 };
            }
            b = t;
            fb = ft;
            side = -1;
        }
        bisect = !bisect && (b - a) > 0.5 * width;
    }
    Ok(b)
}

impl Core {
    /// Checks the guards over the last accepted step `[t_prev, t]`, queues the events found
    /// and, for a terminal one, moves the state to it.
    pub fn detect_events<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error> {
        let m = self.guards.len();
        if m == 0 {
            return Ok(());
        }
        let t0 = self.t_prev;
        let t1 = self.t;
        sys.eval_guards(t1, &self.y, &mut self.g_new);
        self.stats.guard_evals += 1;
        check_guards(&self.g_new, t1)?;

        // Left end of the bracket: the step start, or the end of the restart window.
        let tl = if t0 >= self.restart_until {
            self.g_left.copy_from_slice(&self.g_cur);
            t0
        } else if self.restart_until < t1 {
            let tp = self.restart_until;
            self.complete_dense(sys)?;
            self.dense.eval(tp, &self.y, &self.f, &mut self.y_tmp);
            sys.eval_guards(tp, &self.y_tmp, &mut self.g_left);
            self.stats.guard_evals += 1;
            check_guards(&self.g_left, tp)?;
            for (s, &g) in self.sign.iter_mut().zip(&self.g_left) {
                *s = sgn(g);
            }
            tp
        } else {
            // The whole step lies inside the restart window: no events, signs from t1.
            for (s, &g) in self.sign.iter_mut().zip(&self.g_new) {
                *s = sgn(g);
            }
            std::mem::swap(&mut self.g_cur, &mut self.g_new);
            return Ok(());
        };

        self.sign_old.copy_from_slice(&self.sign);
        self.cands.clear();
        for (i, ((guard, s), &g1)) in self
            .guards
            .iter()
            .zip(self.sign.iter_mut())
            .zip(&self.g_new)
            .enumerate()
        {
            let s0 = *s;
            if s0 == 0 {
                // Pending since a restart: the first nonzero value sets the sign.
                *s = sgn(g1);
                continue;
            }
            let crossed = if s0 > 0 { g1 <= 0.0 } else { g1 >= 0.0 };
            if !crossed {
                continue;
            }
            *s = if g1 == 0.0 { -s0 } else { sgn(g1) };
            if guard.direction.admits(s0 < 0) {
                self.cands.push(Cand {
                    guard: i,
                    t: t1,
                    ta: tl,
                    ga: self.g_left.get(i).copied().unwrap_or(0.0),
                    tb: t1,
                    gb: g1,
                    sign: s0,
                });
            }
        }
        if self.ev.samples > 0 {
            // Interior samples: the first admitted crossing of each sampled guard, in its
            // sub-bracket (unsampled guards keep their step-end bracket).
            let guards = &self.guards;
            self.cands
                .retain(|c| guards.get(c.guard).is_some_and(|g| !g.sampled));
            self.complete_dense(sys)?;
            self.scan_sign.copy_from_slice(&self.sign_old);
            for (s, g) in self.scan_sign.iter_mut().zip(&self.guards) {
                if !g.sampled {
                    *s = DONE;
                }
            }
            self.g_sa.copy_from_slice(&self.g_left);
            let k = self.ev.samples;
            let mut ta = tl;
            for j in 1..=k + 1 {
                let tb = if j == k + 1 {
                    self.g_sb.copy_from_slice(&self.g_new);
                    t1
                } else {
                    let tj = tl + (t1 - tl) * (j as f64 / (k + 1) as f64);
                    self.dense.eval(tj, &self.y, &self.f, &mut self.y_tmp);
                    self.g_sb.fill(0.0);
                    sys.eval_sampled_guards(tj, &self.y_tmp, &mut self.g_sb);
                    self.stats.guard_evals += 1;
                    check_guards(&self.g_sb, tj)?;
                    tj
                };
                for (i, (guard, s)) in self
                    .guards
                    .iter()
                    .zip(self.scan_sign.iter_mut())
                    .enumerate()
                {
                    let (s0, gb) = (*s, self.g_sb.get(i).copied().unwrap_or(0.0));
                    if s0 == DONE {
                        continue;
                    }
                    if s0 == 0 {
                        *s = sgn(gb);
                        continue;
                    }
                    if !(if s0 > 0 { gb <= 0.0 } else { gb >= 0.0 }) {
                        continue;
                    }
                    if guard.direction.admits(s0 < 0) {
                        self.cands.push(Cand {
                            guard: i,
                            t: tb,
                            ta,
                            ga: self.g_sa.get(i).copied().unwrap_or(0.0),
                            tb,
                            gb,
                            sign: s0,
                        });
                        *s = DONE; // one crossing per guard and step
                    } else {
                        *s = if gb == 0.0 { -s0 } else { sgn(gb) };
                    }
                }
                std::mem::swap(&mut self.g_sa, &mut self.g_sb);
                ta = tb;
            }
        }
        if self.cands.is_empty() {
            std::mem::swap(&mut self.g_cur, &mut self.g_new);
            return Ok(());
        }

        // Crossings to locate: the interpolant is needed from here on.
        self.complete_dense(sys)?;
        let tol = self.ev.tol(t1);
        for c in self.cands.iter_mut() {
            let i = c.guard;
            let s = f64::from(c.sign);
            // Only guard `i` is read: a sampled one needs no more than the sampled evaluation
            // (a position guard located without the contact forces' linear solve).
            let sampled = self.guards.get(i).is_some_and(|g| g.sampled);
            let (dense, y, f, y_tmp, g_tmp, stats) = (
                &self.dense,
                &self.y,
                &self.f,
                &mut self.y_tmp,
                &mut self.g_tmp,
                &mut self.stats,
            );
            c.t = find_crossing(c.ta, s * c.ga, c.tb, s * c.gb, tol, |t| {
                dense.eval(t, y, f, y_tmp);
                if sampled {
                    sys.eval_sampled_guards(t, y_tmp, g_tmp);
                } else {
                    sys.eval_guards(t, y_tmp, g_tmp);
                }
                stats.guard_evals += 1;
                match g_tmp.get(i) {
                    Some(&g) if g.is_finite() => Ok(s * g),
                    _ => Err(Error::NonFiniteGuard { t, guard: i }),
                }
            })?;
        }

        // Earliest terminal crossing; ties within `tol` go to the lowest index.
        let mut term: Option<(usize, f64)> = None;
        for c in &self.cands {
            let terminal = self.guards.get(c.guard).is_some_and(|g| g.terminal);
            if terminal && term.is_none_or(|(_, tb)| c.t < tb - tol) {
                term = Some((c.guard, c.t));
            }
        }
        // Non-terminal crossings up to the terminal one (within `tol`), in (time, index) order.
        let limit = term.map_or(f64::INFINITY, |(_, tt)| tt + tol);
        let guards = &self.guards;
        let sign_term =
            term.and_then(|(ie, _)| self.cands.iter().find(|c| c.guard == ie).map(|c| c.sign));
        self.cands
            .retain(|c| !guards.get(c.guard).is_some_and(|g| g.terminal) && c.t <= limit);
        self.cands
            .sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.guard.cmp(&b.guard)));
        for c in &self.cands {
            let mut ye = vec![0.0; self.n];
            self.dense.eval(c.t, &self.y, &self.f, &mut ye);
            self.pending.push_back(Event {
                t: c.t,
                y: ye,
                guard: c.guard,
                terminal: false,
            });
            self.stats.events += 1;
        }

        let Some((ie, te)) = term else {
            std::mem::swap(&mut self.g_cur, &mut self.g_new);
            return Ok(());
        };
        // Terminal: move the state to the event.
        let mut ye = vec![0.0; self.n];
        self.dense.eval(te, &self.y, &self.f, &mut ye);
        self.dense.detach(&self.y, &self.f);
        self.y.copy_from_slice(&ye);
        self.t = te;
        self.dense.t1 = te;
        self.f_valid = false;
        sys.eval_guards(te, &self.y, &mut self.g_cur);
        self.stats.guard_evals += 1;
        check_guards(&self.g_cur, te)?;
        for (k, ((s, &s_old), &g)) in self
            .sign
            .iter_mut()
            .zip(&self.sign_old)
            .zip(&self.g_cur)
            .enumerate()
        {
            // A reported guard has just crossed: its sign is the opposite of its bracket's.
            let reported = if k == ie {
                sign_term
            } else {
                self.cands.iter().find(|c| c.guard == k).map(|c| c.sign)
            };
            *s = if let Some(sb) = reported {
                -sb
            } else if g != 0.0 {
                sgn(g)
            } else {
                s_old
            };
        }
        self.pending.push_back(Event {
            t: te,
            y: ye,
            guard: ie,
            terminal: true,
        });
        self.stats.events += 1;
        Ok(())
    }
}

/// Marks a guard whose crossing in the current step is already bracketed (interior scan).
const DONE: i8 = 2;

/// A guard crossing in the step being checked: its bracket `[ta, tb]` (guard values `ga`,
/// `gb`; `sign` is the guard's sign at `ta`), then its located time `t`.
#[derive(Debug, Clone, Copy)]
pub struct Cand {
    /// Guard index.
    pub guard: usize,
    /// Located time (the right end of the bracket until located).
    pub t: f64,
    /// Left end of the bracket.
    pub ta: f64,
    /// Guard value at `ta`.
    pub ga: f64,
    /// Right end of the bracket.
    pub tb: f64,
    /// Guard value at `tb`.
    pub gb: f64,
    /// Sign of the guard at `ta` (nonzero).
    pub sign: i8,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solve(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> (f64, usize) {
        let mut n = 0;
        let r = find_crossing(a, f(a), b, f(b), tol, |t| {
            n += 1;
            Ok(f(t))
        })
        .unwrap();
        (r, n)
    }

    #[test]
    fn locates_smooth_root_from_the_right() {
        let root = 1.0;
        let c1 = 1.0_f64.cos();
        let (r, n) = solve(|t| t.cos() - c1, 0.0, 3.0, 1e-13);
        assert!(
            r >= root - 1e-15 && r - root <= 1e-13,
            "r = {r}, root = {root}"
        );
        assert!(n < 20, "{n} iterations");
    }

    #[test]
    fn terminates_on_step_function_and_flat_guards() {
        // Discontinuous: bisection safeguard must take over.
        let (r, n) = solve(|t| if t < 0.3 { 1.0 } else { -1.0 }, 0.0, 1.0, 1e-12);
        assert!((r - 0.3).abs() <= 1e-12 && r >= 0.3);
        assert!(n < 120, "{n}");
        // Very flat near the root (multiplicity 5).
        let (r, n) = solve(|t| -(t - 0.7).powi(5), 0.0, 1.0, 1e-13);
        assert!((r - 0.7).abs() < 1e-2, "{r}");
        assert!(n < 300, "{n}");
    }

    #[test]
    fn degenerate_brackets() {
        assert_eq!(
            find_crossing(0.0, 0.0, 1.0, -1.0, 1e-9, |_| Ok(1.0)),
            Ok(0.0)
        );
        assert_eq!(
            find_crossing(0.0, 1.0, 1.0, 0.0, 1e-9, |_| Ok(1.0)),
            Ok(1.0)
        );
        assert_eq!(
            find_crossing(0.0, f64::NAN, 1.0, -1.0, 1e-9, |_| Ok(1.0)),
            Ok(0.0)
        );
        // Error from phi propagates.
        let e = find_crossing(0.0, 1.0, 1.0, -1.0, 1e-9, |t| {
            Err(Error::NonFiniteGuard { t, guard: 3 })
        });
        assert!(matches!(e, Err(Error::NonFiniteGuard { guard: 3, .. })));
    }
}
