//! Rays per pixel: the prefix property of per-pixel budgets from importance, the q-buffer
//! rules of the on-screen-distractor renderer on masks with known answers, and OSD detection
//! on real scenes (direct, through a mirror, found late).

mod common;

use crex::Component;
use crex::plan::ComponentSet;
use crex_runtime::importance::task::Viewing;
use crex_runtime::osd::{OsdOptions, qbuffer_target, render_osd, render_osd_timed};
use crex_runtime::rays::{Mapping, RaysPerPixel};
use crex_runtime::scene::file::ObjectTags;
use crex_runtime::scene::{Camera, FovAxis, Group, Material, Settings, TriangleInput};
use crex_runtime::shading::Bsdf;
use crex_runtime::{ImportanceMap, RenderOptions, SampleBudget, Scene, ScenePlan, builtin, render};
use glam::Vec3;

fn small(w: u32, h: u32, threads: usize) -> RenderOptions {
    RenderOptions {
        size: Some((w, h)),
        threads: Some(threads),
        seed: 11,
        ..RenderOptions::default()
    }
}

fn tags(pairs: &[(&str, &str)]) -> ObjectTags {
    let mut t = ObjectTags::default();
    for (group, tag) in pairs {
        t.by_group
            .entry(group.to_string())
            .or_default()
            .push(tag.to_string());
    }
    t
}

#[test]
fn a_pixel_given_q_rays_by_importance_equals_that_pixel_of_the_uniform_q_render() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let (w, h) = (24, 18);
    let options = small(w, h, 2);
    for crex in ["(DGSTRM)*", "TT{M(TTMRSGD)6}"] {
        let plan = ScenePlan::bind(&scene, &crex::check_str(crex).unwrap());
        // A ramp left to right and a step top to bottom: every count of 1..=6 occurs.
        let values: Vec<f32> = (0..h)
            .flat_map(|y| {
                (0..w).map(move |x| (x as f32 / (w - 1) as f32) * if y < h / 2 { 1.0 } else { 0.5 })
            })
            .collect();
        let map = ImportanceMap::new(w, h, values).unwrap();
        for mapping in [Mapping::Linear, Mapping::Steps(3)] {
            let rays = RaysPerPixel {
                min: 1,
                max: 6,
                mapping,
            };
            let budget = rays.budget(&map);
            let SampleBudget::PerPixel(counts) = &budget else {
                unreachable!()
            };
            let selective = render(&scene, &plan, Some(&map), &budget, 0..6, &options).unwrap();
            for q in 1..=6 {
                let uniform = render(
                    &scene,
                    &plan,
                    Some(&map),
                    &SampleBudget::Uniform(q),
                    0..q,
                    &options,
                )
                .unwrap();
                for (i, &c) in counts.iter().enumerate() {
                    if c == q {
                        assert_eq!(
                            selective.image.pixels[i], uniform.image.pixels[i],
                            "{crex} {mapping}: pixel {i} with {q} rays"
                        );
                    }
                }
            }
        }
    }
}

fn viewing(foveal_angle: f64) -> Viewing {
    Viewing {
        foveal_angle,
        ..Viewing::default()
    }
}

#[test]
fn the_qbuffer_raises_osd_pixels_and_degrades_linearly_in_visual_angle_to_the_base() {
    let (w, h) = (101u32, 41u32);
    let mut mask = vec![false; (w * h) as usize];
    // One OSD pixel in the middle.
    let centre = (20 * w + 50) as usize;
    mask[centre] = true;
    let v = viewing(2.0);
    let q = qbuffer_target(&mask, w, h, 1, 16, &v);
    assert_eq!(q[centre], 16, "interior pixels get the distractor quality");
    // Along the row: the radius of 2° in pixels, from the viewing conditions.
    let ppd = v.pixels_per_degree(w);
    let row: Vec<u32> = (0..w).map(|x| q[(20 * w + x) as usize]).collect();
    for x in 0..w as usize {
        let d = (x as f64 - 50.0).abs();
        // The small-angle value of θ/θf; the exact angle differs far below a count here.
        let expect = 1.0 + (15.0 * (1.0 - d / (2.0 * ppd)).max(0.0)).round();
        assert!(
            (f64::from(row[x]) - expect).abs() <= 1.0,
            "x {x}: {} against about {expect}",
            row[x]
        );
        if x > 0 && x <= 50 {
            assert!(row[x] >= row[x - 1], "rises toward the object at {x}");
        }
        if d > 2.0 * ppd + 1.0 {
            assert_eq!(row[x], 1, "beyond the radius the base quality, at {x}");
        }
    }
    // The radius is the angle, not a number of pixels: four times the image width, four
    // times the pixels (the same screen, finer pixels).
    let wide = 4 * w;
    let mut mask4 = vec![false; (wide * h) as usize];
    mask4[(20 * wide + wide / 2) as usize] = true;
    let q4 = qbuffer_target(&mask4, wide, h, 1, 16, &v);
    let reach = |q: &[u32], width: u32| {
        (0..width)
            .filter(|&x| q[(20 * width + x) as usize] > 1)
            .count()
    };
    let (r1, r4) = (reach(&q, w), reach(&q4, wide));
    assert!(
        (r4 as f64 / r1 as f64 - 4.0).abs() < 0.5,
        "{r1} and {r4} pixels within the radius"
    );
}

#[test]
fn overlapping_radii_take_the_highest_quality_any_object_asks_for() {
    let (w, h) = (80u32, 30u32);
    let at = |x: u32, y: u32| (y * w + x) as usize;
    let mut a = vec![false; (w * h) as usize];
    let mut b = a.clone();
    for y in 10..20 {
        a[at(30, y)] = true;
        b[at(40, y)] = true;
    }
    let both: Vec<bool> = a.iter().zip(&b).map(|(x, y)| *x || *y).collect();
    // About 14 pixels of radius at this width: the radii overlap between the objects.
    let v = viewing(8.0);
    let (qa, qb, qab) = (
        qbuffer_target(&a, w, h, 2, 12, &v),
        qbuffer_target(&b, w, h, 2, 12, &v),
        qbuffer_target(&both, w, h, 2, 12, &v),
    );
    for i in 0..qab.len() {
        assert_eq!(qab[i], qa[i].max(qb[i]), "pixel {i}");
    }
    assert!(qab[at(35, 15)] > 2, "both radii reach the middle");
}

/// A diffuse wall, a thin vertical sliver (`sliver`, thinner than a pixel) and a square
/// (`square`) in front of it, lit by a panel behind the camera.
fn sliver_scene() -> Scene {
    let quad = |c: Vec3, hx: f32, hy: f32, material: u32, facing_z: f32| {
        let (a, b, cc, d) = (
            c + Vec3::new(-hx, -hy, 0.0),
            c + Vec3::new(hx, -hy, 0.0),
            c + Vec3::new(hx, hy, 0.0),
            c + Vec3::new(-hx, hy, 0.0),
        );
        let tri = |v: [Vec3; 3]| TriangleInput {
            v: if facing_z > 0.0 {
                v
            } else {
                [v[0], v[2], v[1]]
            },
            n: None,
            material,
        };
        vec![tri([a, b, cc]), tri([a, cc, d])]
    };
    let mut input = quad(Vec3::new(0.0, 0.0, -1.0), 3.0, 3.0, 0, 1.0);
    input.extend(quad(Vec3::new(-0.5, 0.0, 0.0), 0.004, 0.6, 0, 1.0));
    input.extend(quad(Vec3::new(0.6, 0.0, 0.0), 0.25, 0.25, 0, 1.0));
    input.extend(quad(Vec3::new(0.0, 0.0, 7.0), 2.0, 2.0, 1, -1.0));
    let diffuse = Material {
        name: "grey".into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(0.5),
        },
        emission: Vec3::ZERO,
    };
    let light = Material {
        name: "light".into(),
        bsdf: Bsdf::Diffuse { albedo: Vec3::ZERO },
        emission: Vec3::splat(5.0),
    };
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        30.0,
        FovAxis::X,
        48,
        32,
    );
    let mut scene = Scene::new(
        "sliver",
        input,
        vec![diffuse, light],
        camera,
        Settings::default(),
    )
    .unwrap();
    let group = |name: &str, first, count| Group {
        name: name.into(),
        first,
        count,
    };
    scene.groups = vec![
        group("wall", 0, 2),
        group("sliver", 2, 2),
        group("square", 4, 2),
        group("light", 6, 2),
    ];
    scene
}

#[test]
fn osd_pixels_get_the_distractor_quality_and_thin_objects_found_late_are_raised() {
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("sliver", "distractor"), ("square", "distractor")]);
    // About 4 pixels of radius at this width.
    let osd = OsdOptions {
        viewing: viewing(4.0),
        ..OsdOptions::default()
    };
    let out = render_osd(&scene, &plan, None, &t, &osd, &small(48, 32, 2)).unwrap();
    let camera = scene.camera.with_size(48, 32);
    // Pixel centres that see the square: all OSD pixels at the distractor quality.
    let hits = |x: u32, y: u32| {
        scene
            .intersect(
                camera.origin,
                camera.direction(x as f32 + 0.5, y as f32 + 0.5),
                f32::INFINITY,
            )
            .map(|h| h.triangle)
    };
    let mut square = 0;
    for y in 0..32 {
        for x in 0..48 {
            let i = (y * 48 + x) as usize;
            if out.osd[i] {
                assert_eq!(out.qbuffer[i], 16, "OSD pixel ({x}, {y})");
            }
            assert!(out.qbuffer[i] >= 1);
            if matches!(hits(x, y), Some(4 | 5)) {
                // A pixel whose centre shows the square: some of its samples hit it.
                assert!(out.osd[i], "square pixel ({x}, {y}) was not detected");
                square += 1;
            }
            if out.osd[i] {
                assert!(
                    out.osdl.iter().any(|r| r.pixel == i as u32),
                    "OSD pixel without a record"
                );
            }
        }
    }
    assert!(square > 4);
    // The sliver is a tenth of a pixel wide: one ray per pixel misses most of its pixels; the
    // raised neighbours' rays find them, and they are raised in turn.
    assert!(out.passes.len() >= 3, "{:?}", out.passes);
    assert!(
        out.passes[1..].iter().any(|p| p.found > 0),
        "no OSD pixel found after the base pass: {:?}",
        out.passes
    );
    let sliver = out.osdl.iter().filter(|r| r.object == 1).count();
    assert!(sliver >= 10, "{sliver} sliver pixels");
    // Pixels far from both objects keep the base quality.
    assert_eq!(out.qbuffer[(16 * 48 + 2) as usize], 1);
    assert_eq!(out.qbuffer[(2 * 48 + 47) as usize], 1);
    // The passes ended because nothing changed: every OSD pixel is fully raised, and the
    // q-buffer is what the rule gives for the final mask.
    let target = qbuffer_target(&out.osd, 48, 32, 1, 16, &osd.viewing);
    assert_eq!(out.qbuffer, target);
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
}

#[test]
fn distractors_seen_in_a_mirror_count_only_when_mirror_rays_detect() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("red-wall", "distractor")]);
    let options = small(32, 32, 2);
    let camera_only = OsdOptions {
        detect: ComponentSet::default(),
        ..OsdOptions::default()
    };
    let mirrors = OsdOptions {
        detect: ComponentSet::of(Component::M),
        ..OsdOptions::default()
    };
    let a = render_osd(&scene, &plan, None, &t, &camera_only, &options).unwrap();
    let b = render_osd(&scene, &plan, None, &t, &mirrors, &options).unwrap();
    let count = |v: &[bool]| v.iter().filter(|&&x| x).count();
    assert!(count(&a.osd) > 0);
    for i in 0..a.osd.len() {
        assert!(!a.osd[i] || b.osd[i], "pixel {i} lost by adding M");
    }
    // The mirror sphere shows the red wall: those pixels only count through M.
    let camera = scene.camera.with_size(32, 32);
    let mirror_group = scene
        .groups
        .iter()
        .find(|g| g.name == "mirror-sphere")
        .unwrap();
    let on_mirror = |i: usize| {
        let (x, y) = ((i % 32) as f32 + 0.5, (i / 32) as f32 + 0.5);
        scene
            .intersect(camera.origin, camera.direction(x, y), f32::INFINITY)
            .is_some_and(|h| {
                (mirror_group.first..mirror_group.first + mirror_group.count)
                    .contains(&(h.triangle as usize))
            })
    };
    let through_mirror = (0..b.osd.len()).filter(|&i| b.osd[i] && !a.osd[i]).count();
    assert!(through_mirror > 0);
    // A pixel found only through M shows the mirror sphere, at its centre or (an edge pixel
    // whose samples reached the sphere) at a neighbour's.
    let near_mirror = |i: usize| {
        let (x, y) = ((i % 32) as i64, (i / 32) as i64);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                (0..32).contains(&nx) && (0..32).contains(&ny) && on_mirror((ny * 32 + nx) as usize)
            })
        })
    };
    for i in (0..b.osd.len()).filter(|&i| b.osd[i] && !a.osd[i]) {
        assert!(
            near_mirror(i),
            "pixel {i} found through M is not on the mirror sphere"
        );
    }
    assert!(
        (0..a.osd.len())
            .filter(|&i| a.osd[i])
            .all(|i| !on_mirror(i)),
        "camera rays alone see no wall on the mirror"
    );
}

#[test]
fn an_osd_render_is_the_same_for_any_thread_count() {
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("sliver", "distractor"), ("square", "distractor")]);
    let osd = OsdOptions::default();
    let one = render_osd(&scene, &plan, None, &t, &osd, &small(48, 32, 1)).unwrap();
    let two = render_osd(&scene, &plan, None, &t, &osd, &small(48, 32, 2)).unwrap();
    assert_eq!(one.image.pixels, two.image.pixels);
    assert_eq!(one.qbuffer, two.qbuffer);
    assert_eq!(one.osdl, two.osdl);
}

#[test]
fn bad_osd_settings_and_unknown_distractors_are_refused_and_unseen_ones_warned() {
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("sliver", "distractor"), ("light", "emitter")]);
    let options = small(16, 12, 1);
    let run = |o: OsdOptions| render_osd(&scene, &plan, None, &t, &o, &options);
    for (o, says) in [
        (
            OsdOptions {
                base: 0,
                ..OsdOptions::default()
            },
            "at least one ray",
        ),
        (
            OsdOptions {
                base: 4,
                distractor: 2,
                ..OsdOptions::default()
            },
            "below the base",
        ),
        (
            OsdOptions {
                viewing: viewing(f64::NAN),
                ..OsdOptions::default()
            },
            "radius",
        ),
        (
            OsdOptions {
                viewing: viewing(-1.0),
                ..OsdOptions::default()
            },
            "radius",
        ),
        (
            OsdOptions {
                tag: "nothing".into(),
                ..OsdOptions::default()
            },
            "no object tagged `nothing`",
        ),
        (
            OsdOptions {
                active: Some(vec!["square".into()]),
                ..OsdOptions::default()
            },
            "`square` is not an object tagged",
        ),
    ] {
        let e = run(o).expect_err(says).to_string();
        assert!(e.contains(says), "`{e}` lacks `{says}`");
    }
    // The sliver is tagged but hidden: a camera that looks away sees none of it.
    let mut away = sliver_scene();
    away.camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::new(0.0, 0.0, 10.0),
        Vec3::Y,
        30.0,
        FovAxis::X,
        16,
        12,
    );
    let out = render_osd(
        &away,
        &ScenePlan::full(&away),
        None,
        &t,
        &OsdOptions::default(),
        &options,
    )
    .unwrap();
    assert!(out.qbuffer.iter().all(|&q| q == 1));
    assert_eq!(out.passes.len(), 1);
    assert!(
        out.warnings
            .iter()
            .any(|w| w.contains("`sliver` is not on screen")),
        "{:?}",
        out.warnings
    );
}

fn budget(seconds: f64) -> crex_runtime::schedule::TimeBudget {
    crex_runtime::schedule::TimeBudget {
        start: std::time::Instant::now(),
        seconds,
        reserve: 0.0,
    }
}

#[test]
fn a_budgeted_osd_render_that_completes_is_the_unbudgeted_one() {
    // The sliver is found late, by the raised neighbours' rays: the budgeted render raises
    // in rounds of a few samples and must reach the same least q-buffer.
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("sliver", "distractor"), ("square", "distractor")]);
    let osd = OsdOptions {
        viewing: viewing(4.0),
        ..OsdOptions::default()
    };
    let options = small(48, 32, 2);
    let plain = render_osd(&scene, &plan, None, &t, &osd, &options).unwrap();
    let timed = render_osd_timed(
        &scene,
        &plan,
        None,
        &t,
        &osd,
        &options,
        &budget(60.0),
        &mut |_, _, _| {},
    )
    .unwrap();
    assert!(timed.complete && plain.complete);
    assert!(timed.warnings.is_empty(), "{:?}", timed.warnings);
    assert_eq!(timed.qbuffer, plain.qbuffer);
    assert_eq!(timed.osd, plain.osd);
    assert_eq!(timed.osdl, plain.osdl);
    // Rounds of a few samples each: more passes than the unbudgeted render's.
    assert!(timed.passes.len() > plain.passes.len());
    // The same samples, summed in other groupings.
    for (a, b) in timed.image.pixels.iter().zip(&plain.image.pixels) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-5 * (1.0 + b[c].abs()),
                "{a:?} {b:?}"
            );
        }
    }
}

#[test]
fn a_tight_osd_budget_stops_in_time_with_a_complete_estimate_and_osd_pixels_served_first() {
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    // Only the square: every pixel whose 3x3 neighbourhood's centres see it is found by
    // the base pass, so its target is the distractor quality from the first round on.
    let t = tags(&[("square", "distractor")]);
    let osd = OsdOptions {
        distractor: 1 << 20,
        viewing: viewing(4.0),
        ..OsdOptions::default()
    };
    let options = small(48, 32, 2);
    let seconds = 0.5;
    let b = budget(seconds);
    let mut pieces = 0;
    let out = render_osd_timed(
        &scene,
        &plan,
        None,
        &t,
        &osd,
        &options,
        &b,
        &mut |_, _, left| {
            assert!(left.is_finite());
            pieces += 1;
        },
    )
    .unwrap();
    assert!(pieces > 1, "progress after every piece: {pieces}");
    let elapsed = b.start.elapsed().as_secs_f64();
    assert!(!out.complete, "far more work than the budget holds");
    assert!(elapsed <= seconds * 1.05, "{elapsed:.3} s for {seconds} s");
    assert!(
        out.warnings.iter().any(|w| w.contains("time budget ended")),
        "{:?}",
        out.warnings
    );
    // The image is exactly a one-call render of each pixel's samples.
    let counts = SampleBudget::PerPixel(out.qbuffer.clone());
    let direct = render(&scene, &plan, None, &counts, 0..counts.max(), &options).unwrap();
    for (a, b) in out.image.pixels.iter().zip(&direct.image.pixels) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-5 * (1.0 + b[c].abs()),
                "{a:?} {b:?}"
            );
        }
    }
    // The square's inner pixels (found by the base pass) have at least as many samples as
    // any pixel that is not an OSD pixel, and the work reached past them.
    let camera = scene.camera.with_size(48, 32);
    let sees = |x: u32, y: u32| {
        scene
            .intersect(
                camera.origin,
                camera.direction(x as f32 + 0.5, y as f32 + 0.5),
                f32::INFINITY,
            )
            .is_some_and(|h| matches!(h.triangle, 4 | 5))
    };
    let mut inner = Vec::new();
    for y in 1..31 {
        for x in 1..47 {
            if (0..9).all(|k| sees(x + k % 3 - 1, y + k / 3 - 1)) {
                inner.push((y * 48 + x) as usize);
            }
        }
    }
    assert!(inner.len() > 4, "{} inner pixels", inner.len());
    let least_inner = inner.iter().map(|&i| out.qbuffer[i]).min().unwrap();
    let most_other = (0..out.qbuffer.len())
        .filter(|&i| !out.osd[i])
        .map(|i| out.qbuffer[i])
        .max()
        .unwrap();
    assert!(least_inner >= most_other, "{least_inner} < {most_other}");
    assert!(
        most_other > 1,
        "the neighbours within the radius got samples too"
    );
    assert!(least_inner > 8, "{least_inner}");
    // Far from the square: the base quality.
    assert_eq!(out.qbuffer[(16 * 48 + 2) as usize], 1);
}

#[test]
fn an_osd_budget_below_the_base_pass_is_refused_with_the_smallest_possible() {
    let scene = sliver_scene();
    let plan = ScenePlan::full(&scene);
    let t = tags(&[("square", "distractor")]);
    let b = budget(1e-4);
    let err = render_osd_timed(
        &scene,
        &plan,
        None,
        &t,
        &OsdOptions::default(),
        &small(48, 32, 2),
        &b,
        &mut |_, _, _| {},
    )
    .unwrap_err();
    match err {
        crex_runtime::osd::OsdError::Schedule(
            crex_runtime::schedule::ScheduleError::TooSmall { budget, smallest },
        ) => {
            assert_eq!(budget, 1e-4);
            assert!(smallest > budget, "{smallest}");
        }
        e => panic!("{e}"),
    }
    for bad in [0.0, -1.0, f64::NAN] {
        let err = render_osd_timed(
            &scene,
            &plan,
            None,
            &t,
            &OsdOptions::default(),
            &small(48, 32, 2),
            &budget(bad),
            &mut |_, _, _| {},
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                crex_runtime::osd::OsdError::Schedule(
                    crex_runtime::schedule::ScheduleError::Usage(_)
                )
            ),
            "{bad}: {err}"
        );
    }
}
