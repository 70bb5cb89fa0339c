//! `crex render` as a user runs it: images written atomically, and every
//! kind of bad input refused before rendering, with exit code 2 and a
//! message that names the problem.

use std::path::PathBuf;

mod common;

use common::{crex, stderr};

fn tmp(name: &str) -> PathBuf {
    common::tmp("render", name)
}

#[test]
fn renders_exr_and_png_with_a_summary() {
    for ext in ["exr", "png"] {
        // A folder of its own: the other tests' temporaries must not count as leftovers.
        let out = common::tmp("render-summary", &format!("small.{ext}"));
        let o = crex(&[
            "render",
            "--scene",
            "cbox-spheres",
            "--size",
            "24x16",
            "--spp",
            "2",
            "--crex",
            "TT{TTMRSGD}2",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let bytes = std::fs::read(&out).expect("image written");
        let magic: &[u8] = if ext == "exr" {
            &[0x76, 0x2f, 0x31, 0x01]
        } else {
            b"\x89PNG"
        };
        assert!(bytes.starts_with(magic), "{ext} magic");
        let e = stderr(&o);
        assert!(
            e.contains("24x16") && e.contains("Mrays/s") && e.contains("camera 768"),
            "{e}"
        );
        let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left behind");
    }
}

#[test]
fn bad_input_is_refused_before_rendering() {
    let out = tmp("never.exr");
    let o = out.to_str().unwrap();
    let bad_toml = tmp("bad.toml");
    std::fs::write(
        &bad_toml,
        "obj = \"x.obj\"\n[camera]\norigin = [0, 0, 1]\ntarget = [0, 0, 0]\nfov = 400\n",
    )
    .unwrap();
    let missing_obj = tmp("missing.toml");
    std::fs::write(
        &missing_obj,
        "obj = \"nowhere.obj\"\n[camera]\norigin = [0, 0, 1]\ntarget = [0, 0, 0]\nfov = 40\n",
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--size".into(), "100000x100000".into()], "16384"),
        (vec!["--size".into(), "16384x16384".into()], "limit"),
        (vec!["--size".into(), "wide".into()], "WIDTHxHEIGHT"),
        (vec!["--spp".into(), "1000000000".into()], "--spp"),
        (vec!["--spp".into(), "0".into()], "--spp"),
        (vec!["--max-depth".into(), "0".into()], "--max-depth"),
        (vec!["--scene".into(), "no-such-scene".into()], "built-in"),
        (
            vec!["--scene".into(), "/no/such/scene.toml".into()],
            "/no/such/scene.toml",
        ),
        (
            vec!["--scene".into(), bad_toml.to_str().unwrap().into()],
            ":5:",
        ),
        (
            vec!["--scene".into(), missing_obj.to_str().unwrap().into()],
            "nowhere.obj",
        ),
        (vec!["--crex".into(), "{D*}".into()], "E0012"),
    ];
    for (extra, needle) in cases {
        let mut args = vec![
            "render".to_string(),
            "--spp".into(),
            "1".into(),
            "-o".into(),
            o.into(),
        ];
        args.extend(extra.clone());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = crex(&argv);
        // The one exit-code contract: an invalid crex is 1, every other refusal here 2.
        let code = if needle == "E0012" { 1 } else { 2 };
        assert_eq!(r.status.code(), Some(code), "{extra:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(needle),
            "{extra:?}: `{}` lacks `{needle}`",
            stderr(&r)
        );
        assert!(!out.exists(), "{extra:?} wrote an image");
    }
    for bad_out in ["/no/such/dir/x.exr", "/tmp/image.jpg"] {
        let r = crex(&["render", "--spp", "1", "--size", "4x4", "-o", bad_out]);
        assert_eq!(r.status.code(), Some(2), "{bad_out}");
        assert!(stderr(&r).contains(bad_out), "{}", stderr(&r));
    }
}

/// `dry-run --scene` takes the graph, depth and camera rays from the scene
/// and the branching from a probe, and predicts the rays a real render
/// traces within the accuracy of an expected-count model.
#[test]
fn dry_run_with_a_scene_predicts_the_render() {
    let o = crex(&[
        "dry-run",
        "--scene",
        "cbox",
        "--format",
        "json",
        "T(DGSTRM)*",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["pixels"], 65536);
    assert_eq!(
        doc["depth"], 7,
        "8 segments = paths of at most 7 components"
    );
    assert_eq!(doc["dropped"].as_f64(), Some(0.0));
    let steps = doc["steps"].as_array().unwrap();
    let execs: Vec<&str> = steps
        .iter()
        .map(|s| s["instruction"].as_str().unwrap())
        .filter(|i| i.starts_with("exec"))
        .collect();
    assert_eq!(execs, vec!["exec D"], "cbox has only diffuse surfaces");
    let predicted = doc["executed"].as_f64().unwrap();
    // The cost model's time: the sum of its steps', and only with a scene to time.
    let seconds = doc["predicted_seconds"].as_f64().expect("a predicted time");
    let steps_sum: f64 = doc["predicted_steps"]
        .as_array()
        .expect("predicted steps")
        .iter()
        .map(|s| s["seconds"].as_f64().unwrap())
        .sum();
    assert!(seconds > 0.0, "{seconds}");
    assert!(
        (seconds - steps_sum).abs() <= 1e-9 * seconds,
        "{seconds} {steps_sum}"
    );
    let bare = crex(&["dry-run", "--format", "json", "T(DGSTRM)*"]);
    let bare: serde_json::Value = serde_json::from_slice(&bare.stdout).unwrap();
    assert!(bare.get("predicted_seconds").is_none(), "{bare}");
    assert!(bare.get("executed").is_some(), "{bare}");
    let out = tmp("dry.exr");
    let r = crex(&[
        "render",
        "--scene",
        "cbox",
        "--spp",
        "1",
        "--crex",
        "T(DGSTRM)*",
        "-o",
        out.to_str().unwrap(),
    ]);
    let summary = stderr(&r);
    let real: f64 = summary
        .split(", ")
        .find_map(|part| part.strip_prefix("D ").and_then(|n| n.parse().ok()))
        .unwrap_or_else(|| panic!("no D count in {summary}"));
    let ratio = predicted / real;
    assert!(
        (0.8..1.25).contains(&ratio),
        "predicted {predicted}, rendered {real}"
    );
}

fn read_exr(path: &std::path::Path) -> crex_runtime::Image {
    crex_runtime::Image::read_exr(path).expect("an EXR")
}

/// The importance issue's criterion, through the command line: with a ramp
/// importance file, every pixel of `{DMT}` equals the render of the prefix
/// its band selects (the base pass alone, `D`, `DM`, `DMT`), to 1e-5.
#[test]
fn a_ramp_importance_file_selects_per_pixel_prefixes() {
    use crex_runtime::importance::{Map, read_map, write_map};
    let n = 24usize;
    let ramp = Map {
        width: n,
        height: n,
        data: (0..n * n)
            .map(|i| (i % n) as f32 / (n - 1) as f32)
            .collect(),
    };
    let ramp_path = tmp("ramp.png");
    write_map(&ramp, &ramp_path).unwrap();
    let levels = read_map(&ramp_path).unwrap().data;
    let render = |crex_expr: &str, name: &str, importance: bool| {
        let out = tmp(name);
        let file = format!("file:{}", ramp_path.display());
        let mut args = vec![
            "render",
            "--scene",
            "cbox-spheres",
            "--size",
            "24x24",
            "--spp",
            "2",
            "--crex",
            crex_expr,
            "-o",
            out.to_str().unwrap(),
        ];
        if importance {
            args.extend(["--importance", file.as_str()]);
        }
        let o = crex(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        read_exr(&out)
    };
    let selective = render("{DMT}", "sel.exr", true);
    // `G` executes nothing in cbox-spheres: the base pass alone.
    let prefixes = [
        render("G", "p0.exr", false),
        render("D", "p1.exr", false),
        render("(DM)", "p2.exr", false),
        render("(DMT)", "p3.exr", false),
    ];
    for (i, &level) in levels.iter().enumerate() {
        let band = if level > 2.0 / 3.0 {
            3
        } else if level > 1.0 / 3.0 {
            2
        } else if level > 0.0 {
            1
        } else {
            0
        };
        let (p, q) = (selective.pixels[i], prefixes[band].pixels[i]);
        for c in 0..3 {
            assert!(
                (p[c] - q[c]).abs() <= 1e-5,
                "pixel {i}: importance {level}, band {band}"
            );
        }
    }
    let nan = tmp("nan.exr");
    let mut bad = crex_runtime::Image::new(2, 2);
    bad.pixels[3] = [f32::NAN; 3];
    bad.write_exr(&nan).unwrap();
    let o = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--crex",
        "{D}",
        "--importance",
        &format!("file:{}", nan.display()),
        "-o",
        tmp("x.exr").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("NaN"), "{}", stderr(&o));
    let o = crex(&[
        "render",
        "--size",
        "4x4",
        "--spp",
        "1",
        "--importance",
        "file:/no/such/map.png",
        "-o",
        tmp("x.exr").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/no/such/map.png"));
}

#[test]
fn saliency_puts_its_maximum_on_the_planted_disc() {
    let (w, h) = (200u32, 150u32);
    let (cx, cy, r) = (140.0f32, 50.0f32, 14.0f32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([60, 60, 60]));
    for (x, y, p) in img.enumerate_pixels_mut() {
        let grey_disc = [(40.0, 40.0), (40.0, 110.0), (100.0, 100.0), (160.0, 115.0)]
            .iter()
            .any(|&(gx, gy): &(f32, f32)| (x as f32 - gx).hypot(y as f32 - gy) <= r);
        if (x as f32 - cx).hypot(y as f32 - cy) <= r {
            *p = image::Rgb([200, 70, 60]);
        } else if grey_disc {
            *p = image::Rgb([110, 110, 110]);
        }
    }
    let input = tmp("discs.png");
    img.save(&input).unwrap();
    let map_path = tmp("discs-saliency.png");
    let o = crex(&[
        "saliency",
        input.to_str().unwrap(),
        "-o",
        map_path.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let map = crex_runtime::importance::read_map(&map_path).unwrap();
    let (x, y) = map.argmax();
    assert!(
        (x as f32 + 0.5 - cx).hypot(y as f32 + 0.5 - cy) <= r,
        "maximum at ({x}, {y})"
    );
    assert_eq!(
        crex(&["saliency", "/no/such.png", "-o", map_path.to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
}

/// A selective render executes a superset of its pre-selective prefix's
/// rays and a subset of the full crex's; contributions are non-negative and
/// keyed by ray identity, so per pixel: prefix <= selective <= gold.
#[test]
fn saliency_importance_lies_between_the_prefix_and_the_gold_render() {
    let render = |crex_expr: &str, name: &str, saliency: bool| {
        let out = tmp(name);
        let mut args = vec![
            "render",
            "--scene",
            "cbox-spheres",
            "--size",
            "32x32",
            "--spp",
            "2",
            "--crex",
            crex_expr,
            "-o",
            out.to_str().unwrap(),
        ];
        if saliency {
            args.extend(["--importance", "saliency"]);
        }
        let o = crex(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        read_exr(&out)
    };
    let prefix = render("TT", "tt.exr", false);
    let selective = render("TT{TTMRSGD}2", "sel-s.exr", true);
    let gold = render("TT{TTMRSGD}2", "gold.exr", false);
    let mut strictly_between = 0;
    for i in 0..prefix.pixels.len() {
        for c in 0..3 {
            let (p, s, g) = (
                prefix.pixels[i][c],
                selective.pixels[i][c],
                gold.pixels[i][c],
            );
            assert!(p <= s + 1e-5 && s <= g + 1e-5, "pixel {i}: {p} {s} {g}");
            if s > p + 1e-4 && s < g - 1e-4 {
                strictly_between += 1;
            }
        }
    }
    assert!(
        strictly_between > 0,
        "saliency selected nothing or everything"
    );
    assert!(selective.mean() < gold.mean() && selective.mean() > prefix.mean());
}

/// The Mitsuba scenes of the runtime's convergence tests.
fn mitsuba_scene(name: &str) -> String {
    format!(
        "{}/../runtime/tests/mitsuba/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn a_mitsuba_scene_renders_with_its_own_sample_count() {
    let out = tmp("env.exr");
    let scene = mitsuba_scene("env.xml");
    let o = crex(&[
        "render",
        "--scene",
        &scene,
        "--size",
        "12x10",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // env.xml's sampler asks for 64 samples per pixel.
    assert!(stderr(&o).contains("12x10, 64 spp"), "{}", stderr(&o));
    let image = crex_runtime::Image::read_exr(&out).unwrap();
    assert!(image.mean() > 0.1, "the sky lights the scene");
}

#[test]
fn a_bare_obj_renders_with_a_stated_camera_and_light() {
    let obj = tmp("tetra.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let out = tmp("tetra.exr");
    let o = crex(&[
        "render",
        "--scene",
        obj.to_str().unwrap(),
        "--spp",
        "4",
        "--size",
        "16x16",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("default camera") && e.contains("origin = ["),
        "{e}"
    );
    assert!(e.contains("default white environment"), "{e}");
    let image = crex_runtime::Image::read_exr(&out).unwrap();
    // The model is in view: the centre is the grey model, darker than the white sky.
    let centre = image.get(8, 8);
    let corner = image.get(0, 0);
    assert!(corner.iter().all(|&c| (c - 1.0).abs() < 1e-6), "{corner:?}");
    assert!(centre[0] < 0.9 && centre[0] > 0.0, "{centre:?}");
}

#[test]
fn bad_mitsuba_and_ply_input_exits_2_naming_the_place() {
    let out = tmp("never-mitsuba.exr");
    let cases = [
        (
            "broken.xml",
            "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>\n",
            "broken.xml:3:",
        ),
        (
            "velvet.xml",
            "<scene version=\"3.0.0\">\n\n<bsdf type=\"velvet\" id=\"v\"/>\n</scene>\n",
            "velvet.xml:3: <bsdf type=\"velvet\">",
        ),
        (
            "lying.ply",
            "ply\nformat ascii 1.0\nelement vertex 3000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
            "lying.ply",
        ),
    ];
    for (name, text, needle) in cases {
        let path = tmp(name);
        std::fs::write(&path, text).unwrap();
        let r = crex(&[
            "render",
            "--scene",
            path.to_str().unwrap(),
            "--spp",
            "1",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(2), "{name}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(needle),
            "{name}: `{}` lacks `{needle}`",
            stderr(&r)
        );
        assert!(!out.exists(), "{name} wrote an image");
    }
}

/// `--irradiance-cache`: a bad accuracy, a crex without `D` and the records AOV without a
/// cache are refused before rendering with exit 2 and a message naming the problem; a good
/// one renders and writes the records layer.
#[test]
fn irradiance_cache_bad_input_and_its_aov() {
    let out = tmp("irradiance.exr");
    let out_s = out.to_str().unwrap();
    let base = ["render", "--scene", "cbox", "--size", "16x16", "--spp", "1"];
    for (extra, needle) in [
        (vec!["--irradiance-cache", "0"], "positive finite"),
        (vec!["--irradiance-cache", "-0.5"], "positive finite"),
        (vec!["--irradiance-cache", "nan"], "positive finite"),
        (vec!["--irradiance-cache", "inf"], "positive finite"),
        (
            vec!["--irradiance-cache", "fast"],
            "the accuracy is a positive number",
        ),
        (
            vec!["--irradiance-cache", "--irradiance-spread", "0.5"],
            "irradiance-spread 0.5",
        ),
        (vec!["--irradiance-cache", "--crex", "TTM"], "no D step"),
        (vec!["--aov", "irradiance"], "needs --irradiance-cache"),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra.iter().copied());
        args.extend(["-o", out_s]);
        let o = crex(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{extra:?}: {}", stderr(&o));
        assert!(!out.exists(), "{extra:?}: nothing written");
    }
    let mut args: Vec<&str> = base.to_vec();
    args.extend(["--irradiance-cache", "--aov", "irradiance", "-o", out_s]);
    let o = crex(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("irradiance cache: "), "{}", stderr(&o));
    let layer = crex_runtime::aov::read_exr_channel(&out, "irradiance.Y").unwrap();
    assert!(layer.iter().any(|&r| r > 0.0), "records are marked");
    assert!(out.with_file_name("irradiance.irradiance.png").exists());
    std::fs::remove_file(&out).unwrap();
    std::fs::remove_file(out.with_file_name("irradiance.irradiance.png")).unwrap();
}

/// `--tiles` changes how the work is cut, not the image; a tiling that does not parse is
/// refused before rendering.
#[test]
fn tilings_give_the_same_image_and_bad_ones_are_refused() {
    let render = |tiles: &str, name: &str| {
        let out = tmp(name);
        let o = crex(&[
            "render",
            "--scene",
            "cbox",
            "--size",
            "24x20",
            "--spp",
            "2",
            "--tiles",
            tiles,
            "--quiet",
            "-o",
            out.to_str().unwrap(),
        ]);
        (o, out)
    };
    let (o, fixed) = render("fixed:16", "tiles-fixed.exr");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for (tiles, name) in [("fixed:5", "tiles-5.exr"), ("balanced:9", "tiles-b9.exr")] {
        let (o, out) = render(tiles, name);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(
            crex_runtime::Image::read_exr(&out).unwrap().pixels,
            crex_runtime::Image::read_exr(&fixed).unwrap().pixels,
            "{tiles}"
        );
    }
    for bad in ["fixed:0", "balanced:0", "squares"] {
        let (o, out) = render(bad, "tiles-bad.exr");
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains("--tiles"), "{}", stderr(&o));
        assert!(!out.exists());
    }
}
