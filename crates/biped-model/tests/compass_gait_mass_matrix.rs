//! The compass gait (MODEL.md 9) with its stance foot pinned has the textbook mass matrix of
//! Goswami, Thuilot & Espiau (1998), eq. (2), in `(theta_ns, theta_s)` = swing and stance leg
//! angles from the vertical:
//!
//! `M = [[m b^2, -m l b cos(theta_s - theta_ns)], [-m l b cos(theta_s - theta_ns),
//! (m_H + m) l^2 + m a^2]]`
//!
//! with `a` the foot-to-leg-CoM and `b` the hip-to-leg-CoM distance (`a + b = l`). Our walker
//! has floating coordinates `(x_h, y_h, theta1, theta2)`; pinning the stance foot at the origin
//! gives `x_h = -l sin theta1`, `y_h = l cos theta1`, and the reduced matrix
//! `G^T M_q G`, `G = dq/d(theta1, theta2)`. It must equal the closed form to 1e-12.

mod common;
use approx::assert_abs_diff_eq;
use biped_model::{Walker, WalkerParams};
use common::*;
use rand::Rng;

#[test]
fn reduced_mass_matrix_equals_goswami_closed_form() {
    let w = Walker::new(WalkerParams::compass_gait()).unwrap();
    let (m_h, m, l, b) = (10.0, 5.0, 1.0, 0.5);
    let a = l - b;
    let mut r = rng(5);
    for _ in 0..100 {
        let th1: f64 = r.random_range(-0.8..0.8); // stance
        let th2: f64 = r.random_range(-0.8..0.8); // swing
        let q = [-l * th1.sin(), l * th1.cos(), th1, th2];
        let mq = w.mass_matrix(&q).unwrap();
        // G: columns d q / d theta1 and d q / d theta2.
        let g = nalgebra::DMatrix::from_row_slice(
            4,
            2,
            &[-l * th1.cos(), 0.0, -l * th1.sin(), 0.0, 1.0, 0.0, 0.0, 1.0],
        );
        let red = g.transpose() * mq * g; // order (theta1 = stance, theta2 = swing)
        let c = (th1 - th2).cos();
        let m_ss = (m_h + m) * l * l + m * a * a;
        let m_nn = m * b * b;
        let m_sn = -m * l * b * c;
        assert_abs_diff_eq!(red[(0, 0)], m_ss, epsilon = 1e-12);
        assert_abs_diff_eq!(red[(1, 1)], m_nn, epsilon = 1e-12);
        assert_abs_diff_eq!(red[(0, 1)], m_sn, epsilon = 1e-12);
        assert_abs_diff_eq!(red[(1, 0)], m_sn, epsilon = 1e-12);
    }
}
