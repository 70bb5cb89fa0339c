//! Lambertian diffuse lobe, one-sided like the reference's `diffuse` BSDF: zero unless both
//! directions lie above the shading surface.
//!
//! All lobes share the reference's convention that `eval` returns f·cos θo (the cosine
//! foreshortening included) and that a sample's weight is f·cos θo / pdf.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4};

/// A direction sampled from a non-delta lobe.
#[derive(Clone, Copy, Debug)]
pub struct LobeSample {
    /// Local outgoing direction.
    pub wo: Vec3,
    /// f·cos θo / pdf.
    pub weight: Vec3,
    /// Solid-angle density of `wo`.
    pub pdf: f32,
}

/// f·cos θo for albedo `albedo`.
pub fn eval(albedo: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return Vec3::ZERO;
    }
    albedo * (FRAC_1_PI * wo.z)
}

/// Density of [`sample`] (cosine-weighted hemisphere).
pub fn pdf(wi: Vec3, wo: Vec3) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    FRAC_1_PI * wo.z
}

/// Cosine-weighted sample; `None` when `wi` is below the surface (the lobe is black there).
pub fn sample(albedo: Vec3, wi: Vec3, u: Vec2) -> Option<LobeSample> {
    if wi.z <= 0.0 {
        return None;
    }
    let wo = cosine_hemisphere(u);
    if wo.z <= 0.0 {
        return None;
    }
    Some(LobeSample {
        wo,
        weight: albedo,
        pdf: FRAC_1_PI * wo.z,
    })
}

/// Malley's method: lift a concentric (Shirley–Chiu) disk sample to the hemisphere, which
/// maps stratified squares to compact regions and has no fold at the pole.
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let (x, y) = (2.0 * u.x - 1.0, 2.0 * u.y - 1.0);
    let (r, phi) = if x == 0.0 && y == 0.0 {
        (0.0, 0.0)
    } else if x.abs() > y.abs() {
        (x, FRAC_PI_4 * (y / x))
    } else {
        (y, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (x / y))
    };
    let (s, c) = phi.sin_cos();
    let (dx, dy) = (r * c, r * s);
    Vec3::new(dx, dy, (1.0 - dx * dx - dy * dy).max(0.0).sqrt())
}
