//! Smooth specular coat over a Lambertian base (no reference scene uses it yet, so this is our
//! own model, chosen to be simple, energy-bounded and easy to sample):
//!
//! * an ideally smooth dielectric coat of relative IOR η reflects with the exact unpolarised
//!   Fresnel weight F(θi) (the S component, a delta lobe about the shading normal);
//! * the light it transmits reaches a Lambertian base of albedo Kd and leaves through the coat
//!   again: f_D = (1 − F(θi))·(1 − F(θo))·Kd / π (the D component). Light reflected back down
//!   by the coat's underside is dropped rather than re-scattered, and refraction's change of
//!   direction and solid angle is ignored, so the model is not reciprocal-exact like a layered
//!   BSDF, but albedo = F(θi) + (1 − F(θi))·∫(1 − F(θo))Kd cos θo/π ≤ 1 always holds.
//! * Sampling picks S with probability F(θi) and D otherwise; the S weight is then 1 and the D
//!   weight (1 − F(θo))·Kd. One-sided like the diffuse lobe.

use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

use super::dielectric::fresnel;
use super::diffuse::{LobeSample, cosine_hemisphere};

/// f·cos θo of the diffuse (non-delta) part.
pub fn eval(albedo: Vec3, eta: f32, wi: Vec3, wo: Vec3) -> Vec3 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return Vec3::ZERO;
    }
    let ti = 1.0 - fresnel(wi.z, eta).r;
    let to = 1.0 - fresnel(wo.z, eta).r;
    albedo * (ti * to * FRAC_1_PI * wo.z)
}

/// Probability of choosing the specular lobe.
pub fn specular_prob(eta: f32, wi: Vec3) -> f32 {
    fresnel(wi.z, eta).r
}

/// Density of the diffuse part of [`sample_diffuse`] (including its selection probability).
pub fn pdf(eta: f32, wi: Vec3, wo: Vec3) -> f32 {
    if wi.z <= 0.0 || wo.z <= 0.0 {
        return 0.0;
    }
    (1.0 - specular_prob(eta, wi)) * FRAC_1_PI * wo.z
}

/// Samples the diffuse part given that it was selected (probability 1 − F(θi)); the weight
/// already divides by that probability.
pub fn sample_diffuse(albedo: Vec3, eta: f32, wi: Vec3, u: Vec2) -> Option<LobeSample> {
    if wi.z <= 0.0 {
        return None;
    }
    let wo = cosine_hemisphere(u);
    if wo.z <= 0.0 {
        return None;
    }
    let to = 1.0 - fresnel(wo.z, eta).r;
    Some(LobeSample {
        wo,
        weight: albedo * to,
        pdf: pdf(eta, wi, wo),
    })
}
