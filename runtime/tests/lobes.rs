//! Per-lobe checks: energy (albedo ≤ 1, and the exact value where it is known), consistency of
//! sample weights with eval/pdf, and a chi-square test of each lobe's sampled directions
//! against its pdf.

mod common;

use common::{chi2_critical, u1, u2};
use crex_runtime::Component;
use crex_runtime::shading::Bsdf;
use crex_runtime::shading::dielectric::{fresnel, sample as sample_dielectric};
use glam::{Vec2, Vec3};
use std::f64::consts::{FRAC_PI_2, PI};

fn dir_from_theta(theta_deg: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Vec3::new(t.sin(), 0.0, t.cos())
}

fn lobes_under_test() -> Vec<(&'static str, Bsdf)> {
    let kd = Vec3::new(0.8, 0.5, 0.2);
    vec![
        ("diffuse", Bsdf::Diffuse { albedo: kd }),
        (
            "ggx 0.1",
            Bsdf::RoughConductor {
                alpha: 0.1,
                reflectance: Vec3::ONE,
            },
        ),
        (
            "ggx 0.3",
            Bsdf::RoughConductor {
                alpha: 0.3,
                reflectance: Vec3::ONE,
            },
        ),
        (
            "ggx 0.8",
            Bsdf::RoughConductor {
                alpha: 0.8,
                reflectance: Vec3::ONE,
            },
        ),
        (
            "coat",
            Bsdf::Coat {
                albedo: kd,
                eta: 1.5,
            },
        ),
    ]
}

/// Chi-square test of `bsdf.sample` against `bsdf.pdf`, on a (θ, φ) grid over the upper
/// hemisphere, plus one cell for delta samples and one for failed samples, whose expected
/// counts follow from the pdf's integral and the delta probability.
fn chi_square(bsdf: &Bsdf, wi: Vec3, stream: u32, delta_prob: f64) -> (f64, usize, f64) {
    const NT: usize = 12;
    const NP: usize = 24;
    const SUB: usize = 64;
    const N: u32 = 200_000;
    let mut observed = vec![0f64; NT * NP + 2];
    for i in 0..N {
        match bsdf.sample(wi, u1(stream, i), u2(stream, i)) {
            Some(s) if s.delta => observed[NT * NP] += 1.0,
            Some(s) => {
                let wo = s.wo.normalize();
                let theta = f64::from(wo.z.clamp(-1.0, 1.0)).acos();
                let mut phi = f64::from(wo.y).atan2(f64::from(wo.x));
                if phi < 0.0 {
                    phi += 2.0 * PI;
                }
                let it = ((theta / FRAC_PI_2) * NT as f64) as usize;
                let ip = ((phi / (2.0 * PI)) * NP as f64) as usize;
                observed[it.min(NT - 1) * NP + ip.min(NP - 1)] += 1.0;
            }
            None => observed[NT * NP + 1] += 1.0,
        }
    }
    let mut expected = vec![0f64; NT * NP + 2];
    let (dt, dp) = (FRAC_PI_2 / NT as f64, 2.0 * PI / NP as f64);
    let mut integral = 0.0;
    for it in 0..NT {
        for ip in 0..NP {
            let mut e = 0.0;
            for a in 0..SUB {
                for b in 0..SUB {
                    let theta = (it as f64 + (a as f64 + 0.5) / SUB as f64) * dt;
                    let phi = (ip as f64 + (b as f64 + 0.5) / SUB as f64) * dp;
                    let wo = Vec3::new(
                        (theta.sin() * phi.cos()) as f32,
                        (theta.sin() * phi.sin()) as f32,
                        theta.cos() as f32,
                    );
                    e += f64::from(bsdf.pdf(wi, wo)) * theta.sin();
                }
            }
            let e = e * dt * dp / (SUB * SUB) as f64;
            integral += e;
            expected[it * NP + ip] = e * f64::from(N);
        }
    }
    expected[NT * NP] = delta_prob * f64::from(N);
    expected[NT * NP + 1] = (1.0 - integral - delta_prob).max(0.0) * f64::from(N);
    if std::env::var("CHI2_DEBUG").is_ok() {
        let mut cells: Vec<(f64, usize)> = observed
            .iter()
            .zip(&expected)
            .enumerate()
            .map(|(i, (o, e))| ((o - e) * (o - e) / e.max(1.0), i))
            .collect();
        cells.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(c, i) in cells.iter().take(6) {
            eprintln!(
                "cell {} {} obs {} exp {:.1} chi {:.1}",
                i / NP,
                i % NP,
                observed[i],
                expected[i],
                c
            );
        }
    }
    // Pool cells with small expectations so the chi-square approximation holds.
    let (mut chi2, mut dof) = (0.0, 0usize);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for (o, e) in observed.iter().zip(&expected) {
        if *e < 20.0 {
            pool_o += o;
            pool_e += e;
        } else {
            chi2 += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    if pool_e > 20.0 {
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1;
    } else {
        assert!(
            pool_o <= 50.0 + 10.0 * pool_e,
            "{pool_o} samples where the pdf expects {pool_e}"
        );
    }
    (chi2, dof.saturating_sub(1), integral)
}

#[test]
fn sampling_matches_pdf_chi_square() {
    let mut stream = 100;
    for (name, bsdf) in lobes_under_test() {
        for theta in [0.0f32, 30.0, 60.0, 85.0] {
            let wi = dir_from_theta(theta);
            let delta_prob = match bsdf {
                Bsdf::Coat { eta, .. } => f64::from(fresnel(wi.z, eta).r),
                _ => 0.0,
            };
            stream += 1;
            let (chi2, dof, integral) = chi_square(&bsdf, wi, stream, delta_prob);
            // z = 4.26: significance 1e-5 per test, 20 tests.
            let critical = chi2_critical(dof, 4.26);
            assert!(
                chi2 < critical,
                "{name} at {theta}°: chi2 {chi2:.1} > {critical:.1} (dof {dof}, ∫pdf {integral:.4})"
            );
            assert!(integral <= 1.0 + 1e-3, "{name}: ∫pdf = {integral}");
        }
    }
}

#[test]
fn weights_equal_eval_over_pdf_and_albedo_is_bounded() {
    for (name, bsdf) in lobes_under_test() {
        for theta in [0.0f32, 45.0, 80.0, 89.0] {
            let wi = dir_from_theta(theta);
            let mut albedo = [0f64; 3];
            let n = 100_000;
            for i in 0..n {
                let Some(s) = bsdf.sample(wi, u1(7, i), u2(7, i)) else {
                    continue;
                };
                assert!(s.weight.is_finite() && s.weight.min_element() >= 0.0);
                for (a, w) in albedo.iter_mut().zip(s.weight.to_array()) {
                    *a += f64::from(w);
                }
                if !s.delta {
                    let f = bsdf.eval(wi, s.wo);
                    let pdf = bsdf.pdf(wi, s.wo);
                    assert!((pdf - s.pdf).abs() <= 1e-3 * pdf, "{name}: pdf mismatch");
                    let w = f / pdf;
                    assert!(
                        (w - s.weight).abs().max_element() <= 1e-3 * (1.0 + w.max_element()),
                        "{name}: weight {:?} vs eval/pdf {:?}",
                        s.weight,
                        w
                    );
                }
            }
            let albedo = albedo.map(|a| a / f64::from(n));
            assert!(
                albedo.iter().all(|&a| a <= 1.0 + 0.01),
                "{name} at {theta}°: albedo {albedo:?}"
            );
            if let Bsdf::Diffuse { albedo: kd } = bsdf {
                for (a, k) in albedo.iter().zip(kd.to_array()) {
                    assert!((a - f64::from(k)).abs() < 1e-5);
                }
            }
        }
    }
}

#[test]
fn lobes_are_black_from_below_except_glass() {
    let below = Vec3::new(0.3, 0.1, -0.9).normalize();
    for (_, bsdf) in lobes_under_test() {
        assert!(bsdf.sample(below, 0.5, Vec2::splat(0.3)).is_none());
        assert_eq!(bsdf.eval(below, Vec3::Z), Vec3::ZERO);
    }
    let mirror = Bsdf::Mirror {
        reflectance: Vec3::ONE,
    };
    assert!(mirror.sample(below, 0.5, Vec2::splat(0.3)).is_none());
    let glass = Bsdf::Dielectric { eta: 1.5 };
    assert!(glass.sample(below, 0.5, Vec2::splat(0.3)).is_some());
}

#[test]
fn mirror_reflects_with_weight_one() {
    let mirror = Bsdf::Mirror {
        reflectance: Vec3::ONE,
    };
    let wi = Vec3::new(0.3, -0.4, 0.5).normalize();
    let s = mirror.sample(wi, 0.9, Vec2::splat(0.7)).unwrap();
    assert!(s.delta && s.component == Component::M);
    assert_eq!(s.weight, Vec3::ONE);
    assert!((s.wo - Vec3::new(-wi.x, -wi.y, wi.z)).length() < 1e-6);
}

#[test]
fn dielectric_fresnel_snell_and_energy() {
    let eta = 1.5f32;
    // Normal incidence: ((η − 1)/(η + 1))² from either side.
    let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
    assert!((fresnel(1.0, eta).r - r0).abs() < 1e-6);
    assert!((fresnel(-1.0, eta).r - r0).abs() < 1e-6);
    // Total internal reflection beyond the critical angle from inside.
    let crit = (1.0 / eta).asin();
    assert_eq!(fresnel(-(crit + 0.01).cos(), eta).r, 1.0);
    assert!(fresnel(-(crit - 0.01).cos(), eta).r < 1.0);
    for theta in [0.0f32, 20.0, 45.0, 70.0, 89.0] {
        for side in [1.0f32, -1.0] {
            let mut wi = dir_from_theta(theta);
            wi.z *= side;
            let f = fresnel(wi.z, eta);
            let n = 200_000;
            let (mut reflected, mut flux) = (0u32, 0.0f64);
            for i in 0..n {
                let s = sample_dielectric(eta, wi, u1(11, i));
                if s.reflected {
                    reflected += 1;
                    assert_eq!(s.weight, 1.0);
                    assert!((s.wo - Vec3::new(-wi.x, -wi.y, wi.z)).length() < 1e-6);
                } else {
                    // Snell: η_from·sin θi = η_to·sin θt, and the ray crosses the surface.
                    let sin_i = (1.0 - wi.z * wi.z).sqrt();
                    let sin_t = (1.0 - s.wo.z * s.wo.z).max(0.0).sqrt();
                    assert!((sin_i - s.eta * sin_t).abs() < 1e-4);
                    assert!(s.wo.z * wi.z < 0.0);
                    assert!((s.weight - 1.0 / (s.eta * s.eta)).abs() < 1e-6);
                }
                // Flux is conserved: undo the radiance scaling 1/η².
                flux += f64::from(s.weight * s.eta * s.eta);
            }
            let p = f64::from(f.r);
            let sigma = (p * (1.0 - p) / f64::from(n)).sqrt().max(1e-9);
            let freq = f64::from(reflected) / f64::from(n);
            assert!(
                (freq - p).abs() < 5.0 * sigma + 1e-9,
                "θ {theta} side {side}: reflected {freq} vs F {p}"
            );
            assert!((flux / f64::from(n) - 1.0).abs() < 1e-6);
        }
    }
}

#[test]
fn ggx_matches_the_reference_formulas() {
    use crex_runtime::shading::ggx::{d, g1};
    for alpha in [0.05f32, 0.2, 0.6, 1.0] {
        // The projected microfacet area is the macro surface: ∫ D(m) cos θm dm = 1.
        let n = 2000;
        let mut integral = 0.0f64;
        for i in 0..n {
            let theta = (i as f64 + 0.5) / n as f64 * FRAC_PI_2;
            let m = Vec3::new(theta.sin() as f32, 0.0, theta.cos() as f32);
            integral += f64::from(d(alpha, m)) * theta.cos() * theta.sin() * 2.0 * PI * FRAC_PI_2
                / n as f64;
        }
        assert!(
            (integral - 1.0).abs() < 2e-3,
            "α {alpha}: ∫D cos = {integral}"
        );
        // D and G1 in the exact form of the reference renderer's GGX (Mitsuba 3's
        // `roughconductor`: α not squared, separable Smith shadowing).
        for theta_deg in [0.0f32, 20.0, 50.0, 80.0] {
            let t = theta_deg.to_radians();
            let m = Vec3::new(t.sin(), 0.0, t.cos());
            let tan2 = t.tan() * t.tan();
            let a2 = alpha * alpha;
            let d_ref =
                1.0 / (std::f32::consts::PI * a2 * t.cos().powi(4) * (1.0 + tan2 / a2).powi(2));
            assert!((d(alpha, m) - d_ref).abs() <= 1e-4 * d_ref);
            let g_ref = 2.0 / (1.0 + (1.0 + a2 * tan2).sqrt());
            assert!((g1(alpha, m, Vec3::Z) - g_ref).abs() < 1e-5);
        }
    }
}
