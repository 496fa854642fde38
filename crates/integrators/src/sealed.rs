//! Solver machinery shared by all methods: state, dense output, guard bookkeeping and event
//! location. Sealed: nothing here is nameable outside the crate.

use std::collections::VecDeque;

use crate::events::{find_crossing, sgn, EventTol};
use crate::tableau::{DP5_D, DP8_A14, DP8_A15, DP8_A16, DP8_C, DP8_D4, DP8_D5, DP8_D6, DP8_D7};
use crate::{Error, Event, Guard, Stats, StopReason, System};

/// How [`Dense`] interprets its vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DenseKind {
    /// `v[0]` on the single point `t0` (after `init`/`reset`).
    #[default]
    Constant,
    /// Cubic Hermite from `y0 = v[0]`, `f0 = v[2]`, `y1`, `f1`.
    Hermite,
    /// DOPRI5 `contd5` from `y0 = v[0]`, `k1 = v[2]`, `k3..k6 = v[3..7]`, `y1`, `k7`.
    Dp5,
    /// DOP853 step data, interpolant not prepared yet: `y0 = v[0]`, `k1 = v[1]`,
    /// `k6..k12 = v[2..9]`, `y1`, `k13` (detached: `v[12]`, `v[13]`). [`Core::complete_dense`]
    /// evaluates `k14..k16` into `v[9..12]` and turns it into [`DenseKind::Dp8`].
    Dp8Raw,
    /// DOP853 `contd8` coefficients `r1..r8 = v[0..8]` (self-contained).
    Dp8,
}

/// Dense output of the last accepted step, valid on `[t0, t1]`.
///
/// The raw step data are kept (moved in by swapping buffers, no copies) and the `contd5`
/// coefficients `r1..r5` of Hairer's form
/// `y(t0 + θh) = r1 + θ(r2 + (1-θ)(r3 + θ(r4 + (1-θ) r5)))` are formed on evaluation, so a
/// step costs nothing for dense output unless it is used. The end-of-step state `y1` and
/// derivative (`f1`, `k7`) are the solver's current `y` and `f` (FSAL) until the state is
/// moved (terminal event); [`Dense::detach`] then copies them into `v[1]` and `v[7]`.
///
/// DOP853 keeps its raw stages ([`DenseKind::Dp8Raw`]) until [`Core::complete_dense`]
/// spends the three extra stage evaluations and overwrites them with the `contd8`
/// coefficients ([`DenseKind::Dp8`], self-contained: detaching copies nothing).
#[derive(Debug, Clone, Default)]
pub struct Dense {
    /// Interpretation of `v`.
    pub kind: DenseKind,
    /// Start of the step.
    pub t0: f64,
    /// Step size used for `θ`.
    pub h: f64,
    /// End of the validity interval (the current time; earlier than `t0 + h` after a
    /// terminal event).
    pub t1: f64,
    /// Step data, see [`DenseKind`].
    pub v: [Vec<f64>; 14],
    /// Whether `y1`, `f1` are held in `v[1]`, `v[7]` (`v[12]`, `v[13]` for
    /// [`DenseKind::Dp8Raw`]; else in the solver's `y`, `f`).
    pub detached: bool,
}

impl Dense {
    /// Constant interpolant `y` on the single point `t`.
    pub fn set_constant(&mut self, t: f64, y: &[f64]) {
        self.kind = DenseKind::Constant;
        self.t0 = t;
        self.t1 = t;
        self.h = 0.0;
        self.detached = false;
        let [v0, ..] = &mut self.v;
        v0.clear();
        v0.extend_from_slice(y);
    }

    /// Sizes the first `count` vectors to `n` (for the buffer swaps of the methods), keeping
    /// `v[0]`.
    pub fn size(&mut self, n: usize, count: usize) {
        for v in self.v.iter_mut().take(count) {
            v.resize(n, 0.0);
        }
    }

    /// Copies the end-of-step data `y1 = y`, `f1 = f` into the interpolant, before the
    /// solver's `y` and `f` change without a new step.
    pub fn detach(&mut self, y: &[f64], f: &[f64]) {
        if self.detached {
            return;
        }
        let [_, v1, _, _, _, _, _, v7, _, _, _, _, v12, v13] = &mut self.v;
        let (vy, vf) = match self.kind {
            // Self-contained.
            DenseKind::Constant | DenseKind::Dp8 => (None, None),
            DenseKind::Hermite | DenseKind::Dp5 => (Some(v1), Some(v7)),
            DenseKind::Dp8Raw => (Some(v12), Some(v13)),
        };
        for (v, src) in [(vy, y), (vf, f)] {
            if let Some(v) = v {
                v.clear();
                v.extend_from_slice(src);
            }
        }
        self.detached = true;
    }

    /// Evaluates the interpolant at `t` into `out`. `y_end`, `f_end` are the solver's
    /// current state and derivative; `y_end` is returned exactly at `t == t1`.
    #[allow(clippy::needless_range_loop)] // several equal-length slices indexed together
    pub fn eval(&self, t: f64, y_end: &[f64], f_end: &[f64], out: &mut [f64]) {
        let [v0, v1, v2, v3, v4, v5, v6, v7, _, _, _, _, v12, v13] = &self.v;
        if t == self.t1 {
            for (o, &v) in out.iter_mut().zip(y_end) {
                *o = v;
            }
            return;
        }
        if self.kind == DenseKind::Constant || self.h == 0.0 || t == self.t0 {
            for (o, &v) in out.iter_mut().zip(v0) {
                *o = v;
            }
            return;
        }
        let (y1, f1) = match (self.detached, self.kind) {
            (false, _) => (y_end, f_end),
            (true, DenseKind::Dp8Raw) => (&v12[..], &v13[..]),
            (true, _) => (&v1[..], &v7[..]),
        };
        let h = self.h;
        let th = (t - self.t0) / h;
        let th1 = 1.0 - th;
        match self.kind {
            DenseKind::Constant => {}
            DenseKind::Hermite | DenseKind::Dp8Raw => {
                // Dp8Raw: never evaluated by the solvers (they prepare the interpolant first and
                // `Stepper::dense` refuses); the cubic Hermite through the step ends is a safe
                // fallback (`f0 = k1 = v[1]`).
                let f0 = if self.kind == DenseKind::Hermite {
                    v2
                } else {
                    v1
                };
                let n = [v0, f0].iter().fold(out.len(), |n, v| n.min(v.len()));
                let n = n.min(y1.len()).min(f1.len());
                let (y0, y1, f0, f1) = (&v0[..n], &y1[..n], &f0[..n], &f1[..n]);
                for i in 0..n {
                    let r2 = y1[i] - y0[i];
                    let r3 = h * f0[i] - r2;
                    let r4 = r2 - h * f1[i] - r3;
                    out[i] = y0[i] + th * (r2 + th1 * (r3 + th * r4));
                }
            }
            DenseKind::Dp5 => {
                let n = [v0, v2, v3, v4, v5, v6]
                    .iter()
                    .fold(out.len(), |n, v| n.min(v.len()));
                let n = n.min(y1.len()).min(f1.len());
                let (y0, y1, k1, k3) = (&v0[..n], &y1[..n], &v2[..n], &v3[..n]);
                let (k4, k5, k6, k7) = (&v4[..n], &v5[..n], &v6[..n], &f1[..n]);
                let [d1, _, d3, d4, d5, d6, d7] = DP5_D;
                for i in 0..n {
                    let r2 = y1[i] - y0[i];
                    let r3 = h * k1[i] - r2;
                    let r4 = r2 - h * k7[i] - r3;
                    let r5 = h
                        * (d1 * k1[i]
                            + d3 * k3[i]
                            + d4 * k4[i]
                            + d5 * k5[i]
                            + d6 * k6[i]
                            + d7 * k7[i]);
                    out[i] = y0[i] + th * (r2 + th1 * (r3 + th * (r4 + th1 * r5)));
                }
            }
            DenseKind::Dp8 => {
                // Hairer's `CONTD8`.
                let r = (v0.iter().zip(v1).zip(v2).zip(v3)).zip(v4.iter().zip(v5).zip(v6).zip(v7));
                for (o, ((((&r1, &r2), &r3), &r4), (((&r5, &r6), &r7), &r8))) in
                    out.iter_mut().zip(r)
                {
                    let conpar = r5 + th * (r6 + th1 * (r7 + th * r8));
                    *o = r1 + th * (r2 + th1 * (r3 + th * (r4 + th1 * conpar)));
                }
            }
        }
    }
}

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
    pub ev: EventTol,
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
    /// Guard values at the previous interior sample (`event_samples > 0`).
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
    pub fn new(ev: EventTol) -> Self {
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
                sys.eval_guards(t, y_tmp, g_tmp);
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

/// Method-specific part of a solver. Sealed: implemented only by this crate's methods.
pub trait Method {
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
pub fn start<M: Method + ?Sized, S: System + ?Sized>(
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
pub fn step_impl<M: Method + ?Sized, S: System + ?Sized>(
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
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_guards(g: &[f64], t: f64) -> Result<(), Error> {
    match g.iter().position(|x| !x.is_finite()) {
        Some(guard) => Err(Error::NonFiniteGuard { t, guard }),
        None => Ok(()),
    }
}
