//! The small dense kernels of the solves: Cholesky factors with reciprocal pivots and the
//! triangular substitutions that use them, on fixed-capacity arrays (no allocation), for the
//! KKT and impact systems of eq. (11) and (15) ([`crate::constraints`]) and their derivatives
//! ([`crate::derivatives`]).

// Index loops mirror the Cholesky recurrences.
#![allow(clippy::needless_range_loop)]

/// In-place Cholesky `A = L L^T` of the leading n x n block (lower triangle read and
/// written), with the *reciprocals* `1 / L_jj` stored on the diagonal: the substitutions
/// ([`forward`], [`backward`]) multiply by them instead of dividing (a division's latency is
/// several multiplications', and the substitutions are chains of them). Fails with
/// `(pivot, value)` at a pivot that is not positive and finite.
#[inline(always)]
pub(crate) fn cholesky<const N: usize>(
    a: &mut [[f64; N]; N],
    n: usize,
) -> Result<(), (usize, f64)> {
    cholesky_rel(a, n, 0.0)
}

/// [`cholesky`] with pivots required above `min_pivot` (a bound relative to the matrix's
/// scale rejects numerically dependent rows of a Schur complement).
#[inline(always)]
pub(crate) fn cholesky_rel<const N: usize>(
    a: &mut [[f64; N]; N],
    n: usize,
    min_pivot: f64,
) -> Result<(), (usize, f64)> {
    let n = n.min(N);
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        // Not above the bound, infinite or NaN.
        if !(d > min_pivot && d < f64::INFINITY) {
            return Err((j, d));
        }
        let r = 1.0 / d.sqrt();
        a[j][j] = r;
        let (top, bottom) = a.split_at_mut(j + 1);
        let aj = &top[j];
        for ai in bottom.iter_mut().take(n - j - 1) {
            let mut s = ai[j];
            for k in 0..j {
                s -= ai[k] * aj[k];
            }
            ai[j] = s * r;
        }
    }
    Ok(())
}

/// Solve `L x = b` in place (forward substitution), `L` from [`cholesky`] (reciprocal
/// diagonal).
#[inline(always)]
pub(crate) fn forward<const N: usize>(l: &[[f64; N]; N], n: usize, b: &mut [f64; N]) {
    let n = n.min(N);
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s * l[i][i];
    }
}

/// Solve `L^T x = b` in place (backward substitution), `L` from [`cholesky`] (reciprocal
/// diagonal).
#[inline(always)]
pub(crate) fn backward<const N: usize>(l: &[[f64; N]; N], n: usize, b: &mut [f64; N]) {
    let n = n.min(N);
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s * l[i][i];
    }
}

#[inline(always)]
pub(crate) fn chol_solve<const N: usize>(l: &[[f64; N]; N], n: usize, b: &mut [f64; N]) {
    forward(l, n, b);
    backward(l, n, b);
}

/// [`forward`] on several right-hand sides side by side (their substitutions are independent
/// chains, interleaved).
#[inline(always)]
pub(crate) fn forward_many<const N: usize>(l: &[[f64; N]; N], n: usize, xs: &mut [[f64; N]]) {
    let n = n.min(N);
    for i in 0..n {
        let li = &l[i];
        for x in xs.iter_mut() {
            let mut s = x[i];
            for k in 0..i {
                s -= li[k] * x[k];
            }
            x[i] = s * li[i];
        }
    }
}

/// [`backward`] on several right-hand sides side by side.
#[inline(always)]
pub(crate) fn backward_many<const N: usize>(l: &[[f64; N]; N], n: usize, xs: &mut [[f64; N]]) {
    let n = n.min(N);
    for i in (0..n).rev() {
        for x in xs.iter_mut() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k][i] * x[k];
            }
            x[i] = s * l[i][i];
        }
    }
}

/// [`chol_solve`] on several right-hand sides side by side.
#[inline(always)]
pub(crate) fn chol_solve_many<const N: usize>(l: &[[f64; N]; N], n: usize, xs: &mut [[f64; N]]) {
    forward_many(l, n, xs);
    backward_many(l, n, xs);
}
