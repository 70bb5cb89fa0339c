//! The irradiance cache (spec/semantics.md §6): known answers, the split-sphere rule,
//! convergence to the uncached render, per-band residual languages, determinism across
//! thread counts and the importance modulation of record density.

use crex_runtime::importance::ImportanceMap;
use crex_runtime::irradiance::{CacheError, CacheSettings, render_cached};
use crex_runtime::scene::shapes::cuboid;
use crex_runtime::scene::{Camera, FovAxis, Material, Settings, TriangleInput};
use crex_runtime::shading::Bsdf;
use crex_runtime::{Image, RenderOptions, SampleBudget, Scene, ScenePlan, builtin, render};
use glam::Vec3;

fn plan(scene: &Scene, crex: &str) -> ScenePlan {
    ScenePlan::bind(scene, &crex::check_str(crex).unwrap())
}

fn options(threads: usize) -> RenderOptions {
    RenderOptions {
        threads: Some(threads),
        ..RenderOptions::default()
    }
}

fn uncached(
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&ImportanceMap>,
    spp: u32,
    o: &RenderOptions,
) -> Image {
    render(scene, plan, map, &SampleBudget::Uniform(spp), 0..spp, o)
        .unwrap()
        .image
}

fn cached(
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&ImportanceMap>,
    spp: u32,
    o: &RenderOptions,
    s: &CacheSettings,
) -> crex_runtime::irradiance::CachedRender {
    render_cached(scene, plan, map, &SampleBudget::Uniform(spp), 0..spp, o, s).unwrap()
}

fn mean(image: &Image, inside: impl Fn(usize) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, p) in image.pixels.iter().enumerate() {
        if inside(i) {
            sum += p.iter().map(|&v| f64::from(v)).sum::<f64>() / 3.0;
            n += 1;
        }
    }
    sum / n as f64
}

/// A closed box whose walls emit 1 and reflect with albedo `albedo`, seen from inside.
fn furnace(albedo: f32, size: u32, max_depth: u32) -> Scene {
    let materials = vec![Material {
        name: "wall".into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(albedo),
        },
        emission: Vec3::ONE,
    }];
    let tris = cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 0.9),
        Vec3::ZERO,
        Vec3::Y,
        70.0,
        FovAxis::X,
        size,
        size,
    );
    let settings = Settings {
        max_depth,
        rr_depth: max_depth,
    };
    Scene::new("furnace", tris, materials, camera, settings).unwrap()
}

/// In a furnace every path segment ends on an emitter, so with N segments the radiance is
/// 1 + a + … + a^(N−1), whatever the cache interpolates: a record stands for the D child
/// and everything after it (MIS-weighted emission at its hit, the remaining segments), and
/// a wrong share of any of them shows in the mean.
#[test]
fn a_cached_furnace_has_the_analytic_radiance() {
    let a = 0.5f32;
    let depth = 6;
    let scene = furnace(a, 24, depth);
    let p = plan(&scene, "(DGSTRM)*");
    let expected: f64 = (0..depth).map(|k| f64::from(a).powi(k as i32)).sum();
    let out = cached(&scene, &p, None, 8, &options(2), &CacheSettings::default());
    assert!(out.cache.record_count() > 0);
    let m = mean(&out.rendered.image, |_| true);
    assert!(
        (m / expected - 1.0).abs() < 0.01,
        "cached furnace {m}, analytic {expected}"
    );
    // The D children of camera hits were answered, not traced.
    let plain = render(
        &scene,
        &p,
        None,
        &SampleBudget::Uniform(8),
        0..8,
        &options(2),
    )
    .unwrap();
    assert!(
        out.rendered.plan_stats.per_component[0] * 4 < plain.plan_stats.per_component[0],
        "the cache answers most camera hits' D children"
    );
}

/// A record for one band stands for that band's residual language only. With `{D D}` a
/// pixel of importance ≤ 1/2 executes `D` and not `DD`, one above 1/2 both; in a furnace
/// the two bands have different radiance, and each band's cached mean is its uncached mean.
#[test]
fn each_band_is_answered_by_its_own_records() {
    let scene = furnace(0.8, 32, 8);
    let p = plan(&scene, "{D D}");
    let values: Vec<f32> = (0..32 * 32)
        .map(|i| if i % 32 < 16 { 0.25 } else { 1.0 })
        .collect();
    let map = ImportanceMap::new(32, 32, values).unwrap();
    let o = options(2);
    let plain = uncached(&scene, &p, Some(&map), 64, &o);
    let out = cached(&scene, &p, Some(&map), 8, &o, &CacheSettings::default());
    assert_eq!(out.cache.bands().len(), 3, "bands I = 0, ≤ 1/2, > 1/2");
    assert!(!out.cache.bands()[1].records().is_empty());
    assert!(!out.cache.bands()[2].records().is_empty());
    let low = |i: usize| i % 32 < 16;
    let high = |i: usize| i % 32 >= 16;
    let (pl, ph) = (mean(&plain, low), mean(&plain, high));
    let (cl, ch) = (
        mean(&out.rendered.image, low),
        mean(&out.rendered.image, high),
    );
    assert!(ph > pl * 1.2, "the bands differ: {pl} against {ph}");
    assert!((cl / pl - 1.0).abs() < 0.02, "low band {cl} against {pl}");
    assert!((ch / ph - 1.0).abs() < 0.02, "high band {ch} against {ph}");
}

/// Two parallel planes `h` apart, the camera between them looking at the lower one: from a
/// point of the floor every direction meets the ceiling at h / cos θ, so the harmonic mean
/// distance over the cosine-weighted hemisphere is h / E[cos θ] = 3h/2 (planes 100 h wide
/// leave out a negligible rim of directions).
fn two_planes(h: f32) -> Scene {
    let w = 100.0 * h;
    let quad = |y: f32, up: bool, material: u32| -> Vec<TriangleInput> {
        let (a, b, c, d) = (
            Vec3::new(-w, y, -w),
            Vec3::new(w, y, -w),
            Vec3::new(w, y, w),
            Vec3::new(-w, y, w),
        );
        let tri = |v: [Vec3; 3]| TriangleInput {
            v,
            n: None,
            material,
        };
        if up {
            vec![tri([a, d, c]), tri([a, c, b])]
        } else {
            vec![tri([a, b, c]), tri([a, c, d])]
        }
    };
    let mut tris = quad(0.0, true, 0);
    tris.extend(quad(h, false, 1));
    let materials = vec![
        Material {
            name: "floor".into(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
            emission: Vec3::ZERO,
        },
        Material {
            name: "ceiling".into(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
            emission: Vec3::ONE,
        },
    ];
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.9 * h, 0.0),
        Vec3::new(0.0, 0.0, 0.001),
        Vec3::Z,
        60.0,
        FovAxis::X,
        32,
        32,
    );
    Scene::new("two-planes", tris, materials, camera, Settings::default()).unwrap()
}

#[test]
fn the_split_sphere_rule_on_two_planes() {
    let h = 2.0;
    let scene = two_planes(h);
    let p = plan(&scene, "(DGSTRM)*");
    let settings = CacheSettings {
        rays: 1024,
        ..CacheSettings::default()
    };
    let out = cached(&scene, &p, None, 1, &options(2), &settings);
    let records = out.cache.bands()[0].records();
    assert!(!records.is_empty());
    for r in records {
        assert!(
            (r.r / (1.5 * h) - 1.0).abs() < 0.03,
            "harmonic mean distance {} against {}",
            r.r,
            1.5 * h
        );
        assert!((r.n - Vec3::Y).length() < 1e-5);
    }
    // A point of the floor is answered exactly when some record's split-sphere error
    // |x − xᵢ|/Rᵢ + √(1 − n·nᵢ) is below the accuracy, at every accuracy and tilt.
    for &a in &[0.05f32, 0.2, 0.6] {
        for &tilt in &[0.0f32, 0.02, 0.1] {
            let n = Vec3::new(tilt.sin(), tilt.cos(), 0.0);
            let mut answered = 0;
            for i in 0..400 {
                let x = Vec3::new(
                    ((i % 20) as f32 - 9.5) * 0.07 * h,
                    0.0,
                    ((i / 20) as f32 - 9.5) * 0.07 * h,
                );
                let expected = records
                    .iter()
                    .any(|r| (x - r.p).length() / r.r + (1.0 - n.dot(r.n)).max(0.0).sqrt() < a);
                let got = out.cache.lookup_in(0, a, x, n);
                assert_eq!(got.is_some(), expected, "a = {a}, tilt {tilt}, point {x}");
                answered += usize::from(expected);
            }
            if (1.0 - tilt.cos()).sqrt() >= a {
                assert_eq!(answered, 0, "a tilt beyond the accuracy is never answered");
            }
        }
    }
}

/// As the accuracy goes to 0 no record answers any point but its own, the D children are
/// spawned again, and the cached render becomes the uncached one (the records draw from a
/// seed of their own, so the render's samples are the same).
#[test]
fn the_cached_render_converges_to_the_uncached_one() {
    let scene = builtin::load("cbox").unwrap();
    let p = plan(&scene, "(DGSTRM)*");
    let o = RenderOptions {
        size: Some((32, 32)),
        ..options(2)
    };
    let plain = uncached(&scene, &p, None, 4, &o);
    let mut last_same = 0;
    let mut last_diff = f64::INFINITY;
    for &a in &[0.4f32, 0.1, 0.01, 1e-4, 1e-6] {
        let s = CacheSettings {
            rays: 32,
            ..CacheSettings::with_accuracy(a)
        };
        let img = cached(&scene, &p, None, 4, &o, &s).rendered.image;
        let same = img
            .pixels
            .iter()
            .zip(&plain.pixels)
            .filter(|(x, y)| x == y)
            .count();
        let diff: f64 = img
            .pixels
            .iter()
            .zip(&plain.pixels)
            .map(|(x, y)| (0..3).map(|c| f64::from((x[c] - y[c]).abs())).sum::<f64>())
            .sum();
        assert!(
            same >= last_same,
            "a = {a}: {same} pixels equal, before {last_same}"
        );
        assert!(
            diff <= last_diff,
            "a = {a}: difference {diff}, before {last_diff}"
        );
        last_same = same;
        last_diff = diff;
    }
    assert_eq!(
        last_same,
        plain.pixels.len(),
        "at a = 1e-6 every lookup falls back"
    );
}

/// The records and the image are the same for any thread count.
#[test]
fn cached_renders_are_identical_for_any_thread_count() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let p = plan(&scene, "{DGSTRM}(DGSTRM)*");
    let (w, h) = (40, 32);
    let values: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 / w as f32).collect();
    let map = ImportanceMap::new(w, h, values).unwrap();
    let renders: Vec<_> = [1, 2, 3]
        .iter()
        .map(|&t| {
            let o = RenderOptions {
                size: Some((w, h)),
                tile: 8,
                ..options(t)
            };
            cached(&scene, &p, Some(&map), 2, &o, &CacheSettings::default())
        })
        .collect();
    for r in &renders[1..] {
        assert_eq!(r.rendered.image.pixels, renders[0].rendered.image.pixels);
        assert_eq!(r.cache.record_count(), renders[0].cache.record_count());
        for (a, b) in r.cache.bands().iter().zip(renders[0].cache.bands()) {
            assert_eq!(a.records(), b.records());
        }
    }
}

/// Yee et al.'s modulation: a tighter accuracy where importance is high places more
/// records there. Swapping which half of the image is important swaps where they are.
#[test]
fn records_are_denser_where_importance_is_high() {
    let scene = builtin::load("cbox").unwrap();
    let p = plan(&scene, "(DGSTRM)*");
    let (w, h) = (48u32, 48u32);
    let o = RenderOptions {
        size: Some((w, h)),
        ..options(2)
    };
    let settings = CacheSettings {
        accuracy: 0.1,
        spread: 6.0,
        rays: 32,
        ..CacheSettings::default()
    };
    let count = |left_important: bool| {
        let values: Vec<f32> = (0..w * h)
            .map(|i| f32::from(((i % w) < w / 2) == left_important))
            .collect();
        let map = ImportanceMap::new(w, h, values).unwrap();
        let out = cached(&scene, &p, Some(&map), 1, &o, &settings);
        let (mut left, mut right) = (0, 0);
        for b in out.cache.bands() {
            for r in b.records() {
                if r.pixel % w < w / 2 {
                    left += 1;
                } else {
                    right += 1;
                }
            }
        }
        (left, right)
    };
    let (l1, r1) = count(true);
    let (l2, r2) = count(false);
    assert!(l1 > 2 * l2, "left important: {l1} records there, else {l2}");
    assert!(
        r2 > 2 * r1,
        "right important: {r2} records there, else {r1}"
    );
}

#[test]
fn a_crex_without_d_is_refused_and_a_scene_without_diffuse_warns() {
    let scene = builtin::load("cbox").unwrap();
    let p = plan(&scene, "TTM");
    let o = RenderOptions {
        size: Some((8, 8)),
        ..options(1)
    };
    let e = render_cached(
        &scene,
        &p,
        None,
        &SampleBudget::Uniform(1),
        0..1,
        &o,
        &CacheSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, CacheError::NoDiffuse { .. }), "{e}");
    assert!(e.to_string().contains("no D step"), "{e}");

    // A box of mirrors lit by a mirror that emits: no purely diffuse surface.
    let materials = vec![Material {
        name: "mirror".into(),
        bsdf: Bsdf::Mirror {
            reflectance: Vec3::splat(0.9),
        },
        emission: Vec3::splat(0.5),
    }];
    let tris = cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 0.9),
        Vec3::ZERO,
        Vec3::Y,
        70.0,
        FovAxis::X,
        8,
        8,
    );
    let mirrors = Scene::new("mirrors", tris, materials, camera, Settings::default()).unwrap();
    let p = plan(&mirrors, "(DGSTRM)*");
    let out = cached(
        &mirrors,
        &p,
        None,
        1,
        &options(1),
        &CacheSettings::default(),
    );
    assert_eq!(out.cache.record_count(), 0);
    assert!(
        out.warnings
            .iter()
            .any(|w| w.contains("no purely diffuse surface")),
        "{:?}",
        out.warnings
    );
}

#[test]
fn bad_settings_are_refused() {
    for a in [0.0f32, -0.1, f32::NAN, f32::INFINITY] {
        let e = CacheSettings::with_accuracy(a).check().unwrap_err();
        assert!(e.to_string().contains("positive finite"), "{a}: {e}");
        assert!(e.to_string().starts_with("irradiance-cache "), "{e}");
    }
    for s in [0.5f32, f32::NAN, f32::INFINITY] {
        let settings = CacheSettings {
            spread: s,
            ..CacheSettings::default()
        };
        assert!(settings.check().is_err(), "spread {s}");
    }
    let none = CacheSettings {
        rays: 0,
        ..CacheSettings::default()
    };
    assert!(none.check().is_err());
    let negative = CacheSettings {
        min_radius_pixels: -1.0,
        ..CacheSettings::default()
    };
    assert!(negative.check().is_err());
    assert!(CacheSettings::default().check().is_ok());
    let s = CacheSettings {
        accuracy: 0.1,
        spread: 4.0,
        ..CacheSettings::default()
    };
    assert!((s.accuracy_at(1.0) - 0.1).abs() < 1e-7);
    assert!((s.accuracy_at(0.0) - 0.4).abs() < 1e-6);
    assert!((s.accuracy_at(0.5) - 0.2).abs() < 1e-6);
}
