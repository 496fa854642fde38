//! The classical fixed-step Runge–Kutta method.

use crate::dense::DenseKind;
use crate::events::EventOptions;
use crate::state::{all_finite, Core, Scheme};
use crate::{Error, System};

/// Options of [`Rk4`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4Options {
    /// The fixed step size (> 0). The last step before `t_end` is shrunk to end exactly there
    /// (or stretched by at most a relative `1e-9` to absorb rounding).
    pub h: f64,
    /// Maximum number of steps in one `step`/`integrate` call (default `10_000_000`).
    pub max_steps: usize,
    /// Event location: time tolerances, restart window, interior guard samples.
    pub events: EventOptions,
}

impl Default for Rk4Options {
    /// `h = 1e-3` and the defaults listed on the fields.
    fn default() -> Self {
        Self {
            h: 1e-3,
            max_steps: 10_000_000,
            events: EventOptions::default(),
        }
    }
}

/// Classical 4th-order Runge–Kutta with a fixed step (tableau in [`crate::tableau`]).
///
/// Four right-hand-side evaluations per step (the derivative at the step end is reused as the
/// first stage of the next step). Dense output: the cubic Hermite interpolant through
/// `(y0, f0)` and `(y1, f1)`, error `O(h^4)`.
///
/// ```
/// use integrators::{problems::HarmonicOscillator, Rk4, Stepper};
/// let mut sys = HarmonicOscillator::new(1.0);
/// let mut rk = Rk4::new(0.01)?;
/// rk.init(&mut sys, 0.0, &[1.0, 0.0])?;
/// let out = rk.integrate(&mut sys, 1.0)?;
/// assert!((out.y[0] - 1.0_f64.cos()).abs() < 1e-9);
/// # Ok::<(), integrators::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Rk4 {
    core: Core,
    h: f64,
    max_steps: usize,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    ys: Vec<f64>,
    y1: Vec<f64>,
}

impl Rk4 {
    /// RK4 with fixed step `h` and default options. Fails with
    /// [`Error::InvalidStepSize`] unless `h` is positive and finite.
    pub fn new(h: f64) -> Result<Self, Error> {
        Self::with_options(Rk4Options {
            h,
            ..Rk4Options::default()
        })
    }

    /// RK4 with the given options (validated).
    pub fn with_options(opts: Rk4Options) -> Result<Self, Error> {
        if !(opts.h.is_finite() && opts.h > 0.0) {
            return Err(Error::InvalidStepSize { h: opts.h });
        }
        if opts.max_steps == 0 {
            return Err(Error::InvalidOption {
                name: "max_steps",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        opts.events.validate()?;
        Ok(Self {
            core: Core::new(opts.events),
            h: opts.h,
            max_steps: opts.max_steps,
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            ys: Vec::new(),
            y1: Vec::new(),
        })
    }
}

impl Scheme for Rk4 {
    fn core(&self) -> &Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }

    fn prepare<S: System + ?Sized>(&mut self, _sys: &mut S) -> Result<(), Error> {
        let n = self.core.n;
        for v in [
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.ys,
            &mut self.y1,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.core.dense.size(n, 8);
        Ok(())
    }

    #[allow(clippy::needless_range_loop)] // several equal-length slices indexed together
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
        if *used >= max {
            return Err(Error::TooManySteps { t, steps: *used });
        }
        if !c.f_valid {
            sys.rhs(t, &c.y, &mut c.f);
            c.stats.rhs_evals += 1;
            if !all_finite(&c.f) {
                return Err(Error::NonFiniteDerivative { t });
            }
            c.f_valid = true;
        }
        let rem = t_end - t;
        let (h, t_new) = if rem <= self.h * (1.0 + 1e-9) {
            (rem, t_end)
        } else {
            (self.h, t + self.h)
        };
        if !(t_new > t) {
            return Err(Error::StepSizeTooSmall { t, h });
        }
        *used += 1;
        let y = &c.y[..n];
        let k1 = &c.f[..n];
        let (k2, k3, k4) = (&mut self.k2[..n], &mut self.k3[..n], &mut self.k4[..n]);
        let ys = &mut self.ys[..n];
        let y1 = &mut self.y1[..n];
        let hh = 0.5 * h;
        let tm = t + hh;
        for i in 0..n {
            ys[i] = y[i] + hh * k1[i];
        }
        sys.rhs(tm, ys, k2);
        for i in 0..n {
            ys[i] = y[i] + hh * k2[i];
        }
        sys.rhs(tm, ys, k3);
        for i in 0..n {
            ys[i] = y[i] + h * k3[i];
        }
        sys.rhs(t_new, ys, k4);
        c.stats.rhs_evals += 3;
        let h6 = h / 6.0;
        for i in 0..n {
            y1[i] = y[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        if !all_finite(y1) {
            let bad_stage = !(all_finite(k2) && all_finite(k3) && all_finite(k4));
            return Err(if bad_stage {
                Error::NonFiniteDerivative { t }
            } else {
                Error::NonFiniteState { t: t_new }
            });
        }
        // f1 = f(t_new, y1) into k4's buffer (k4 is no longer needed).
        sys.rhs(t_new, y1, k4);
        c.stats.rhs_evals += 1;
        if !all_finite(k4) {
            return Err(Error::NonFiniteDerivative { t: t_new });
        }
        // Dense output data by buffer swaps (no copies): y0, f0 into the interpolant; the
        // new y and f (= y1, f1) are its end data.
        let [dy0, _, df0, ..] = &mut c.dense.v;
        std::mem::swap(dy0, &mut c.y);
        std::mem::swap(&mut c.y, &mut self.y1);
        std::mem::swap(df0, &mut c.f);
        std::mem::swap(&mut c.f, &mut self.k4);
        c.dense.kind = DenseKind::Hermite;
        c.dense.detached = false;
        c.t_prev = t;
        c.t = t_new;
        c.dense.t0 = t;
        c.dense.h = h;
        c.dense.t1 = t_new;
        c.stats.accepted += 1;
        Ok(())
    }

    fn max_steps(&self) -> usize {
        self.max_steps
    }

    fn step_size(&self) -> f64 {
        self.h
    }
}
