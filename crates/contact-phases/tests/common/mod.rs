//! Helpers shared by the contact-phases tests that build heel-strike states by hand.

/// theta2 such that the leading heel (foot locked perpendicular to the shank, the trailing
/// ankle at the origin, legs of length 1) is at height `y`: bisection on `[0, 1]` rad of
/// `cos theta1 - cos theta2 - heel sin theta2 = y`.
pub fn theta2_for_heel_height(th1: f64, y: f64, heel: f64) -> f64 {
    let f = |th2: f64| th1.cos() - th2.cos() - heel * th2.sin() - y;
    let (mut a, mut b) = (0.0, 1.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(a) * f(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    0.5 * (a + b)
}
