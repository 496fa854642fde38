//! nalgebra against faer at the sizes of the multiple-shooting Newton systems (issue 12):
//! a square solve by LU with partial pivoting, and the minimum-norm solution of an
//! underdetermined system (more unknowns than equations: Gauss-Newton with free paths).
//!
//! Sizes: a seven-link gait of about 8 phases, each with its start state in minimal
//! coordinates (4 to 10 numbers) and a duration, plus free configuration paths, gives 40 to
//! 100 unknowns; full coordinates give up to about 150. The matrices are random but
//! well-conditioned (diagonally weighted), and the same for both libraries.
//!
//! Run: `cargo bench --bench linear_algebra`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use faer::linalg::solvers::Solve;
use std::hint::black_box;

/// A deterministic pseudo-random entry in [-1, 1) (a 64-bit LCG, so the bench needs no RNG
/// crate), plus `n` on the diagonal of the leading square block for conditioning.
fn entry(i: usize, j: usize, n: usize) -> f64 {
    let mut s = (i as u64 + 1)
        .wrapping_mul(6364136223846793005)
        .wrapping_add((j as u64 + 1).wrapping_mul(1442695040888963407));
    s ^= s >> 29;
    s = s.wrapping_mul(0xbf58476d1ce4e5b9);
    s ^= s >> 32;
    let u = (s >> 11) as f64 / (1u64 << 53) as f64;
    2.0 * u - 1.0 + if i == j { n as f64 } else { 0.0 }
}

fn square(c: &mut Criterion) {
    let mut g = c.benchmark_group("lu_solve");
    for n in [40usize, 70, 100, 150] {
        let na = nalgebra::DMatrix::from_fn(n, n, |i, j| entry(i, j, n));
        let nb = nalgebra::DVector::from_fn(n, |i, _| entry(i, n, 0));
        let fa = faer::Mat::from_fn(n, n, |i, j| entry(i, j, n));
        let fb = faer::Mat::from_fn(n, 1, |i, _| entry(i, n, 0));
        // The two must agree before their speed means anything.
        let x1 = na.clone().lu().solve(&nb).expect("nalgebra LU: singular");
        let x2 = fa.partial_piv_lu().solve(&fb);
        let diff = (0..n)
            .map(|i| (x1[i] - x2[(i, 0)]).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "LU solutions differ by {diff:e} at n = {n}");
        g.bench_with_input(BenchmarkId::new("nalgebra", n), &n, |b, _| {
            b.iter(|| black_box(na.clone().lu().solve(&nb)))
        });
        g.bench_with_input(BenchmarkId::new("faer", n), &n, |b, _| {
            b.iter(|| black_box(fa.partial_piv_lu().solve(&fb)))
        });
    }
    g.finish();
}

fn min_norm(c: &mut Criterion) {
    let mut g = c.benchmark_group("min_norm");
    // m equations, n = m + 8 unknowns (eight free configuration paths).
    for m in [40usize, 70, 100] {
        let n = m + 8;
        let na = nalgebra::DMatrix::from_fn(m, n, |i, j| entry(i, j, m));
        let nb = nalgebra::DVector::from_fn(m, |i, _| entry(i, n, 0));
        let fa = faer::Mat::from_fn(m, n, |i, j| entry(i, j, m));
        let fb = faer::Mat::from_fn(m, 1, |i, _| entry(i, n, 0));
        // nalgebra: x = A^T (A A^T)^-1 b by Cholesky of the m x m Gram matrix, and by SVD;
        // faer: x = A^+ b by its SVD pseudo-inverse.
        let gram = |a: &nalgebra::DMatrix<f64>, b: &nalgebra::DVector<f64>| {
            let aat = a * a.transpose();
            aat.cholesky().map(|ch| a.transpose() * ch.solve(b))
        };
        let x1 = gram(&na, &nb).expect("Gram matrix not positive definite");
        let x2 = fa.thin_svd().expect("faer SVD").pseudoinverse() * &fb;
        let x3 = na.clone().svd(true, true).solve(&nb, 1e-14).expect("SVD");
        let diff = (0..n)
            .map(|i| (x1[i] - x2[(i, 0)]).abs().max((x1[i] - x3[i]).abs()))
            .fold(0.0, f64::max);
        assert!(
            diff < 1e-10,
            "min-norm solutions differ by {diff:e} at m = {m}"
        );
        g.bench_with_input(BenchmarkId::new("nalgebra_gram_cholesky", m), &m, |b, _| {
            b.iter(|| black_box(gram(&na, &nb)))
        });
        g.bench_with_input(BenchmarkId::new("nalgebra_svd", m), &m, |b, _| {
            b.iter(|| black_box(na.clone().svd(true, true).solve(&nb, 1e-14)))
        });
        g.bench_with_input(BenchmarkId::new("faer_svd", m), &m, |b, _| {
            b.iter(|| black_box(fa.thin_svd().map(|s| s.pseudoinverse() * &fb)))
        });
    }
    g.finish();
}

criterion_group!(benches, square, min_norm);
criterion_main!(benches);
