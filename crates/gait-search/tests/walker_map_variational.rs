//! `dP/dz` of the general engine's foot-strike map by the variational equations with
//! saltation matrices ([`WalkerMap::variational_linearization`]) against central differences
//! of the map ([`central_differences`]) at the fixed point of the `gait5` preset (Newton with
//! the default options from the preset's start), and the section's own Jacobian checked on
//! the way through the map's value.

use contact_phases::WalkerConfig;
use gait_search::{
    central_differences, find_fixed_point, NewtonOptions, StepMap, WalkerMap, WalkerMapOptions,
};

#[test]
fn gait5_variational_jacobian_agrees_with_differences_at_its_fixed_point() {
    check("gait5", None, &[1e-4, 1e-5]);
}

/// The other presets with a fixed point on the trailing-air section. Their maps are noisier
/// than gait5's at the default tolerance `1e-12` (gait3: `|P|` to about 5e-12, so the
/// central differences of step `h` are off by `5e-12 / h`, and steps of 1e-4 already straddle
/// a change of the step's structure): the comparison is made at `1e-14`, where the
/// fourth-order differences of step 1e-5 are good to about 1e-8. (At `1e-12` the variational
/// Jacobian is within each difference quotient's noise: 7e-7 of the fourth-order 1e-5 one,
/// 5e-6 of the 1e-6 central one, falling with the tolerance as the differences' error does.)
#[test]
fn other_presets_variational_jacobians_agree_with_differences() {
    for preset in ["gait3", "gait4", "prototype", "compass-gait"] {
        check(preset, Some(1e-14), &[1e-5]);
    }
}

fn check(preset: &str, tol: Option<f64>, steps: &[f64]) {
    eprintln!("== {preset}");
    let opts = WalkerMapOptions {
        rtol: tol.or(Some(1e-12)),
        atol: tol.or(Some(1e-12)),
        ..WalkerMapOptions::default()
    };
    let map = WalkerMap::with_options(WalkerConfig::preset(preset).unwrap(), opts).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    let z = fp.z.clone();
    let v = map.variational_linearization(&z).unwrap();
    let step = map.apply(&z).unwrap();
    let gap = v
        .step
        .z
        .iter()
        .zip(&step.z)
        .fold(0.0f64, |g, (a, b)| g.max((a - b).abs()));
    eprintln!("P(z): variational chain vs apply {gap:.1e}");
    assert!(gap < 1e-9, "{preset}: {gap:e}");
    assert!((v.step.step_time - step.step_time).abs() < 1e-9);
    assert!((v.step.step_length - step.step_length).abs() < 1e-9);
    let d = central_differences(&map, &z, 1e-6).unwrap();
    let err = (&v.jacobian - &d).amax();
    let scale = d.amax();
    eprintln!(
        "z* = {z:?}\nvariational {:.10}\ndifferences {:.10}",
        v.jacobian, d
    );
    eprintln!("|J_var - J_cd| = {err:.2e} (of {scale:.3e})");
    // A reference with less noise than the map's own 1e-6 central differences (whose
    // error, 9e-8, is the map's integration noise divided by the step): fourth-order
    // differences with steps 1e-4 and 1e-5.
    for &h in steps {
        let d4 = fourth_order(&map, &z, h);
        let e4 = (&v.jacobian - &d4).amax();
        eprintln!(
            "h {h:.0e}: |J_var - J_cd4| = {e4:.2e}, |J_cd(1e-6) - J_cd4| = {:.2e}",
            (&d - &d4).amax()
        );
        assert!(e4 <= 1e-7 * scale.max(1.0), "{preset}: {e4:e}");
    }
    if tol.is_none() {
        assert!(err <= 1e-7 * scale.max(1.0), "{preset}: {err:e}");
    }
}

/// Fourth-order central differences of the map, steps `h max(1, |z_j|)`.
fn fourth_order(map: &WalkerMap, z: &[f64], h: f64) -> nalgebra::DMatrix<f64> {
    let n = z.len();
    let mut d = nalgebra::DMatrix::zeros(n, n);
    for j in 0..n {
        let hj = h * z[j].abs().max(1.0);
        let at = |s: f64| {
            let mut zp = z.to_vec();
            zp[j] += s * hj;
            map.apply(&zp).unwrap().z
        };
        let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
        for i in 0..n {
            d[(i, j)] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * hj);
        }
    }
    d
}

/// Through the `StepMap` interface: `--jacobian variational` and `auto` give the variational
/// step on the trailing-air section, `differences` the central differences, and they agree at
/// gait5's fixed point; on the toe section (no variational pass) `auto` does not ask for it.
#[test]
fn walker_map_jacobian_methods() {
    use contact_phases::ContactKind;
    use gait_search::{JacobianMethod, JacobianOptions};
    let map = WalkerMap::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    assert_eq!(fp.jacobian_method, JacobianMethod::Variational);
    let with = |method| JacobianOptions {
        method,
        ..JacobianOptions::default()
    };
    let v = map
        .jacobian(&fp.z, &with(JacobianMethod::Variational))
        .unwrap();
    let a = map.jacobian(&fp.z, &with(JacobianMethod::Auto)).unwrap();
    let d = map
        .jacobian(&fp.z, &with(JacobianMethod::Differences))
        .unwrap();
    assert_eq!(v.method, JacobianMethod::Variational);
    assert_eq!(a.method, JacobianMethod::Variational);
    assert_eq!(a.jacobian, v.jacobian);
    assert_eq!(d.method, JacobianMethod::Differences);
    assert_eq!(d.evaluations, 2 * map.dim() + 1);
    let scale = d.jacobian.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let worst = (&v.jacobian - &d.jacobian).amax();
    assert!(worst <= 1e-6 * scale, "{worst:e} of {scale}");

    let toe = WalkerMapOptions {
        trailing: Some(ContactKind::Toe),
        ..WalkerMapOptions::default()
    };
    let map = WalkerMap::with_options(WalkerConfig::preset("gait5").unwrap(), toe).unwrap();
    assert!(!map.variational_by_default());
}

/// The sections it does not differentiate yet, and bad `z`, are typed errors.
#[test]
fn unsupported_sections_and_bad_z_are_typed_errors() {
    use contact_phases::ContactKind;
    use gait_search::JacobianError;
    let toe = WalkerMapOptions {
        trailing: Some(ContactKind::Toe),
        ..WalkerMapOptions::default()
    };
    let map = WalkerMap::with_options(WalkerConfig::preset("gait5").unwrap(), toe).unwrap();
    let z = vec![0.1; map.dim()];
    assert_eq!(
        map.variational_linearization(&z),
        Err(JacobianError::NoVariational)
    );
    let map = WalkerMap::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    assert!(matches!(
        map.variational_linearization(&[f64::NAN, 0.0, 0.0, 0.0]),
        Err(JacobianError::StepFailed { .. })
    ));
    assert!(matches!(
        map.variational_linearization(&[0.1]),
        Err(JacobianError::StepFailed { .. })
    ));
}
