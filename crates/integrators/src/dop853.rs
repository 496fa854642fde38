//! The adaptive Dormand–Prince 8(5,3) method (Hairer's `DOP853`) with 7th-order dense output.

use crate::adaptive::{decide, Common, Controller, Scales, Tolerance, Trial};
use crate::dense::DenseKind;
use crate::events::EventOptions;
use crate::state::{all_finite, Core, Scheme};
use crate::tableau::{
    DP8_A10, DP8_A11, DP8_A12, DP8_A2, DP8_A3, DP8_A4, DP8_A5, DP8_A6, DP8_A7, DP8_A8, DP8_A9,
    DP8_B, DP8_BHH, DP8_C, DP8_ER,
};
use crate::{Error, System};

/// Options of [`Dop853`]. Defaults are those of Hairer's `DOP853` code unless noted; the
/// fields mean what they mean in [`Dopri5Options`](crate::Dopri5Options).
///
/// **Fixed-step mode**: `fixed_step: Some(h)` disables error control and step-size selection
/// (every step has length `h`, the last one shrunk to end at `t_end`, or stretched by at most a
/// relative `1e-9`); this is how the convergence order of the 8th-order formula is measured.
///
/// **Dense output**: the 7th-order interpolant of a step needs three more right-hand-side
/// evaluations. With `dense_output: false` (default) they are spent only on the steps whose
/// interpolant is used: by the event machinery (steps with a guard crossing to locate, and
/// the first step after `init`/`reset`, whose restart window ends inside it) or by an explicit
/// [`Stepper::prepare_dense`](crate::Stepper::prepare_dense); [`Stepper::dense`](crate::Stepper::dense)
/// on any other step fails with [`Error::DenseNotPrepared`]. With `dense_output: true` every
/// accepted step prepares its interpolant (like Hairer's `IOUT = 2`).
///
/// **Missed crossings**: by default guards are compared at step ends only; where a guard may
/// change sign twice within one step, set [`EventOptions::samples`] or bound the step with
/// `h_max` (as for [`Dopri5Options`](crate::Dopri5Options)).
#[derive(Debug, Clone, PartialEq)]
pub struct Dop853Options {
    /// Relative tolerance (default `1e-6`, as for [`Dopri5Options`](crate::Dopri5Options)).
    pub rtol: Tolerance,
    /// Absolute tolerance (default `1e-9`).
    pub atol: Tolerance,
    /// First step size; `None` (default) selects it by Hairer's `HINIT` with order 8.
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
    /// Smallest step-size ratio `h_new/h` (default `0.333`), in `(0, 1]`.
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (default `6`), `>= 1`.
    pub fac_max: f64,
    /// PI (Lund) stabilization exponent `β` (default `0`), in `[0, 0.2]`;
    /// `expo1 = 1/8 - 0.2 β`.
    pub beta: f64,
    /// Fixed step size (disables adaptivity), default `None`.
    pub fixed_step: Option<f64>,
    /// Whether every accepted step prepares its dense output (default `false`: only when
    /// needed, see above).
    pub dense_output: bool,
    /// Event location: time tolerances, restart window, interior guard samples.
    pub events: EventOptions,
}

impl Default for Dop853Options {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-9),
            h_init: None,
            h_min: 0.0,
            h_max: f64::INFINITY,
            max_steps: 100_000,
            safety: 0.9,
            fac_min: 0.333,
            fac_max: 6.0,
            beta: 0.0,
            fixed_step: None,
            dense_output: false,
            events: EventOptions::default(),
        }
    }
}

/// Dormand–Prince 8(5,3): Hairer & Wanner's `DOP853` (HNW I, 2nd ed., Sect. II.10; the
/// tableau, error estimator and dense output are in [`crate::tableau`]).
///
/// An accepted step costs 12 right-hand-side evaluations (11 stages plus `f(t + h, y1)`, the
/// first stage of the next step), a rejected one 11, and a prepared dense output 3 more.
/// The error of a step is Hairer's combination of the 5th- and 3rd-order estimators,
/// `err = |h| E5 / sqrt(n (E5 + 0.01 E3))`; the step is accepted if `err <= 1` and the next
/// step size is `h / clamp(err^expo1 / err_old^β / safety, 1/fac_max, 1/fac_min)` with
/// `expo1 = 1/8 - 0.2 β` (after a rejection the step is not increased). A step that produces
/// NaN or infinite values is rejected and retried with `h * fac_min`; if that is impossible the
/// solver fails with [`Error::NonFiniteDerivative`] or [`Error::NonFiniteState`].
///
/// ```
/// use integrators::{problems::HarmonicOscillator, Dop853, Stepper};
/// let mut sys = HarmonicOscillator::new(1.0);
/// let mut solver = Dop853::with_tolerances(1e-12, 1e-12)?;
/// solver.init(&mut sys, 0.0, &[1.0, 0.0])?;
/// let out = solver.integrate(&mut sys, 10.0)?;
/// assert!((out.y[0] - 10.0_f64.cos()).abs() < 1e-11);
/// // The interpolant is prepared on demand (three more evaluations).
/// solver.prepare_dense(&mut sys)?;
/// let mut y = [0.0; 2];
/// let t = 0.5 * (solver.t_prev() + solver.t());
/// solver.dense(t, &mut y)?;
/// assert!((y[0] - t.cos()).abs() < 1e-11);
/// # Ok::<(), integrators::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Dop853 {
    opts: Dop853Options,
    core: Core,
    /// Stages `k2..k13` (`k1` is the core's `f`; `k13 = f(t + h, y1)`).
    k: [Vec<f64>; 12],
    ys: Vec<f64>,
    y1: Vec<f64>,
    scales: Scales,
    ctrl: Controller,
    h: f64,
    rejected_last: bool,
}

impl Dop853 {
    /// A solver with validated options.
    pub fn new(opts: Dop853Options) -> Result<Self, Error> {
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
        // DOP853: expo1 = 1/8 - 0.2 beta.
        let ctrl = Controller::new(
            0.125 - opts.beta * 0.2,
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
        Self::new(Dop853Options {
            rtol: Tolerance::Scalar(rtol),
            atol: Tolerance::Scalar(atol),
            ..Dop853Options::default()
        })
    }

    /// The options in use.
    pub fn options(&self) -> &Dop853Options {
        &self.opts
    }
}

/// `q = e / sk`, with `0/0 = 0` and `e/0 = inf` (a component with `atol = 0` at `y = 0`).
#[inline]
fn scaled(e: f64, sk: f64) -> f64 {
    if sk > 0.0 {
        e / sk
    } else if e == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

impl Scheme for Dop853 {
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
        self.core.dense.size(n, 12);
        self.ctrl.reset();
        self.rejected_last = false;
        self.h = match (self.opts.fixed_step, self.opts.h_init) {
            (Some(h), _) => h,
            (None, Some(h)) => h.min(self.opts.h_max).max(self.opts.h_min),
            (None, None) => {
                let [k2, ..] = &mut self.k;
                let bounds = (self.opts.h_min, self.opts.h_max);
                self.scales
                    .hinit(sys, &mut self.core, 8, bounds, &mut self.ys, k2)
            }
        };
        Ok(())
    }

    #[allow(clippy::needless_range_loop)] // many equal-length slices indexed together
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
        let [_, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, ..] = DP8_C;
        let [a21] = DP8_A2;
        let [a31, a32] = DP8_A3;
        let [a41, _, a43] = DP8_A4;
        let [a51, _, a53, a54] = DP8_A5;
        let [a61, _, _, a64, a65] = DP8_A6;
        let [a71, _, _, a74, a75, a76] = DP8_A7;
        let [a81, _, _, a84, a85, a86, a87] = DP8_A8;
        let [a91, _, _, a94, a95, a96, a97, a98] = DP8_A9;
        let [a101, _, _, a104, a105, a106, a107, a108, a109] = DP8_A10;
        let [a111, _, _, a114, a115, a116, a117, a118, a119, a1110] = DP8_A11;
        let [a121, _, _, a124, a125, a126, a127, a128, a129, a1210, a1211] = DP8_A12;
        let [b1, _, _, _, _, b6, b7, b8, b9, b10, b11, b12] = DP8_B;
        let [bhh1, bhh2, bhh3] = DP8_BHH;
        let [er1, _, _, _, _, er6, er7, er8, er9, er10, er11, er12] = DP8_ER;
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

            // All slices have length exactly n (sized by `prepare`), so the indexed loops
            // compile without bounds checks. Stage sums are `y + h (Σ a_ij k_j)` as in
            // Hairer's code.
            let y = &c.y[..n];
            let k1 = &c.f[..n];
            let [k2, k3, k4, k5, k6, k7, k8, k9, k10, k11, k12, k13] = &mut self.k;
            let (k2, k3, k4, k5) = (&mut k2[..n], &mut k3[..n], &mut k4[..n], &mut k5[..n]);
            let (k6, k7, k8, k9) = (&mut k6[..n], &mut k7[..n], &mut k8[..n], &mut k9[..n]);
            let (k10, k11, k12) = (&mut k10[..n], &mut k11[..n], &mut k12[..n]);
            let k13 = &mut k13[..n];
            let ys = &mut self.ys[..n];
            let y1 = &mut self.y1[..n];
            for i in 0..n {
                ys[i] = y[i] + h * (a21 * k1[i]);
            }
            sys.rhs(t + c2 * h, ys, k2);
            for i in 0..n {
                ys[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
            }
            sys.rhs(t + c3 * h, ys, k3);
            for i in 0..n {
                ys[i] = y[i] + h * (a41 * k1[i] + a43 * k3[i]);
            }
            sys.rhs(t + c4 * h, ys, k4);
            for i in 0..n {
                ys[i] = y[i] + h * (a51 * k1[i] + a53 * k3[i] + a54 * k4[i]);
            }
            sys.rhs(t + c5 * h, ys, k5);
            for i in 0..n {
                ys[i] = y[i] + h * (a61 * k1[i] + a64 * k4[i] + a65 * k5[i]);
            }
            sys.rhs(t + c6 * h, ys, k6);
            for i in 0..n {
                ys[i] = y[i] + h * (a71 * k1[i] + a74 * k4[i] + a75 * k5[i] + a76 * k6[i]);
            }
            sys.rhs(t + c7 * h, ys, k7);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (a81 * k1[i] + a84 * k4[i] + a85 * k5[i] + a86 * k6[i] + a87 * k7[i]);
            }
            sys.rhs(t + c8 * h, ys, k8);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (a91 * k1[i]
                        + a94 * k4[i]
                        + a95 * k5[i]
                        + a96 * k6[i]
                        + a97 * k7[i]
                        + a98 * k8[i]);
            }
            sys.rhs(t + c9 * h, ys, k9);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (a101 * k1[i]
                        + a104 * k4[i]
                        + a105 * k5[i]
                        + a106 * k6[i]
                        + a107 * k7[i]
                        + a108 * k8[i]
                        + a109 * k9[i]);
            }
            sys.rhs(t + c10 * h, ys, k10);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (a111 * k1[i]
                        + a114 * k4[i]
                        + a115 * k5[i]
                        + a116 * k6[i]
                        + a117 * k7[i]
                        + a118 * k8[i]
                        + a119 * k9[i]
                        + a1110 * k10[i]);
            }
            sys.rhs(t + c11 * h, ys, k11);
            for i in 0..n {
                ys[i] = y[i]
                    + h * (a121 * k1[i]
                        + a124 * k4[i]
                        + a125 * k5[i]
                        + a126 * k6[i]
                        + a127 * k7[i]
                        + a128 * k8[i]
                        + a129 * k9[i]
                        + a1210 * k10[i]
                        + a1211 * k11[i]);
            }
            sys.rhs(t_new, ys, k12);
            c.stats.rhs_evals += 11;

            // New solution and, unless the step is fixed, the two error sums. Non-finite values
            // propagate into `finite` and `err`.
            let mut finite = true;
            let mut err5 = 0.0;
            let mut err3 = 0.0;
            let (atol, rtol) = (&self.scales.atol[..n], &self.scales.rtol[..n]);
            for i in 0..n {
                let bsum = b1 * k1[i]
                    + b6 * k6[i]
                    + b7 * k7[i]
                    + b8 * k8[i]
                    + b9 * k9[i]
                    + b10 * k10[i]
                    + b11 * k11[i]
                    + b12 * k12[i];
                let y1i = y[i] + h * bsum;
                y1[i] = y1i;
                finite &= y1i.is_finite();
                if fixed.is_none() {
                    let sk = atol[i] + rtol[i] * y[i].abs().max(y1i.abs());
                    let e3 = scaled(bsum - bhh1 * k1[i] - bhh2 * k9[i] - bhh3 * k12[i], sk);
                    err3 += e3 * e3;
                    let e5 = scaled(
                        er1 * k1[i]
                            + er6 * k6[i]
                            + er7 * k7[i]
                            + er8 * k8[i]
                            + er9 * k9[i]
                            + er10 * k10[i]
                            + er11 * k11[i]
                            + er12 * k12[i],
                        sk,
                    );
                    err5 += e5 * e5;
                }
            }
            let err = if fixed.is_some() || n == 0 {
                0.0
            } else if err5.is_infinite() {
                f64::INFINITY
            } else {
                let mut deno = err5 + 0.01 * err3;
                if deno <= 0.0 {
                    deno = 1.0;
                }
                h.abs() * err5 * (1.0 / (n as f64 * deno)).sqrt()
            };
            // The FSAL stage, only for a step that is going to be accepted.
            let mut k13_ok = true;
            if finite && (fixed.is_some() || err <= 1.0) {
                sys.rhs(t_new, y1, k13);
                c.stats.rhs_evals += 1;
                k13_ok = all_finite(k13);
            }
            let non_finite = if !finite || !k13_ok || err.is_nan() {
                let stages_ok = [&*k2, &*k3, &*k4, &*k5, &*k6, &*k7, &*k8, &*k9, &*k10, &*k11]
                    .iter()
                    .all(|k| all_finite(k))
                    && all_finite(k12);
                let e = if !stages_ok {
                    Error::NonFiniteDerivative { t }
                } else if !finite {
                    Error::NonFiniteState { t: t_new }
                } else {
                    Error::NonFiniteDerivative { t: t_new }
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

            // Step data into the interpolant by buffer swaps (no copies): y0, k1, k6..k12;
            // the new y and f (= y1, k13, FSAL) are its end data.
            let d = &mut c.dense;
            let [dy0, dk1, dk6, dk7, dk8, dk9, dk10, dk11, dk12, ..] = &mut d.v;
            let [_, _, _, _, k6, k7, k8, k9, k10, k11, k12, k13] = &mut self.k;
            std::mem::swap(dy0, &mut c.y);
            std::mem::swap(&mut c.y, &mut self.y1);
            std::mem::swap(dk1, &mut c.f);
            std::mem::swap(&mut c.f, k13);
            for (dk, k) in [dk6, dk7, dk8, dk9, dk10, dk11, dk12]
                .into_iter()
                .zip([k6, k7, k8, k9, k10, k11, k12])
            {
                std::mem::swap(dk, k);
            }
            d.detached = false;
            d.kind = DenseKind::Dp8Raw;
            d.t0 = t;
            d.h = h;
            d.t1 = t_new;
            c.t_prev = t;
            c.t = t_new;
            c.stats.accepted += 1;
            if o.dense_output {
                c.complete_dense(sys)?;
            }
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
