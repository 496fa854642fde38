//! The mass matrix `M_q` (eq. 8) and the generalized forces `F_q` (eq. 9) in closed form, for
//! the KKT solve's hot path: the sums over point masses are done once, when the walker is
//! built, and each evaluation is a few products per pair of coordinates.
//!
//! # Derivation
//! Every point is the hip plus rotated constant vectors, `p_k = (x_h, y_h) + sum_t R(q_t) c_t`
//! (eq. 1-4), so `dp_k/dq_i = sum_{t: idx t = i} J R(q_i) c_t` with `J` the quarter turn, and
//! `J` and the rotations commute. For two angles `i`, `j` with `D = q_j - q_i`,
//! `(J R_i c1) . (J R_j c2) = c1^T R(D) c2 = A cos D + B sin D`, with `A = c1 . c2` and
//! `B = c1_y c2_x - c1_x c2_y`. Summed over the masses and their ordered pairs of terms:
//! - `M_ij = A_ij cos D + B_ij sin D` (`A_ij`, `B_ij` the sums of `m A`, `m B` over the term
//!   pairs with `idx t1 = i`, `idx t2 = j`); `M_ii = A_ii`, a constant; the rotors (feet with
//!   inertia) add theirs;
//! - the hip rows: with `C_i = sum m c_t` over the terms on `i`, `M_i,x_h = -(s_i C_ix + c_i C_iy)`,
//!   `M_i,y_h = c_i C_ix - s_i C_iy`, `M_x_h,x_h = M_y_h,y_h = sum m`;
//! - `F_q = sum m (dp_k/dq)^T (g - a_k)` with the convective acceleration
//!   `a_k = -sum_t R(q_t) c_t w_t^2` (`w = qdot`): gravity gives `g_x M_i,x_h + g_y M_i,y_h` on an
//!   angle, the convective part `(J R_i c1) . (R_j c2) w_j^2 = c1^T R(D - pi/2) c2 w_j^2`, so
//!   `F_i += w_j^2 (A_ij sin D - B_ij cos D)` (the term `j = i` cancels: `B_ii = 0`), and on
//!   the hip `F_x_h += w_i^2 M_i,y_h`, `F_y_h -= w_i^2 M_i,x_h`.
//!
//! [`crate::Walker::mass_matrix_into`] and [`crate::Walker::generalized_forces_into`] keep the
//! sums over masses (the definitions); `tests/kkt_elimination_vs_dense_lu.rs` solves the KKT
//! system from those and compares.

use crate::derivatives::{G_COLS, G_RATES};
use crate::walker::MAX_DOF;

/// One point mass as the terms `(coordinate index, c)` of its chain and its mass.
pub(crate) type MassTerms = (Vec<(usize, [f64; 2])>, f64);

/// Most pairs of angles `(i > j)` with a mass on both.
const MAX_PAIRS: usize = MAX_DOF * (MAX_DOF - 1) / 2;

/// The constants of `M_q` and `F_q` in closed form (module docs).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Assembly {
    /// The angles that carry a mass, in order.
    angles: [usize; MAX_DOF],
    na: usize,
    /// `C_i = sum m c_t` over the terms on angle `i`.
    lin: [[f64; 2]; MAX_DOF],
    /// `M_ii`: `A_ii` plus a rotor's inertia.
    diag: [f64; MAX_DOF],
    /// `(i, j, A_ij, B_ij)` with `i > j`.
    pairs: [(usize, usize, f64, f64); MAX_PAIRS],
    npairs: usize,
    /// `sum m`.
    mass_sum: f64,
}

impl Assembly {
    /// The constants of the masses `(terms (index, c) of the chain, mass)` and the rotors
    /// `(index, inertia)`, for `n` coordinates (`x_h`, `y_h` first).
    pub(crate) fn new(
        n: usize,
        masses: &[MassTerms],
        rotors: &[(usize, f64)],
        mass_sum: f64,
    ) -> Assembly {
        let n = n.min(MAX_DOF);
        let mut lin = [[0.0; 2]; MAX_DOF];
        let mut diag = [0.0; MAX_DOF];
        let mut carries = [false; MAX_DOF];
        let mut pair_ab = [[(0.0, 0.0); MAX_DOF]; MAX_DOF];
        let mut pair_on = [[false; MAX_DOF]; MAX_DOF];
        for (terms, m) in masses {
            for &(i, c1) in terms {
                let i = i.min(MAX_DOF - 1);
                carries[i] = true;
                lin[i][0] += m * c1[0];
                lin[i][1] += m * c1[1];
                for &(j, c2) in terms {
                    let j = j.min(MAX_DOF - 1);
                    let a = m * (c1[0] * c2[0] + c1[1] * c2[1]);
                    let b = m * (c1[1] * c2[0] - c1[0] * c2[1]);
                    if i == j {
                        diag[i] += a;
                    } else if i > j {
                        pair_ab[i][j].0 += a;
                        pair_ab[i][j].1 += b;
                        pair_on[i][j] = true;
                    }
                }
            }
        }
        for &(f, inertia) in rotors {
            diag[f.min(MAX_DOF - 1)] += inertia;
        }
        let mut angles = [0usize; MAX_DOF];
        let mut na = 0;
        for i in 2..n {
            if carries[i] || diag[i] != 0.0 {
                angles[na] = i;
                na += 1;
            }
        }
        let mut pairs = [(0usize, 0usize, 0.0, 0.0); MAX_PAIRS];
        let mut npairs = 0;
        for i in 0..n {
            for j in 0..i {
                if pair_on[i][j] && npairs < MAX_PAIRS {
                    let (a, b) = pair_ab[i][j];
                    pairs[npairs] = (i, j, a, b);
                    npairs += 1;
                }
            }
        }
        Assembly {
            angles,
            na,
            lin,
            diag,
            pairs,
            npairs,
            mass_sum,
        }
    }

    /// `(M_i,x_h, M_i,y_h)` of angle `i`: `J R(q_i) C_i`.
    #[inline(always)]
    fn hip_entries(&self, i: usize, s: &[f64; MAX_DOF], c: &[f64; MAX_DOF]) -> (f64, f64) {
        let [cx, cy] = self.lin[i];
        let (si, ci) = (s[i], c[i]);
        (-(si * cx + ci * cy), ci * cx - si * cy)
    }

    /// The lower triangle of `M_q` into `l` (rows `..n` zeroed first) and `F_q` without the
    /// joint torques into `f`, at the angles' sines `s` and cosines `c` and the velocity `qd`,
    /// with gravity `g` (module docs).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn assemble(
        &self,
        n: usize,
        s: &[f64; MAX_DOF],
        c: &[f64; MAX_DOF],
        qd: &[f64],
        g: [f64; 2],
        l: &mut [[f64; MAX_DOF]; MAX_DOF],
        f: &mut [f64; MAX_DOF],
    ) {
        let n = n.min(MAX_DOF);
        for row in l.iter_mut().take(n) {
            *row = [0.0; MAX_DOF];
        }
        *f = [0.0; MAX_DOF];
        let mut w2 = [0.0; MAX_DOF];
        for (k, v) in qd.iter().take(n).enumerate() {
            w2[k] = v * v;
        }
        l[0][0] = self.mass_sum;
        l[1][1] = self.mass_sum;
        let (mut fx, mut fy) = (self.mass_sum * g[0], self.mass_sum * g[1]);
        for &i in &self.angles[..self.na.min(MAX_DOF)] {
            let i = i.min(MAX_DOF - 1);
            let (mx, my) = self.hip_entries(i, s, c);
            let li = &mut l[i];
            li[0] = mx;
            li[1] = my;
            li[i] = self.diag[i];
            f[i] = g[0] * mx + g[1] * my;
            fx += w2[i] * my;
            fy -= w2[i] * mx;
        }
        f[0] = fx;
        f[1] = fy;
        for &(i, j, a, b) in &self.pairs[..self.npairs.min(MAX_PAIRS)] {
            let (i, j) = (i.min(MAX_DOF - 1), j.min(MAX_DOF - 1));
            let (cd, sd) = cos_sin_difference(i, j, s, c);
            l[i][j] = a * cd + b * sd;
            let h = a * sd - b * cd;
            f[i] += w2[j] * h;
            f[j] -= w2[i] * h;
        }
    }

    /// The derivatives of `R = M_q q'' - F_q` (without the joint torques) with respect to the
    /// angles (angle `j` at column `j - 2`) and their rates (at [`G_RATES`]` + j - 2`) at a
    /// fixed `q''`, added to `gm` (`R` does not depend on `x_h`, `y_h` or their rates): the
    /// state part of the KKT solve's tangents
    /// ([`crate::derivatives`]). From the closed form (module docs), with
    /// `dM_i,x_h/dq_i = -M_i,y_h`, `dM_i,y_h/dq_i = M_i,x_h` and, for a pair, `dM_ij/dD = -h`,
    /// `dh/dD = M_ij` (`h = A_ij sin D - B_ij cos D`, `D = q_j - q_i`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn state_jacobian(
        &self,
        s: &[f64; MAX_DOF],
        c: &[f64; MAX_DOF],
        qd: &[f64],
        qdd: &[f64; MAX_DOF],
        g: [f64; 2],
        gm: &mut [[f64; G_COLS]; MAX_DOF],
    ) {
        let w = |k: usize| qd.get(k).copied().unwrap_or(0.0);
        for &i in &self.angles[..self.na.min(MAX_DOF)] {
            let i = i.min(MAX_DOF - 1);
            let (mx, my) = self.hip_entries(i, s, c);
            let wi = w(i);
            let (ci, vi) = (i.max(2) - 2, G_RATES + i.max(2) - 2);
            gm[0][ci] += -my * qdd[i] - wi * wi * mx;
            gm[1][ci] += mx * qdd[i] - wi * wi * my;
            gm[i][ci] += -my * (qdd[0] - g[0]) + mx * (qdd[1] - g[1]);
            gm[0][vi] += -2.0 * wi * my;
            gm[1][vi] += 2.0 * wi * mx;
        }
        for &(i, j, a, b) in &self.pairs[..self.npairs.min(MAX_PAIRS)] {
            let (i, j) = (i.min(MAX_DOF - 1), j.min(MAX_DOF - 1));
            let (cd, sd) = cos_sin_difference(i, j, s, c);
            let m = a * cd + b * sd;
            let h = a * sd - b * cd;
            let (wi, wj) = (w(i), w(j));
            let ei = -h * qdd[j] - wj * wj * m;
            let ej = -h * qdd[i] + wi * wi * m;
            // Pairs are of angles: i > j >= 2.
            let (ci, cj) = (i.max(2) - 2, j.max(2) - 2);
            gm[i][cj] += ei;
            gm[i][ci] -= ei;
            gm[j][cj] += ej;
            gm[j][ci] -= ej;
            gm[i][G_RATES + cj] -= 2.0 * wj * h;
            gm[j][G_RATES + ci] += 2.0 * wi * h;
        }
    }
}

/// `(cos D, sin D)` of `D = q_j - q_i` from the angles' sines and cosines.
#[inline(always)]
fn cos_sin_difference(i: usize, j: usize, s: &[f64; MAX_DOF], c: &[f64; MAX_DOF]) -> (f64, f64) {
    (c[j] * c[i] + s[j] * s[i], s[j] * c[i] - c[j] * s[i])
}
