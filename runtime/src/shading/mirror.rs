//! Perfect mirror: the reference's `conductor` with `material: none`, whose Fresnel factor is
//! exactly 1 at every angle. Delta reflection about the shading normal, one-sided.

use glam::Vec3;

/// Mirror reflection of `wi` about the local normal.
#[inline]
pub fn reflect(wi: Vec3) -> Vec3 {
    Vec3::new(-wi.x, -wi.y, wi.z)
}

/// The reflected direction and its weight, or `None` from below the surface (black, as the
/// reference's front-side-only conductor).
pub fn sample(reflectance: Vec3, wi: Vec3) -> Option<(Vec3, Vec3)> {
    (wi.z > 0.0).then(|| (reflect(wi), reflectance))
}
