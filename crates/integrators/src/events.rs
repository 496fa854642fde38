//! Event tolerances and the bracketing root finder used to locate guard crossings.

use crate::Error;

/// Upper bound on root-finder iterations. With the bisection safeguard the bracket at least
/// halves every two iterations, so 300 iterations shrink any bracket by `2^-150`, far below the
/// resolution of `f64`; the cap only guarantees termination for pathological guards.
const MAX_ITER: usize = 300;

/// Event time tolerances, shared by all methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventTol {
    /// Relative time tolerance.
    pub rel: f64,
    /// Absolute time tolerance.
    pub abs: f64,
    /// Restart window in units of the time tolerance.
    pub restart_factor: f64,
    /// Interior points of each accepted step at which the guards are also evaluated.
    pub samples: usize,
}

impl EventTol {
    pub(crate) const DEFAULT: EventTol = EventTol {
        rel: 1e-13,
        abs: 1e-13,
        restart_factor: 100.0,
        samples: 0,
    };

    /// Largest accepted `event_samples`.
    pub(crate) const MAX_SAMPLES: usize = 1000;

    /// Validated tolerances.
    pub(crate) fn new(
        rel: f64,
        abs: f64,
        restart_factor: f64,
        samples: usize,
    ) -> Result<Self, Error> {
        check_tol("event_tol_rel", rel)?;
        check_tol("event_tol_abs", abs)?;
        if !(restart_factor.is_finite() && restart_factor >= 0.0) {
            return Err(Error::InvalidOption {
                name: "event_restart_factor",
                value: restart_factor,
                reason: "must be finite and >= 0",
            });
        }
        if samples > Self::MAX_SAMPLES {
            return Err(Error::InvalidOption {
                name: "event_samples",
                value: samples as f64,
                reason: "must be <= 1000",
            });
        }
        Ok(Self {
            rel,
            abs,
            restart_factor,
            samples,
        })
    }

    /// Time tolerance at `t`: `max(abs, rel * |t|)` (defaults: `1e-13 * max(1, |t|)`).
    pub(crate) fn tol(&self, t: f64) -> f64 {
        self.abs.max(self.rel * t.abs())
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
