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
///
/// The disk angle is φ = π/4·(y/x) in one pair of octants and φ = π/2 − π/4·(x/y) in the
/// other; both are a quarter-turn angle θ ∈ [−π/4, π/4] (in the second case cos φ = sin θ and
/// sin φ = cos θ), so `sin_cos_octant`'s polynomials replace libm's `sinf`/`cosf`, whose
/// range reduction and call were a tenth of this function's callers' time.
///
/// Which pair of octants a sample falls in is a coin toss for the branch predictor, so both
/// choices are selects of values computed either way; the centre, where the ratio would be
/// 0/0, takes θ = 0 with r = 0, which is the point (0, 0, 1).
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let (x, y) = (2.0 * u.x - 1.0, 2.0 * u.y - 1.0);
    let first = x.abs() > y.abs();
    let (r, q) = if first { (x, y) } else { (y, x) };
    let t = if r == 0.0 { 0.0 } else { q / r };
    let (s, c) = sin_cos_octant(FRAC_PI_4 * t);
    let (c, s) = if first { (c, s) } else { (s, c) };
    let (dx, dy) = (r * c, r * s);
    Vec3::new(dx, dy, (1.0 - dx * dx - dy * dy).max(0.0).sqrt())
}

/// (sin θ, cos θ) for |θ| ≤ π/4, by the minimax polynomials of Cephes' `sinf`/`cosf` (Moshier)
/// for that interval: odd of degree 7 and even of degree 8, evaluated by Horner's rule.
/// Measured against f64 at every 2^-22 step of the interval (`sin_cos_octant_is_accurate`):
/// within 0.78 ulp of the exact value for sin and 1.25 ulp for cos (libm: ½ ulp), so the sample
/// stays the same function of `u`, rounded differently in its last bit or two.
#[inline]
fn sin_cos_octant(t: f32) -> (f32, f32) {
    let z = t * t;
    let sin = t + t * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let cos = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between `a` and the f64 value `exact`, in units of the ulp of `exact`
    /// rounded to f32.
    fn ulps(a: f32, exact: f64) -> f64 {
        let e = exact as f32;
        let ulp = f64::from(f32::from_bits(e.abs().to_bits() + 1) - e.abs());
        (f64::from(a) - exact).abs() / ulp
    }

    #[test]
    fn sin_cos_octant_is_accurate() {
        // Every 2^-22 step of [−π/4, π/4]: about 6.6 million angles, each an exact f32.
        let n = 1 << 22;
        let (mut worst_sin, mut worst_cos) = (0.0f64, 0.0f64);
        for i in -n..=n {
            let t = FRAC_PI_4 * (i as f32 / n as f32);
            let (s, c) = sin_cos_octant(t);
            let (es, ec) = f64::from(t).sin_cos();
            if t != 0.0 {
                worst_sin = worst_sin.max(ulps(s, es));
            } else {
                assert_eq!(s, 0.0);
            }
            worst_cos = worst_cos.max(ulps(c, ec));
        }
        assert!(worst_sin <= 0.8, "sin: {worst_sin} ulps");
        assert!(worst_cos <= 1.3, "cos: {worst_cos} ulps");
    }

    #[test]
    fn cosine_hemisphere_matches_the_libm_mapping() {
        // The same mapping with libm's sin/cos of the same angle as before: agreement to a
        // few ulps of 1 in x and y (and so in z²), on a grid that crosses both octant pairs, the
        // diagonals and the centre.
        let reference = |u: Vec2| {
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
        };
        let n = 512;
        for i in 0..=n {
            for j in 0..=n {
                let u = Vec2::new(i as f32 / n as f32, j as f32 / n as f32)
                    .min(Vec2::splat(0.999_999_94));
                let (a, b) = (cosine_hemisphere(u), reference(u));
                let dxy = (a.truncate() - b.truncate()).abs().max_element();
                // z = √(1 − r²) amplifies a change of r² near the rim: compare z².
                let dz2 = (a.z * a.z - b.z * b.z).abs();
                assert!(dxy <= 4e-7 && dz2 <= 1e-6, "u = {u}: {a} vs {b}");
                assert!((a.length() - 1.0).abs() < 1e-6);
            }
        }
        assert_eq!(cosine_hemisphere(Vec2::splat(0.5)), Vec3::Z);
    }
}
