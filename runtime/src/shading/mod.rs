//! Materials and light transport at one surface point: one module per lobe, the area lights,
//! and the MIS weights. [`Bsdf`] dispatches to the lobes and says which component each sampled
//! direction belongs to.

pub mod coat;
pub mod dielectric;
pub mod diffuse;
pub mod environment;
pub mod frame;
pub mod ggx;
pub mod light;
pub mod mirror;
pub mod mis;

use crex::plan::ComponentSet;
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
    /// Thin dielectric sheet, two-sided (components R and T): the reference's
    /// `thindielectric`, see [`dielectric::thin_sample`].
    ThinDielectric {
        /// Relative IOR of the sheet.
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
        matches!(
            self,
            Bsdf::Dielectric { .. } | Bsdf::Coat { .. } | Bsdf::ThinDielectric { .. }
        )
    }

    /// The same model with its diffuse reflectance replaced (a texture's value at a hit);
    /// models without one are returned as they are.
    #[inline]
    pub fn with_albedo(self, albedo: Vec3) -> Bsdf {
        match self {
            Bsdf::Diffuse { .. } => Bsdf::Diffuse { albedo },
            Bsdf::Coat { eta, .. } => Bsdf::Coat { albedo, eta },
            other => other,
        }
    }

    /// f·cos θo of the non-delta part, local directions.
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        match *self {
            Bsdf::Diffuse { albedo } => diffuse::eval(albedo, wi, wo),
            Bsdf::RoughConductor { alpha, reflectance } => ggx::eval(alpha, reflectance, wi, wo),
            Bsdf::Coat { albedo, eta } => coat::eval(albedo, eta, wi, wo),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => {
                Vec3::ZERO
            }
        }
    }

    /// Solid-angle density with which [`Bsdf::sample`] produces `wo` (non-delta part).
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    pub fn pdf(&self, wi: Vec3, wo: Vec3) -> f32 {
        match *self {
            Bsdf::Diffuse { .. } => diffuse::pdf(wi, wo),
            Bsdf::RoughConductor { alpha, .. } => ggx::pdf(alpha, wi, wo),
            Bsdf::Coat { eta, .. } => coat::pdf(eta, wi, wo),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => 0.0,
        }
    }

    /// The components [`Bsdf::sample`] tags its continuations with: the queues this material
    /// feeds, from which a scene's transition graph prunes plans
    /// ([`crate::backend::transition_graph`]).
    pub fn components(&self) -> ComponentSet {
        let cs: &[Component] = match self {
            Bsdf::Diffuse { .. } => &[Component::D],
            Bsdf::Mirror { .. } => &[Component::M],
            Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => &[Component::T, Component::R],
            Bsdf::RoughConductor { .. } => &[Component::G],
            Bsdf::Coat { .. } => &[Component::S, Component::D],
        };
        cs.iter().copied().collect()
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
            Bsdf::ThinDielectric { eta } => {
                if wi.z == 0.0 {
                    return None;
                }
                let (wo, reflected) = dielectric::thin_sample(eta, wi, u_lobe);
                Some(BsdfSample {
                    wo,
                    weight: Vec3::ONE,
                    pdf: 0.0,
                    delta: true,
                    component: if reflected {
                        Component::R
                    } else {
                        Component::T
                    },
                    eta: 1.0,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// One material of each kind, with the parameters that reach each lobe's edge cases: glass
    /// denser and thinner than its outside (total internal reflection from either side), GGX
    /// from nearly smooth to fully rough.
    fn every_kind() -> Vec<Bsdf> {
        let albedo = Vec3::new(0.8, 0.5, 0.2);
        vec![
            Bsdf::Diffuse { albedo },
            Bsdf::Mirror {
                reflectance: Vec3::ONE,
            },
            Bsdf::Dielectric { eta: 1.5 },
            Bsdf::Dielectric { eta: 1.0 / 1.5 },
            Bsdf::RoughConductor {
                alpha: 0.001,
                reflectance: Vec3::ONE,
            },
            Bsdf::RoughConductor {
                alpha: 1.0,
                reflectance: albedo,
            },
            Bsdf::Coat { albedo, eta: 1.5 },
            Bsdf::Coat { albedo, eta: 4.0 },
            Bsdf::ThinDielectric { eta: 1.5 },
        ]
    }

    /// Incident directions from both sides: normal, oblique and grazing polar angles at a few
    /// azimuths.
    fn incident_directions() -> Vec<Vec3> {
        let thetas = [
            0.0f32, 10.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.9, 89.999,
        ];
        let mut out = Vec::new();
        for side in [1.0f32, -1.0] {
            for theta in thetas {
                for phi in [0.0f32, 1.0, 2.5, 4.0] {
                    let (t, p) = (theta.to_radians(), phi);
                    out.push(Vec3::new(
                        t.sin() * p.cos(),
                        t.sin() * p.sin(),
                        side * t.cos(),
                    ));
                }
            }
        }
        out
    }

    /// Random numbers covering [0, 1): a midpoint grid plus 0 and the largest number below 1.
    fn unit_numbers(n: u32) -> Vec<f32> {
        let mut out: Vec<f32> = (0..n).map(|i| (i as f32 + 0.5) / n as f32).collect();
        out.extend([0.0, 1.0 - f32::EPSILON / 2.0]);
        out
    }

    #[test]
    fn sample_returns_exactly_the_declared_components() {
        let us = unit_numbers(12);
        for bsdf in every_kind() {
            let declared = bsdf.components();
            let mut returned = ComponentSet::EMPTY;
            for wi in incident_directions() {
                for &u_lobe in &us {
                    for &u0 in &us {
                        for &u1 in &us {
                            if let Some(s) = bsdf.sample(wi, u_lobe, Vec2::new(u0, u1)) {
                                assert!(
                                    declared.contains(s.component),
                                    "{bsdf:?} at {wi}: sampled {} outside {declared}",
                                    s.component
                                );
                                returned.insert(s.component);
                            }
                        }
                    }
                }
            }
            assert_eq!(
                returned, declared,
                "{bsdf:?} never samples some of its components"
            );
            assert_eq!(bsdf.chooses_lobe(), declared.len() > 1, "{bsdf:?}");
        }
    }
}
