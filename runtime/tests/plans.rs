//! Plans executed on real rays: the interpreter over the tracer computes
//! what the crex says, so equivalent crexes render the same image and
//! non-equivalent ones do not.

use crex_runtime::film::Film;
use crex_runtime::render::{RenderError, RenderOptions, SampleBudget, render};
use crex_runtime::scene::{Camera, FovAxis, Scene, builtin};
use crex_runtime::{Image, ImportanceMap, ScenePlan, Tracer};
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

fn options(spp: u32, threads: usize) -> (RenderOptions, u32) {
    let options = RenderOptions {
        seed: 3,
        threads: Some(threads),
        ..RenderOptions::default()
    };
    (options, spp)
}

/// `src` bound to `scene`, pruned for it or as written.
fn plan(src: &str, scene: &Scene, pruned: bool) -> ScenePlan {
    let checked = crex::check_str(src).expect("valid crex");
    if pruned {
        ScenePlan::bind(scene, &checked)
    } else {
        ScenePlan::bind_unpruned(scene, &checked)
    }
}

fn render_with(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    (opts, spp): &(RenderOptions, u32),
) -> Image {
    render(
        scene,
        plan,
        importance,
        &SampleBudget::Uniform(*spp),
        0..*spp,
        opts,
    )
    .expect("renders")
    .image
}

fn image(scene: &Scene, src: &str, opts: &(RenderOptions, u32)) -> Image {
    render_with(scene, &plan(src, scene, false), None, opts)
}

/// The full path tracer without the plan interpreter: the whole image as one film, every
/// queue drained by the tracer itself.
fn traced(scene: &Scene, (opts, spp): &(RenderOptions, u32)) -> Image {
    let tracer = Tracer::new(scene, opts.seed);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut camera = Vec::new();
    tracer.camera_rays((0, 0, w, h), 0..*spp, &mut camera);
    let mut film = Film::new(w, 0, 0, w, h);
    tracer.trace_all(&camera, &mut film);
    let mut image = Image::new(w as usize, h as usize);
    film.resolve_into(&mut image, f64::from(*spp));
    image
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
        let traced = traced(&scene, &opts);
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
            let plain = render_with(&scene, &plan(src, &scene, false), None, &opts);
            let pruned = render_with(&scene, &plan(src, &scene, true), None, &opts);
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
    let ramp = ImportanceMap::new(size, size, ramp).unwrap();
    let selective = render_with(&scene, &plan("{DMT}", &scene, false), Some(&ramp), &opts);
    let ramp = ramp.values();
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

/// A plan pruned for the all-diffuse box has no `T`, `R` or `M` steps left: on the box with
/// the glass and mirror spheres it would silently render them black, so it is refused.
#[test]
fn a_plan_bound_to_one_scene_is_refused_for_another() {
    let cbox = small("cbox", 16);
    let spheres = small("cbox-spheres", 16);
    let bound = plan("(DGSTRM)*", &cbox, true);
    assert!(
        bound.pruned_steps() > 0,
        "pruned for the box: {:?}",
        bound.reports()
    );
    let e = render(
        &spheres,
        &bound,
        None,
        &SampleBudget::Uniform(1),
        0..1,
        &RenderOptions::default(),
    )
    .expect_err("a cbox plan must not render cbox-spheres");
    assert!(matches!(e, RenderError::Scene(_)));
    let message = e.to_string();
    assert!(
        message.contains("`cbox`") && message.contains("`cbox-spheres`"),
        "{message}"
    );
    // A second load of the same scene is the same scene.
    let again = small("cbox", 16);
    assert!(render_with(&again, &bound, None, &options(1, 1)).all_finite());
}

#[test]
fn maps_and_budgets_of_another_size_are_refused_before_rendering() {
    let scene = small("cbox", 8);
    let full = ScenePlan::full(&scene);
    let opts = RenderOptions::default();
    let map = ImportanceMap::uniform(8, 4, 1.0);
    let e = render(
        &scene,
        &full,
        Some(&map),
        &SampleBudget::Uniform(1),
        0..1,
        &opts,
    );
    assert!(matches!(e, Err(RenderError::ImportanceSize { .. })));
    let budget = SampleBudget::PerPixel(vec![1; 63]);
    let e = render(&scene, &full, None, &budget, 0..1, &opts);
    assert!(matches!(e, Err(RenderError::BudgetSize { .. })));
    let deep = RenderOptions {
        max_depth: Some(64),
        ..RenderOptions::default()
    };
    let e = render(&scene, &full, None, &SampleBudget::Uniform(1), 0..1, &deep);
    assert!(matches!(e, Err(RenderError::Depth(64))), "{e:?}");
    // The size override is the image's size, and the map is checked against it.
    let resized = RenderOptions {
        size: Some((8, 4)),
        ..RenderOptions::default()
    };
    let out = render(
        &scene,
        &full,
        Some(&map),
        &SampleBudget::Uniform(1),
        0..1,
        &resized,
    );
    let image = out.unwrap().image;
    assert_eq!((image.width, image.height), (8, 4));
}

/// A pixel given `q` samples of a per-pixel budget is bit-identical to that pixel of a
/// uniform `q`-sample render, for a selective crex under an importance map too; a pixel
/// given none is black.
#[test]
fn a_pixel_with_q_samples_equals_that_pixel_of_the_uniform_q_render() {
    let size = 20u32;
    let scene = small("cbox-spheres", size);
    let n = (size * size) as usize;
    let counts: Vec<u32> = (0..n as u32).map(|i| (i * 7 + i / 3) % 6).collect();
    let ramp: Vec<f32> = (0..n).map(|i| (i % 11) as f32 / 10.0).collect();
    let ramp = ImportanceMap::new(size, size, ramp).unwrap();
    let opts = RenderOptions {
        seed: 5,
        threads: Some(2),
        tile: 8,
        max_rays_per_pass: 256,
        ..RenderOptions::default()
    };
    for (src, importance) in [("(DGSTRM)*", None), ("TT{M(TTMRSGD)6}", Some(&ramp))] {
        let p = plan(src, &scene, true);
        let budget = SampleBudget::PerPixel(counts.clone());
        let mixed = render(&scene, &p, importance, &budget, 0..5, &opts).unwrap();
        for q in 0..=5u32 {
            let uniform = render(
                &scene,
                &p,
                importance,
                &SampleBudget::Uniform(q),
                0..q,
                &opts,
            )
            .unwrap()
            .image;
            for (i, &c) in counts.iter().enumerate() {
                if c == q {
                    assert_eq!(
                        mixed.image.pixels[i], uniform.pixels[i],
                        "{src}: pixel {i} with {q} samples"
                    );
                }
            }
        }
        let zero = counts.iter().position(|&c| c == 0).unwrap();
        assert_eq!(mixed.image.pixels[zero], [0.0; 3]);
    }
}

/// Consecutive sample ranges continue a render: their count-weighted mean is the render of
/// the union (up to rounding), and the camera rays add up.
#[test]
fn sample_ranges_continue_a_render() {
    let scene = small("cbox", 24);
    let p = plan("TT{TTMRSGD}2", &scene, true);
    let opts = RenderOptions {
        seed: 8,
        ..RenderOptions::default()
    };
    let all = SampleBudget::Uniform(6);
    let whole = render(&scene, &p, None, &all, 0..6, &opts).unwrap();
    let a = render(&scene, &p, None, &all, 0..2, &opts).unwrap();
    let b = render(&scene, &p, None, &all, 2..6, &opts).unwrap();
    assert_eq!(a.stats.rays + b.stats.rays, whole.stats.rays);
    for i in 0..whole.image.pixels.len() {
        for c in 0..3 {
            let joined = (2.0 * a.image.pixels[i][c] + 4.0 * b.image.pixels[i][c]) / 6.0;
            let w = whole.image.pixels[i][c];
            assert!(
                (joined - w).abs() <= 1e-5 * (1.0 + w.abs()),
                "{joined} vs {w}"
            );
        }
    }
}
