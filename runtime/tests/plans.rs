//! Plans executed on real rays: the interpreter over the tracer computes
//! what the crex says, so equivalent crexes render the same image and
//! non-equivalent ones do not.

use crex_runtime::Image;
use crex_runtime::backend::{Importance, render_plan, transition_graph};
use crex_runtime::render::{RenderOptions, render};
use crex_runtime::scene::{Camera, FovAxis, Scene, builtin};
use glam::Vec3;

fn small(name: &str, size: u32) -> Scene {
    let mut scene = builtin::load(name).expect("built-in scene");
    scene.camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 3.9),
        Vec3::new(0.0, 0.0, 2.9),
        Vec3::Y,
        39.3077,
        FovAxis::Smaller,
        size,
        size,
    );
    scene
}

fn options(spp: u32, threads: usize) -> RenderOptions {
    RenderOptions {
        spp,
        seed: 3,
        threads: Some(threads),
        ..RenderOptions::default()
    }
}

fn plan(src: &str, scene: Option<&Scene>) -> crex::plan::Plan {
    let checked = crex::check_str(src).expect("valid crex");
    let plan = crex::plan::lower(&checked);
    match scene {
        Some(s) => crex::plan::optimize(&plan, &transition_graph(s)).0,
        None => plan,
    }
}

fn image(scene: &Scene, src: &str, opts: &RenderOptions) -> Image {
    render_plan(scene, &plan(src, None), opts, None)
        .expect("renders")
        .0
        .image
}

fn max_diff(a: &Image, b: &Image) -> f32 {
    let mut m = 0.0f32;
    for y in 0..a.height {
        for x in 0..a.width {
            let (p, q) = (a.get(x, y), b.get(x, y));
            for c in 0..3 {
                m = m.max((p[c] - q[c]).abs());
            }
        }
    }
    m
}

#[test]
fn the_full_crex_is_the_path_tracer() {
    for name in ["cbox", "cbox-spheres"] {
        let scene = small(name, 48);
        let opts = options(8, 2);
        let traced = render(&scene, &opts).image;
        let planned = image(&scene, "(DGSTRM)*", &opts);
        assert!(
            max_diff(&traced, &planned) < 1e-5,
            "{name}: {}",
            max_diff(&traced, &planned)
        );
    }
}

#[test]
fn equivalent_crexes_render_the_same_image_and_others_do_not() {
    let scene = small("cbox-spheres", 48);
    let opts = options(8, 2);
    for (a, b) in [
        ("DD", "D2"),
        ("(DM)", "DM"),
        ("(DGSTRM)*", "(DTRM)*"),
        ("T{RSGM}", "T{RSGM}1"),
        ("<D>2", "DD"),
    ] {
        let d = max_diff(&image(&scene, a, &opts), &image(&scene, b, &opts));
        assert!(d < 1e-5, "{a} vs {b}: {d}");
    }
    // `(DM)` computes DM paths; `<DM>` does not.
    let d = max_diff(&image(&scene, "<DM>", &opts), &image(&scene, "(DM)", &opts));
    assert!(d > 1e-3, "<DM> vs (DM) differ by only {d}");
    // The truncated crex really truncates: less light than the full one.
    let full = image(&scene, "(DGSTRM)*", &opts).mean();
    let partial = image(&scene, "TTM", &opts).mean();
    assert!(partial < full * 0.95, "TTM {partial} vs full {full}");
}

#[test]
fn pruning_components_the_scene_cannot_produce_changes_nothing() {
    for name in ["cbox", "cbox-spheres"] {
        let scene = small(name, 32);
        let opts = options(4, 2);
        for src in ["(DGSTRM)*", "TT{TTMRSGD}2", "MT{TRSGD}3", "(GS)*D"] {
            let plain = render_plan(&scene, &plan(src, None), &opts, None)
                .unwrap()
                .0
                .image;
            let pruned = render_plan(&scene, &plan(src, Some(&scene)), &opts, None)
                .unwrap()
                .0
                .image;
            assert!(max_diff(&plain, &pruned) < 1e-5, "{name} {src}");
        }
    }
}

#[test]
fn thread_count_changes_nothing() {
    let scene = small("cbox-spheres", 40);
    for src in ["TTM{RSGDTTRSG}", "(DGSTRM)*"] {
        let one = image(&scene, src, &options(4, 1));
        let two = image(&scene, src, &options(4, 2));
        assert_eq!(max_diff(&one, &two), 0.0, "{src}");
    }
}

/// With a ramp of importance, each pixel of `{DMT}` is the render of the
/// prefix its importance band selects: the base pass alone (`G`, which
/// cbox-spheres cannot produce), `D`, `DM` or `DMT`.
#[test]
fn a_ramp_importance_selects_per_pixel_prefixes() {
    let size = 36;
    let scene = small("cbox-spheres", size);
    let opts = options(4, 2);
    let ramp: Vec<f32> = (0..size * size)
        .map(|i| (i % size) as f32 / (size - 1) as f32)
        .collect();
    let selective = render_plan(&scene, &plan("{DMT}", None), &opts, Some(Importance(&ramp)))
        .unwrap()
        .0
        .image;
    let prefixes = [
        image(&scene, "G", &opts),
        image(&scene, "D", &opts),
        image(&scene, "(DM)", &opts),
        image(&scene, "(DMT)", &opts),
    ];
    for y in 0..size as usize {
        for x in 0..size as usize {
            let i = ramp[y * size as usize + x];
            let band = if i > 2.0 / 3.0 {
                3
            } else if i > 1.0 / 3.0 {
                2
            } else if i > 0.0 {
                1
            } else {
                0
            };
            let (p, q) = (selective.get(x, y), prefixes[band].get(x, y));
            for c in 0..3 {
                assert!(
                    (p[c] - q[c]).abs() <= 1e-5,
                    "pixel {x},{y} importance {i} band {band}"
                );
            }
        }
    }
}
