//! The compass gait (MODEL.md 9: knee-less legs, point feet, hip mass 10, legs 5 at 0.5 from
//! the hip, slope 0.0525 rad) walks passively down to a stable period-one gait. Newton
//! shooting on its foot-strike map `z = (theta1, theta2, dtheta1, dtheta2)` from the preset's
//! start finds it, near `(0.27128, -0.27128, -1.09287, -0.37613)`; it is symmetric
//! (`theta2* = -theta1*`: both feet are on the slope at foot-strike), stable, and since every
//! image of the map satisfies `theta2 = -theta1`, `dP/dz` has rank 3: one multiplier is 0
//! up to the difference Jacobian's noise.
//!
//! The multipliers from two difference steps `h1 = 1e-5` and `h2 = 1e-6` (relative) agree as
//! the error model of central differences predicts. A multiplier computed with step `h` is
//! `lambda + c h^2 + noise(h)`, `noise(h) <= R / h` (the map's evaluation noise `R` amplified
//! by the difference quotient). With two more steps, `h0 = 1e-4` (truncation-dominated) and
//! `h3 = 1e-7` (noise-dominated):
//! `c ~ |lambda(h0) - lambda(h1)| / (h0^2 - h1^2)` and
//! `R ~ max(0, |lambda(h2) - lambda(h3)| - c h2^2) / (1/h2 + 1/h3)`, so
//! `|lambda(h1) - lambda(h2)| <= c (h1^2 - h2^2) + R (1/h1 + 1/h2)`, asserted with a factor 2
//! for the estimates' own error. If the map were not smooth at this scale (a kink from an event
//! order switch, event-location jitter), the differences would not follow this model.
//!
//! The fixed point's own multipliers come from the variational equations (Newton's default
//! Jacobian for this section); they must lie within that predicted error of the `h2`
//! differences', and their rank-3 multiplier is zero to far less than the differences' noise.

use gait_search::{
    difference_jacobian, find_fixed_point, floquet, Floquet, NewtonOptions, StepMap, WalkerMap,
};

fn multipliers(map: &WalkerMap, z: &[f64], h: f64) -> Floquet {
    floquet(&difference_jacobian(map, z, h).unwrap()).unwrap()
}

/// Largest distance between corresponding multipliers (both sorted the same way).
fn distance(a: &Floquet, b: &Floquet) -> f64 {
    a.multipliers
        .iter()
        .zip(&b.multipliers)
        .map(|(x, y)| (x.re - y.re).hypot(x.im - y.im))
        .fold(0.0, f64::max)
}

#[test]
fn compass_gait_has_a_stable_symmetric_fixed_point() {
    let map =
        WalkerMap::new(contact_phases::WalkerConfig::preset("compass-gait").unwrap()).unwrap();
    assert_eq!(map.names(), ["theta1", "theta2", "dtheta1", "dtheta2"]);
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    let z = &fp.z;
    println!("z* = {z:.12?}\nresiduals {:?}", fp.residuals);
    assert!(fp.residual <= 1e-11);
    for (zi, approx) in z.iter().zip([0.27128, -0.27128, -1.09287, -0.37613]) {
        assert!((zi - approx).abs() <= 5e-5, "{z:?}");
    }
    assert!((z[0] + z[1]).abs() <= 1e-10, "{z:?}");
    let rec = fp.step.record.as_ref().unwrap();
    assert!(rec.failure.is_none());
    assert!(fp.step.step_time > 0.0 && fp.step.step_length > 0.0);

    let f = fp.floquet().unwrap();
    println!("multipliers {:?}", f.multipliers);
    assert!(f.stable, "{f:?}");
    assert!(f.dominant_modulus < 1.0);
    let smallest = f.multipliers[3].modulus;

    // Two difference steps, and the error model's prediction of their difference.
    let (h0, h1, h2, h3) = (1e-4, 1e-5, 1e-6, 1e-7);
    let [m0, m1, m2, m3] = [h0, h1, h2, h3].map(|h| multipliers(&map, z, h));
    assert_eq!(
        fp.jacobian_method,
        gait_search::JacobianMethod::Variational,
        "the fixed point's Jacobian is the variational one"
    );
    let c = distance(&m0, &m1) / (h0 * h0 - h1 * h1);
    let r = (distance(&m2, &m3) - c * h2 * h2).max(0.0) / (1.0 / h2 + 1.0 / h3);
    let predicted = c * (h1 * h1 - h2 * h2) + r * (1.0 / h1 + 1.0 / h2);
    let d12 = distance(&m1, &m2);
    println!(
        "c = {c:e}, R = {r:e}: |lambda(1e-5) - lambda(1e-6)| = {d12:e}, predicted {predicted:e}"
    );
    assert!(d12 <= 2.0 * predicted, "{d12:e} > 2 x {predicted:e}");
    // The difference multipliers at h2 are the exact ones within their error model.
    let h2_error = c * h2 * h2 + r / h2;
    let dv = distance(&m2, &f);
    println!("|lambda(1e-6) - lambda_variational| = {dv:e}, model {h2_error:e}");
    assert!(dv <= 2.0 * h2_error, "{dv:e} > 2 x {h2_error:e}");
    // The rank-3 multiplier is zero to well below the differences' noise level at h2.
    assert!(smallest <= 0.1 * (r / h2 + c * h2 * h2), "{smallest:e}");
}
