//! Numerical stress: the tracer under input that is legal but hostile to floating point.
//!
//! What `scenes.rs`, `offsets.rs`, `watertight.rs` and `furnace.rs` already cover is not
//! repeated here (line-numbered OBJ errors for NaN/Inf/out-of-range faces, skipped collinear
//! faces, rays at shared edges, self-intersection of single rays far from the origin, the
//! all-emitting furnace). Added:
//! * scale: the Cornell box scaled about the origin by 1e-4 and 1e4 renders the unscaled
//!   image within noise;
//! * grazing views along the walls and floor of a closed box: nothing leaks in, no camera ray
//!   slips through an edge, no spawned ray starts behind or re-hits its own wall;
//! * enclosed lights: the irradiance inside a closed box around a light obeys energy
//!   balance, and from outside such a box nothing is lit;
//! * fireflies ([`fireflies`]): none in the Cornell box, few in the scene with glass;
//! * degenerate and extreme OBJ input rendered end to end: whatever the loader keeps renders
//!   finite, and what it drops does not change the image.
//!
//! Images are small and spp low so the whole file stays in seconds; the statistical
//! assertions use the images' own noise (independent sub-renders), not fixed tolerances.

mod common;

use common::{TempDir, render_full, sub_renders, u1, u2};
use crex_runtime::bench::stress;
use crex_runtime::film::Film;
use crex_runtime::geometry::{offset_ray_origin, triangle_scale};
use crex_runtime::reference::{fireflies, mean_and_variance};
use crex_runtime::scene::shapes::cuboid;
use crex_runtime::scene::{
    Camera, Files, FovAxis, MAX_DEPTH, Material, Settings, TriangleInput, builtin, obj,
};
use crex_runtime::shading::Bsdf;
use crex_runtime::shading::diffuse::cosine_hemisphere;
use crex_runtime::shading::frame::Frame;
use crex_runtime::wavefront::Queues;
use crex_runtime::{Component, Image, PathRay, PathString, RenderOptions, Scene, Tracer};
use glam::Vec3;
use std::path::PathBuf;
use std::sync::OnceLock;

fn diffuse(name: &str, albedo: f32, emission: f32) -> Material {
    Material {
        name: name.into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(albedo),
        },
        emission: Vec3::splat(emission),
    }
}

fn camera(origin: Vec3, target: Vec3, fov: f32, size: u32) -> Camera {
    // An up hint that is never parallel to the view direction.
    let forward = (target - origin).normalize();
    let up = if forward.y.abs() > 0.9 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Camera::look_at(origin, target, up, fov, FovAxis::X, size, size)
}

fn render_spp(scene: &Scene, spp: u32, seed: u64) -> Image {
    let options = RenderOptions {
        seed,
        ..RenderOptions::default()
    };
    render_full(scene, spp, &options).image
}

// ---------------------------------------------------------------------------------------------
// Scale invariance
// ---------------------------------------------------------------------------------------------

/// Image side of the scale tests: each pixel covers 4×4 pixels of the reference's 256².
const SCALE_SIZE: u32 = 64;
const SCALE_SPP: u32 = 64;
const SCALE_PARTS: u32 = 8;

/// The Cornell box at `SCALE_SIZE`² with every vertex and its camera multiplied by `s` (the
/// bench's stress variant; the field of view is scale-free).
fn cbox_scaled(s: f32) -> Scene {
    let mut cbox = builtin::load("cbox").unwrap();
    cbox.camera = cbox.camera.with_size(SCALE_SIZE, SCALE_SIZE);
    stress::scaled(&cbox, s, "scaled").unwrap().scene
}

/// Mean and per-pixel variance of the unscaled box, shared by the scale tests.
fn unscaled() -> &'static (Image, Image) {
    static BASE: OnceLock<(Image, Image)> = OnceLock::new();
    BASE.get_or_init(|| {
        mean_and_variance(&sub_renders(&cbox_scaled(1.0), SCALE_SPP, SCALE_PARTS, 1))
    })
}

/// Asserts that two independent renders (means and variances of their means) of scenes that
/// should have the same expected image agree within their noise: the channel means within
/// 4σ, the per-pixel squared difference equal to the summed variances (excess z-score within
/// ±4), and 8×8 block means within noise (mean z² < 1.5, no block beyond 5σ).
fn assert_same_within_noise(what: &str, (a, va): (&Image, &Image), (b, vb): (&Image, &Image)) {
    assert!(
        a.all_finite() && b.all_finite(),
        "{what}: non-finite pixels"
    );
    let (w, h) = (a.width, a.height);
    let n = w * h;
    let px = |img: &Image, i: usize, c: usize| f64::from(img.pixels[i][c]);
    for c in 0..3 {
        let (mut d, mut v) = (0.0, 0.0);
        for i in 0..n {
            d += px(a, i, c) - px(b, i, c);
            v += px(va, i, c) + px(vb, i, c);
        }
        let z = d / v.sqrt();
        let rel = d / (0..n).map(|i| px(a, i, c)).sum::<f64>();
        println!("{what}: channel {c} mean differs by {rel:+.5} ({z:+.2}σ)");
        assert!(z.abs() < 4.0, "{what}: channel {c} mean off by {z:.2}σ");
    }
    let excess: Vec<f64> = (0..n)
        .map(|i| {
            (0..3)
                .map(|c| {
                    let d = px(a, i, c) - px(b, i, c);
                    d * d - px(va, i, c) - px(vb, i, c)
                })
                .sum::<f64>()
                / 3.0
        })
        .collect();
    let m = excess.iter().sum::<f64>() / n as f64;
    let var = excess.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / (n - 1) as f64;
    let z = m / (var / n as f64).sqrt();
    let (mut chi2, mut max_z, mut blocks, mut worst) = (0.0, 0.0f64, 0.0, (0, 0, 0));
    for by in (0..h).step_by(8) {
        for bx in (0..w).step_by(8) {
            for c in 0..3 {
                let (mut d, mut v) = (0.0, 0.0);
                for y in by..(by + 8).min(h) {
                    for x in bx..(bx + 8).min(w) {
                        let i = y * w + x;
                        d += px(a, i, c) - px(b, i, c);
                        v += px(va, i, c) + px(vb, i, c);
                    }
                }
                let bz = if v > 0.0 { d / v.sqrt() } else { 0.0 };
                chi2 += bz * bz;
                blocks += 1.0;
                if bz.abs() > max_z {
                    max_z = bz.abs();
                    worst = (bx, by, c);
                }
            }
        }
    }
    chi2 /= blocks;
    println!(
        "{what}: per-pixel excess z {z:+.2}; blocks mean z² {chi2:.3}, max |z| {max_z:.2} at {worst:?}"
    );
    assert!(
        z.abs() < 4.0,
        "{what}: per-pixel difference exceeds noise, z = {z:.2}"
    );
    assert!(chi2 < 1.5, "{what}: block mean z² = {chi2:.3}");
    assert!(max_z < 5.0, "{what}: block {worst:?} off by {max_z:.2}σ");
}

fn scale_check(s: f32) {
    let (a, va) = unscaled();
    let (b, vb) = mean_and_variance(&sub_renders(&cbox_scaled(s), SCALE_SPP, SCALE_PARTS, 2));
    assert_same_within_noise(&format!("cbox × {s:e}"), (a, va), (&b, &vb));
}

#[test]
fn cbox_scaled_by_1e4_renders_the_same_image() {
    scale_check(1e4);
}

/// The offset's absolute fallback near zero coordinates scales with the triangle (see
/// `geometry/offset.rs`); an absolute 1/65536 in a box 2e-4 wide is 7.5 % of its width
/// (measured with it: block z-scores up to 21, channel means 2 % low).
#[test]
fn cbox_scaled_by_1e_minus_4_renders_the_same_image() {
    scale_check(1e-4);
}

// ---------------------------------------------------------------------------------------------
// Grazing rays
// ---------------------------------------------------------------------------------------------

/// Cameras inside the box [-1, 1]³ looking along its floor, along a wall and down the
/// floor–wall edge, `h` inside the planes they graze: most rays meet a face at a grazing
/// angle, many near an edge or corner.
fn grazing_cameras(h: f32, size: u32) -> Vec<Camera> {
    let lo = -1.0 + h;
    let hi = 1.0 - h;
    vec![
        camera(
            Vec3::new(0.0, lo, 0.95),
            Vec3::new(0.0, lo, -1.0),
            60.0,
            size,
        ),
        camera(
            Vec3::new(hi, 0.0, 0.95),
            Vec3::new(hi, 0.0, -1.0),
            60.0,
            size,
        ),
        camera(Vec3::new(hi, lo, 0.95), Vec3::new(hi, lo, -1.0), 60.0, size),
        // Along the floor's diagonal, towards the far corner.
        camera(Vec3::new(hi, lo, hi), Vec3::new(-1.0, lo, -1.0), 60.0, size),
    ]
}

const GRAZING_HEIGHTS: [f32; 3] = [1e-2, 1e-4, 1e-6];

fn closed_box_lit_from_outside(heights: &[f32]) {
    // The light outside shines on the box's back faces, which absorb; NEE aims at it through
    // the walls. Any non-zero pixel is light that leaked in.
    let mut scene = nested_boxes(0.8, 0.0, 5.0, Settings::default());
    for &h in heights {
        for (k, cam) in grazing_cameras(h, 32).into_iter().enumerate() {
            scene.camera = cam;
            let image = render_spp(&scene, 16, 7);
            let lit = image
                .pixels
                .iter()
                .filter(|p| p.iter().any(|&v| v != 0.0))
                .count();
            assert_eq!(
                lit, 0,
                "h = {h:e}, camera {k}: {lit} pixels lit by a light outside"
            );
        }
    }
}

/// The closed box [-1, 1]³ with walls of albedo `albedo` facing in and emitting `inner_le`,
/// inside a larger closed box whose walls face in and emit `outer_le`.
fn nested_boxes(albedo: f32, inner_le: f32, outer_le: f32, settings: Settings) -> Scene {
    let mut tris = cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    if outer_le > 0.0 {
        tris.extend(cuboid(Vec3::splat(-4.0), Vec3::splat(4.0), true, 1));
    }
    Scene::new(
        "nested",
        tris,
        vec![
            diffuse("inner", albedo, inner_le),
            diffuse("outer", 0.5, outer_le),
        ],
        builtin::cbox_camera(),
        settings,
    )
    .unwrap()
}

#[test]
fn closed_box_lit_from_outside_is_black_inside_at_grazing_views() {
    closed_box_lit_from_outside(&GRAZING_HEIGHTS[..2]);
}

/// From the camera 1e-6 (8 ulps) inside the box's floor–wall edge, the triangle test puts
/// the hit of o = (0.999999, −0.999999, 0.95), d = (0.36982635, −0.36984232, −0.85231745) on
/// the wall at t = 2.7e-6, just outside the wall's flat box; the BVH enlarges its boxes for
/// that (see `geometry/bvh.rs`), else camera rays reach the light outside.
#[test]
fn closed_box_lit_from_outside_is_black_inside_8_ulps_from_the_walls() {
    closed_box_lit_from_outside(&GRAZING_HEIGHTS[2..]);
}

#[test]
fn furnace_seen_at_grazing_angles_has_no_holes_and_no_speckle() {
    // All walls emit Le = 1 and reflect a = 0.5. With one segment every pixel is exactly Le:
    // a camera ray that slipped through an edge or hit a back face would leave a hole. With
    // eight, every sample is Le plus non-negative terms, and the expected value is
    // Le·(1 − a⁸)/(1 − a) in every pixel whatever the viewing angle; rays that re-hit the wall
    // they leave, or shadow rays blocked by it, would pull pixels (and the mean) down.
    let a = 0.5f64;
    let expected = (1.0 - a.powi(8)) / (1.0 - a);
    for h in GRAZING_HEIGHTS {
        for (k, cam) in grazing_cameras(h, 24).into_iter().enumerate() {
            let mut one = nested_boxes(
                0.5,
                1.0,
                0.0,
                Settings {
                    max_depth: 1,
                    rr_depth: 5,
                },
            );
            one.camera = cam;
            let image = render_spp(&one, 4, 3);
            assert!(
                image.pixels.iter().flatten().all(|&v| v == 1.0),
                "h = {h:e}, camera {k}: a depth-1 pixel differs from Le"
            );
            let mut full = nested_boxes(0.5, 1.0, 0.0, Settings::default());
            full.camera = cam;
            let (mean, var) = mean_and_variance(&sub_renders(&full, 32, 4, 5));
            let min = mean
                .pixels
                .iter()
                .flatten()
                .fold(f32::MAX, |m, &v| m.min(v));
            assert!(
                min >= 1.0 - 1e-6,
                "h = {h:e}, camera {k}: a pixel below Le ({min})"
            );
            let n = (mean.width * mean.height * 3) as f64;
            let sigma = (var.mean() * 3.0 * n).sqrt() / n;
            let dev = mean.mean() - expected;
            assert!(
                dev.abs() < 4.0 * sigma + 1e-4 && dev.abs() < 0.01 * expected,
                "h = {h:e}, camera {k}: mean {} vs {expected} ({:.1}σ)",
                mean.mean(),
                dev / sigma
            );
        }
    }
}

#[test]
fn rays_spawned_at_grazing_hits_leave_their_wall() {
    // Each continuation of a grazing camera ray (and of its children) must start strictly
    // inside the box and next hit a wall from the front: an origin offset to the wrong side,
    // or a ray that meets its own wall again, is the speckle of self-intersection.
    let mut scene = nested_boxes(0.8, 1.0, 0.0, Settings::default());
    let mut checked = 0;
    for h in GRAZING_HEIGHTS {
        for (k, cam) in grazing_cameras(h, 32).into_iter().enumerate() {
            scene.camera = cam;
            let tracer = Tracer::new(&scene, 9);
            let mut rays = Vec::new();
            tracer.camera_rays((0, 0, 32, 32), 0..4, &mut rays);
            let mut film = Film::new(32, 0, 0, 32, 32);
            for generation in 0..2 {
                let mut queues = Queues::default();
                tracer.trace(&rays, &mut film, &mut queues);
                rays = queues.take(Component::D);
                assert!(queues.is_empty());
                for r in &rays {
                    checked += 1;
                    let o = r.origin;
                    assert!(
                        o.abs().max_element() < 1.0,
                        "h = {h:e}, camera {k}, generation {generation}: origin {o:?} outside"
                    );
                    let hit = scene
                        .intersect(o, r.dir, f32::INFINITY)
                        .unwrap_or_else(|| panic!("ray from {o:?} escaped the closed box"));
                    let si = scene.surface(&hit);
                    assert!(
                        si.ng.dot(r.dir) < 0.0,
                        "h = {h:e}, camera {k}: ray from {o:?} hit a wall from behind at t = {}",
                        hit.t
                    );
                }
            }
        }
    }
    assert!(checked > 50_000, "only {checked} rays checked");
}

// ---------------------------------------------------------------------------------------------
// Enclosed lights
// ---------------------------------------------------------------------------------------------

#[test]
fn light_inside_a_closed_box_obeys_energy_balance() {
    // Every surface of the enclosure (box walls facing in, the lamp cube's faces facing out)
    // is Lambertian with albedo a; the lamp also emits Le. In equilibrium all the power the
    // lamp emits, Φ = π·Le·A_lamp, is absorbed: (1 − a)·∫E dA = Φ. So the area-averaged
    // irradiance is E = π·Le·A_lamp / ((1 − a)·A_total), and the radiance arriving at a point
    // drawn uniformly by area, along a cosine-distributed direction, averages E/π. Those rays
    // are traced as camera-like rays; at the deepest path the tracer follows, 22 segments, the
    // truncation is a²¹ ≈ 5e-7.
    let (a, le) = (0.5f32, 1.0f32);
    let mut tris = cuboid(Vec3::splat(-1.0), Vec3::splat(1.0), true, 0);
    tris.extend(cuboid(Vec3::splat(-0.2), Vec3::splat(0.2), false, 1));
    let settings = Settings {
        max_depth: MAX_DEPTH,
        rr_depth: 5,
    };
    let mut scene = Scene::new(
        "lamp-in-box",
        tris,
        vec![diffuse("wall", a, 0.0), diffuse("lamp", a, le)],
        camera(Vec3::new(0.7, 0.6, 0.9), Vec3::ZERO, 70.0, 32),
        settings,
    )
    .unwrap();
    let areas: Vec<f64> = (0..scene.triangle_count())
        .map(|i| {
            let [p, q, r] = scene.triangle(i);
            0.5 * f64::from((q - p).cross(r - p).length())
        })
        .collect();
    let total: f64 = areas.iter().sum();
    let lamp: f64 = areas[12..].iter().sum();
    let expected = f64::from(le) * lamp / ((1.0 - f64::from(a)) * total);

    const N: u32 = 50_000;
    let mut rays = Vec::with_capacity(N as usize);
    for i in 0..N {
        let mut pick = f64::from(u1(1, i)) * total;
        let t = areas.iter().position(|&ar| {
            pick -= ar;
            pick < 0.0
        });
        let [p, q, r] = scene.triangle(t.unwrap_or(areas.len() - 1));
        let u = u2(2, i);
        let su = u.x.sqrt();
        let (b1, b2) = (su * (1.0 - u.y), su * u.y);
        let point = (1.0 - b1 - b2) * p + b1 * q + b2 * r;
        let ng = (q - p).cross(r - p).normalize();
        let dir = Frame::from_normal(ng)
            .to_world(cosine_hemisphere(u2(3, i)))
            .normalize();
        rays.push(PathRay {
            origin: offset_ray_origin(point, ng, triangle_scale([p, q, r])),
            dir,
            throughput: Vec3::ONE,
            pixel: i,
            sample: 0,
            path: PathString::EMPTY,
            eta: 1.0,
            prev_pdf: 0.0,
            prev_delta: true,
        });
    }
    let mut film = Film::new(N, 0, 0, N, 1);
    Tracer::new(&scene, 4).trace_all(&rays, &mut film);
    let values: Vec<f64> = film.sums.iter().map(|s| s[0]).collect();
    assert!(values.iter().all(|v| v.is_finite()));
    let mean = values.iter().sum::<f64>() / f64::from(N);
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / f64::from(N - 1);
    let sigma = (var / f64::from(N)).sqrt();
    let dev = mean - expected;
    println!(
        "enclosed lamp: mean incident radiance {mean:.5} vs {expected:.5} ({:+.2}σ)",
        dev / sigma
    );
    assert!(dev.abs() < 4.0 * sigma, "off by {:.1}σ", dev / sigma);
    assert!(
        dev.abs() < 0.02 * expected,
        "off by {:+.2} %",
        100.0 * dev / expected
    );

    // The camera inside sees a finite image without fireflies (lamp and walls differ by a
    // factor of about 30, far below the firefly ratio).
    let image = render_spp(&scene, 16, 2);
    assert!(image.all_finite());
    assert_eq!(fireflies(&image), 0);
    scene.camera = camera(
        Vec3::new(0.0, -1.0 + 1e-5, 0.95),
        Vec3::new(0.0, -1.0 + 1e-5, -1.0),
        60.0,
        32,
    );
    assert!(render_spp(&scene, 16, 2).all_finite());
}

#[test]
fn closed_box_around_a_light_leaves_the_outside_dark() {
    // A lamp cube inside a closed box (walls facing out, so inside they are absorbing back
    // faces), and a furnace box (walls emitting into the box), each standing on a floor, seen
    // from outside: nothing outside is lit, so every pixel is exactly zero. NEE from the floor
    // and from the box's outside aims at emitters behind the walls, through the walls.
    let floor = |tris: &mut Vec<TriangleInput>, m: u32| {
        let (a, b, c, d) = (
            Vec3::new(-20.0, -1.0, -20.0),
            Vec3::new(-20.0, -1.0, 20.0),
            Vec3::new(20.0, -1.0, 20.0),
            Vec3::new(20.0, -1.0, -20.0),
        );
        tris.push(TriangleInput {
            v: [a, b, c],
            n: None,
            material: m,
        });
        tris.push(TriangleInput {
            v: [a, c, d],
            n: None,
            material: m,
        });
    };
    let mut lamp_box = cuboid(
        Vec3::new(-1.0, -1.0, -1.0),
        Vec3::new(1.0, 1.0, 1.0),
        false,
        0,
    );
    lamp_box.extend(cuboid(Vec3::splat(-0.3), Vec3::splat(0.3), false, 1));
    floor(&mut lamp_box, 0);
    let mut furnace = cuboid(
        Vec3::new(-1.0, -1.0, -1.0),
        Vec3::new(1.0, 1.0, 1.0),
        true,
        1,
    );
    floor(&mut furnace, 0);
    let cameras = [
        camera(Vec3::new(3.0, 2.0, 4.0), Vec3::ZERO, 50.0, 32),
        // Grazing the box's +x face and the floor from outside.
        camera(
            Vec3::new(1.0 + 1e-5, -1.0 + 1e-5, 4.0),
            Vec3::new(1.0 + 1e-5, -1.0 + 1e-5, -4.0),
            60.0,
            32,
        ),
        camera(
            Vec3::new(-4.0, -1.0 + 1e-4, 1.0 + 1e-4),
            Vec3::new(4.0, -1.0 + 1e-4, 1.0 + 1e-4),
            60.0,
            32,
        ),
    ];
    for (name, tris) in [("lamp in box", lamp_box), ("furnace", furnace)] {
        let mut scene = Scene::new(
            name,
            tris,
            vec![diffuse("grey", 0.5, 0.0), diffuse("lamp", 0.5, 10.0)],
            cameras[0],
            Settings::default(),
        )
        .unwrap();
        for (k, cam) in cameras.iter().enumerate() {
            scene.camera = *cam;
            // The box is in view: a good share of camera rays hit it.
            let tracer = Tracer::new(&scene, 0);
            let mut rays = Vec::new();
            tracer.camera_rays((0, 0, 32, 32), 0..1, &mut rays);
            let on_box = rays
                .iter()
                .filter_map(|r| scene.intersect(r.origin, r.dir, f32::INFINITY))
                .filter(|hit| scene.surface(hit).p.y > -1.0 + 1e-3)
                .count();
            assert!(
                on_box > 100,
                "{name}, camera {k}: the box is not in view ({on_box})"
            );
            let image = render_spp(&scene, 16, 11);
            let lit = image
                .pixels
                .iter()
                .filter(|p| p.iter().any(|&v| v != 0.0))
                .count();
            assert_eq!(
                lit, 0,
                "{name}, camera {k}: {lit} pixels lit from inside the box"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Fireflies
// ---------------------------------------------------------------------------------------------

#[test]
fn firefly_counter_counts_isolated_outliers_only() {
    let mut img = Image::new(16, 16);
    for p in img.pixels.iter_mut() {
        *p = [0.5; 3];
    }
    assert_eq!(fireflies(&img), 0);
    img.pixels[5 * 16 + 5] = [60.0; 3]; // 120× its neighbours
    img.pixels[10 * 16 + 10] = [40.0; 3]; // 80×: bright, but not a firefly
    assert_eq!(fireflies(&img), 1);
    img.pixels[0] = [f32::NAN, 0.0, 0.0];
    img.pixels[15] = [f32::INFINITY; 3];
    assert_eq!(fireflies(&img), 3);
    // A lit square on black: its edge and corner pixels, partly covered, are not fireflies.
    let mut sq = Image::new(16, 16);
    for y in 4..12 {
        for x in 4..12 {
            let edge = [x == 4 || x == 11, y == 4 || y == 11];
            let cover = match edge {
                [true, true] => 0.25,
                [true, false] | [false, true] => 0.5,
                _ => 1.0,
            };
            sq.pixels[y * 16 + x] = [cover; 3];
        }
    }
    assert_eq!(fireflies(&sq), 0);
    // A lone pixel on black is one when it outshines the image's mean tenfold (here ≈ 0.19).
    sq.pixels[1] = [1.0; 3];
    assert_eq!(fireflies(&sq), 0);
    sq.pixels[1] = [5.0; 3];
    assert_eq!(fireflies(&sq), 1);
}

#[test]
fn cbox_has_no_fireflies_at_64_spp() {
    let scene = builtin::load("cbox").unwrap();
    let image = render_spp(&scene, 64, 21);
    assert!(image.all_finite());
    assert_eq!(fireflies(&image), 0);
}

/// Fireflies allowed in cbox-spheres at 64 spp (see the test).
const SPHERES_FIREFLY_BOUND: usize = 5;

#[test]
fn cbox_spheres_has_few_fireflies_at_64_spp() {
    // The caustics of the glass sphere (on the floor, and seen in the mirror) are reached only
    // by BSDF sampling, through diffuse → glass → glass → light paths whose weight is large
    // and whose probability per sample is small: now and then a pixel catches one and
    // outshines its neighbours a hundredfold. Measured at 64 spp, 256²: seeds 1–8 gave
    // 0, 1, 0, 0, 0, 0, 0, 0 (and 1–3 per image at 8 spp), so about 0.1 per image; 5 would
    // be a rare event (Poisson, p < 1e-4 even at a mean of 0.6) and flags a change that makes
    // high-weight paths common. The Cornell box, without delta lobes, has none at 64 spp
    // (seeds 1–8) and at most 2 at 8 spp.
    let scene = builtin::load("cbox-spheres").unwrap();
    let image = render_spp(&scene, 64, 21);
    assert!(image.all_finite());
    let n = fireflies(&image);
    println!("cbox-spheres: {n} fireflies at 64 spp");
    assert!(n <= SPHERES_FIREFLY_BOUND, "{n} fireflies");
}

// ---------------------------------------------------------------------------------------------
// Degenerate and extreme OBJ input, end to end
// ---------------------------------------------------------------------------------------------

fn load_scene(path: &std::path::Path, size: u32) -> Scene {
    let data = obj::load_obj(path).unwrap();
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 3.9),
        Vec3::new(0.0, 0.0, 2.9),
        Vec3::Y,
        39.3077,
        FovAxis::Smaller,
        size,
        size,
    );
    let mut scene = Scene::new(
        "obj",
        data.triangles,
        data.materials,
        camera,
        Settings::default(),
    )
    .unwrap();
    scene.groups = data.groups;
    scene.warnings.extend(data.warnings);
    scene
}

/// The Cornell box OBJ with `extra` appended (vertex indices in `extra` are relative, so
/// they refer to its own `v` lines).
fn cbox_with(dir: &TempDir, name: &str, extra: &str) -> PathBuf {
    let text = |file: &str| {
        Files::Builtin
            .read_to_string(&builtin::path("cbox", file))
            .unwrap()
    };
    dir.file("cbox.mtl", &text("cbox.mtl"));
    dir.file(name, &format!("{}{extra}", text("cbox.obj")))
}

#[test]
fn degenerate_faces_are_dropped_and_the_rest_renders_unchanged() {
    // Faces the loader must skip, each with a warning naming its line and the reason:
    // collinear vertices, a repeated vertex, coordinates of 1e30, vertices that round to one
    // f32 point, and one vertex just beyond the coordinate limit (see MAX_COORDINATE). What
    // remains is the Cornell box, so the image is the box's, bit for bit.
    let dir = TempDir::new("degenerate");
    let extra = "o junk\nusemtl white\n\
                 v 0 0 0\nv 0.5 0.5 0\nv 1 1 0\nf -3 -2 -1\n\
                 v 0.1 0.2 0.3\nv 0.4 0.5 0.6\nf -2 -1 -2\n\
                 v 1e30 0 0\nv -1e30 1e30 0\nv 0 -1e30 1e30\nf -3 -2 -1\n\
                 v 1 1 1\nv 1.00000001 1 1\nv 1 1.00000001 1\nf -3 -2 -1\n\
                 v 0 0 0\nv 1 0 0\nv 2e12 0 1\nf -3 -2 -1\n";
    let reasons = ["zero area", "zero area", "beyond", "zero area", "beyond"];
    let path = cbox_with(&dir, "junk.obj", extra);
    let data = obj::load_obj(&path).unwrap();
    let junk: Vec<&String> = data
        .warnings
        .iter()
        .filter(|w| w.contains("junk"))
        .collect();
    assert_eq!(junk.len(), 5, "{:?}", data.warnings);
    let text = std::fs::read_to_string(&path).unwrap();
    let face_lines: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.starts_with("f "))
        .map(|(i, _)| i + 1)
        .collect();
    for ((w, line), why) in junk
        .iter()
        .zip(&face_lines[face_lines.len() - 5..])
        .zip(reasons)
    {
        assert!(
            w.contains(&format!(":{line}:")),
            "{w} should name line {line}"
        );
        assert!(w.contains(why), "{w} should say {why}");
    }
    let junk_scene = load_scene(&path, 32);
    let plain = load_scene(&cbox_with(&dir, "plain.obj", ""), 32);
    assert_eq!(junk_scene.triangle_count(), plain.triangle_count());
    let a = render_spp(&junk_scene, 4, 5);
    assert!(a.all_finite());
    assert_eq!(a, render_spp(&plain, 4, 5));
}

#[test]
fn extreme_but_valid_geometry_is_kept_and_renders_finite() {
    // Faces at the limits of what is kept: a small triangle 9e11 away; a ground plane below
    // and an emitting plane above the box, ±1e12 wide (area 2e24 per triangle: in f32 the
    // squared length of the cross product overflows); a needle 1e-30 wide and a triangle
    // with edges of 1e-30 (in f32 the squared length underflows), both inside the box; a
    // vertex normal of length 1e30. All are kept, their areas and normals are right, and
    // the image is finite.
    let dir = TempDir::new("extreme");
    let quad = |name: &str, mtl: &str, y: f32, flip: bool| {
        let mut c = [
            "-1e12 Y -1e12",
            "-1e12 Y 1e12",
            "1e12 Y 1e12",
            "1e12 Y -1e12",
        ];
        if flip {
            c.reverse();
        }
        let v: String = c
            .iter()
            .map(|p| format!("v {}\n", p.replace('Y', &y.to_string())))
            .collect();
        format!("o {name}\nusemtl {mtl}\n{v}f -4 -3 -2 -1\n")
    };
    let extra = format!(
        "o far\nusemtl white\nv 9e11 0 0\nv 9e11 1 0\nv 9e11 0 1\nf -3 -2 -1\n{}{}\
         o needle\nusemtl white\nv -0.5 0 0\nv 0.5 0 0\nv 0 1e-30 0\nf -3 -2 -1\n\
         o speck\nusemtl white\nv 0 0 0\nv 1e-30 0 0\nv 0 1e-30 0\nf -3 -2 -1\n\
         o bent\nusemtl white\nv -0.5 -0.9 0.5\nv 0.5 -0.9 0.5\nv 0 -0.9 -0.5\nvn 0 1e30 0\n\
         f -3//-1 -2//-1 -1//-1\n",
        quad("ground", "white", -10.0, false),
        quad("sky", "light-emit", 1e3, true),
    );
    let path = cbox_with(&dir, "extreme.obj", &extra);
    let scene = load_scene(&path, 32);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let group = |name: &str| scene.groups.iter().find(|g| g.name == name).unwrap();
    for name in ["far", "ground", "sky", "needle", "speck", "bent"] {
        assert!(group(name).count > 0, "group {name} was dropped");
    }
    // The lights are the box's lamp and the sky, 4e24 in all.
    let area = f64::from(scene.lights().total_area());
    assert!((area / 4e24 - 1.0).abs() < 1e-5, "light area {area:e}");
    let bent = group("bent").first;
    for v in scene.vertex_normals(bent).expect("the normal is kept") {
        assert!(
            (v - Vec3::Y).length() < 1e-6,
            "vertex normal {v:?}, expected +y"
        );
    }
    let image = render_spp(&scene, 8, 3);
    let bad = image
        .pixels
        .iter()
        .filter(|p| p.iter().any(|v| !v.is_finite()))
        .count();
    assert_eq!(bad, 0, "{bad} non-finite pixels");
}

#[test]
fn literals_that_overflow_f32_are_errors_with_a_line() {
    // `1e39` is a valid decimal that parses to f32 infinity; a zero index is not an OBJ
    // index. Both are errors naming file and line, like NaN and out-of-range indices.
    let dir = TempDir::new("overflow");
    dir.file("m.mtl", "newmtl w\nKd 0.5 0.5 0.5\n");
    let head = "mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\n";
    for (name, text, line) in [
        ("big.obj", format!("{head}v 0 1e39 0\nf 1 2 3\n"), 5),
        ("neg.obj", format!("{head}v -1e39 1 0\nf 1 2 3\n"), 5),
        (
            "normal.obj",
            format!("{head}v 0 1 0\nvn 0 0 1e39\nf 1//1 2//1 3//1\n"),
            6,
        ),
        ("zero.obj", format!("{head}v 0 1 0\nf 0 1 2\n"), 6),
        ("before.obj", format!("{head}v 0 1 0\nf -4 -2 -1\n"), 6),
    ] {
        let path = dir.file(name, &text);
        match obj::load_obj(&path) {
            Err(e @ crex_runtime::scene::SceneError::Parse { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&format!("{}:{line}:", path.display())),
                    "{msg}"
                );
            }
            other => panic!("{name}: expected a parse error at line {line}, got {other:?}"),
        }
    }
}
