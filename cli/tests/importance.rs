//! Importance sources and AOVs through `crex render`: task maps of tagged
//! objects, `max:`/`mix:`, the importance and component layers and PNGs,
//! and the bad input of each.

use crex_runtime::aov;
use std::path::{Path, PathBuf};

mod common;

use common::{crex, stderr};

fn tmp(name: &str) -> PathBuf {
    common::tmp("importance", name)
}

/// Renders the corridor small and cheap with `importance` and the
/// importance AOV; returns the map read back from the EXR and stderr.
fn corridor_importance(importance: &str, name: &str, extra: &[&str]) -> (Vec<f32>, String) {
    let out = tmp(name);
    let mut args = vec![
        "render",
        "--scene",
        "corridor",
        "--size",
        "80x60",
        "--spp",
        "1",
        "--crex",
        "T{DM}",
        "--importance",
        importance,
        "--aov",
        "importance",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = crex(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    (
        aov::read_exr_channel(&out, "importance.Y").expect("an importance layer"),
        stderr(&o),
    )
}

#[test]
fn the_task_map_is_one_on_the_exit_signs_and_falls_off_around_them() {
    let (map, _) = corridor_importance("task", "task.exr", &[]);
    assert_eq!(map.len(), 80 * 60);
    let ones = map.iter().filter(|&&v| v == 1.0).count();
    let between = map.iter().filter(|&&v| v > 0.0 && v < 1.0).count();
    let zeros = map.iter().filter(|&&v| v == 0.0).count();
    // Three small signs: a few percent of the frame, a fringe around them,
    // and most of the corridor unattended.
    assert!(ones > 10 && ones < map.len() / 10, "{ones} task pixels");
    assert!(between > ones / 2, "a fall-off around the signs: {between}");
    assert!(zeros > map.len() / 2, "{zeros} unattended pixels");
    // The task map is the scene's own: the same at any seed.
    let (again, _) = corridor_importance("task", "task2.exr", &["--seed", "9"]);
    assert_eq!(map, again);
    // A wider fovea attends more of the frame, a larger tag set never less.
    let (wide, _) = corridor_importance("task", "wide.exr", &["--foveal-angle", "6"]);
    assert!(wide.iter().sum::<f32>() > 1.5 * map.iter().sum::<f32>());
    assert!(map.iter().zip(&wide).all(|(a, b)| b >= a));
}

#[test]
fn max_and_mix_combine_sources_per_pixel() {
    let ramp = crex_runtime::importance::Map {
        width: 80,
        height: 60,
        data: (0..80 * 60).map(|i| (i % 80) as f32 / 79.0).collect(),
    };
    let ramp_path = tmp("ramp.exr");
    crex_runtime::importance::write_map(&ramp, &ramp_path).unwrap();
    let file = format!("file:{}", ramp_path.display());
    let (task, _) = corridor_importance("task", "t.exr", &[]);
    let (ramp_map, _) = corridor_importance(&file, "r.exr", &[]);
    let (max, _) = corridor_importance(&format!("max:task,{file}"), "max.exr", &[]);
    let (mix, _) = corridor_importance(&format!("mix:task=3,{file}=1"), "mix.exr", &[]);
    for i in 0..task.len() {
        assert_eq!(max[i], task[i].max(ramp_map[i]), "max at {i}");
        let want = 0.75 * task[i] + 0.25 * ramp_map[i];
        assert!(
            (mix[i] - want).abs() < 1e-6,
            "mix at {i}: {} vs {want}",
            mix[i]
        );
    }
}

#[test]
fn task_tags_that_name_nothing_are_refused_and_out_of_view_is_a_warning() {
    let out = tmp("none.png");
    for (scene, source, says) in [
        ("corridor", "task:nosuch", "no object tagged `nosuch`"),
        ("cbox", "task", "no object tagged `task`"),
    ] {
        let o = crex(&[
            "render",
            "--scene",
            scene,
            "--size",
            "8x8",
            "--crex",
            "{D}",
            "--importance",
            source,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{scene} {source}");
        assert!(stderr(&o).contains(says), "{}", stderr(&o));
        assert!(!out.exists(), "nothing written");
    }
    // The corridor's geometry seen looking down at the floor: the signs are out of view.
    // A scene file of the user's own, beside a copy of the corridor's geometry.
    for file in ["corridor.obj", "corridor.mtl"] {
        let path = crex_runtime::builtin::path("corridor", file);
        let bytes = crex_runtime::scene::Files::Builtin.read(&path).unwrap();
        std::fs::write(tmp(file), bytes).unwrap();
    }
    let obj = tmp("corridor.obj");
    let scene = tmp("floor.toml");
    std::fs::write(
        &scene,
        format!(
            "obj = {:?}\n[camera]\norigin = [0, 1.6, -3]\ntarget = [0, 0, -3.2]\nfov = 20\n\
             [objects.exit-sign-far]\ntags = [\"task\"]\n",
            obj.display().to_string()
        ),
    )
    .unwrap();
    let out = tmp("floor.exr");
    let o = crex(&[
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--size",
        "16x16",
        "--crex",
        "{D}",
        "--importance",
        "task",
        "--aov",
        "importance",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("no object tagged `task` is in view"));
    let map = aov::read_exr_channel(&out, "importance.Y").unwrap();
    assert!(
        map.iter().all(|&v| v == 0.0),
        "the stated fallback: 0 everywhere"
    );
}

#[test]
fn bad_sources_aovs_and_viewing_conditions_are_refused_before_rendering() {
    let out = tmp("bad.png");
    for (args, says) in [
        (
            &["--importance", "salience"][..],
            "not an importance source",
        ),
        (&["--importance", "mix:task=0"][..], "sum to 0"),
        (&["--importance", "max:task,max:task"][..], "plain sources"),
        (&["--aov", "normals"][..], "the AOVs are"),
        (
            &["--importance", "task", "--foveal-angle=-1"][..],
            "foveal angle",
        ),
        (&["--viewing-distance=-1"][..], "viewing distance"),
        (&["--screen-width", "NaN"][..], "screen width"),
    ] {
        let mut all = vec![
            "render",
            "--scene",
            "corridor",
            "--size",
            "8x8",
            "--crex",
            "{D}",
            "-o",
            out.to_str().unwrap(),
        ];
        all.extend(args);
        let o = crex(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "nothing written for {args:?}");
    }
}

/// The seed paper's Figure 3 pair: with a foveal angle of 0 the task map is binary, 1 on the
/// tagged objects and 0 elsewhere; with the default 2° the same objects are 1 and importance
/// falls off around them.
#[test]
fn a_foveal_angle_of_zero_gives_the_binary_task_map() {
    let maps: Vec<Vec<f32>> = ["0", "2"]
        .iter()
        .map(|angle| {
            let out = tmp(&format!("binary-{angle}.exr"));
            let o = crex(&[
                "render",
                "--scene",
                "corridor",
                "--size",
                "64x48",
                "--spp",
                "1",
                "--crex",
                "{D}",
                "--importance",
                "task",
                "--foveal-angle",
                angle,
                "--aov",
                "importance",
                "-o",
                out.to_str().unwrap(),
            ]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            aov::read_exr_channel(&out, "importance.Y").unwrap()
        })
        .collect();
    let (binary, graded) = (&maps[0], &maps[1]);
    assert!(binary.iter().all(|&v| v == 0.0 || v == 1.0));
    assert!(binary.contains(&1.0));
    for (b, g) in binary.iter().zip(graded) {
        if *b == 1.0 {
            assert_eq!(*g, 1.0);
        }
    }
    assert!(graded.iter().any(|&v| v > 0.0 && v < 1.0));
}

fn read_png(path: &Path) -> image::RgbImage {
    image::open(path).expect("a PNG").to_rgb8()
}

/// The component map shows, per pixel, the band of its importance, in the
/// band's colour; the legend below lists the bands present.
#[test]
fn the_component_map_colours_each_pixel_by_the_items_it_received() {
    let ramp = crex_runtime::importance::Map {
        width: 64,
        height: 8,
        data: (0..64 * 8).map(|i| (i % 64) as f32 / 63.0).collect(),
    };
    let ramp_path = tmp("ramp64.png");
    crex_runtime::importance::write_map(&ramp, &ramp_path).unwrap();
    let out = tmp("aov.exr");
    let file = format!("file:{}", ramp_path.display());
    let o = crex(&[
        "render",
        "--scene",
        "cbox-spheres",
        "--size",
        "64x8",
        "--spp",
        "1",
        "--crex",
        "T{RSGM}",
        "--importance",
        &file,
        "--aov",
        "importance,components",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    let importance_png = tmp("aov.importance.png");
    let components_png = tmp("aov.components.png");
    assert!(
        e.contains("aov.importance.png") && e.contains("aov.components.png"),
        "{e}"
    );
    // The EXR's layers: the image, the importance, the component colours.
    let image = crex_runtime::Image::read_exr(&out).unwrap();
    assert_eq!((image.width, image.height), (64, 8));
    let importance = aov::read_exr_channel(&out, "importance.Y").unwrap();
    let red = aov::read_exr_channel(&out, "components.R").unwrap();
    let checked = crex::check_str("T{RSGM}").unwrap();
    let bands = crex::plan::lower(&checked).brace_bands();
    let png = read_png(&components_png);
    assert!(png.width() >= 64, "the image, and the legend no narrower");
    assert!(png.height() > 8 + 4 * 10, "a legend row per band present");
    let mut seen = std::collections::BTreeSet::new();
    for (i, &v) in importance.iter().enumerate() {
        let band = aov::band_of(&bands, v);
        seen.insert(band);
        let colour = aov::band_colour(band, bands.len());
        assert_eq!(red[i], colour[0], "pixel {i}");
        let p = png.get_pixel((i % 64) as u32, (i / 64) as u32).0;
        for c in 0..3 {
            let want = (colour[c] * 255.0 + 0.5) as u8;
            assert!(p[c].abs_diff(want) <= 1, "png pixel {i}");
        }
    }
    // A ramp from 0 to 1 crosses all five bands of `{RSGM}`.
    assert_eq!(seen.len(), 5);
    let grey = image::open(&importance_png).unwrap().to_luma16();
    assert_eq!(grey.dimensions(), (64, 8));
    for (i, &v) in importance.iter().enumerate() {
        let code = grey.get_pixel((i % 64) as u32, (i / 64) as u32).0[0];
        assert!((f32::from(code) / 65535.0 - v).abs() < 1e-4);
    }
}

/// The stated fallbacks for a map file of another size and out-of-range values: it is
/// resampled (bilinear, pixel centres aligned) to the image, and clamped to [0, 1].
#[test]
fn a_map_of_another_size_is_resampled_and_out_of_range_values_are_clamped() {
    let path = tmp("small.exr");
    let mut img = crex_runtime::Image::new(4, 2);
    img.pixels = [2.0, -1.0, 0.25, 0.5, 0.0, 1.0, 7.0, -3.0]
        .iter()
        .map(|&v| [v; 3])
        .collect();
    img.write_exr(&path).unwrap();
    let (map, _) = corridor_importance(&format!("file:{}", path.display()), "rs.exr", &[]);
    let expected = crex_runtime::importance::for_image(
        &crex_runtime::importance::read_map(&path).unwrap(),
        80,
        60,
    );
    assert_eq!(map, expected);
    assert!(map.iter().all(|v| (0.0..=1.0).contains(v)));
    // Corners keep their (clamped) source values: 2 → 1, −3 → 0.
    assert_eq!(map[0], 1.0);
    assert_eq!(map[80 * 60 - 1], 0.0);
}

/// Renders the corridor at 48x32, `spp` samples, with `extra`, to `name`; panics unless it
/// succeeds.
fn corridor_render(name: &str, spp: &str, extra: &[&str]) -> PathBuf {
    let out = tmp(name);
    let mut args = vec![
        "render",
        "--scene",
        "corridor",
        "--size",
        "48x32",
        "--spp",
        spp,
        "--seed",
        "5",
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = crex(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out
}

/// The snapshot AOV is the crex's part before its first `{` rendered at one sample per
/// pixel (the seed paper's Figure 3, left): the same image as rendering that part alone at
/// 1 spp, whatever the importance source (a saliency map's own snapshot is reused; a task
/// map's render makes one), as EXR layers and as a PNG beside a PNG output.
#[test]
fn the_snapshot_aov_is_the_pre_selective_part_at_one_sample() {
    let layers = |path: &Path| -> Vec<Vec<f32>> {
        ["snapshot.R", "snapshot.G", "snapshot.B"]
            .iter()
            .map(|c| aov::read_exr_channel(path, c).expect("a snapshot layer"))
            .collect()
    };
    let crex_args = ["--crex", "TT{MRSGD}"];
    let saliency = corridor_render(
        "snap-saliency.exr",
        "2",
        &[
            &crex_args[..],
            &["--importance", "saliency", "--aov", "snapshot"],
        ]
        .concat(),
    );
    let task = corridor_render(
        "snap-task.exr",
        "2",
        &[
            &crex_args[..],
            &["--importance", "task", "--aov", "snapshot"],
        ]
        .concat(),
    );
    let prefix = corridor_render("snap-prefix.exr", "1", &["--crex", "TT"]);
    let want = crex_runtime::Image::read_exr(&prefix).unwrap();
    let want: Vec<Vec<f32>> = (0..3)
        .map(|c| want.pixels.iter().map(|p| p[c]).collect())
        .collect();
    assert!(want[0].iter().any(|&v| v > 0.0), "a lit prefix image");
    assert_eq!(layers(&saliency), want, "the saliency map's snapshot");
    assert_eq!(layers(&task), want, "a snapshot made for the AOV");
    // The final image is not the snapshot: the render has 2 spp and the `{ }` items.
    let image = crex_runtime::Image::read_exr(&saliency).unwrap();
    assert_ne!(
        image.pixels.iter().map(|p| p[0]).collect::<Vec<_>>(),
        want[0]
    );
    // A PNG output gets NAME.snapshot.png, at the image's size.
    let png = corridor_render(
        "snap.png",
        "2",
        &[
            &crex_args[..],
            &["--importance", "saliency", "--aov", "snapshot"],
        ]
        .concat(),
    );
    let shot = image::open(png.with_file_name("snap.snapshot.png")).unwrap();
    assert_eq!((shot.width(), shot.height()), (48, 32));
}
