//! The KKT system of eq. (11) solved in the coordinates that the constraints leave free: each
//! constraint set eliminates one coordinate per row it can (its *pivot*), and the rest is the
//! Schur complement of [`crate::constraints`] on the rows that remain.
//!
//! # Which rows eliminate which coordinate
//! A row `r` of `Phi` whose pivot `p` has the coefficient `Phi_rp = 1` gives `q''_p` from the
//! other accelerations: `Phi_r q'' = b_r` means `q''_p = b_r - sum_{j != p} Phi_rj q''_j`.
//! Every linear row of the catalogue has such a pivot (its first coordinate:
//! `theta3` for [`Constraint::BodyCoupling`], `theta2s` for [`Constraint::KneeLock`], the
//! foot's angle for [`Constraint::FootLocked`]), and so does the first contact of a set:
//! the hip's `x_h` in its `tangential` row and `y_h` in its `normal` row (every point's
//! position is the hip's plus its chain, eq. 1-4, so those coefficients are exactly 1). The
//! pivots are substituted in an order where each row's other entries are free coordinates or
//! earlier pivots (the coupling, the knee, the feet, then the contact), so
//! `q'' = T u + d(b)`: `u` the free accelerations, `T` (rows of the pivots) and the particular
//! solution `d` by forward substitution, `T^T Phi_E^T = 0` for the eliminated rows `E`.
//!
//! # The reduced system
//! With `K` the rows kept, eq. (11) `M q'' - Phi^T F = a`, `Phi q'' = b` becomes
//! `(T^T M T) u - (Phi_K T)^T F_K = T^T (a - M d)`, `(Phi_K T) u = b_K - Phi_K d`, solved as
//! before (Cholesky of `T^T M T`, Schur complement of the kept rows, one step of refinement on
//! them). The eliminated multipliers follow from the pivots' rows of eq. (6),
//! `Phi^T F = M q'' - a`: at pivot `p` of row `r` only `r` and later pivot rows (those that
//! use `p`) are unknown, with `Phi_rp = 1`, so they come by back substitution in reverse order.
//! This is the same linear system as the full Schur complement's, solved with fewer
//! unknowns (phase B of the seven-link walker: 4 free coordinates and 1 kept row instead of 8
//! and 5, the plan `tests` below checks); `tests/kkt_elimination_vs_dense_lu.rs` compares the
//! solve with a dense LU of the whole KKT matrix.

// Index loops mirror the matrix formulas of the doc comments.
#![allow(clippy::needless_range_loop)]

use crate::constraints::{Constraint, MAX_CHUNK, MAX_ROWS};
use crate::dense::{backward_many, chol_solve_many, cholesky, cholesky_rel, forward_many};
use crate::walker::{Coordinates, MAX_DOF};

/// `i & DOF_MASK < MAX_DOF` for every `i`.
const DOF_MASK: usize = MAX_DOF - 1;
const _: () = assert!(MAX_DOF.is_power_of_two());

/// Which coordinate each row of a constraint set eliminates: fixed with the set. Indices as
/// bytes (a set has at most [`MAX_ROWS`] rows and [`MAX_DOF`] coordinates): the plan is
/// copied into the workspace by every KKT solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plan {
    /// The walker's number of coordinates the plan was made for.
    pub(crate) n: u8,
    /// Free coordinates.
    pub(crate) nr: u8,
    /// The free coordinates in order.
    keep: [u8; MAX_DOF],
    /// Number of eliminated rows (pivots).
    pub(crate) np: u8,
    /// `(row, pivot coordinate)` in substitution order.
    piv: [(u8, u8); MAX_DOF],
    /// Number of rows kept.
    pub(crate) nk: u8,
    /// The kept rows in the set's order.
    kept: [u8; MAX_ROWS],
}

impl Plan {
    /// Free coordinate `k`.
    #[inline(always)]
    fn keep(&self, k: usize) -> usize {
        // Masks, not clamps, keep the indices in range: one instruction each on the hot path
        // (`MAX_DOF` is a power of two; entries past `nr` are never used).
        self.keep[k & DOF_MASK] as usize & DOF_MASK
    }
    /// Pivot `c`: `(row, coordinate)`.
    #[inline(always)]
    fn piv(&self, c: usize) -> (usize, usize) {
        let (r, p) = self.piv[c & DOF_MASK];
        ((r as usize).min(MAX_ROWS - 1), p as usize & DOF_MASK)
    }
    /// Kept row `k`.
    #[inline(always)]
    fn kept(&self, k: usize) -> usize {
        (self.kept[k.min(MAX_ROWS - 1)] as usize).min(MAX_ROWS - 1)
    }
    /// The plan of `items` (rows numbered as [`crate::ConstraintSet`] numbers them) for the
    /// coordinates `c`.
    pub(crate) fn new(c: &Coordinates, items: &[Constraint]) -> Plan {
        let n = c.n.min(MAX_DOF);
        let mut start = Vec::with_capacity(items.len());
        let mut r = 0;
        for it in items {
            start.push(r);
            r += it.rows();
        }
        let m = r.min(MAX_ROWS);
        let mut is_pivot = [false; MAX_DOF];
        let mut row_done = [false; MAX_ROWS];
        let mut piv = [(0u8, 0u8); MAX_DOF];
        let mut np = 0;
        let mut take = |row: usize, p: Option<usize>, is_pivot: &mut [bool; MAX_DOF]| {
            if let Some(p) = p {
                if row < m && p < n && !is_pivot[p] && !row_done[row] && np < MAX_DOF {
                    is_pivot[p] = true;
                    row_done[row] = true;
                    piv[np] = (row as u8, p as u8);
                    np += 1;
                }
            }
        };
        // The linear rows, each after the pivots its other entries use (FootLocked(Two) uses
        // theta2s, KneeLock's pivot).
        let linear = [
            (Constraint::BodyCoupling, c.theta3),
            (Constraint::KneeLock, c.theta2s),
            (Constraint::FootLocked(crate::Leg::One), c.theta1f),
            (Constraint::FootLocked(crate::Leg::Two), c.theta2f),
        ];
        for (kind, p) in linear {
            if let Some(i) = items.iter().position(|it| *it == kind) {
                take(start[i], p, &mut is_pivot);
            }
        }
        // The first contact rows: x_h in a tangential row, y_h in a normal one.
        for (i, it) in items.iter().enumerate() {
            match *it {
                Constraint::PointFixed { .. } => {
                    take(start[i], Some(c.x_h), &mut is_pivot);
                    take(start[i] + 1, Some(c.y_h), &mut is_pivot);
                }
                Constraint::PointHeight { .. } => take(start[i], Some(c.y_h), &mut is_pivot),
                _ => {}
            }
        }
        let mut keep = [0u8; MAX_DOF];
        let mut nr = 0;
        for j in 0..n {
            if !is_pivot[j] {
                keep[nr] = j as u8;
                nr += 1;
            }
        }
        let mut kept = [0u8; MAX_ROWS];
        let mut nk = 0;
        for row in 0..m {
            if !row_done[row] {
                kept[nk] = row as u8;
                nk += 1;
            }
        }
        Plan {
            n: n as u8,
            nr: nr as u8,
            keep,
            np: np as u8,
            piv,
            nk: nk as u8,
            kept,
        }
    }
}

/// The factors of one reduced KKT solve, kept for the solves that share its matrix
/// ([`crate::Workspace::solve_factored`]).
#[derive(Debug, Clone)]
pub(crate) struct Reduced {
    /// Whether the last KKT solve left these factors (not the full ones).
    pub(crate) active: bool,
    pub(crate) plan: Plan,
    /// `M_q`, both triangles.
    pub(crate) mass: [[f64; MAX_DOF]; MAX_DOF],
    /// Rows of `T` at the pivots (by coordinate; the free coordinates' rows are unit rows).
    pub(crate) t: [[f64; MAX_DOF]; MAX_DOF],
    /// `Phi_K T`, by kept row.
    pub(crate) phir: [[f64; MAX_DOF]; MAX_ROWS],
    /// `L` of `T^T M T` (reciprocal diagonal), `Y = L^-1 (Phi_K T)^T`, the factor of
    /// `S = Y^T Y`.
    pub(crate) l: [[f64; MAX_DOF]; MAX_DOF],
    pub(crate) y: [[f64; MAX_DOF]; MAX_ROWS],
    pub(crate) s: [[f64; MAX_ROWS]; MAX_ROWS],
}

impl Default for Reduced {
    fn default() -> Self {
        Reduced {
            active: false,
            plan: Plan {
                n: 0,
                nr: 0,
                keep: [0; MAX_DOF],
                np: 0,
                piv: [(0, 0); MAX_DOF],
                nk: 0,
                kept: [0; MAX_ROWS],
            },
            mass: [[0.0; MAX_DOF]; MAX_DOF],
            t: [[0.0; MAX_DOF]; MAX_DOF],
            phir: [[0.0; MAX_DOF]; MAX_ROWS],
            l: [[0.0; MAX_DOF]; MAX_DOF],
            y: [[0.0; MAX_DOF]; MAX_ROWS],
            s: [[0.0; MAX_ROWS]; MAX_ROWS],
        }
    }
}

/// Why a reduced factorization failed: the reduced mass matrix at a free coordinate, or the
/// Schur complement at a kept row (the set's row index).
pub(crate) enum FactorError {
    Mass { coord: usize, value: f64 },
    Rows { row: usize, value: f64 },
}

impl Reduced {
    /// Factor the system of `phi` (the full rows) with `self.mass` holding `M_q`'s lower
    /// triangle (the upper is filled here): `T`, `T^T M T = L L^T`, `Phi_K T`, `Y`, `S`.
    #[inline(always)]
    pub(crate) fn factor(
        &mut self,
        plan: &Plan,
        phi: &[[f64; MAX_DOF]; MAX_ROWS],
    ) -> Result<(), FactorError> {
        // Constant dimensions for the compass gait's and the seven-link walker's sets: the
        // loops unroll.
        match (plan.n as usize, plan.nr as usize) {
            (4, 1) => self.factor_with::<2>(4, 1, plan, phi),
            (4, 2) => self.factor_with::<2>(4, 2, plan, phi),
            (4, 3) => self.factor_with::<4>(4, 3, plan, phi),
            (8, 2) => self.factor_with::<2>(8, 2, plan, phi),
            (8, 3) => self.factor_with::<4>(8, 3, plan, phi),
            (8, 4) => self.factor_with::<4>(8, 4, plan, phi),
            (8, 5) => self.factor_with::<MAX_DOF>(8, 5, plan, phi),
            (8, 6) => self.factor_with::<MAX_DOF>(8, 6, plan, phi),
            (n, nr) => self.factor_with::<MAX_DOF>(n, nr, plan, phi),
        }
    }

    /// [`Reduced::factor`] for `n` coordinates, `nr <= W` of them free: the loops over free
    /// coordinates run over `W` entries (a power of two, so they vectorize whole).
    #[inline(always)]
    fn factor_with<const W: usize>(
        &mut self,
        n: usize,
        nr: usize,
        plan: &Plan,
        phi: &[[f64; MAX_DOF]; MAX_ROWS],
    ) -> Result<(), FactorError> {
        self.active = false;
        self.plan = *plan;
        let (n, nr, np, nk) = (
            n.min(MAX_DOF),
            nr.min(W),
            (plan.np as usize).min(MAX_DOF),
            (plan.nk as usize).min(MAX_ROWS),
        );
        for i in 0..n {
            for j in 0..i {
                self.mass[j][i] = self.mass[i][j];
            }
        }
        // The pivots' coordinates.
        let mut pc = [0usize; MAX_DOF];
        for a in 0..np {
            pc[a] = plan.piv(a).1;
        }
        // The loops over free coordinates run over W entries: the rows of T, M T and T^T M T
        // are zero past nr, and fixed-length loops vectorize.
        const { assert!(W <= MAX_DOF) };
        // T at the pivots, in substitution order: T_p = -sum_{j != p} Phi_rj T_j, the free
        // coordinates' T_j unit rows and the pivots' earlier rows (a row has no entry on a
        // later pivot: the order of [`Plan::new`]).
        for c in 0..np {
            let (r, p) = (plan.piv(c).0, pc[c]);
            let phr = &phi[r];
            let mut tp = [0.0; MAX_DOF];
            for b in 0..nr {
                tp[b] = -phr[plan.keep(b)];
            }
            for &pe in &pc[..c] {
                let (v, te) = (phr[pe], &self.t[pe]);
                for b in 0..W {
                    tp[b] -= v * te[b];
                }
            }
            self.t[p] = tp;
        }
        // M T (every row), then T^T M T (whole rows; the Cholesky reads the lower triangle).
        // Pivot by pivot, every row at once: the rows' sums are independent chains side by
        // side (each row's terms are still added in the pivots' order). No test for M's zeros
        // (the legs' angles do not couple): a branch whose pattern changes with the set
        // mispredicts more than the product costs. `M_ip = M_pi`: row p is read.
        let mut mt = [[0.0; MAX_DOF]; MAX_DOF];
        for i in 0..n {
            let mi = &self.mass[i];
            for b in 0..nr {
                mt[i][b] = mi[plan.keep(b)];
            }
        }
        for &p in &pc[..np] {
            let (mp, tp) = (&self.mass[p], &self.t[p]);
            for i in 0..n {
                let mip = mp[i];
                for b in 0..W {
                    mt[i][b] += mip * tp[b];
                }
            }
        }
        for a in 0..nr {
            self.l[a] = mt[plan.keep(a)];
        }
        for &p in &pc[..np] {
            let (tp, mtp) = (&self.t[p], &mt[p]);
            for a in 0..nr {
                let tpa = tp[a];
                for b in 0..W {
                    self.l[a][b] += tpa * mtp[b];
                }
            }
        }
        cholesky(&mut self.l, nr).map_err(|(k, value)| FactorError::Mass {
            coord: plan.keep(k),
            value,
        })?;
        // Phi_K T.
        for k in 0..nk {
            let r = plan.kept(k);
            let mut row = [0.0; MAX_DOF];
            for b in 0..nr {
                row[b] = phi[r][plan.keep(b)];
            }
            for &p in &pc[..np] {
                let v = phi[r][p];
                if v != 0.0 {
                    let tp = &self.t[p];
                    for b in 0..W {
                        row[b] += v * tp[b];
                    }
                }
            }
            self.phir[k] = row;
        }
        schur_rows(nr, nk, &self.l, &self.phir, &mut self.y, &mut self.s).map_err(
            |(k, value)| FactorError::Rows {
                row: plan.kept(k),
                value,
            },
        )?;
        self.active = true;
        Ok(())
    }

    /// Solve `M x - Phi^T y = a`, `Phi x = b` in place for up to [`MAX_CHUNK`] right-hand
    /// sides side by side (`a` becomes `x`, `b` becomes `y`; `phi` the full rows the factors
    /// were made from), with one step of refinement on the kept rows when `refine`. The
    /// columns' substitutions are independent chains, interleaved. Without `multipliers`,
    /// `b` gets the kept rows' multipliers only (the eliminated rows' recovery is skipped).
    #[inline(always)]
    pub(crate) fn solve(
        &self,
        phi: &[[f64; MAX_DOF]; MAX_ROWS],
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
        refine: bool,
        multipliers: bool,
    ) {
        let kc = a.len().min(b.len());
        if kc <= 1 {
            self.solve_k::<1>(phi, a, b, refine, multipliers);
        } else if kc <= 4 {
            self.solve_k::<4>(phi, a, b, refine, multipliers);
        } else {
            self.solve_k::<MAX_CHUNK>(phi, a, b, refine, multipliers);
        }
    }

    /// [`Reduced::solve`] with scratch for `K` columns.
    #[inline(always)]
    fn solve_k<const K: usize>(
        &self,
        phi: &[[f64; MAX_DOF]; MAX_ROWS],
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
        refine: bool,
        multipliers: bool,
    ) {
        match (self.plan.n as usize, self.plan.nr as usize) {
            (4, 1) => self.solve_with::<K, 2>(4, 1, phi, a, b, refine, multipliers),
            (4, 2) => self.solve_with::<K, 2>(4, 2, phi, a, b, refine, multipliers),
            (4, 3) => self.solve_with::<K, 4>(4, 3, phi, a, b, refine, multipliers),
            (8, 2) => self.solve_with::<K, 2>(8, 2, phi, a, b, refine, multipliers),
            (8, 3) => self.solve_with::<K, 4>(8, 3, phi, a, b, refine, multipliers),
            (8, 4) => self.solve_with::<K, 4>(8, 4, phi, a, b, refine, multipliers),
            (8, 5) => self.solve_with::<K, MAX_DOF>(8, 5, phi, a, b, refine, multipliers),
            (8, 6) => self.solve_with::<K, MAX_DOF>(8, 6, phi, a, b, refine, multipliers),
            (n, nr) => self.solve_with::<K, MAX_DOF>(n, nr, phi, a, b, refine, multipliers),
        }
    }

    /// [`Reduced::solve`] for `n` coordinates, `nr <= W` of them free (as for
    /// [`Reduced::factor`]), at most `K` columns.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn solve_with<const K: usize, const W: usize>(
        &self,
        n: usize,
        nr: usize,
        phi: &[[f64; MAX_DOF]; MAX_ROWS],
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
        refine: bool,
        multipliers: bool,
    ) {
        let plan = &self.plan;
        let (n, nr, np, nk) = (
            n.min(MAX_DOF),
            nr.min(W),
            (plan.np as usize).min(MAX_DOF),
            (plan.nk as usize).min(MAX_ROWS),
        );
        const { assert!(W <= MAX_DOF) };
        let kc = a.len().min(b.len()).min(K);
        let (a, b) = (&mut a[..kc], &mut b[..kc]);
        let pv = |c: usize| plan.piv(c);
        // The particular solutions d (nonzero at the pivots only), by forward substitution.
        let mut d = [[0.0; MAX_DOF]; K];
        for c in 0..np {
            let (r, p) = pv(c);
            for (dc, bc) in d.iter_mut().zip(b.iter()) {
                let mut v = bc[r];
                for e in 0..c {
                    let (_, pe) = pv(e);
                    v -= phi[r][pe] * dc[pe];
                }
                dc[p] = v;
            }
        }
        // g = a - M d, then w = T^T g (F_r).
        let mut w = [[0.0; MAX_DOF]; K];
        for ((wc, ac), dc) in w.iter_mut().zip(a.iter()).zip(d.iter()) {
            let mut g = *ac;
            for c in 0..np {
                let (_, p) = pv(c);
                // Zero at a joint row's pivot (its right-hand side is zero without Baumgarte
                // terms, and so its tangents').
                let (dp, mp) = (dc[p], &self.mass[p]);
                if dp != 0.0 {
                    for i in 0..n {
                        g[i] -= mp[i] * dp;
                    }
                }
            }
            for k in 0..nr {
                wc[k] = g[plan.keep(k)];
            }
            for c in 0..np {
                let (_, p) = pv(c);
                let (gp, tp) = (g[p], &self.t[p]);
                for k in 0..W {
                    wc[k] += tp[k] * gp;
                }
            }
        }
        // The kept rows' right-hand sides b_K - Phi_K d.
        let mut lk = [[0.0; MAX_ROWS]; K];
        for ((lc, bc), dc) in lk.iter_mut().zip(b.iter()).zip(d.iter()) {
            for k in 0..nk {
                let r = plan.kept(k);
                let mut v = bc[r];
                for c in 0..np {
                    let (_, p) = pv(c);
                    v -= phi[r][p] * dc[p];
                }
                lc[k] = v;
            }
        }
        let bk = lk;
        // The reduced Schur solve: w = L^-1 F_r, S lk = bk - Y^T w, u = L^-T (w + Y lk).
        forward_many(&self.l, nr, &mut w[..kc]);
        for (lc, wc) in lk.iter_mut().zip(w.iter()).take(kc) {
            for k in 0..nk {
                let yk = &self.y[k];
                let mut v = lc[k];
                for j in 0..nr {
                    v -= yk[j] * wc[j];
                }
                lc[k] = v;
            }
        }
        chol_solve_many(&self.s, nk, &mut lk[..kc]);
        let mut u = w;
        self.back_from_rows::<W>(nr, nk, &lk[..kc], &mut u[..kc]);
        if refine && nk > 0 {
            let mut dl = [[0.0; MAX_ROWS]; K];
            for ((dlc, bc), uc) in dl.iter_mut().zip(bk.iter()).zip(u.iter()).take(kc) {
                for k in 0..nk {
                    let pk = &self.phir[k];
                    let mut v = bc[k];
                    for j in 0..nr {
                        v -= pk[j] * uc[j];
                    }
                    dlc[k] = v;
                }
            }
            chol_solve_many(&self.s, nk, &mut dl[..kc]);
            let mut du = [[0.0; MAX_DOF]; K];
            self.back_from_rows::<W>(nr, nk, &dl[..kc], &mut du[..kc]);
            for c in 0..kc {
                for j in 0..W {
                    u[c][j] += du[c][j];
                }
                for k in 0..nk {
                    lk[c][k] += dl[c][k];
                }
            }
        }
        for c in 0..kc {
            let (uc, dc) = (&u[c], &d[c]);
            // x = T u + d.
            let mut x = [0.0; MAX_DOF];
            for k in 0..nr {
                x[plan.keep(k)] = uc[k];
            }
            for e in 0..np {
                let (_, p) = pv(e);
                let tp = &self.t[p];
                let mut v = dc[p];
                for k in 0..nr {
                    v += tp[k] * uc[k];
                }
                x[p] = v;
            }
            // The multipliers: the kept ones, then the eliminated ones from the pivots' rows
            // of Phi^T y = M x - a, in reverse substitution order. M x by columns (M
            // symmetric): independent fixed-length sums, not one dot product after another.
            let mut y = [0.0; MAX_ROWS];
            for k in 0..nk {
                y[plan.kept(k)] = lk[c][k];
            }
            if !multipliers {
                a[c] = x;
                b[c] = y;
                continue;
            }
            let mut mx = [0.0; MAX_DOF];
            for j in 0..n {
                let (mj, xj) = (&self.mass[j], x[j]);
                for i in 0..n {
                    mx[i] += mj[i] * xj;
                }
            }
            let ac = &a[c];
            for e in (0..np).rev() {
                let (r, p) = pv(e);
                let mut v = mx[p] - ac[p];
                for k in 0..nk {
                    let rk = plan.kept(k);
                    v -= phi[rk][p] * y[rk];
                }
                for f in e + 1..np {
                    let (rf, _) = pv(f);
                    v -= phi[rf][p] * y[rf];
                }
                y[r] = v;
            }
            a[c] = x;
            b[c] = y;
        }
    }
}

impl Reduced {
    /// `u <- L^-T (u + Y l)` for each column (the last substitution of the Schur solve).
    #[inline(always)]
    fn back_from_rows<const W: usize>(
        &self,
        nr: usize,
        nk: usize,
        l: &[[f64; MAX_ROWS]],
        u: &mut [[f64; MAX_DOF]],
    ) {
        for (uc, lc) in u.iter_mut().zip(l.iter()) {
            for k in 0..nk.min(MAX_ROWS) {
                let (yk, lv) = (&self.y[k], lc[k]);
                for j in 0..W {
                    uc[j] += yk[j] * lv;
                }
            }
        }
        backward_many(&self.l, nr, u);
    }
}

/// `Y = L^-1 Phi^T` (by rows of `phi`) and `S = Y^T Y`, then the Cholesky factor of `S` in
/// place, for `n` coordinates and `m` rows. Fails with `(row, pivot)` at a dependent row.
#[inline(always)]
pub(crate) fn schur_rows(
    n: usize,
    m: usize,
    l: &[[f64; MAX_DOF]; MAX_DOF],
    phi: &[[f64; MAX_DOF]; MAX_ROWS],
    y: &mut [[f64; MAX_DOF]; MAX_ROWS],
    s: &mut [[f64; MAX_ROWS]; MAX_ROWS],
) -> Result<(), (usize, f64)> {
    let (n, m) = (n.min(MAX_DOF), m.min(MAX_ROWS));
    // The rows of Phi are sparse (the linear rows have two or three entries, late in q): row
    // r of Y = L^-1 Phi^T is zero before the first nonzero of Phi's row r, so its forward
    // substitution, and the dot products of S, start there.
    let mut first = [0usize; MAX_ROWS];
    for r in 0..m {
        y[r] = phi[r];
        first[r] = phi[r][..n].iter().position(|&v| v != 0.0).unwrap_or(n);
    }
    // All rows at once, row of L by row of L: the m substitutions are independent, so they
    // proceed side by side instead of one latency-bound chain after another.
    for i in 0..n {
        let li = &l[i];
        for r in 0..m {
            if i < first[r] {
                continue;
            }
            let yr = &mut y[r];
            let mut v = yr[i];
            for k in first[r]..i {
                v -= li[k] * yr[k];
            }
            yr[i] = v * li[i];
        }
    }
    let mut smax: f64 = 0.0;
    for a in 0..m {
        let ya = &y[a];
        for b in 0..=a {
            let yb = &y[b];
            let mut v = 0.0;
            for k in first[a].max(first[b])..n {
                v += ya[k] * yb[k];
            }
            s[a][b] = v;
        }
        smax = smax.max(s[a][a]);
    }
    cholesky_rel(s, m, 1e-13 * smax)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Leg, Point, Walker, WalkerParams};

    /// The module docs' example: phase B of the seven-link walker (coupling, heel 1 fixed,
    /// toe 1 on the ground, foot 2 locked) leaves 4 free coordinates and 1 row of its 5.
    #[test]
    fn phase_b_keeps_four_coordinates_and_the_toe_row() {
        let w = Walker::new(WalkerParams::seven_link()).unwrap();
        let c = *w.coords();
        let items = [
            Constraint::BodyCoupling,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: [0.0; 2],
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::One),
                height: 0.0,
            },
            Constraint::FootLocked(Leg::Two),
        ];
        let plan = Plan::new(&c, &items);
        assert_eq!((plan.n, plan.nr, plan.np, plan.nk), (8, 4, 4, 1));
        let free: Vec<usize> = (0..4).map(|k| plan.keep(k)).collect();
        assert_eq!(
            free,
            [c.theta1, c.theta2, c.theta2s.unwrap(), c.theta1f.unwrap()]
        );
        // Rows: body.coupling 0, heel1.tangential 1, heel1.normal 2, toe1.normal 3, ankle2 4.
        assert_eq!(plan.kept(0), 3);
        let pivots: Vec<(usize, usize)> = (0..4).map(|k| plan.piv(k)).collect();
        assert_eq!(
            pivots,
            [
                (0, c.theta3.unwrap()),
                (4, c.theta2f.unwrap()),
                (1, c.x_h),
                (2, c.y_h)
            ]
        );
    }
}
