//! Furnace tests: closed scenes with analytic radiance.
//!
//! Inside a closed box whose walls all emit Le (front side, into the box) and reflect with
//! Lambertian albedo a, every path segment ends on an emitter and every scattering multiplies
//! by a, so the radiance seen is Le·(1 + a + … + a^(N−1)) for N path segments. Smooth glass
//! and a perfect mirror inside the box neither absorb nor emit and keep the field uniform
//! (Fresnel-weighted reflection plus η²-scaled transmission), so with a depth limit high
//! enough for the truncation to vanish the image is Le / (1 − a) there too.
//!
//! The glass object is an icosahedron, not a fine sphere: light entering a near-spherical
//! dielectric at grazing incidence meets the inside surface near the critical angle, where
//! the Fresnel reflectance is close to 1, and circulates for many segments (measured: with
//! black walls a level-2 icosphere still loses 0.27 % of the image at 22 segments, 0.43 % at
//! 12). That truncation is physical and the references share it at their depth, but it would
//! spoil the analytic value here; the icosahedron's sharp facets let such light out quickly
//! (0.013 % lost at 22 segments).

mod common;

use common::render_full;
use crex_runtime::scene::shapes::{cuboid, icosphere};
use crex_runtime::scene::{Camera, FovAxis, MAX_DEPTH, Material, Settings};
use crex_runtime::shading::Bsdf;
use crex_runtime::{Image, RenderOptions, Scene};
use glam::Vec3;

fn furnace_box(albedo: f32, extra: &[(Bsdf, Vec3, u32)], settings: Settings) -> Scene {
    let mut materials = vec![Material {
        name: "wall".into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(albedo),
        },
        emission: Vec3::ONE,
    }];
    let mut tris = cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    for (i, &(bsdf, centre, level)) in extra.iter().enumerate() {
        materials.push(Material {
            name: format!("object{i}"),
            bsdf,
            emission: Vec3::ZERO,
        });
        tris.extend(icosphere(centre, 0.3, level, false, i as u32 + 1));
    }
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 0.9),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::Y,
        70.0,
        FovAxis::X,
        24,
        24,
    );
    Scene::new("furnace", tris, materials, camera, settings).unwrap()
}

fn mean_and_spread(image: &Image) -> (f64, f64) {
    let vals: Vec<f64> = image
        .pixels
        .iter()
        .flatten()
        .map(|&v| f64::from(v))
        .collect();
    let m = vals.iter().sum::<f64>() / vals.len() as f64;
    let (lo, hi) = vals
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    (m, hi - lo)
}

#[test]
fn diffuse_furnace_matches_truncated_series() {
    let a = 0.5f32;
    let scene = furnace_box(a, &[], Settings::default());
    let out = render_full(
        &scene,
        64,
        &RenderOptions {
            seed: 3,
            ..RenderOptions::default()
        },
    );
    assert!(out.image.all_finite());
    let expected = (1.0 - f64::from(a).powi(8)) / (1.0 - f64::from(a));
    let (mean, _) = mean_and_spread(&out.image);
    let rel = mean / expected - 1.0;
    assert!(
        rel.abs() < 0.005,
        "mean {mean}, expected {expected} ({rel:+.4})"
    );
}

#[test]
fn furnace_depth_one_and_two_are_exact() {
    // One segment: only the walls' emission, with no randomness at all. Two segments: emission
    // plus one bounce, where NEE and BSDF sampling are MIS-combined.
    for (depth, expected) in [(1u32, 1.0f64), (2, 1.5)] {
        let scene = furnace_box(
            0.5,
            &[],
            Settings {
                max_depth: depth,
                rr_depth: 5,
            },
        );
        let out = render_full(
            &scene,
            32,
            &RenderOptions {
                seed: 1,
                ..RenderOptions::default()
            },
        );
        let (mean, spread) = mean_and_spread(&out.image);
        assert!(
            (mean / expected - 1.0).abs() < 0.005,
            "depth {depth}: mean {mean}, expected {expected}"
        );
        if depth == 1 {
            assert!(spread < 1e-6, "depth 1 must be noise-free, spread {spread}");
        }
    }
}

#[test]
fn glass_and_mirror_keep_the_furnace_uniform() {
    let a = 0.3f32;
    let scene = furnace_box(
        a,
        &[
            (
                Bsdf::Dielectric { eta: 1.5 },
                Vec3::new(-0.35, 0.0, -0.3),
                0,
            ),
            (
                Bsdf::Mirror {
                    reflectance: Vec3::ONE,
                },
                Vec3::new(0.35, 0.0, -0.3),
                2,
            ),
        ],
        Settings {
            max_depth: MAX_DEPTH,
            rr_depth: 5,
        },
    );
    let out = render_full(
        &scene,
        64,
        &RenderOptions {
            seed: 5,
            ..RenderOptions::default()
        },
    );
    assert!(out.image.all_finite());
    // Truncation after 22 segments: a^21 ≈ 1e-11 for the walls, about 1e-4 for light caught
    // in the glass (see the module note), far under the tolerance.
    let expected = 1.0 / (1.0 - f64::from(a));
    let (mean, _) = mean_and_spread(&out.image);
    let rel = mean / expected - 1.0;
    assert!(
        rel.abs() < 0.005,
        "mean {mean}, expected {expected} ({rel:+.4})"
    );
}
