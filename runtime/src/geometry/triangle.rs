//! Watertight ray–triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013).
//!
//! The ray is sheared so that it runs along +z from the origin; the test then reduces to 2D
//! edge functions of the sheared vertices. Those edge functions depend only on the edge's two
//! vertices (not on the triangle's third one), so two triangles that share an edge compute the
//! same value for it with opposite sign: a ray can hit the edge of one, the other or both, but
//! never slip between them. Möller–Trumbore lacks this property, hence our own test.

use glam::Vec3;

/// Per-ray constants of the test: the axis permutation and the shear.
#[derive(Clone, Copy, Debug)]
pub struct RayPrecomp {
    origin: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl RayPrecomp {
    /// Prepares the ray `origin + t * dir` (dir need not be normalised; t is in its units).
    pub fn new(origin: Vec3, dir: Vec3) -> RayPrecomp {
        let a = dir.abs();
        // The dominant axis becomes z, which keeps the shear bounded (|sx|, |sy| <= 1).
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keep the winding (and so the edge functions' signs) when the view flips.
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        RayPrecomp {
            origin,
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }
}

/// Hit of the ray prepared in `pre` with triangle (v0, v1, v2) at 0 < t < tmax: returns
/// (t, b1, b2), the barycentric weights of v1 and v2 (v0's is 1 − b1 − b2). Both faces count.
#[inline]
pub fn intersect_triangle(
    pre: &RayPrecomp,
    v0: Vec3,
    v1: Vec3,
    v2: Vec3,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    let a = v0 - pre.origin;
    let b = v1 - pre.origin;
    let c = v2 - pre.origin;
    let (kx, ky, kz) = (pre.kx, pre.ky, pre.kz);
    let ax = a[kx] - pre.sx * a[kz];
    let ay = a[ky] - pre.sy * a[kz];
    let bx = b[kx] - pre.sx * b[kz];
    let by = b[ky] - pre.sy * b[kz];
    let cx = c[kx] - pre.sx * c[kz];
    let cy = c[ky] - pre.sy * c[kz];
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
    let az = pre.sz * a[kz];
    let bz = pre.sz * b[kz];
    let cz = pre.sz * c[kz];
    let t_scaled = u * az + v * bz + w * cz;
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
