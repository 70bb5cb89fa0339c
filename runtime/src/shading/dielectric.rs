//! Smooth dielectric interface (the reference's `dielectric`): exact unpolarised Fresnel
//! reflectance F, reflection chosen with probability F and refraction with 1 − F, so both
//! sample weights are 1 before the radiance scaling of refraction by 1/η².
//!
//! Two-sided: the sign of cos θi with the shading normal decides whether the ray arrives from
//! outside (the front side, ext_ior) or inside (int_ior).

use glam::Vec3;

/// Result of [`fresnel`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fresnel {
    /// Unpolarised reflectance (1 under total internal reflection).
    pub r: f32,
    /// Signed cosine of the refracted direction (opposite side to the incident one).
    pub cos_t: f32,
    /// Relative IOR n_to / n_from of the crossing.
    pub eta_it: f32,
    /// Its inverse.
    pub eta_ti: f32,
}

/// Exact unpolarised Fresnel reflectance for cosine `cos_i` (signed, relative to the normal of
/// the outside medium) and relative IOR `eta` = int/ext. Follows the reference's formulation so
/// the same special cases hold: index-matched gives 0, grazing incidence gives 1.
pub fn fresnel(cos_i: f32, eta: f32) -> Fresnel {
    let outside = cos_i >= 0.0;
    let (eta_it, eta_ti) = if outside {
        (eta, 1.0 / eta)
    } else {
        (1.0 / eta, eta)
    };
    let cos_t_sqr = 1.0 - (1.0 - cos_i * cos_i) * eta_ti * eta_ti;
    let ci = cos_i.abs();
    let ct = cos_t_sqr.max(0.0).sqrt();
    let r = if eta == 1.0 {
        0.0
    } else if ci == 0.0 {
        1.0
    } else {
        let a_s = (ci - eta_it * ct) / (ci + eta_it * ct);
        let a_p = (ct - eta_it * ci) / (ct + eta_it * ci);
        0.5 * (a_s * a_s + a_p * a_p)
    };
    Fresnel {
        r,
        cos_t: if outside { -ct } else { ct },
        eta_it,
        eta_ti,
    }
}

/// One sampled interaction.
#[derive(Clone, Copy, Debug)]
pub struct DielectricSample {
    /// Local outgoing direction.
    pub wo: Vec3,
    /// Throughput factor: 1 on reflection, 1/η_it² on refraction (radiance transport).
    pub weight: f32,
    /// Relative IOR crossed (1 on reflection), for Russian roulette.
    pub eta: f32,
    /// True when the reflection lobe (R) was chosen, false for refraction (T).
    pub reflected: bool,
    /// Probability of the chosen lobe (F or 1 − F).
    pub prob: f32,
}

/// Chooses reflection with probability F using `u_lobe`, else refracts (Snell).
pub fn sample(eta: f32, wi: Vec3, u_lobe: f32) -> DielectricSample {
    let f = fresnel(wi.z, eta);
    if u_lobe < f.r {
        DielectricSample {
            wo: Vec3::new(-wi.x, -wi.y, wi.z),
            weight: 1.0,
            eta: 1.0,
            reflected: true,
            prob: f.r,
        }
    } else {
        DielectricSample {
            wo: Vec3::new(-f.eta_ti * wi.x, -f.eta_ti * wi.y, f.cos_t),
            weight: f.eta_ti * f.eta_ti,
            eta: f.eta_it,
            reflected: false,
            prob: 1.0 - f.r,
        }
    }
}

/// A thin dielectric sheet of relative IOR `eta` (the reference's `thindielectric`): light
/// bounces inside the sheet any number of times, so the total reflectance is
/// R' = R + T²R / (1 − R²) = 2R / (1 + R) with R the Fresnel reflectance at the incident
/// angle, and what is not reflected leaves on the other side undeviated. Reflection is
/// chosen with probability R', so either weight is 1. Returns the direction and whether it
/// was the reflection.
pub fn thin_sample(eta: f32, wi: Vec3, u_lobe: f32) -> (Vec3, bool) {
    let r = fresnel(wi.z.abs(), eta).r;
    let r = if r < 1.0 { 2.0 * r / (1.0 + r) } else { 1.0 };
    if u_lobe < r {
        (Vec3::new(-wi.x, -wi.y, wi.z), true)
    } else {
        (-wi, false)
    }
}
