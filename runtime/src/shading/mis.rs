//! Multiple importance sampling weights.

/// Power heuristic (β = 2) weight of a strategy with density `a` against one with density `b`,
/// as the reference's path integrator uses; 0 when the ratio is not finite (both zero).
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    let w = a2 / (a2 + b2);
    if w.is_finite() { w } else { 0.0 }
}
