//! Step-map Jacobians from the variational equations with saltation matrices
//! (`gait_search::jacobian`) against central differences, for the two reduced-coordinate
//! maps (the simplest walker and the compass gait's reduced path), and the simplest walker's
//! Floquet multipliers against the SciPy outside reference.
//!
//! The reference for the multipliers: `shared/peers/simplest_walker_scipy.py 0.009` (Garcia
//! et al.'s eq. (3) on the slope `gamma = 0.009`, SciPy's DOP853 at rtol = atol = 1e-12, the
//! same model, slope, integrator and tolerances as `SimplestWalker::new(0.009)`), whose
//! converged multipliers are `-0.190099841 +- 0.557598777 i`. The script's own printout,
//! central differences with `h = 1e-6`, is `-0.1900998390 +- 0.5575987842 i`: `2e-9` and
//! `7e-9` off, the `h^2` truncation of its difference quotient (Richardson-extrapolating the
//! script's differences from `h = 1e-5` and `5e-6` gives `-0.1900998413 +- 0.5575987762 i`).
//!
//! Why `1e-7` against central differences with the default step `1e-6`: their truncation
//! error is `h^2 |P'''| / 6`, measured `~4e-8` for the simplest walker at its fixed point
//! (differences with `h = 1e-5` are `~4e-6` off, 100 times more), `~5e-9` for the compass
//! gait; against a Richardson extrapolation of the differences (`h = 2e-5`, `1e-5`), which
//! removes the `h^2` term, what is left is the integration error of both sides.

use contact_phases::{SectionEvent, WalkerConfig};
use gait_search::{
    central_differences, find_fixed_point, CompassGait, JacobianError, JacobianMethod,
    JacobianOptions, NewtonError, NewtonOptions, SectionMap, SimplestWalker, StepMap,
};
use nalgebra::DMatrix;

/// `max |a_ij - b_ij|`.
fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn opts(method: JacobianMethod) -> JacobianOptions {
    JacobianOptions {
        method,
        ..JacobianOptions::default()
    }
}

/// The variational Jacobian at `z`, checked to carry the step `P(z)` of `apply` (to `tol`).
fn variational<M: StepMap>(map: &M, z: &[f64], tol: f64) -> DMatrix<f64> {
    let lin = map.jacobian(z, &opts(JacobianMethod::Variational)).unwrap();
    assert_eq!(lin.method, JacobianMethod::Variational);
    assert_eq!(lin.evaluations, 1);
    let plain = map.apply(z).unwrap();
    for (a, b) in lin.step.z.iter().zip(&plain.z) {
        assert!((a - b).abs() <= tol, "{:?} vs {:?}", lin.step.z, plain.z);
    }
    assert!((lin.step.step_time - plain.step_time).abs() <= tol);
    lin.jacobian
}

/// `(4 J(h/2) - J(h)) / 3`: central differences without their `h^2` term.
fn richardson<M: StepMap>(map: &M, z: &[f64], h: f64) -> DMatrix<f64> {
    let a = central_differences(map, z, h).unwrap();
    let b = central_differences(map, z, h / 2.0).unwrap();
    (4.0 * b - a) / 3.0
}

/// Checks `map`'s variational Jacobian at each of `points` against central differences
/// (default step, `<= fd_tol`) and their Richardson extrapolation (`<= richardson_tol`).
fn check_against_differences<M: StepMap>(
    map: &M,
    points: &[Vec<f64>],
    fd_tol: f64,
    richardson_tol: f64,
) {
    for z in points {
        let jv = variational(map, z, 1e-9);
        let jd = central_differences(map, z, 1e-6).unwrap();
        let jr = richardson(map, z, 2e-5);
        let (d, r) = (max_abs_diff(&jv, &jd), max_abs_diff(&jv, &jr));
        println!("z = {z:?}: max |J_var - J_fd| = {d:.2e}, against Richardson {r:.2e}");
        assert!(d <= fd_tol, "{jv}{jd}");
        assert!(r <= richardson_tol, "{jv}{jr}");
    }
}

#[test]
fn simplest_walker_variational_jacobian_matches_differences() {
    let w = SimplestWalker::new(0.009).unwrap();
    let fp = find_fixed_point(
        &w,
        &SimplestWalker::asymptotic_gait(0.009),
        &NewtonOptions::default(),
    )
    .unwrap();
    let points = [
        // The stable gait, the unstable (short-period) one, and states off both.
        fp.z.clone(),
        vec![0.19393736960624, -0.20386692731962],
        vec![0.195, -0.2],
        vec![0.198, -0.202],
        vec![0.2, -0.198],
    ];
    check_against_differences(&w, &points, 1e-7, 1e-8);
    // Closer to the fall boundary the map's third derivative grows: there central differences
    // with the default step are `~2e-6` off (their `h^2` term), and only their Richardson
    // extrapolation checks the variational Jacobian (to `1.5e-8`).
    check_against_differences(&w, &[vec![0.205, -0.197]], 5e-6, 3e-8);
}

#[test]
fn compass_gait_reduced_variational_jacobian_matches_differences() {
    // The preset's own tolerances (1e-10).
    let c = CompassGait::from_config(&WalkerConfig::preset("compass-gait").unwrap()).unwrap();
    let fp = find_fixed_point(&c, c.start(), &NewtonOptions::default()).unwrap();
    assert_eq!(fp.jacobian_method, JacobianMethod::Variational);
    let points = [
        fp.z.clone(),
        vec![0.25, -0.29, -1.05, -0.30],
        vec![0.30, -0.26, -1.15, -0.45],
        vec![0.28, -0.28, -1.0, -0.2],
    ];
    check_against_differences(&c, &points, 1e-7, 5e-8);
    // Every image of the map has both feet on the slope (`cos theta1 = cos theta2`): `dP/dz`
    // has rank 3 and one multiplier is 0, which the variational Jacobian gives to rounding
    // (the differences to their noise, `~1e-9`).
    let f = fp.floquet().unwrap();
    println!("compass multipliers {:?}", f.multipliers);
    assert!(f.stable);
    assert!(f.multipliers[3].modulus < 1e-12, "{:?}", f.multipliers);
}

#[test]
fn simplest_walker_multipliers_match_scipy() {
    let w = SimplestWalker::new(0.009).unwrap();
    let newton = NewtonOptions {
        jacobian: JacobianMethod::Variational,
        ..NewtonOptions::default()
    };
    let fp = find_fixed_point(&w, &SimplestWalker::asymptotic_gait(0.009), &newton).unwrap();
    assert_eq!(fp.jacobian_method, JacobianMethod::Variational);
    let f = fp.floquet().unwrap();
    let (l1, l2) = (f.multipliers[0], f.multipliers[1]);
    println!("z* = {:?}, multipliers {l1:?} {l2:?}", fp.z);
    assert!(l1.im > 0.0 && l1.re == l2.re && l1.im == -l2.im);
    let (re, im) = (-0.190099841, 0.557598777);
    println!(
        "against SciPy: {:.1e} {:.1e}",
        (l1.re - re).abs(),
        (l1.im - im).abs()
    );
    assert!((l1.re - re).abs() <= 1e-9, "{l1:?}");
    assert!((l1.im - im).abs() <= 1e-9, "{l1:?}");
    // The script's raw difference multipliers, to their h^2 truncation (module docs).
    assert!((l1.re - -0.1900998390300117).abs() <= 1e-8);
    assert!((l1.im - 0.5575987842041198).abs() <= 1e-8);
}

#[test]
fn newton_finds_the_same_fixed_point_with_either_jacobian() {
    let w = SimplestWalker::new(0.009).unwrap();
    let guess = SimplestWalker::asymptotic_gait(0.009);
    let run = |jacobian| {
        let o = NewtonOptions {
            jacobian,
            ..NewtonOptions::default()
        };
        find_fixed_point(&w, &guess, &o).unwrap()
    };
    let (v, d) = (
        run(JacobianMethod::Variational),
        run(JacobianMethod::Differences),
    );
    assert_eq!(
        run(JacobianMethod::Auto),
        v,
        "auto is variational for this map"
    );
    assert_eq!(d.jacobian_method, JacobianMethod::Differences);
    println!(
        "variational: {} iterations, {} evaluations; differences: {} iterations, {} evaluations",
        v.iterations, v.evaluations, d.iterations, d.evaluations
    );
    assert!(v.iterations <= d.iterations);
    assert!(v.evaluations < d.evaluations);
    for (a, b) in v.z.iter().zip(&d.z) {
        assert!((a - b).abs() <= 1e-11, "{:?} {:?}", v.z, d.z);
    }
    assert!(max_abs_diff(&v.jacobian, &d.jacobian) <= 1e-7);
}

#[test]
fn variational_is_a_typed_error_where_a_map_has_none() {
    // The general engine has variational equations at its foot-strike section with the
    // trailing foot in the air only: a section at the knee lock has none.
    let map = SectionMap::new(
        WalkerConfig::preset("prototype").unwrap(),
        SectionEvent::KneeLock,
        1e-12,
    )
    .unwrap();
    let z = map.start().to_vec();
    assert_eq!(
        map.jacobian(&z, &opts(JacobianMethod::Variational)),
        Err(JacobianError::NoVariational)
    );
    let newton = NewtonOptions {
        jacobian: JacobianMethod::Variational,
        ..NewtonOptions::default()
    };
    assert!(matches!(
        find_fixed_point(&map, &z, &newton),
        Err(NewtonError::NoVariationalJacobian)
    ));
    // A failing step is a typed failure too (the hip reaches the slope).
    let w = SimplestWalker::new(0.009).unwrap();
    assert!(matches!(
        w.jacobian(&[0.21, -0.19], &opts(JacobianMethod::Variational)),
        Err(JacobianError::StepFailed { column: None, .. })
    ));
    assert!(w
        .jacobian(&[f64::NAN, 0.0], &opts(JacobianMethod::Auto))
        .is_err());
}
