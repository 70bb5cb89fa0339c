//! Watertight ray–triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013).
//!
//! The ray is sheared so that it runs along +z from the origin; the test then reduces to 2D
//! edge functions of the sheared vertices. Those edge functions depend only on the edge's two
//! vertices (not on the triangle's third one), so two triangles that share an edge compute the
//! same value for it with opposite sign: a ray can hit the edge of one, the other or both, but
//! never slip between them. Möller–Trumbore lacks this property, hence our own test.

use glam::{Vec3, Vec3A};

/// Per-ray constants of the test: the axis permutation and the shear.
///
/// With kz the dominant axis of the direction and (kx, ky) the other two (swapped when the
/// direction along kz is negative, to keep the winding), the test needs, for each vertex
/// relative to the origin `a`, the sheared coordinates (a\[kx\] − sx·a\[kz\], a\[ky\] − sy·a\[kz\],
/// sz·a\[kz\]). Watertightness only needs those to be a function of the vertex alone (so a
/// shared edge gets the same edge function in both triangles), which they are.
#[derive(Clone, Copy, Debug)]
pub struct RayPrecomp {
    /// kx, ky, kz.
    k: [usize; 3],
    /// The origin along kx, ky, kz.
    o: [f32; 3],
    /// sx, sy, sz.
    s: [f32; 3],
}

impl RayPrecomp {
    /// Prepares the ray `origin + t * dir` (dir need not be normalised; t is in its units).
    #[inline(always)]
    pub fn new(origin: Vec3, dir: Vec3) -> RayPrecomp {
        let k = RayPrecomp::axes(dir);
        let d = dir.to_array();
        let o = origin.to_array();
        let dz = d[k[2]];
        RayPrecomp {
            k,
            o: [o[k[0]], o[k[1]], o[k[2]]],
            s: [d[k[0]] / dz, d[k[1]] / dz, 1.0 / dz],
        }
    }

    /// The permutation (kx, ky, kz) of the axes for direction `dir`.
    #[inline(always)]
    pub(crate) fn axes(dir: Vec3) -> [usize; 3] {
        let a = dir.abs();
        // The dominant axis becomes z, which keeps the shear bounded (|sx|, |sy| <= 1).
        // (kx, ky) follow cyclically, swapped when the view flips to keep the winding (and so
        // the edge functions' signs).
        if a.x >= a.y && a.x >= a.z {
            if dir.x < 0.0 { [2, 1, 0] } else { [1, 2, 0] }
        } else if a.y >= a.z {
            if dir.y < 0.0 { [0, 2, 1] } else { [2, 0, 1] }
        } else if dir.z < 0.0 {
            [1, 0, 2]
        } else {
            [0, 1, 2]
        }
    }

    /// The axes (kx, ky, kz), the origin along them and the shear (sx, sy, sz), for tests that
    /// apply the permutation themselves.
    #[inline(always)]
    pub(crate) fn permutation(&self) -> ([usize; 3], [f32; 3], [f32; 3]) {
        (self.k, self.o, self.s)
    }
}

/// Hit of the ray prepared in `pre` with triangle (v0, v1, v2) at 0 < t < tmax: returns
/// (t, b1, b2), the barycentric weights of v1 and v2 (v0's is 1 − b1 − b2). Both faces count.
#[inline(always)]
pub fn intersect_triangle(
    pre: &RayPrecomp,
    v0: impl Into<Vec3A>,
    v1: impl Into<Vec3A>,
    v2: impl Into<Vec3A>,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    let [kx, ky, kz] = pre.k;
    let shear = |v: Vec3A| {
        let v = v.to_array();
        let az = v[kz] - pre.o[2];
        Vec3::new(
            (v[kx] - pre.o[0]) - pre.s[0] * az,
            (v[ky] - pre.o[1]) - pre.s[1] * az,
            pre.s[2] * az,
        )
    };
    let (a, b, c) = (shear(v0.into()), shear(v1.into()), shear(v2.into()));
    let (ax, ay, bx, by, cx, cy) = (a.x, a.y, b.x, b.y, c.x, c.y);
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // An edge function of exactly zero may be a rounding artefact: decide it in double
    // precision, where the products of f32 values are exact.
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            f64::from(ax),
            f64::from(ay),
            f64::from(bx),
            f64::from(by),
            f64::from(cx),
            f64::from(cy),
        );
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = u * a.z + v * b.z + w * c.z;
    // Compare t = t_scaled / det against (0, tmax) without dividing, minding det's sign.
    if det > 0.0 {
        if t_scaled <= 0.0 || t_scaled >= tmax * det {
            return None;
        }
    } else if t_scaled >= 0.0 || t_scaled <= tmax * det {
        return None;
    }
    let inv = 1.0 / det;
    Some((t_scaled * inv, v * inv, w * inv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hit_point_matches_barycentrics() {
        let (v0, v1, v2) = (
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(1.0, -1.0, -2.5),
            Vec3::new(0.0, 1.0, -3.0),
        );
        let o = Vec3::new(0.1, 0.2, 1.0);
        let d = Vec3::new(0.05, -0.1, -1.0).normalize();
        let (t, b1, b2) = intersect_triangle(&RayPrecomp::new(o, d), v0, v1, v2, 100.0).unwrap();
        let p_bary = (1.0 - b1 - b2) * v0 + b1 * v1 + b2 * v2;
        assert!((o + t * d - p_bary).length() < 1e-5);
        assert!(intersect_triangle(&RayPrecomp::new(o, -d), v0, v1, v2, 100.0).is_none());
        assert!(intersect_triangle(&RayPrecomp::new(o, d), v0, v1, v2, t * 0.99).is_none());
    }

    #[test]
    fn shared_edge_is_hit_by_at_least_one_side() {
        let (a, b) = (Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0));
        let (c, d) = (Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, -1.0, 0.0));
        for i in 0..=1000 {
            let x = -0.999 + 1.998 * i as f32 / 1000.0;
            let o = Vec3::new(x * 0.3, 0.0, 5.0);
            let dir = Vec3::new(x, 0.0, 0.0) - o;
            let pre = RayPrecomp::new(o, dir);
            let h1 = intersect_triangle(&pre, a, b, c, f32::INFINITY);
            let h2 = intersect_triangle(&pre, b, a, d, f32::INFINITY);
            assert!(
                h1.is_some() || h2.is_some(),
                "ray {i} passed through the edge"
            );
        }
    }
}
