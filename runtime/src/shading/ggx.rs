//! GGX rough conductor (the reference's `roughconductor` with `distribution: ggx`,
//! `material: none`), with the reference's exact choices:
//!
//! * D(m) = 1 / (π α² cos⁴θm (1 + tan²θm / α²)²), α not squared;
//! * separable Smith shadowing G = G1(wi)·G1(wo), G1(v) = 2 / (1 + √(1 + α² tan²θv)), zero
//!   when v lies on the other side of the microfacet than of the macro surface;
//! * f = F·D·G / (4 cos θi cos θo) with a constant F (the specular reflectance; 1 for
//!   `material: none`);
//! * sampling by visible normals (Heitz 2018), pdf(wo) = D(m)·G1(wi)/(4 cos θi), so a sample's
//!   weight is F·G1(wo).

use glam::{Vec2, Vec3};
use std::f32::consts::{PI, TAU};

use super::diffuse::LobeSample;

/// Microfacet normal density D(m).
pub fn d(alpha: f32, m: Vec3) -> f32 {
    if m.z <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let s = (m.x * m.x + m.y * m.y) / a2 + m.z * m.z;
    1.0 / (PI * a2 * s * s)
}

/// Smith's monodirectional shadowing G1(v, m).
pub fn g1(alpha: f32, v: Vec3, m: Vec3) -> f32 {
    if v.dot(m) * v.z <= 0.0 {
        return 0.0;
    }
    let z2 = v.z * v.z;
    if z2 == 0.0 {
        return 0.0;
    }
    let tan2_alpha2 = alpha * alpha * (v.x * v.x + v.y * v.y) / z2;
    2.0 / (1.0 + (1.0 + tan2_alpha2).sqrt())
}

/// f·cos θo.
pub fn eval(alpha: f32, reflectance: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return Vec3::ZERO;
    }
    let m = (wi + wo).normalize();
    let v = d(alpha, m) * g1(alpha, wi, m) * g1(alpha, wo, m) / (4.0 * wi.z);
    reflectance * v
}

/// Density of [`sample`].
pub fn pdf(alpha: f32, wi: Vec3, wo: Vec3) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    let m = (wi + wo).normalize();
    d(alpha, m) * g1(alpha, wi, m) / (4.0 * wi.z)
}

/// A visible normal for view `wi` (Heitz, "Sampling the GGX Distribution of Visible Normals",
/// JCGT 2018): stretch the view to the α = 1 configuration, sample the projected hemisphere
/// there, and unstretch.
pub fn sample_visible_normal(alpha: f32, wi: Vec3, u: Vec2) -> Vec3 {
    let vh = Vec3::new(alpha * wi.x, alpha * wi.y, wi.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len2 > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    let r = u.x.sqrt();
    let (s, c) = (TAU * u.y).sin_cos();
    let p1 = r * c;
    let mut p2 = r * s;
    let blend = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - blend) * (1.0 - p1 * p1).max(0.0).sqrt() + blend * p2;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(0.0)).normalize()
}

/// Samples wo by reflecting `wi` about a visible normal; `None` below the surface.
pub fn sample(alpha: f32, reflectance: Vec3, wi: Vec3, u: Vec2) -> Option<LobeSample> {
    if wi.z <= 0.0 {
        return None;
    }
    let m = sample_visible_normal(alpha, wi, u);
    let wo = 2.0 * wi.dot(m) * m - wi;
    if wo.z <= 0.0 {
        return None;
    }
    let pdf = d(alpha, m) * g1(alpha, wi, m) / (4.0 * wi.z);
    if !(pdf > 0.0 && pdf.is_finite()) {
        return None;
    }
    Some(LobeSample {
        wo,
        weight: reflectance * g1(alpha, wo, m),
        pdf,
    })
}
