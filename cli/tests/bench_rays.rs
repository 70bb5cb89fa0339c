//! `crex bench --osd`: the rays-per-pixel renderers against gold in one run. Checked: the
//! rows and their order, OSD pixels rendered exactly as gold renders them (so their error is
//! gold's), fewer rays than gold everywhere else, the rays of the importance rows within
//! their bounds, the files written together, and bad settings refused before anything is.

use crex_runtime::bench::rays::{RaysResults, Renderer};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

fn crex(args: &[&str]) -> (u8, String, String) {
    let mut argv: Vec<OsString> = vec!["crex".into()];
    argv.extend(args.iter().map(OsString::from));
    let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
    let code = crex_cli::run(argv, &mut std::io::empty(), &mut stdout, &mut stderr);
    (
        code,
        String::from_utf8_lossy(&stdout).into_owned(),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crex-bench-rays-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn osd_pixels_match_gold_and_every_row_shoots_fewer_rays() {
    let out = tmp("corridor");
    let table = out.join("table.md");
    let (code, stdout, stderr) = crex(&[
        "bench",
        "--scene",
        "corridor",
        "--size",
        "48x36",
        "--gold",
        "(DGSTRM)*",
        "--osd",
        "--osd-rpp",
        "8",
        "--importance",
        "task",
        "--rpp",
        "1..8",
        "--combined",
        "TT{M(TTMRSGD)2}",
        "--reference-spp",
        "16",
        "--repeat",
        "1",
        "--quiet",
        "--table",
        s(&table),
        "--out",
        s(&out),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let results: RaysResults =
        serde_json::from_str(&std::fs::read_to_string(out.join("rays.json")).unwrap()).unwrap();
    let kinds: Vec<Renderer> = results.rows.iter().map(|r| r.renderer).collect();
    assert_eq!(
        kinds,
        [
            Renderer::Gold,
            Renderer::Osd,
            Renderer::Rays,
            Renderer::Components,
            Renderer::Combined
        ]
    );
    let row = |k: Renderer| results.rows.iter().find(|r| r.renderer == k).unwrap();
    let (gold, osd) = (row(Renderer::Gold), row(Renderer::Osd));
    let pixels = 48 * 36;
    assert_eq!(gold.camera_rays, 8 * pixels);
    assert_eq!(gold.speedup, 1.0);
    // The exit signs are on screen: some pixels are OSD pixels, and not all of them.
    let on = osd.errors.attended.expect("an OSD mask").pixels as u64;
    assert!(on > 0 && on < pixels, "{on} OSD pixels");
    // An OSD pixel renders gold's 8 samples, bit for bit: its error is gold's.
    assert_eq!(
        osd.errors.attended.unwrap().mse,
        gold.errors.attended.unwrap().mse
    );
    assert!(osd.camera_rays < gold.camera_rays && osd.camera_rays >= pixels);
    assert!(osd.passes >= 2, "a base pass and at least one refinement");
    for k in [Renderer::Rays, Renderer::Combined] {
        let r = row(k);
        assert!(
            (1.0..=8.0).contains(&r.mean_rpp) && r.camera_rays < gold.camera_rays,
            "{k:?}: mean {} rpp",
            r.mean_rpp
        );
        assert!(r.map_seconds > 0.0 && r.map_seconds < r.seconds);
    }
    // The components row renders every pixel at gold's rays: the same camera rays, fewer
    // rays in all (its `{ }` skips items where the map is low).
    let c = row(Renderer::Components);
    assert_eq!(c.camera_rays, gold.camera_rays);
    assert!(c.total_rays < gold.total_rays);
    assert!(row(Renderer::Combined).total_rays < c.total_rays);
    // The files: CSV with one line per row, the table on stdout and in --table.
    let csv = std::fs::read_to_string(out.join("rays.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + kinds.len());
    let md = std::fs::read_to_string(&table).unwrap();
    assert_eq!(md, stdout);
    assert!(md.contains("| corridor | OSD |") && md.contains("crex bench"));
}

#[test]
fn bad_rays_settings_are_refused_before_anything_is_written() {
    let base = [
        "bench",
        "--scene",
        "corridor",
        "--size",
        "8x8",
        "--gold",
        "(DGSTRM)*",
        "--reference-spp",
        "4",
        "--quiet",
    ];
    let cases: &[(&[&str], &str)] = &[
        (&["--osd", "--osd-rpp", "0"], "quality"),
        (&["--osd", "--osd-radius", "0"], "radius"),
        (
            &["--osd", "--osd-tag", "nothing-has-it"],
            "no object tagged",
        ),
        (&["--osd", "--spp-list", "1,4"], "--spp-list"),
        (&["--osd", "--rpp", "1..4"], "--importance"),
        (
            &["--osd", "--importance", "task", "--rpp", "4..1"],
            "MIN is above MAX",
        ),
        (
            &[
                "--osd",
                "--importance",
                "task",
                "--rpp",
                "1..4",
                "--combined",
                "TTMRSGD",
            ],
            "has no { }",
        ),
    ];
    for (i, (extra, needle)) in cases.iter().enumerate() {
        let out = tmp(&format!("bad-{i}"));
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        args.extend(["--out", s(&out)]);
        let (code, _, stderr) = crex(&args);
        assert_eq!(code, 2, "{extra:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{extra:?}: `{stderr}` lacks `{needle}`"
        );
        assert!(!out.exists(), "{extra:?}: wrote {}", out.display());
    }
}
