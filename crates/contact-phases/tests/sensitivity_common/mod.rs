//! Helpers shared by the sensitivity tests (`reset_jacobians`, `segment_sensitivity`): a
//! state as the vector `x = (q, qdot)` that the Jacobians act on, and back.

use contact_phases::FullState;

/// `x = (q, qdot)` of `s`.
pub fn x_of(s: &FullState) -> Vec<f64> {
    s.q.iter().chain(&s.qd).copied().collect()
}

/// `s` with its coordinates and rates from `x = (q, qdot)`.
pub fn with_x(s: &FullState, x: &[f64]) -> FullState {
    let n = s.q.len();
    FullState {
        t: s.t,
        q: x[..n].to_vec(),
        qd: x[n..].to_vec(),
        hybrid: s.hybrid,
    }
}
