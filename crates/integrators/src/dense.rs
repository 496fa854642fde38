//! Dense output: the interpolant of the last accepted step of every method.

use crate::tableau::DP5_D;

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
