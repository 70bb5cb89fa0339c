//! Materials and light transport at one surface point: one module per lobe, the area lights,
//! and the MIS weights. [`Bsdf`] dispatches to the lobes and says which component each sampled
//! direction belongs to.

pub mod coat;
pub mod dielectric;
pub mod diffuse;
pub mod frame;
pub mod ggx;
pub mod light;
pub mod mirror;
pub mod mis;

use glam::{Vec2, Vec3};

use crate::component::Component;

/// The scattering model of a material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian, one-sided (component D).
    Diffuse {
        /// Reflectance Kd.
        albedo: Vec3,
    },
    /// Perfect mirror, one-sided (component M).
    Mirror {
        /// Reflectance (1 for the reference's `material: none`).
        reflectance: Vec3,
    },
    /// Smooth dielectric, two-sided (components R and T).
    Dielectric {
        /// Relative IOR inside/outside.
        eta: f32,
    },
    /// GGX rough conductor, one-sided (component G).
    RoughConductor {
        /// GGX α (not squared).
        alpha: f32,
        /// Constant Fresnel factor (1 for `material: none`).
        reflectance: Vec3,
    },
    /// Smooth specular coat (S) over a Lambertian base (D); see [`coat`].
    Coat {
        /// Base albedo.
        albedo: Vec3,
        /// Relative IOR of the coat.
        eta: f32,
    },
}

/// A sampled continuation.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Local outgoing direction.
    pub wo: Vec3,
    /// f·cos θo / pdf, including the lobe-selection probability.
    pub weight: Vec3,
    /// Solid-angle density of the whole BSDF's sampling at `wo` (0 for delta lobes).
    pub pdf: f32,
    /// True for delta lobes: emitters hit next get MIS weight 1.
    pub delta: bool,
    /// The lobe's component: the queue the child ray goes to.
    pub component: Component,
    /// Relative IOR crossed (1 unless refracted), for Russian roulette.
    pub eta: f32,
}

impl Bsdf {
    /// True when the BSDF has a non-delta part, so next-event estimation can contribute.
    pub fn has_smooth(&self) -> bool {
        matches!(
            self,
            Bsdf::Diffuse { .. } | Bsdf::RoughConductor { .. } | Bsdf::Coat { .. }
        )
    }

    /// Whether [`Bsdf::sample`] reads its `u_lobe` (a choice between lobes); the others
    /// ignore it, and the tracer then skips drawing it.
    pub fn chooses_lobe(&self) -> bool {
        matches!(self, Bsdf::Dielectric { .. } | Bsdf::Coat { .. })
    }

    /// f·cos θo of the non-delta part, local directions.
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        match *self {
            Bsdf::Diffuse { albedo } => diffuse::eval(albedo, wi, wo),
            Bsdf::RoughConductor { alpha, reflectance } => ggx::eval(alpha, reflectance, wi, wo),
            Bsdf::Coat { albedo, eta } => coat::eval(albedo, eta, wi, wo),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => Vec3::ZERO,
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] produces `wo` (non-delta part).
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        match *self {
            Bsdf::Diffuse { .. } => diffuse::pdf(wi, wo),
            Bsdf::RoughConductor { alpha, .. } => ggx::pdf(alpha, wi, wo),
            Bsdf::Coat { eta, .. } => coat::pdf(eta, wi, wo),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => 0.0,
        }
    }

    /// Samples one lobe (`u_lobe`) and a direction in it (`u`); `None` when the path ends here.
    pub fn sample(&self, wi: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let smooth = |s: diffuse::LobeSample, component| BsdfSample {
            wo: s.wo,
            weight: s.weight,
            pdf: s.pdf,
            delta: false,
            component,
            eta: 1.0,
        };
        match *self {
            Bsdf::Diffuse { albedo } => {
                diffuse::sample(albedo, wi, u).map(|s| smooth(s, Component::D))
            }
            Bsdf::RoughConductor { alpha, reflectance } => {
                ggx::sample(alpha, reflectance, wi, u).map(|s| smooth(s, Component::G))
            }
            Bsdf::Mirror { reflectance } => {
                mirror::sample(reflectance, wi).map(|(wo, weight)| BsdfSample {
                    wo,
                    weight,
                    pdf: 0.0,
                    delta: true,
                    component: Component::M,
                    eta: 1.0,
                })
            }
            Bsdf::Dielectric { eta } => {
                if wi.z == 0.0 {
                    return None;
                }
                let s = dielectric::sample(eta, wi, u_lobe);
                Some(BsdfSample {
                    wo: s.wo,
                    weight: Vec3::splat(s.weight),
                    pdf: 0.0,
                    delta: true,
                    component: if s.reflected {
                        Component::R
                    } else {
                        Component::T
                    },
                    eta: s.eta,
                })
            }
            Bsdf::Coat { albedo, eta } => {
                if wi.z <= 0.0 {
                    return None;
                }
                if u_lobe < coat::specular_prob(eta, wi) {
                    Some(BsdfSample {
                        wo: mirror::reflect(wi),
                        weight: Vec3::ONE,
                        pdf: 0.0,
                        delta: true,
                        component: Component::S,
                        eta: 1.0,
                    })
                } else {
                    coat::sample_diffuse(albedo, eta, wi, u).map(|s| smooth(s, Component::D))
                }
            }
        }
    }
}
