//! The solver state every method shares ([`Core`]), the method-specific trait ([`Scheme`],
//! sealed: nothing here is nameable outside the crate), and the `init`/`reset`/`step` logic
//! built on them. Event detection over a step lives in [`crate::events`].

use std::collections::VecDeque;

use crate::dense::{Dense, DenseKind};
use crate::events::{sgn, Cand, EventOptions};
use crate::tableau::{DP8_A14, DP8_A15, DP8_A16, DP8_C, DP8_D4, DP8_D5, DP8_D6, DP8_D7};
use crate::{Error, Event, Guard, Stats, StopReason, System};

/// The state every method shares.
#[derive(Debug, Clone)]
pub struct Core {
    /// State dimension.
    pub n: usize,
    /// Set by a successful `init`/`reset`.
    pub initialized: bool,
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: Vec<f64>,
    /// `f(t, y)` when `f_valid` (first stage of the next step, FSAL).
    pub f: Vec<f64>,
    /// Whether `f` matches `(t, y)`.
    pub f_valid: bool,
    /// Start of the last accepted step.
    pub t_prev: f64,
    /// Interpolant of the last accepted step.
    pub dense: Dense,
    /// Work counters.
    pub stats: Stats,
    /// Event tolerances.
    pub ev: EventOptions,
    /// Guard specs, copied at `init`/`reset`.
    pub guards: Vec<Guard>,
    /// Guard values at `t`.
    pub g_cur: Vec<f64>,
    /// Guard values at the end of the step being checked.
    pub g_new: Vec<f64>,
    /// Guard values at the left end of the bracket.
    pub g_left: Vec<f64>,
    /// Scratch guard values for the root finder.
    pub g_tmp: Vec<f64>,
    /// Reference signs (see the crate docs).
    pub sign: Vec<i8>,
    /// Reference signs before the step being checked.
    pub sign_old: Vec<i8>,
    /// Scratch state for interior guard evaluations.
    pub y_tmp: Vec<f64>,
    /// Crossings of the current step, bracketed, then located.
    pub cands: Vec<Cand>,
    /// Guard values at the previous interior sample (`EventOptions::samples > 0`).
    pub g_sa: Vec<f64>,
    /// Guard values at the current interior sample.
    pub g_sb: Vec<f64>,
    /// Running signs of the interior scan.
    pub scan_sign: Vec<i8>,
    /// Events located but not yet returned.
    pub pending: VecDeque<Event>,
    /// End of the restart window.
    pub restart_until: f64,
}

impl Core {
    /// An uninitialized core.
    pub fn new(ev: EventOptions) -> Self {
        Self {
            n: 0,
            initialized: false,
            t: 0.0,
            y: Vec::new(),
            f: Vec::new(),
            f_valid: false,
            t_prev: 0.0,
            dense: Dense::default(),
            stats: Stats::default(),
            ev,
            guards: Vec::new(),
            g_cur: Vec::new(),
            g_new: Vec::new(),
            g_left: Vec::new(),
            g_tmp: Vec::new(),
            sign: Vec::new(),
            sign_old: Vec::new(),
            y_tmp: Vec::new(),
            cands: Vec::new(),
            g_sa: Vec::new(),
            g_sb: Vec::new(),
            scan_sign: Vec::new(),
            pending: VecDeque::new(),
            restart_until: 0.0,
        }
    }

    /// Validates and installs `(t, y0)`, evaluates `f` and the guards. Leaves
    /// `initialized == false` (the caller sets it once the method is prepared).
    pub fn setup<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y0: &[f64],
        stats: Stats,
    ) -> Result<(), Error> {
        self.initialized = false;
        self.pending.clear();
        if !t.is_finite() {
            return Err(Error::InvalidInterval { t0: t, t_end: t });
        }
        let n = sys.dim();
        if y0.len() != n {
            return Err(Error::DimensionMismatch {
                expected: n,
                got: y0.len(),
            });
        }
        if !all_finite(y0) {
            return Err(Error::NonFiniteState { t });
        }
        self.n = n;
        self.stats = stats;
        self.t = t;
        self.t_prev = t;
        self.y.clear();
        self.y.extend_from_slice(y0);
        self.f.clear();
        self.f.resize(n, 0.0);
        self.y_tmp.clear();
        self.y_tmp.resize(n, 0.0);
        sys.rhs(t, &self.y, &mut self.f);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f) {
            return Err(Error::NonFiniteDerivative { t });
        }
        self.f_valid = true;
        self.dense.set_constant(t, &self.y);

        self.guards.clear();
        self.guards.extend_from_slice(sys.guards());
        let m = self.guards.len();
        for g in [
            &mut self.g_cur,
            &mut self.g_new,
            &mut self.g_left,
            &mut self.g_tmp,
            &mut self.g_sa,
            &mut self.g_sb,
        ] {
            g.clear();
            g.resize(m, 0.0);
        }
        self.sign.clear();
        self.sign.resize(m, 0);
        self.sign_old.clear();
        self.sign_old.resize(m, 0);
        self.scan_sign.clear();
        self.scan_sign.resize(m, 0);
        self.cands.clear();
        self.cands.reserve(m);
        // At most one crossing per guard and step is queued.
        self.pending.reserve(m);
        if m > 0 {
            sys.eval_guards(t, &self.y, &mut self.g_cur);
            self.stats.guard_evals += 1;
            check_guards(&self.g_cur, t)?;
            for (s, &g) in self.sign.iter_mut().zip(&self.g_cur) {
                *s = sgn(g);
            }
        }
        self.restart_until = t + self.ev.window(t);
        Ok(())
    }

    /// Whether the interpolant of the last step still needs [`Core::complete_dense`].
    pub fn dense_pending(&self) -> bool {
        self.dense.kind == DenseKind::Dp8Raw
    }

    /// Prepares the interpolant of the last accepted step if it is pending (DOP853 evaluated
    /// lazily): evaluates the three extra stages `k14..k16` and forms the `contd8`
    /// coefficients in place (tableau and formulas in [`crate::tableau`]). A no-op otherwise.
    #[allow(clippy::needless_range_loop)] // many equal-length slices indexed together
    pub fn complete_dense<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error> {
        if self.dense.kind != DenseKind::Dp8Raw {
            return Ok(());
        }
        let d = &mut self.dense;
        let (t0, h) = (d.t0, d.h);
        let [y0, k1, k6, k7, k8, k9, k10, k11, k12, k14, k15, k16, vy, vf] = &mut d.v;
        let (y1, k13) = if d.detached {
            (&vy[..], &vf[..])
        } else {
            (&self.y[..], &self.f[..])
        };
        let n = [
            &*y0, &*k1, &*k6, &*k7, &*k8, &*k9, &*k10, &*k11, &*k12, &*k14, &*k15, &*k16,
        ]
        .iter()
        .fold(self.y_tmp.len(), |n, v| n.min(v.len()))
        .min(y1.len())
        .min(k13.len());
        let ys = &mut self.y_tmp[..n];
        let (y0, k1, k6, k7) = (&y0[..n], &mut k1[..n], &mut k6[..n], &mut k7[..n]);
        let (k8, k9, k10, k11) = (&mut k8[..n], &mut k9[..n], &mut k10[..n], &mut k11[..n]);
        let (k12, y1, k13) = (&mut k12[..n], &y1[..n], &k13[..n]);
        let (k14, k15, k16) = (&mut k14[..n], &mut k15[..n], &mut k16[..n]);
        let [.., c14, c15, c16] = DP8_C;
        let [a1, _, _, _, _, _, a7, a8, a9, a10, a11, a12, a13] = DP8_A14;
        for i in 0..n {
            ys[i] = y0[i]
                + h * (a1 * k1[i]
                    + a7 * k7[i]
                    + a8 * k8[i]
                    + a9 * k9[i]
                    + a10 * k10[i]
                    + a11 * k11[i]
                    + a12 * k12[i]
                    + a13 * k13[i]);
        }
        sys.rhs(t0 + c14 * h, ys, k14);
        let [a1, _, _, _, _, a6, a7, a8, _, _, a11, a12, a13, a14] = DP8_A15;
        for i in 0..n {
            ys[i] = y0[i]
                + h * (a1 * k1[i]
                    + a6 * k6[i]
                    + a7 * k7[i]
                    + a8 * k8[i]
                    + a11 * k11[i]
                    + a12 * k12[i]
                    + a13 * k13[i]
                    + a14 * k14[i]);
        }
        sys.rhs(t0 + c15 * h, ys, k15);
        let [a1, _, _, _, _, a6, a7, a8, a9, _, _, _, a13, a14, a15] = DP8_A16;
        for i in 0..n {
            ys[i] = y0[i]
                + h * (a1 * k1[i]
                    + a6 * k6[i]
                    + a7 * k7[i]
                    + a8 * k8[i]
                    + a9 * k9[i]
                    + a13 * k13[i]
                    + a14 * k14[i]
                    + a15 * k15[i]);
        }
        sys.rhs(t0 + c16 * h, ys, k16);
        self.stats.rhs_evals += 3;
        if !(all_finite(k14) && all_finite(k15) && all_finite(k16)) {
            return Err(Error::NonFiniteDerivative { t: t0 });
        }
        // Every coefficient of component i depends on component i only, so the stage data are
        // overwritten in place: v[0] = y0 is r1, v[1..8] become r2..r8 (`CONTD8` layout).
        for i in 0..n {
            let k = [
                k1[i], k6[i], k7[i], k8[i], k9[i], k10[i], k11[i], k12[i], k13[i], k14[i], k15[i],
                k16[i],
            ];
            // r5..r8 = h Σ_j d_mj k_j, summed in the order of Hairer's code.
            let r = [DP8_D4, DP8_D5, DP8_D6, DP8_D7].map(|d| {
                let [d1, _, _, _, _, d6, d7, d8, d9, d10, d11, d12, d13, d14, d15, d16] = d;
                let [k1, k6, k7, k8, k9, k10, k11, k12, k13, k14, k15, k16] = k;
                h * (d1 * k1
                    + d6 * k6
                    + d7 * k7
                    + d8 * k8
                    + d9 * k9
                    + d10 * k10
                    + d11 * k11
                    + d12 * k12
                    + d13 * k13
                    + d14 * k14
                    + d15 * k15
                    + d16 * k16)
            });
            let ydiff = y1[i] - y0[i];
            let bspl = h * k1[i] - ydiff;
            let r4 = ydiff - h * k13[i] - bspl;
            k1[i] = ydiff;
            k6[i] = bspl;
            k7[i] = r4;
            let [r5, r6, r7, r8] = r;
            k8[i] = r5;
            k9[i] = r6;
            k10[i] = r7;
            k11[i] = r8;
        }
        d.kind = DenseKind::Dp8;
        Ok(())
    }
}

/// The method-specific part of a solver. Sealed: implemented only by this crate's methods
/// (and by [`crate::Solver`], which dispatches to them).
pub trait Scheme {
    /// Shared state.
    fn core(&self) -> &Core;
    /// Shared state, mutable.
    fn core_mut(&mut self) -> &mut Core;
    /// Called after `Core::setup` succeeded: validates method options against the dimension,
    /// sizes the scratch vectors and chooses the first step size.
    fn prepare<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error>;
    /// Takes one accepted step towards `t_end > t` (shrinking it to end exactly at `t_end`),
    /// updating `t_prev`, `t`, `y`, `f` and the dense output. Counts attempts in `used` and
    /// fails with `TooManySteps` once `used` reaches `max`.
    fn advance<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        used: &mut usize,
        max: usize,
    ) -> Result<(), Error>;
    /// Attempt budget of one `step`/`integrate` call.
    fn max_steps(&self) -> usize;
    /// Step size of the next attempt.
    fn step_size(&self) -> f64;
}

/// `init` (`keep_stats == false`) and `reset` (`true`).
pub fn start<M: Scheme + ?Sized, S: System + ?Sized>(
    m: &mut M,
    sys: &mut S,
    t: f64,
    y: &[f64],
    keep_stats: bool,
) -> Result<(), Error> {
    let stats = if keep_stats {
        m.core().stats
    } else {
        Stats::default()
    };
    m.core_mut().setup(sys, t, y, stats)?;
    m.prepare(sys)?;
    m.core_mut().initialized = true;
    Ok(())
}

/// One call of `step` with a shared attempt budget.
pub fn step_impl<M: Scheme + ?Sized, S: System + ?Sized>(
    m: &mut M,
    sys: &mut S,
    t_end: f64,
    used: &mut usize,
    max: usize,
) -> Result<StopReason, Error> {
    if !m.core().initialized {
        return Err(Error::NotInitialized);
    }
    if let Some(e) = m.core_mut().pending.pop_front() {
        return Ok(StopReason::Event(e));
    }
    let t = m.core().t;
    if !(t_end.is_finite() && t_end >= t) {
        return Err(Error::InvalidInterval { t0: t, t_end });
    }
    if t_end == t {
        return Ok(StopReason::StopTime);
    }
    m.advance(sys, t_end, used, max)?;
    let core = m.core_mut();
    if let Err(e) = core.detect_events(sys) {
        core.initialized = false;
        return Err(e);
    }
    if let Some(e) = core.pending.pop_front() {
        return Ok(StopReason::Event(e));
    }
    Ok(if core.t == t_end {
        StopReason::StopTime
    } else {
        StopReason::InternalStep
    })
}

/// Whether every value is finite.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

pub(crate) fn check_guards(g: &[f64], t: f64) -> Result<(), Error> {
    match g.iter().position(|x| !x.is_finite()) {
        Some(guard) => Err(Error::NonFiniteGuard { t, guard }),
        None => Ok(()),
    }
}
