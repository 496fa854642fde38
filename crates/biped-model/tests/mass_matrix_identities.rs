//! The mass matrix `M_q = T^T M T` (eq. 8) of point masses is symmetric positive definite
//! whenever the masses span every coordinate, and `0.5 qdot^T M_q qdot` is the kinetic energy
//! `sum 0.5 m |v|^2` of the point masses, each velocity computed from its own chain. Checked
//! on seeded random states of both presets.

mod common;
use approx::assert_abs_diff_eq;
use biped_model::{Walker, WalkerParams};
use common::*;

#[test]
fn mass_matrix_is_spd_and_gives_the_kinetic_energy() {
    for params in [WalkerParams::seven_link(), WalkerParams::compass_gait()] {
        let w = Walker::new(params).unwrap();
        let n = w.dof();
        let mut r = rng(3);
        for _ in 0..200 {
            let q = random_q(&w, &mut r);
            let qd = random_qd(&w, &mut r);
            let m = w.mass_matrix(&q).unwrap();
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(m[(i, j)], m[(j, i)], "M_q symmetric");
                }
            }
            assert!(m.clone().cholesky().is_some(), "M_q positive definite");
            let eig = m.clone().symmetric_eigen();
            assert!(eig.eigenvalues.min() > 0.0);
            let v = nalgebra::DVector::from_column_slice(&qd);
            let quad = 0.5 * (v.transpose() * &m * &v)[(0, 0)];
            let mut direct = 0.0;
            for pm in w.point_masses() {
                let vel = w.velocity(pm.point, &q, &qd).unwrap();
                direct += 0.5 * pm.mass * (vel[0] * vel[0] + vel[1] * vel[1]);
            }
            assert!(
                (quad - direct).abs() <= 1e-13 * direct,
                "{quad} vs {direct}"
            );
            let ke = w.kinetic_energy(&q, &qd).unwrap();
            assert_abs_diff_eq!(ke, direct, epsilon = 1e-14 * direct);
        }
    }
}
