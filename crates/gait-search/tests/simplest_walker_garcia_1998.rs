//! The simplest walking model of Garcia, Chatterjee, Ruina & Coleman (1998) at slope
//! `gamma = 0.009` has a stable period-one gait ("long-period" / long-step gait) and an
//! unstable one ("short-period"). At the heel-strike section `z = (theta, theta')` the stable
//! one is `z* ~ (0.2003109, -0.1998325)` with a complex pair of multipliers of modulus ~0.59,
//! the unstable one `z* ~ (0.1939374, -0.2038669)` with real multipliers ~4.00 and ~0.459.
//!
//! Sources of the reference digits:
//! - Garcia et al., "The Simplest Walking Model: Stability, Complexity, and Scaling",
//!   ASME J. Biomech. Eng. 120(2):281-288, 1998; the 7-digit fixed point quoted in the
//!   project brief, `(0.2003109, -0.1998325)`.
//! - M. Garcia's 1998 simulation code, "used to produce results for the paper" (a MATLAB file
//!   headed "All code by Mariano Garcia (msg5@cornell.edu), 1998", in public mirrors of it):
//!   long step "to 1e-10": `theta = 0.20031090049483`, `theta' = -0.19983247291764`,
//!   eigenvalues ("loc") `-0.19120868949940 +- 0.55633363687106 i`; short step:
//!   `theta = 0.19393736960624`, `theta' = -0.20386692731962`, eigenvalues `4.000, 0.459`.
//! - The outside SciPy reference `shared/peers/simplest_walker_scipy.py 0.009` (DOP853,
//!   rtol = atol = 1e-12, central differences with h = 1e-6), run on this machine:
//!   `theta = 0.2003109005450036`, `theta' = -0.1998324730056512`, eigenvalues
//!   `-0.19009983932144445 +- 0.557598783963188 i`.
//!
//! What is asserted, and why these tolerances:
//! - the fixed point equals the 7 published digits when rounded (`|error| <= 5e-8`), and
//!   Garcia's 14-digit code values to what their stated stride-function accuracy `1e-10`
//!   allows: a residual `|P(z) - z| <= 1e-10` places `z` within
//!   `|(I - dP/dz)^-1|_inf * 1e-10` of the fixed point (about 7e-10 for either
//!   gait, from our Jacobian);
//! - it equals the independent SciPy solution to `1e-11`: both solve `|P(z) - z|` below
//!   `1e-15` with integrators at `1e-12`, and the fixed point moves by the map's error times
//!   `|(I - dP/dz)^-1| ~ 1.3`, i.e. `~1e-12`;
//! - the multipliers equal SciPy's to `1e-8`. The fixed point's Jacobian is by the
//!   variational equations (the default for this map, `tests/variational_jacobians.rs`),
//!   SciPy's by central differences with `h = 1e-6`, whose `h^2` truncation leaves it `2e-9`
//!   (real part) and `7e-9` (imaginary) off the converged multipliers; with differences here
//!   too (same step, same truncation), what is left is each code's rounding noise amplified
//!   by `1/h` (`~1e-15 / 1e-6`) and the derivative of its integration error (`~1e-12`);
//! - Garcia's code eigenvalues are not converged in the difference step: ours, converged to
//!   `~1e-9` (see the compass-gait test for the method), differ from them by `1.1e-3` and
//!   `1.3e-3`, and agree with them to the two significant digits `-0.19 +- 0.56 i`
//!   (`|error| < 5e-3`); the moduli agree to `1e-3` (0.5883 against our 0.5891). The short
//!   gait's published `4.000, 0.459` show the same ~1e-3 error (ours: 4.0039, 0.4596), and are
//!   checked to the same two significant digits.

use gait_search::{find_fixed_point, FixedPoint, NewtonOptions, SimplestWalker, StepMap};
use nalgebra::DMatrix;

const GAMMA: f64 = 0.009;

/// `|(I - dP/dz)^-1|_inf`: how far a residual of 1 can leave `z` from the fixed point.
fn residual_to_error(fp: &FixedPoint) -> f64 {
    let n = fp.z.len();
    let inv = (DMatrix::<f64>::identity(n, n) - &fp.jacobian)
        .try_inverse()
        .unwrap();
    (0..n).map(|i| inv.row(i).abs().sum()).fold(0.0, f64::max)
}

#[test]
fn stable_long_period_gait_matches_garcia_1998() {
    let walker = SimplestWalker::new(GAMMA).unwrap();
    assert_eq!(walker.names(), ["theta", "dtheta"]);
    // Start from the paper's asymptotic formula, not from the digits checked below.
    let guess = SimplestWalker::asymptotic_gait(GAMMA);
    let fp = find_fixed_point(&walker, &guess, &NewtonOptions::default()).unwrap();
    let (th, thd) = (fp.z[0], fp.z[1]);
    println!("z* = ({th:.15}, {thd:.15}), residuals {:?}", fp.residuals);
    assert!(fp.residual <= 1e-11);

    // 7 published digits.
    assert!((th - 0.2003109).abs() <= 5e-8, "theta* = {th}");
    assert!((thd - -0.1998325).abs() <= 5e-8, "theta'* = {thd}");
    // Garcia's code, "to 1e-10".
    let bound = residual_to_error(&fp) * 1e-10;
    println!("bound from a 1e-10 residual: {bound:e}");
    assert!((th - 0.20031090049483).abs() <= bound, "theta* = {th}");
    assert!((thd - -0.19983247291764).abs() <= bound, "theta'* = {thd}");
    // The independent SciPy solution.
    assert!((th - 0.2003109005450036).abs() <= 1e-11, "theta* = {th}");
    assert!(
        (thd - -0.1998324730056512).abs() <= 1e-11,
        "theta'* = {thd}"
    );

    // Step length 2 sin(theta*), and P(z*) = z*.
    assert!((fp.step.step_length - 2.0 * th.sin()).abs() <= 1e-10);
    assert!((fp.step.z[0] - th).abs() <= 1e-11);

    let f = fp.floquet().unwrap();
    println!("multipliers {:?}", f.multipliers);
    assert!(f.stable);
    assert_eq!(f.multipliers.len(), 2);
    let (l1, l2) = (f.multipliers[0], f.multipliers[1]);
    // A complex-conjugate pair, positive imaginary part first.
    assert!(l1.im > 0.0 && (l1.re - l2.re).abs() <= 1e-14 && (l1.im + l2.im).abs() <= 1e-14);
    // SciPy (module docs).
    assert!((l1.re - -0.19009983932144445).abs() <= 1e-8, "{l1:?}");
    assert!((l1.im - 0.557598783963188).abs() <= 1e-8, "{l1:?}");
    // Garcia's code digits, to the two significant digits they carry.
    assert!((l1.re - -0.19120868949940).abs() < 5e-3, "{l1:?}");
    assert!((l1.im - 0.55633363687106).abs() < 5e-3, "{l1:?}");
    let published_modulus = (-0.19120868949940_f64).hypot(0.55633363687106);
    assert!((f.dominant_modulus - published_modulus).abs() < 1e-3);
}

#[test]
fn unstable_short_period_gait_matches_garcia_1998() {
    let walker = SimplestWalker::new(GAMMA).unwrap();
    // A guess 1e-4 off the published short-period digits.
    let fp = find_fixed_point(&walker, &[0.1939, -0.2038], &NewtonOptions::default()).unwrap();
    println!("z* = {:?}", fp.z);
    let bound = residual_to_error(&fp) * 1e-10;
    println!("bound from a 1e-10 residual: {bound:e}");
    assert!((fp.z[0] - 0.19393736960624).abs() <= bound, "{:?}", fp.z);
    assert!((fp.z[1] - -0.20386692731962).abs() <= bound, "{:?}", fp.z);
    let f = fp.floquet().unwrap();
    println!("multipliers {:?}", f.multipliers);
    assert!(!f.stable);
    // Published 4.000 and 0.459, both real; two significant digits (module docs).
    assert!(f.multipliers.iter().all(|m| m.im == 0.0));
    assert!(
        (f.multipliers[0].re - 4.000).abs() < 5e-3,
        "{:?}",
        f.multipliers
    );
    assert!(
        (f.multipliers[1].re - 0.459).abs() < 5e-3,
        "{:?}",
        f.multipliers
    );
}
