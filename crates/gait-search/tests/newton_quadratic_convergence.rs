//! Newton's method converges quadratically near a fixed point whose `I - dP/dz` is regular:
//! `r_{k+1} ~ C r_k^2` for the residuals `r_k = |P(z_k) - z_k|_inf`, so the order estimate
//! `p_k = ln(r_{k+1} / r_k) / ln(r_k / r_{k-1})` is ~2. Only a Jacobian accurate to much better
//! than `r_k` keeps this up: with a Jacobian error `E` the error recursion picks up a term
//! `~ |(I - J)^-1| E r_k` and the order falls to 1 once that term dominates.
//!
//! On the simplest walker at `gamma = 0.009`, from guesses 1e-2 off the stable gait (along
//! `(1, -1)` and `(-1, 1)`: a `theta` error alone makes the walker fall back), every iteration
//! takes the full step and every order estimate made of residuals above the map's accuracy
//! (`1e-12`, the integration tolerance) lies in `[1.8, 2.2]`.
//!
//! Both Jacobians keep it: the variational equations (the default for this map) and central
//! differences with the default step `1e-6`.
//!
//! Control, showing the test can fail: with the difference step `1e-3` the Jacobian carries
//! an `O(h^2)` error of ~4e-2 (the map's third derivative is large, ~2e5, near the fall
//! boundary), and the same iteration converges only linearly: some order estimate falls
//! below 1.5.

use gait_search::{find_fixed_point, JacobianMethod, NewtonOptions, SimplestWalker};

/// Residuals under this are integration error, not Newton's.
const FLOOR: f64 = 1e-12;

fn orders(residuals: &[f64]) -> Vec<f64> {
    let r: Vec<f64> = residuals
        .iter()
        .copied()
        .take_while(|&r| r > FLOOR)
        .collect();
    r.windows(3)
        .map(|w| (w[2] / w[1]).ln() / (w[1] / w[0]).ln())
        .collect()
}

fn start(sign: f64) -> [f64; 2] {
    // The stable gait to 7 digits (Garcia et al. 1998), moved by 1e-2 in each coordinate.
    [0.2003109 + sign * 1e-2, -0.1998325 - sign * 1e-2]
}

#[test]
fn residuals_fall_quadratically() {
    let walker = SimplestWalker::new(0.009).unwrap();
    for (sign, jacobian) in [1.0, -1.0].into_iter().flat_map(|s| {
        [
            (s, JacobianMethod::Variational),
            (s, JacobianMethod::Differences),
        ]
    }) {
        let opts = NewtonOptions {
            jacobian,
            ..NewtonOptions::default()
        };
        let fp = find_fixed_point(&walker, &start(sign), &opts).unwrap();
        assert_eq!(fp.jacobian_method, jacobian);
        let p = orders(&fp.residuals);
        println!("residuals {:?}\norders {p:?}", fp.residuals);
        assert!(fp.damping.iter().all(|&a| a == 1.0), "{:?}", fp.damping);
        assert!(!p.is_empty(), "too few residuals above the floor");
        for &pk in &p {
            assert!((1.8..=2.2).contains(&pk), "order {pk}");
        }
        assert!(fp.residual <= 1e-11);
    }
}

#[test]
fn control_a_coarse_jacobian_converges_only_linearly() {
    let walker = SimplestWalker::new(0.009).unwrap();
    let opts = NewtonOptions {
        rel_step: 1e-3,
        jacobian: JacobianMethod::Differences,
        ..NewtonOptions::default()
    };
    let fp = find_fixed_point(&walker, &start(1.0), &opts).unwrap();
    let p = orders(&fp.residuals);
    println!("residuals {:?}\norders {p:?}", fp.residuals);
    assert!(p.iter().any(|&pk| pk < 1.5), "{p:?}");
}
