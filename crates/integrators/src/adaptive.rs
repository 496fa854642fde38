//! Machinery shared by the adaptive embedded methods ([`Dopri5`](crate::Dopri5) and
//! [`Dop853`](crate::Dop853)): tolerances, option validation, Hairer's PI step-size controller
//! and his initial step-size selection `HINIT`.

use crate::events::{check_tol, EventOptions};
use crate::state::Core;
use crate::{Error, System};

/// A tolerance: one value for all components, or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// The same value for every component.
    Scalar(f64),
    /// One value per component (length must equal the system dimension).
    PerComponent(Vec<f64>),
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl From<Vec<f64>> for Tolerance {
    fn from(v: Vec<f64>) -> Self {
        Tolerance::PerComponent(v)
    }
}

impl Tolerance {
    fn validate(&self, name: &'static str) -> Result<(), Error> {
        match self {
            Tolerance::Scalar(v) => check_tol(name, *v),
            Tolerance::PerComponent(vs) => vs.iter().try_for_each(|&v| check_tol(name, v)),
        }
    }

    fn expand_into(&self, n: usize, out: &mut Vec<f64>) -> Result<(), Error> {
        out.clear();
        match self {
            Tolerance::Scalar(v) => out.resize(n, *v),
            Tolerance::PerComponent(vs) => {
                if vs.len() != n {
                    return Err(Error::DimensionMismatch {
                        expected: n,
                        got: vs.len(),
                    });
                }
                out.extend_from_slice(vs);
            }
        }
        Ok(())
    }
}

fn bad(name: &'static str, value: f64, reason: &'static str) -> Error {
    Error::InvalidOption {
        name,
        value,
        reason,
    }
}

/// The options both adaptive methods share, borrowed from their option structs.
pub(crate) struct Common<'a> {
    pub rtol: &'a Tolerance,
    pub atol: &'a Tolerance,
    pub h_init: Option<f64>,
    pub h_min: f64,
    pub h_max: f64,
    pub max_steps: usize,
    pub safety: f64,
    pub fac_min: f64,
    pub fac_max: f64,
    pub beta: f64,
    pub fixed_step: Option<f64>,
    pub events: EventOptions,
}

impl Common<'_> {
    /// Validates every option; returns the event tolerances.
    pub(crate) fn validate(&self) -> Result<EventOptions, Error> {
        self.rtol.validate("rtol")?;
        self.atol.validate("atol")?;
        if let (Tolerance::Scalar(r), Tolerance::Scalar(a)) = (self.rtol, self.atol) {
            if *r == 0.0 && *a == 0.0 {
                return Err(Error::InvalidTolerance {
                    name: "rtol",
                    value: 0.0,
                    reason: "rtol and atol are both zero",
                });
            }
        }
        let pos = |h: f64| h.is_finite() && h > 0.0;
        for h in [self.h_init, self.fixed_step].into_iter().flatten() {
            if !pos(h) {
                return Err(Error::InvalidStepSize { h });
            }
        }
        if !(self.h_min.is_finite() && self.h_min >= 0.0) {
            return Err(Error::InvalidStepSize { h: self.h_min });
        }
        if !(self.h_max > 0.0) {
            return Err(Error::InvalidStepSize { h: self.h_max });
        }
        if self.h_min > self.h_max {
            return Err(Error::InvalidStepSize { h: self.h_min });
        }
        if self.max_steps == 0 {
            return Err(bad("max_steps", 0.0, "must be >= 1"));
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Err(bad("safety", self.safety, "must be in (0, 1]"));
        }
        if !(self.fac_min > 0.0 && self.fac_min <= 1.0) {
            return Err(bad("fac_min", self.fac_min, "must be in (0, 1]"));
        }
        if !(self.fac_max >= 1.0 && self.fac_max.is_finite()) {
            return Err(bad("fac_max", self.fac_max, "must be finite and >= 1"));
        }
        if !(self.beta >= 0.0 && self.beta <= 0.2) {
            return Err(bad("beta", self.beta, "must be in [0, 0.2]"));
        }
        self.events.validate()?;
        Ok(self.events)
    }
}

/// Per-component tolerances, expanded at `init`/`reset`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scales {
    pub atol: Vec<f64>,
    pub rtol: Vec<f64>,
}

impl Scales {
    /// Expands the tolerances to dimension `n` and rejects components with both zero.
    pub(crate) fn expand(
        &mut self,
        n: usize,
        rtol: &Tolerance,
        atol: &Tolerance,
    ) -> Result<(), Error> {
        rtol.expand_into(n, &mut self.rtol)?;
        atol.expand_into(n, &mut self.atol)?;
        if self
            .rtol
            .iter()
            .zip(&self.atol)
            .any(|(&r, &a)| r == 0.0 && a == 0.0)
        {
            return Err(Error::InvalidTolerance {
                name: "atol",
                value: 0.0,
                reason: "rtol and atol are both zero for a component",
            });
        }
        Ok(())
    }

    /// Initial step size (HNW I, Sect. II.4, "Automatic selection of the initial step size";
    /// Hairer's function `HINIT` of `DOPRI5`/`DOP853` with `IORD = order`): an explicit Euler
    /// step estimates the second derivative, and `h` is chosen so that
    /// `h^order max(|f0|, |y''|) = 0.01` (norms weighted by `atol + rtol |y0|`), at most
    /// `100` times the Euler guess and within `[h_min, h_max]`. Costs one right-hand-side
    /// evaluation; `ys` and `f1` are scratch vectors of the dimension.
    pub(crate) fn hinit<S: System + ?Sized>(
        &self,
        sys: &mut S,
        core: &mut Core,
        order: i32,
        (h_min, h_max): (f64, f64),
        ys: &mut [f64],
        f1: &mut [f64],
    ) -> f64 {
        let (t, y, f0) = (core.t, &core.y, &core.f);
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for (((&yi, &fi), &a), &r) in y.iter().zip(f0).zip(&self.atol).zip(&self.rtol) {
            let sk = a + r * yi.abs();
            dnf += (fi / sk).powi(2);
            dny += (yi / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(h_max);
        for ((ys, &yi), &fi) in ys.iter_mut().zip(y).zip(f0) {
            *ys = yi + h * fi;
        }
        sys.rhs(t + h, ys, f1);
        core.stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for ((((&f1, &fi), &yi), &a), &r) in
            f1.iter().zip(f0).zip(y).zip(&self.atol).zip(&self.rtol)
        {
            let sk = a + r * yi.abs();
            der2 += ((f1 - fi) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            let x = 0.01 / der12;
            if order == 8 {
                x.sqrt().sqrt().sqrt()
            } else {
                x.powf(1.0 / f64::from(order))
            }
        };
        let h = (100.0 * h).min(h1).min(h_max).max(h_min);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(h_max).max(h_min)
        }
    }
}

/// `ln(1e-4)`: Hairer's lower bound `1e-4` on the previous error in the PI controller.
const LN_1E_4: f64 = -9.210_340_371_976_182;

/// Hairer's step-size controller (`DOPRI5`, `DOP853`; HNW I, Sect. II.4 and, for the PI
/// (Lund) stabilization, Sect. IV.2 of volume II): with `fac11 = err^expo1`,
///
/// * accepted step (`err <= 1`): `h_new = h / clamp(fac11 / facold^β / safety, 1/fac_max,
///   1/fac_min)`, then `facold = max(err, 1e-4)` (initially `1e-4`);
/// * rejected step: `h_new = h / min(1/fac_min, fac11 / safety)`.
///
/// The transcendental work is one `powf` per step when `β = 0` (three square roots for
/// DOP853's default `expo1 = 1/8`). With
/// `β > 0` the controller keeps `ln facold` instead of `facold^β`, so that an accepted step
/// costs one `ln` and one `exp`: `fac11 / facold^β = exp(expo1 ln err - β ln facold)` (the
/// previous code took one `ln` and two `exp`). The results agree with Hairer's formulas up to
/// rounding.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Controller {
    expo1: f64,
    beta: f64,
    safety: f64,
    /// `1 / fac_min`.
    facc1: f64,
    /// `1 / fac_max`.
    facc2: f64,
    /// `ln facold`.
    ln_facold: f64,
}

impl Controller {
    /// A controller with exponent `expo1` and validated constants.
    pub(crate) fn new(expo1: f64, beta: f64, safety: f64, fac_min: f64, fac_max: f64) -> Self {
        Self {
            expo1,
            beta,
            safety,
            facc1: 1.0 / fac_min,
            facc2: 1.0 / fac_max,
            ln_facold: LN_1E_4,
        }
    }

    /// Forgets the error history (`facold = 1e-4`), at `init`/`reset`.
    pub(crate) fn reset(&mut self) {
        self.ln_facold = LN_1E_4;
    }

    /// `err^expo1`; for DOP853's `expo1 = 1/8` by three square roots (correctly rounded
    /// and faster than `powf`; the result differs from `powf` by rounding only).
    #[inline]
    fn pow_expo1(&self, err: f64) -> f64 {
        if self.expo1 == 0.125 {
            err.sqrt().sqrt().sqrt()
        } else {
            err.powf(self.expo1)
        }
    }

    /// `h / h_new` after an accepted step with error `err` in `[0, 1]`; updates `facold`.
    #[inline]
    pub(crate) fn accept(&mut self, err: f64) -> f64 {
        let fac = if self.beta == 0.0 {
            self.pow_expo1(err)
        } else {
            // err = 0 gives ln = -inf, fac = 0 (clamped below), facold = 1e-4.
            let ln_err = err.ln();
            let fac = (self.expo1 * ln_err - self.beta * self.ln_facold).exp();
            self.ln_facold = ln_err.max(LN_1E_4);
            fac
        };
        (fac / self.safety).max(self.facc2).min(self.facc1)
    }

    /// `h / h_new` after a rejected step with error `err > 1` (at most `1/fac_min`).
    #[inline]
    pub(crate) fn reject(&self, err: f64) -> f64 {
        self.facc1.min(self.pow_expo1(err) / self.safety)
    }
}

/// The controller's verdict on a finished step of error norm `err` (Hairer's DOPRI5 and
/// DOP853 share it): the next step size, after a rejection or an acceptance.
pub(crate) enum Verdict {
    /// `err > 1`: redo the step with this size.
    Reject(f64),
    /// Accepted: the next step's size.
    Accept(f64),
}

/// Judge a step of size `h` from `t` with error norm `err`: a rejection shrinks the step (not
/// below `h_min`; a step that cannot shrink further is [`Error::StepSizeTooSmall`]); an
/// acceptance grows it by the PI controller, not past `h` right after a rejection, not below
/// the proposal `h_prop` after a step shortened to hit `t_end` (`last`), within
/// `[h_min, h_max]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn judge(
    ctrl: &mut Controller,
    err: f64,
    h: f64,
    t: f64,
    h_prop: f64,
    last: bool,
    rejected_last: bool,
    (h_min, h_max): (f64, f64),
) -> Result<Verdict, Error> {
    if err > 1.0 {
        let mut h_next = h / ctrl.reject(err);
        if h_next < h_min {
            if h > h_min {
                h_next = h_min;
            } else {
                return Err(Error::StepSizeTooSmall { t, h: h_next });
            }
        }
        if 0.1 * h_next <= t.abs() * f64::EPSILON || !(t + h_next > t) {
            return Err(Error::StepSizeTooSmall { t, h: h_next });
        }
        return Ok(Verdict::Reject(h_next));
    }
    let mut h_next = h / ctrl.accept(err);
    if rejected_last {
        h_next = h_next.min(h);
    }
    if last {
        // A step shortened to hit t_end says little about the next one.
        h_next = h_next.max(h_prop);
    }
    Ok(Verdict::Accept(h_next.min(h_max).max(h_min)))
}

/// What a Dormand-Prince method does after a trial step ([`decide`]).
pub(crate) enum Trial {
    /// Redo the step with size `h`; `failure` is the non-finite error that caused the retry,
    /// reported if the retries run out.
    Retry {
        /// The new trial size.
        h: f64,
        /// Why, when the trial produced NaN or infinite values.
        failure: Option<Error>,
    },
    /// The step is accepted; the next step's size (`None` with a fixed step).
    Accept(Option<f64>),
}

/// The decision after a trial step of size `h` from `t`, shared by DOPRI5 and DOP853:
/// a trial with non-finite values (`non_finite`, the error to report) is retried with
/// `h * fac_min` while that stays at least `h_min` and advances `t` (a fixed step cannot
/// retry); otherwise the error norm `err` is [`judge`]d (adaptive steps) or the step is
/// accepted (fixed steps). Counts rejections in `stats` and keeps `rejected_last`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn decide(
    ctrl: &mut Controller,
    stats: &mut crate::Stats,
    rejected_last: &mut bool,
    non_finite: Option<Error>,
    err: f64,
    (h, t, h_prop, last): (f64, f64, f64, bool),
    fixed: bool,
    fac_min: f64,
    (h_min, h_max): (f64, f64),
) -> Result<Trial, Error> {
    if let Some(e) = non_finite {
        stats.rejected += 1;
        *rejected_last = true;
        let h_next = h * fac_min;
        if fixed || h_next < h_min || !(t + h_next > t) {
            return Err(e);
        }
        return Ok(Trial::Retry {
            h: h_next,
            failure: Some(e),
        });
    }
    if fixed {
        *rejected_last = false;
        return Ok(Trial::Accept(None));
    }
    match judge(
        ctrl,
        err,
        h,
        t,
        h_prop,
        last,
        *rejected_last,
        (h_min, h_max),
    ) {
        Err(e) => {
            stats.rejected += 1;
            Err(e)
        }
        Ok(Verdict::Reject(h_next)) => {
            stats.rejected += 1;
            *rejected_last = true;
            Ok(Trial::Retry {
                h: h_next,
                failure: None,
            })
        }
        Ok(Verdict::Accept(h_next)) => {
            *rejected_last = false;
            Ok(Trial::Accept(Some(h_next)))
        }
    }
}
