//! The adaptive Dormand–Prince 5(4) method with dense output.

use crate::adaptive::{decide, Common, Controller, Scales, Tolerance, Trial};
use crate::dense::DenseKind;
use crate::events::EventOptions;
use crate::state::{all_finite, Core, Scheme};
use crate::tableau::{DP5_A2, DP5_A3, DP5_A4, DP5_A5, DP5_A6, DP5_B, DP5_C, DP5_E};
use crate::{Error, System};

/// Options of [`Dopri5`]. Defaults are those of Hairer's `DOPRI5` code unless noted.
///
/// **Fixed-step mode**: `fixed_step: Some(h)` disables error control and step-size selection:
/// every step has length `h` (the last one shrunk to end at `t_end`, or stretched by at most a
/// relative `1e-9`); `rtol`, `atol`, `h_init`, `h_min`, `h_max` and the controller constants are
/// then unused. This is how the convergence order of the 5th-order formula is measured.
///
/// **Missed crossings**: by default guards are compared at step ends only, so a guard that
/// changes sign twice within one step is not seen. Where this matters, set
/// [`EventOptions::samples`] (guards also checked at interior points of each step, on its dense
/// output) or bound the step with `h_max` (e.g. below half the shortest expected time between
/// zeros of a guard).
#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance (default `1e-6`).
    pub rtol: Tolerance,
    /// Absolute tolerance (default `1e-9`).
    pub atol: Tolerance,
    /// First step size; `None` (default) selects it by Hairer's `HINIT` (HNW I, Sect. II.4).
    pub h_init: Option<f64>,
    /// Smallest step size allowed (default `0`; the resolution of `t` always applies).
    pub h_min: f64,
    /// Largest step size (default `f64::INFINITY`).
    pub h_max: f64,
    /// Maximum step attempts (accepted and rejected) in one `step`/`integrate` call
    /// (default `100_000`).
    pub max_steps: usize,
    /// Safety factor of the controller (default `0.9`), in `(0, 1]`.
    pub safety: f64,
    /// Smallest step-size ratio `h_new/h` (default `0.2`), in `(0, 1]`.
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (default `10`), `>= 1`.
    pub fac_max: f64,
    /// PI (Lund) stabilization exponent `β` (default `0.04`), in `[0, 0.2]`;
    /// `expo1 = 0.2 - 0.75 β`.
    pub beta: f64,
    /// Fixed step size (disables adaptivity), default `None`.
    pub fixed_step: Option<f64>,
    /// Event location: time tolerances, restart window, interior guard samples.
    pub events: EventOptions,
}

impl Default for Dopri5Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-9),
            h_init: None,
            h_min: 0.0,
            h_max: f64::INFINITY,
            max_steps: 100_000,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
            fixed_step: None,
            events: EventOptions::default(),
        }
    }
}

/// Dormand–Prince 5(4) with FSAL, PI step-size control and 4th-order dense output
/// (Dormand & Prince 1980; HNW I, Table 5.2 p. 178; the tableau is in [`crate::tableau`]).
///
/// A step costs 6 right-hand-side evaluations (the last stage is the first of the next step).
/// The error of a step is the RMS norm
/// `err = sqrt(1/n Σ (e_i / (atol_i + rtol_i max(|y_i|, |y1_i|)))²)` of the difference `e`
/// between the 5th- and 4th-order solutions; the step is accepted if `err <= 1`, and the next
/// step size is `h / clamp(err^expo1 / err_old^β / safety, 1/fac_max, 1/fac_min)` (Hairer's
/// `DOPRI5`; after a rejection the step is not increased). A step that produces NaN or
/// infinite values is rejected and retried with `h * fac_min`; if that is impossible the
/// solver fails with [`Error::NonFiniteDerivative`] or [`Error::NonFiniteState`].
#[derive(Debug, Clone)]
pub struct Dopri5 {
    opts: Dopri5Options,
    core: Core,
    /// Stages `k2..k7` (`k1` is the core's `f`).
    k: [Vec<f64>; 6],
    ys: Vec<f64>,
    y1: Vec<f64>,
    scales: Scales,
    ctrl: Controller,
    h: f64,
    rejected_last: bool,
}

impl Dopri5 {
    /// A solver with validated options.
    pub fn new(opts: Dopri5Options) -> Result<Self, Error> {
        let ev = Common {
            rtol: &opts.rtol,
            atol: &opts.atol,
            h_init: opts.h_init,
            h_min: opts.h_min,
            h_max: opts.h_max,
            max_steps: opts.max_steps,
            safety: opts.safety,
            fac_min: opts.fac_min,
            fac_max: opts.fac_max,
            beta: opts.beta,
            fixed_step: opts.fixed_step,
            events: opts.events,
        }
        .validate()?;
        // DOPRI5: expo1 = 1/5 - 0.75 beta.
        let ctrl = Controller::new(
            0.2 - opts.beta * 0.75,
            opts.beta,
            opts.safety,
            opts.fac_min,
            opts.fac_max,
        );
        Ok(Self {
            opts,
            core: Core::new(ev),
            k: Default::default(),
            ys: Vec::new(),
            y1: Vec::new(),
            scales: Scales::default(),
            ctrl,
            h: 0.0,
            rejected_last: false,
        })
    }

    /// Shorthand: default options with scalar `rtol` and `atol`.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Result<Self, Error> {
        Self::new(Dopri5Options {
            rtol: Tolerance::Scalar(rtol),
            atol: Tolerance::Scalar(atol),
            ..Dopri5Options::default()
        })
    }

    /// The options in use.
    pub fn options(&self) -> &Dopri5Options {
        &self.opts
    }
}

impl Scheme for Dopri5 {
    fn core(&self) -> &Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    fn prepare<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error> {
        let n = self.core.n;
        self.scales.expand(n, &self.opts.rtol, &self.opts.atol)?;
        for v in self.k.iter_mut().chain([&mut self.ys, &mut self.y1]) {
            v.clear();
            v.resize(n, 0.0);
        }
        self.core.dense.size(n, 8);
        self.ctrl.reset();
        self.rejected_last = false;
        self.h = match (self.opts.fixed_step, self.opts.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h.min(self.opts.h_max).max(self.opts.h_min),
            (None, None) => {
                let [k2, ..] = &mut self.k;
                let bounds = (self.opts.h_min, self.opts.h_max);
                self.scales
                    .hinit(sys, &mut self.core, 5, bounds, &mut self.ys, k2)
            }
        };
        Ok(())
    }

    fn advance<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        used: &mut usize,
        max: usize,
    ) -> Result<(), Error> {
        let n = self.core.n;
        let c = &mut self.core;
        let t = c.t;
        if !c.f_valid {
            sys.rhs(t, &c.y, &mut c.f);
            c.stats.rhs_evals += 1;
            if !all_finite(&c.f) {
                return Err(Error::NonFiniteDerivative { t });
            }
            c.f_valid = true;
        }
        let o = &self.opts;
        let fixed = o.fixed_step;
        let [a21] = DP5_A2;
        let [a31, a32] = DP5_A3;
        let [a41, a42, a43] = DP5_A4;
        let [a51, a52, a53, a54] = DP5_A5;
        let [a61, a62, a63, a64, a65] = DP5_A6;
        let [b1, _, b3, b4, b5, b6, _] = DP5_B;
        let [e1, _, e3, e4, e5, e6, e7] = DP5_E;
        let [_, c2, c3, c4, c5, _, _] = DP5_C;
        // Diagnosis of the last non-finite attempt, reported if the step cannot shrink.
        let mut failure: Option<Error> = None;
        loop {
            if *used >= max {
                return Err(Error::TooManySteps { t, steps: *used });
            }
            let h_prop = match fixed {
                Some(hf) => hf,
                None => self.h.min(o.h_max),
            };
            let rem = t_end - t;
            let last = match fixed {
                Some(_) => rem <= h_prop * (1.0 + 1e-9),
                None => 1.01 * h_prop >= rem,
            };
            let (h, t_new) = if last {
                (rem, t_end)
            } else {
                (h_prop, t + h_prop)
            };
            if !(t_new > t) {
                return Err(failure.unwrap_or(Error::StepSizeTooSmall { t, h }));
            }
            *used += 1;

            // All slices have length exactly n (sized by `prepare`): the zipped loops below
            // compile without bounds checks.
            let y = &c.y[..n];
            let k1 = &c.f[..n];
            let [k2, k3, k4, k5, k6, k7] = &mut self.k;
            let (k2, k3, k4) = (&mut k2[..n], &mut k3[..n], &mut k4[..n]);
            let (k5, k6, k7) = (&mut k5[..n], &mut k6[..n], &mut k7[..n]);
            let ys = &mut self.ys[..n];
            let y1 = &mut self.y1[..n];
            // Coefficients pre-multiplied by h (one multiply less per element and stage).
            let (ha21, ha31, ha32) = (h * a21, h * a31, h * a32);
            let (ha41, ha42, ha43) = (h * a41, h * a42, h * a43);
            let (ha51, ha52, ha53, ha54) = (h * a51, h * a52, h * a53, h * a54);
            let (ha61, ha62, ha63, ha64, ha65) = (h * a61, h * a62, h * a63, h * a64, h * a65);
            let (hb1, hb3, hb4, hb5, hb6) = (h * b1, h * b3, h * b4, h * b5, h * b6);
            for ((s, &y), &k1) in ys.iter_mut().zip(y).zip(k1) {
                *s = y + ha21 * k1;
            }
            sys.rhs(t + c2 * h, ys, k2);
            for (((s, &y), &k1), &k2) in ys.iter_mut().zip(y).zip(k1).zip(&*k2) {
                *s = y + ha31 * k1 + ha32 * k2;
            }
            sys.rhs(t + c3 * h, ys, k3);
            for ((((s, &y), &k1), &k2), &k3) in ys.iter_mut().zip(y).zip(k1).zip(&*k2).zip(&*k3) {
                *s = y + ha41 * k1 + ha42 * k2 + ha43 * k3;
            }
            sys.rhs(t + c4 * h, ys, k4);
            for (((((s, &y), &k1), &k2), &k3), &k4) in
                ys.iter_mut().zip(y).zip(k1).zip(&*k2).zip(&*k3).zip(&*k4)
            {
                *s = y + ha51 * k1 + ha52 * k2 + ha53 * k3 + ha54 * k4;
            }
            sys.rhs(t + c5 * h, ys, k5);
            for ((((((s, &y), &k1), &k2), &k3), &k4), &k5) in ys
                .iter_mut()
                .zip(y)
                .zip(k1)
                .zip(&*k2)
                .zip(&*k3)
                .zip(&*k4)
                .zip(&*k5)
            {
                *s = y + ha61 * k1 + ha62 * k2 + ha63 * k3 + ha64 * k4 + ha65 * k5;
            }
            sys.rhs(t_new, ys, k6);
            for ((((((y1, &y), &k1), &k3), &k4), &k5), &k6) in y1
                .iter_mut()
                .zip(y)
                .zip(k1)
                .zip(&*k3)
                .zip(&*k4)
                .zip(&*k5)
                .zip(&*k6)
            {
                *y1 = y + hb1 * k1 + hb3 * k3 + hb4 * k4 + hb5 * k5 + hb6 * k6;
            }
            sys.rhs(t_new, y1, k7);
            c.stats.rhs_evals += 6;

            // Error norm (also detects non-finite values: NaN propagates into `err`).
            let mut finite = true;
            let err = if fixed.is_some() {
                finite = all_finite(y1) && all_finite(k7);
                0.0
            } else {
                let mut sum = 0.0;
                let (atol, rtol) = (&self.scales.atol[..n], &self.scales.rtol[..n]);
                let stages = k1.iter().zip(&*k3).zip(&*k4).zip(&*k5).zip(&*k6).zip(&*k7);
                let vals = y.iter().zip(&*y1).zip(atol).zip(rtol);
                for ((((((&k1, &k3), &k4), &k5), &k6), &k7), (((&y, &y1), &a), &r)) in
                    stages.zip(vals)
                {
                    finite &= y1.is_finite();
                    let sk = a + r * y.abs().max(y1.abs());
                    let ei = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
                    let q = if sk > 0.0 {
                        ei / sk
                    } else if ei == 0.0 {
                        0.0
                    } else {
                        f64::INFINITY
                    };
                    sum += q * q;
                }
                if n == 0 {
                    0.0
                } else {
                    (sum / n as f64).sqrt()
                }
            };
            let non_finite = if !finite || err.is_nan() {
                let stages_ok = [&*k2, &*k3, &*k4, &*k5, &*k6, &*k7]
                    .iter()
                    .all(|k| all_finite(k));
                let e = if stages_ok {
                    Error::NonFiniteState { t: t_new }
                } else {
                    Error::NonFiniteDerivative { t }
                };
                Some(e)
            } else {
                None
            };
            match decide(
                &mut self.ctrl,
                &mut c.stats,
                &mut self.rejected_last,
                non_finite,
                err,
                (h, t, h_prop, last),
                fixed.is_some(),
                o.fac_min,
                (o.h_min, o.h_max),
            )? {
                Trial::Retry { h, failure: f } => {
                    self.h = h;
                    failure = f;
                    continue;
                }
                Trial::Accept(Some(h_next)) => self.h = h_next,
                Trial::Accept(None) => {}
            }

            // Dense output data by buffer swaps (no copies): y0, k1, k3..k6 into the
            // interpolant; the new y and f (= y1, k7, FSAL) are its end data.
            let d = &mut c.dense;
            let [dy0, _, dk1, dk3, dk4, dk5, dk6, ..] = &mut d.v;
            let [_, k3, k4, k5, k6, k7] = &mut self.k;
            std::mem::swap(dy0, &mut c.y);
            std::mem::swap(&mut c.y, &mut self.y1);
            std::mem::swap(dk1, &mut c.f);
            std::mem::swap(&mut c.f, k7);
            std::mem::swap(dk3, k3);
            std::mem::swap(dk4, k4);
            std::mem::swap(dk5, k5);
            std::mem::swap(dk6, k6);
            d.detached = false;
            d.kind = DenseKind::Dp5;
            d.t0 = t;
            d.h = h;
            d.t1 = t_new;
            c.t_prev = t;
            c.t = t_new;
            c.stats.accepted += 1;
            return Ok(());
        }
    }

    fn max_steps(&self) -> usize {
        self.opts.max_steps
    }

    fn step_size(&self) -> f64 {
        match self.opts.fixed_step {
            Some(h) => h,
            None => self.h,
        }
    }
}
