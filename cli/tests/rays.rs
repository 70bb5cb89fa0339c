//! Rays per pixel through the command line: `--rpp` from an importance map keeps every pixel's
//! samples a prefix of the uniform render's, `--osd` writes its q-buffer and OSD map, and every
//! bad setting is refused before rendering with exit code 2 and nothing written.

use std::path::{Path, PathBuf};

mod common;

use common::{crex, stderr};
use crex_runtime::aov::read_exr_channel;

fn tmp(name: &str) -> PathBuf {
    common::tmp("rays", name)
}

fn ok(args: &[&str]) -> String {
    let o = crex(args);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
    stderr(&o)
}

fn image(path: &Path) -> crex_runtime::Image {
    crex_runtime::Image::read_exr(path).expect("an EXR")
}

#[test]
fn rays_per_pixel_from_importance_are_prefixes_of_the_uniform_renders() {
    use crex_runtime::importance::{Map, write_map};
    let (w, h) = (20usize, 12usize);
    let ramp = Map {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|i| (i % w) as f32 / (w - 1) as f32)
            .collect(),
    };
    let ramp_path = tmp("ramp.png");
    write_map(&ramp, &ramp_path).unwrap();
    let source = format!("file:{}", ramp_path.display());
    let out = tmp("rpp.exr");
    let base = [
        "render",
        "--scene",
        "cbox-spheres",
        "--size",
        "20x12",
        "--seed",
        "3",
        "--crex",
        "TT{TTMRSGD}2",
        "--importance",
        &source,
    ];
    let mut args = base.to_vec();
    args.extend([
        "--rpp",
        "1..4",
        "--rpp-map",
        "steps:4",
        "--aov",
        "qbuffer",
        "-o",
        out.to_str().unwrap(),
    ]);
    let summary = ok(&args);
    assert!(
        summary.contains("1..4 rays per pixel (steps:4)"),
        "{summary}"
    );
    let q = read_exr_channel(&out, "qbuffer.Y").unwrap();
    assert!(aov_png(&out, "qbuffer").exists());
    let selective = image(&out);
    for k in 1..=4u32 {
        let uniform = tmp(&format!("u{k}.exr"));
        let mut args = base.to_vec();
        let spp = k.to_string();
        args.extend(["--spp", &spp, "-o", uniform.to_str().unwrap()]);
        ok(&args);
        let uniform = image(&uniform);
        let mut seen = 0;
        for (i, &c) in q.iter().enumerate() {
            if c as u32 == k {
                assert_eq!(
                    selective.pixels[i], uniform.pixels[i],
                    "pixel {i} with {k} rays"
                );
                seen += 1;
            }
        }
        assert!(seen > 0, "no pixel got {k} rays");
    }
}

fn aov_png(out: &Path, name: &str) -> PathBuf {
    crex_runtime::aov::beside(out, name)
}

#[test]
fn the_osd_renderer_writes_its_qbuffer_and_osd_map_and_raises_the_exit_signs() {
    let out = tmp("osd.exr");
    let summary = ok(&[
        "render",
        "--scene",
        "corridor",
        "--size",
        "64x48",
        "--osd",
        "--osd-rpp",
        "6",
        "--osd-radius",
        "4",
        "--aov",
        "qbuffer,osd",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(summary.contains("OSD pixels"), "{summary}");
    let q = read_exr_channel(&out, "qbuffer.Y").unwrap();
    let osd = read_exr_channel(&out, "osd.Y").unwrap();
    let osd_pixels = osd.iter().filter(|&&v| v == 1.0).count();
    assert!(osd_pixels > 0, "the exit signs are on screen");
    assert!(osd_pixels < osd.len() / 4, "{osd_pixels} OSD pixels");
    for (i, (&o, &n)) in osd.iter().zip(&q).enumerate() {
        assert!((1.0..=6.0).contains(&n), "pixel {i}: {n} rays");
        if o == 1.0 {
            assert_eq!(n, 6.0, "OSD pixel {i}");
        }
    }
    assert!(q.iter().filter(|&&n| n == 1.0).count() > q.len() / 2);
    for name in ["qbuffer", "osd"] {
        let png = aov_png(&out, name);
        let bytes = std::fs::read(&png).unwrap_or_else(|_| panic!("{}", png.display()));
        assert!(bytes.starts_with(b"\x89PNG"));
    }
}

#[test]
fn bad_ray_settings_are_refused_before_rendering() {
    let out = tmp("never.exr");
    let o = out.to_str().unwrap();
    for (extra, says) in [
        (
            vec!["--rpp", "4..1", "--importance", "task"],
            "MIN is above MAX",
        ),
        (
            vec!["--rpp", "0..4", "--importance", "task"],
            "at least one ray",
        ),
        (
            vec!["--rpp", "1..2000000", "--importance", "task"],
            "sample limit",
        ),
        (vec!["--rpp", "1..4"], "needs an --importance"),
        (
            vec![
                "--rpp",
                "1..4",
                "--rpp-map",
                "cubic",
                "--importance",
                "task",
            ],
            "steps:N",
        ),
        (vec!["--rpp", "1..4", "--spp", "4"], "cannot be used with"),
        (vec!["--osd", "--osd-radius", "0"], "radius"),
        (vec!["--osd", "--osd-radius", "NaN"], "radius"),
        (vec!["--osd", "--osd-base", "0"], "at least one ray"),
        (
            vec!["--osd", "--osd-base", "8", "--osd-rpp", "4"],
            "below the base",
        ),
        (vec!["--osd", "--osd-detect", "MX"], "not a component"),
        (
            vec!["--osd", "--osd-tag", "nothing"],
            "no object tagged `nothing`",
        ),
        (
            vec!["--osd", "--osd-objects", "mirror"],
            "`mirror` is not an object tagged",
        ),
        (vec!["--aov", "osd"], "needs --osd"),
        (vec!["--osd", "--spp", "4"], "cannot be used with"),
    ] {
        let mut args = vec!["render", "--scene", "corridor", "--size", "8x6", "-o", o];
        args.extend(extra.iter().copied());
        let r = crex(&args);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(says),
            "{extra:?}: `{}` lacks `{says}`",
            stderr(&r)
        );
        assert!(!out.exists(), "{extra:?} wrote the output");
    }
}
