//! Self-intersection avoidance for spawned rays, after Wächter and Binder, "A Fast and Robust
//! Method for Avoiding Self-Intersection" (Ray Tracing Gems, ch. 6).
//!
//! A hit point computed in floating point lies slightly off its surface, by an amount that
//! grows with the point's magnitude. A fixed epsilon is either too small far from the origin
//! (rays re-hit their own surface: acne) or too large near it (rays skip thin gaps: leaks).
//! Instead the origin is moved along the geometric normal by a fixed number of ulps of each
//! coordinate, which scales with the coordinate's magnitude; near zero, where ulps vanish, a
//! small absolute offset takes over.
//!
//! That absolute offset is relative to the hit triangle's magnitude (its largest vertex
//! coordinate), not a constant: near a zero coordinate the hit point's error is set by the
//! vertices it is interpolated from, not by the point itself. The chapter's constants (below
//! 1/32 offset by 1/65536) are for a scene of unit size; with them a box 2e-4 wide would be
//! offset by 7.5 % of its width. With `scale` = 1 this is exactly the chapter's method.

use glam::Vec3;

/// Below this magnitude, relative to the triangle's, a coordinate is offset by an absolute
/// amount.
const ORIGIN: f32 = 1.0 / 32.0;
/// The absolute offset near the origin, relative to the triangle's magnitude.
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
/// The offset in ulps per unit of normal component.
const INT_SCALE: f32 = 256.0;

/// Moves `p` off its surface to the side `n` points to. `p` should come from barycentric
/// interpolation of the triangle's vertices (more accurate than origin + t·dir), `n` is the
/// unit geometric normal flipped toward the side the new ray leaves into, and `scale` is the
/// largest coordinate magnitude of the triangle's vertices ([`triangle_scale`]).
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
    SurfaceOffset::new(n, scale).apply(p, true)
}

/// [`offset_ray_origin`] for one triangle, with what depends on its normal and scale alone
/// computed once (the scene keeps one per triangle): every hit spawns one or two rays from its
/// triangle, each of which would otherwise redo six multiplications and three saturating
/// float-to-int conversions. Only the side is left per ray, and flipping the normal negates
/// both precomputed steps exactly (a product and a truncation toward zero are odd in `n`), so
/// `apply` is [`offset_ray_origin`] with `n` or `−n` bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceOffset {
    /// Coordinates below this magnitude move by `float`.
    origin: f32,
    /// The absolute step along `n` near the origin.
    float: Vec3,
    /// The step along `n` in ulps, per coordinate.
    ulps: [i32; 3],
}

impl SurfaceOffset {
    /// The offset of a surface with unit geometric normal `n` and scale `scale`.
    #[inline]
    pub fn new(n: Vec3, scale: f32) -> SurfaceOffset {
        let float = FLOAT_SCALE * scale;
        SurfaceOffset {
            origin: ORIGIN * scale,
            float: Vec3::new(float * n.x, float * n.y, float * n.z),
            ulps: [
                (INT_SCALE * n.x) as i32,
                (INT_SCALE * n.y) as i32,
                (INT_SCALE * n.z) as i32,
            ],
        }
    }

    /// Moves `p` off the surface to the side of `n` when `front`, of `−n` otherwise.
    ///
    /// Without branches: each coordinate's two candidates (the absolute step and the ulp
    /// step) are computed and one is selected, and the step's sign comes from a mask. The
    /// side and the signs of the coordinates follow no pattern a predictor could learn (a
    /// diffuse bounce leaves to either side of every wall's axis), so branching on them
    /// mispredicts often.
    #[inline]
    pub fn apply(&self, p: Vec3, front: bool) -> Vec3 {
        // All ones to negate both steps for the back side.
        let back = -i32::from(!front);
        let float = if front { self.float } else { -self.float };
        let axis = |p: f32, float: f32, ulps: i32| -> f32 {
            // The bits of an IEEE float are sign–magnitude: adding to the magnitude of a
            // negative number moves it toward −∞, so the step's sign follows p's to move along
            // n. `(x ^ m) - m` is x for m = 0 and −x (wrapping) for m = −1.
            let negate = -i32::from(p < 0.0) ^ back;
            let step = (ulps ^ negate).wrapping_sub(negate);
            let moved = f32::from_bits((p.to_bits() as i32).wrapping_add(step) as u32);
            if p.abs() < self.origin {
                p + float
            } else {
                moved
            }
        };
        Vec3::new(
            axis(p.x, float.x, self.ulps[0]),
            axis(p.y, float.y, self.ulps[1]),
            axis(p.z, float.z, self.ulps[2]),
        )
    }
}

/// The `scale` of [`offset_ray_origin`] for a triangle: its largest vertex coordinate
/// magnitude.
#[inline]
pub fn triangle_scale(v: [Vec3; 3]) -> f32 {
    v[0].abs().max(v[1].abs()).max(v[2].abs()).max_element()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_along_normal_at_every_magnitude() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        for &s in &[0.0f32, 1e-3, 0.5, 3.0, -7.0, 1e3, -1e5] {
            let p = Vec3::new(s, -s * 0.7, s * 0.3);
            let q = offset_ray_origin(p, n, p.abs().max_element().max(1.0));
            let d = (q - p).dot(n);
            assert!(d > 0.0, "no progress at scale {s}");
            // Scaled to the point's magnitude: a few hundred ulps at most.
            let bound = 1e-4 * (1.0 + p.abs().max_element());
            assert!((q - p).length() < bound, "offset too large at scale {s}");
        }
    }

    /// The method as the chapter states it, per call: the reference for [`SurfaceOffset`].
    fn direct(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
        let (origin, float) = (ORIGIN * scale, FLOAT_SCALE * scale);
        let axis = |p: f32, n: f32| -> f32 {
            if p.abs() < origin {
                return p + float * n;
            }
            let ulps = (INT_SCALE * n) as i32;
            let step = if p < 0.0 { -ulps } else { ulps };
            f32::from_bits((p.to_bits() as i32).wrapping_add(step) as u32)
        };
        Vec3::new(axis(p.x, n.x), axis(p.y, n.y), axis(p.z, n.z))
    }

    #[test]
    fn precomputed_offset_is_the_direct_one_on_both_sides() {
        let normals = [
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::new(-0.0, 0.0, 1.0),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(1e-3, 0.6, -0.8).normalize(),
        ];
        let points = [
            Vec3::ZERO,
            Vec3::new(-0.0, 0.0, -0.0),
            Vec3::new(1e-3, -0.02, 0.9),
            Vec3::new(-3.0, 7.5, -1e-5),
            Vec3::new(1e4, -2e5, 3.0),
        ];
        for n in normals {
            for scale in [1e-3f32, 1.0, 3.7, 1e5] {
                let offset = SurfaceOffset::new(n, scale);
                for p in points {
                    for (front, side) in [(true, n), (false, -n)] {
                        let (a, b) = (offset.apply(p, front), direct(p, side, scale));
                        // Bit for bit, signed zeros included.
                        assert_eq!(
                            a.to_array().map(f32::to_bits),
                            b.to_array().map(f32::to_bits),
                            "p {p}, n {side}, scale {scale}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn offset_scales_with_the_triangle() {
        // The same point and triangle scaled by a power of two: the offset scales exactly,
        // in the absolute regime near a zero coordinate as in the ulp regime.
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let p = Vec3::new(0.0, 0.01, -0.7);
        let base = offset_ray_origin(p, n, 1.0) - p;
        for k in [-20i32, -13, 0, 7, 20] {
            let s = 2f32.powi(k);
            let q = offset_ray_origin(p * s, n, s) - p * s;
            assert_eq!(q, base * s, "scale 2^{k}");
        }
    }
}
