//! `crex bench` driven in-process through `crex_cli::run`: the files it writes, the properties
//! of its numbers (error falls with spp, ꟻLIP in [0, 1], masks split), the reference cache,
//! peer rows, time budgets, stress mode, and bad input refused before anything is written.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

struct Out {
    code: u8,
    stdout: String,
    stderr: String,
}

fn crex(args: &[&str]) -> Out {
    let mut argv: Vec<OsString> = vec!["crex".into()];
    argv.extend(args.iter().map(OsString::from));
    let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
    let code = crex_cli::run(argv, &mut std::io::empty(), &mut stdout, &mut stderr);
    Out {
        code,
        stdout: String::from_utf8_lossy(&stdout).into_owned(),
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
    }
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crex-bench-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The CSV as a header and rows of cells (no field here contains a comma).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("results.csv written");
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    &row[i]
}

fn num(header: &[String], row: &[String], name: &str) -> f64 {
    cell(header, row, name)
        .parse()
        .unwrap_or_else(|_| panic!("{name} = `{}`", cell(header, row, name)))
}

#[test]
fn two_crexes_on_cbox_give_falling_error_valid_flip_and_a_readable_plot() {
    let out = tmp("two");
    let o = crex(&[
        "bench",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--crex",
        "TT{TTMRSGD}2",
        "--spp-list",
        "1,4,16",
        "--size",
        "32x32",
        "--repeat",
        "2",
        "--target-rmse",
        "0.2",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("results.csv"));
    for col in [
        "crex",
        "spp",
        "seconds",
        "cpu_seconds",
        "rmse",
        "relmse",
        "flip",
        "corrected_mse",
        "speedup",
    ] {
        assert!(header.iter().any(|h| h == col), "missing {col}: {header:?}");
    }
    assert!(
        !header.iter().any(|h| h.ends_with("_attended")),
        "no mask, no masked columns"
    );
    assert_eq!(rows.len(), 6);
    let full: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| cell(&header, r, "crex") == "(DGSTRM)*")
        .collect();
    let rmse: Vec<f64> = full.iter().map(|r| num(&header, r, "rmse")).collect();
    assert!(rmse[0] > rmse[1] && rmse[1] > rmse[2], "{rmse:?}");
    let relmse: Vec<f64> = full.iter().map(|r| num(&header, r, "relmse")).collect();
    assert!(relmse[0] > relmse[2], "{relmse:?}");
    for r in &rows {
        let flip = num(&header, r, "flip");
        assert!((0.0..=1.0).contains(&flip), "{flip}");
        assert!(num(&header, r, "seconds") > 0.0 && num(&header, r, "cpu_seconds") >= 0.0);
        // The reference's noise is positive (tiny here), so the corrected MSE is at most the MSE.
        assert!(num(&header, r, "corrected_mse") <= num(&header, r, "mse"));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 6);
    let reference = &json["references"][0];
    assert_eq!(reference["kind"], "shipped");
    assert_eq!(reference["downsampled_from"], serde_json::json!([256, 256]));
    assert!(reference["noise_mse"].as_f64().unwrap() > 0.0);
    // The image's 32 pixels fill a 0.5 m screen seen from 0.6 m (the default viewing).
    let ppd = 32.0 / (2.0 * (0.5f64 / 1.2).atan()).to_degrees();
    let got = json["flip"]["pixels_per_degree"].as_f64().unwrap();
    assert!((got - ppd).abs() < 1e-5, "{got} ppd, not {ppd}");
    assert!(
        json["target_rmse"]["times"][0]["seconds"]
            .as_f64()
            .is_some(),
        "{}",
        json["target_rmse"]
    );
    assert!(o.stderr.contains("noise floor"), "{}", o.stderr);
    assert!(
        o.stdout.contains("TT{TTMRSGD}2") && o.stdout.contains("time to RMSE"),
        "{}",
        o.stdout
    );

    let svg = std::fs::read_to_string(out.join("error_vs_time.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for text in ["(DGSTRM)*", "TT{TTMRSGD}2", "wall-clock time (s)", "RMSE"] {
        assert!(svg.contains(text), "SVG lacks `{text}`");
    }
    let png = image::open(out.join("error_vs_time.png")).expect("a valid PNG");
    assert_eq!((png.width(), png.height()), (900, 600));
    // Text was rasterised: the plot is not just lines on white.
    let dark = png
        .to_rgb8()
        .pixels()
        .filter(|p| p.0.iter().all(|&c| c < 80))
        .count();
    assert!(dark > 1000, "{dark} dark pixels");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn an_importance_map_splits_the_errors() {
    let out = tmp("masked");
    let map = tmp("half.png");
    // Left half attended, right half not.
    let img = image::GrayImage::from_fn(32, 32, |x, _| image::Luma([if x < 16 { 255 } else { 0 }]));
    img.save(&map).unwrap();
    let table = out.join("docs").join("selective.md");
    let o = crex(&[
        "bench",
        "--scene",
        "cbox-spheres",
        "--gold",
        "(DGSTRM)*",
        "--crex",
        "TT{TTMRSGD}2",
        "--importance",
        &format!("file:{}", s(&map)),
        "--spp-list",
        "2,8",
        "--size",
        "32x32",
        "--repeat",
        "1",
        "--table",
        s(&table),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 4);
    for r in &rows {
        for region in ["attended", "elsewhere"] {
            for m in ["rmse", "relmse", "flip"] {
                let v = num(&header, r, &format!("{m}_{region}"));
                assert!(v.is_finite() && v >= 0.0);
            }
        }
        // Overall MSE is the pixel-weighted mean of the two halves.
        let (a, e) = (
            num(&header, r, "mse_attended"),
            num(&header, r, "mse_elsewhere"),
        );
        assert!((num(&header, r, "mse") - 0.5 * (a + e)).abs() < 1e-6 * (1.0 + a + e));
    }
    assert_eq!(cell(&header, &rows[0], "role"), "gold");
    assert_eq!(num(&header, &rows[0], "speedup"), 1.0);
    let md = std::fs::read_to_string(&table).expect("table written");
    for text in [
        "| scene | crex |",
        "RMSE attended",
        "ꟻLIP elsewhere",
        "(gold)",
        "crex bench",
        "Machine:",
        "`TT{TTMRSGD}2`",
    ] {
        assert!(md.contains(text), "table lacks `{text}`:\n{md}");
    }
}

#[test]
fn our_own_reference_is_cached() {
    let out = tmp("cached");
    let args = [
        "bench",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--spp-list",
        "1,4",
        "--size",
        "16x16",
        "--repeat",
        "1",
        "--reference-spp",
        "32",
        "--out",
        s(&out),
    ];
    let first = crex(&args);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.join("results.json")).unwrap()).unwrap()
    };
    let j1 = json(&out);
    assert_eq!(j1["references"][0]["cached"], false);
    assert!(j1["references"][0]["noise_mse"].as_f64().unwrap() > 0.0);
    let cached: Vec<PathBuf> = std::fs::read_dir(out.join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(cached.len(), 2, "{cached:?}");
    let mtimes: Vec<_> = cached
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().modified().unwrap())
        .collect();
    let second = crex(&args);
    assert_eq!(second.code, 0, "{}", second.stderr);
    assert_eq!(json(&out)["references"][0]["cached"], true);
    assert!(second.stderr.contains("(cached)"), "{}", second.stderr);
    let again: Vec<_> = cached
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().modified().unwrap())
        .collect();
    assert_eq!(mtimes, again, "the cache was rewritten");
    // Another seed is another reference.
    let mut other = args.to_vec();
    other.extend(["--seed", "5"]);
    assert_eq!(crex(&other).code, 0);
    assert_eq!(std::fs::read_dir(out.join("cache")).unwrap().count(), 4);
}

#[test]
fn peer_images_join_the_table() {
    let out = tmp("peer");
    let peer = tmp("peer-dir");
    std::fs::create_dir_all(&peer).unwrap();
    for spp in [2, 8] {
        let img = peer.join(format!("fake_spp{spp}.exr"));
        let o = crex(&[
            "render",
            "--scene",
            "cbox",
            "--size",
            "16x16",
            "--spp",
            &spp.to_string(),
            "--seed",
            "42",
            "--quiet",
            "-o",
            s(&img),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
    }
    std::fs::write(
        peer.join("fake.json"),
        r#"{"results": [{"spp": 2, "seconds": 0.5, "cpu_seconds": 0.9},
                        {"spp": 8, "seconds": 2.0, "cpu_seconds": 3.5}], "repeat": 3}"#,
    )
    .unwrap();
    let o = crex(&[
        "bench",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--spp-list",
        "2,8",
        "--size",
        "16x16",
        "--repeat",
        "1",
        "--peer",
        &format!("fake={}", s(&peer)),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("results.csv"));
    let peer_rows: Vec<_> = rows
        .iter()
        .filter(|r| cell(&header, r, "crex") == "fake")
        .collect();
    assert_eq!(peer_rows.len(), 2);
    assert_eq!(cell(&header, peer_rows[1], "role"), "peer");
    assert_eq!(num(&header, peer_rows[1], "seconds"), 2.0);
    assert_eq!(num(&header, peer_rows[1], "cpu_seconds"), 3.5);
    assert!(num(&header, peer_rows[0], "rmse") > num(&header, peer_rows[1], "rmse"));
    assert!(o.stdout.contains("fake"));
    assert!(
        std::fs::read_to_string(out.join("error_vs_time.svg"))
            .unwrap()
            .contains("fake")
    );
}

#[test]
fn time_budgets_report_the_samples_reached() {
    let out = tmp("budget");
    let o = crex(&[
        "bench",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--time-list",
        "0.2,0.5",
        "--size",
        "16x16",
        "--repeat",
        "1",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 2);
    let spp: Vec<f64> = rows.iter().map(|r| num(&header, r, "spp")).collect();
    assert!(spp[0] >= 1.0 && spp[1] >= spp[0], "{spp:?}");
    assert_eq!(num(&header, &rows[1], "budget_seconds"), 0.5);
    assert_eq!(cell(&header, &rows[1], "speedup"), "");
    // A budget no base pass fits is refused with the smallest one, not overrun.
    let small = tmp("budget-small");
    let o = crex(&[
        "bench",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--time-list",
        "0.000001",
        "--size",
        "16x16",
        "--repeat",
        "1",
        "--out",
        s(&small),
    ]);
    assert_ne!(o.code, 0);
    assert!(
        o.stderr.contains("cannot hold one base pass"),
        "{}",
        o.stderr
    );
    assert!(!small.join("results.csv").exists());
}

#[test]
fn stress_mode_reports_non_finite_values_fireflies_and_energy() {
    let out = tmp("stress");
    let o = crex(&[
        "bench",
        "--stress",
        "--scene",
        "cbox",
        "--crex",
        "(DGSTRM)*",
        "--spp-list",
        "4",
        "--size",
        "16x16",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("stress.csv"));
    let variants: Vec<&str> = rows.iter().map(|r| cell(&header, r, "variant")).collect();
    assert_eq!(
        variants,
        [
            "unscaled",
            "scale-1e-4",
            "scale-1e4",
            "tiny-emitter",
            "grazing-light"
        ]
    );
    for r in &rows {
        for c in ["nan", "inf", "fireflies"] {
            cell(&header, r, c).parse::<usize>().unwrap();
        }
        assert!(num(&header, r, "mean").is_finite());
    }
    assert_eq!(num(&header, &rows[0], "energy_ratio"), 1.0);
    // Scale-free: the 1e4 box renders the same light.
    assert!((num(&header, &rows[2], "energy_ratio") - 1.0).abs() < 0.1);
    assert!(out.join("stress.json").exists());
}

#[test]
fn bad_input_is_refused_before_anything_is_written() {
    let small_ref = tmp("small-ref.exr");
    let o = crex(&[
        "render",
        "--scene",
        "cbox",
        "--size",
        "8x8",
        "--spp",
        "1",
        "--quiet",
        "-o",
        s(&small_ref),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let luminance = tmp("luminance.exr");
    {
        use exr::prelude::*;
        let channels = SpecificChannels::build()
            .with_channel("Y")
            .with_pixel_fn(|_: Vec2<usize>| (0.5f32,));
        Image::from_channels((16, 16), channels)
            .write()
            .to_file(&luminance)
            .unwrap();
    }
    let file = tmp("a-file");
    std::fs::write(&file, b"x").unwrap();
    let bad_peer = tmp("bad-peer");
    std::fs::create_dir_all(&bad_peer).unwrap();
    std::fs::write(
        bad_peer.join("p.json"),
        r#"{"results": [{"spp": 1, "seconds": 1, "cpu_seconds": 1}]}"#,
    )
    .unwrap();
    std::fs::copy(&small_ref, bad_peer.join("p_spp1.exr")).unwrap();
    let out = tmp("never");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--reference".into(), s(&small_ref).into()],
            "8x8 but the render is 16x16",
        ),
        (
            vec!["--reference".into(), s(&luminance).into()],
            "has channels [Y]",
        ),
        (
            vec!["--reference".into(), "/no/such.exr".into()],
            "/no/such.exr",
        ),
        (vec!["--size".into(), "15x15".into()], "divides"),
        (
            vec!["--spp-list".into(), "1,0,4".into()],
            "`0` is not a sample count",
        ),
        (vec!["--spp-list".into(), "1,x".into()], "`x` is not"),
        (vec!["--spp-list".into(), "".into()], "empty list"),
        (vec!["--time-list".into(), "0".into()], "--time-list"),
        (vec!["--time-list".into(), "-1".into()], "--time-list"),
        (vec!["--time-list".into(), "NaN".into()], "--time-list"),
        (
            vec![
                "--spp-list".into(),
                "1".into(),
                "--time-list".into(),
                "1".into(),
            ],
            "cannot be used with",
        ),
        (vec!["--repeat".into(), "0".into()], "--repeat 0"),
        (vec!["--crex".into(), "{D*}".into()], "E0012"),
        (
            vec!["--reference-spp".into(), "1".into()],
            "--reference-spp 1",
        ),
        (
            vec!["--importance".into(), "nonsense".into()],
            "--importance",
        ),
        (
            vec!["--peer".into(), format!("p={}", s(&bad_peer))],
            "--peer p",
        ),
        (vec!["--peer".into(), "no-equals".into()], "NAME=DIR"),
        (
            vec!["--scene".into(), "no-such-scene".into()],
            "no-such-scene",
        ),
    ];
    for (extra, needle) in cases {
        let mut args: Vec<String> = ["bench", "--crex", "(DGSTRM)*", "--out"]
            .iter()
            .map(|a| a.to_string())
            .collect();
        args.push(s(&out).into());
        if !extra.contains(&"--size".to_string()) {
            args.extend(["--size".into(), "16x16".into()]);
        }
        args.extend(extra.clone());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = crex(&argv);
        // The one exit-code contract: an invalid crex is 1, every other refusal here 2.
        let code = if needle == "E0012" { 1 } else { 2 };
        assert_eq!(r.code, code, "{extra:?}: {}", r.stderr);
        assert!(
            r.stderr.contains(needle),
            "{extra:?}: `{}` lacks `{needle}`",
            r.stderr
        );
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    // An --out that cannot be written: under a regular file.
    let under_file = file.join("out");
    let r = crex(&[
        "bench",
        "--crex",
        "(DGSTRM)*",
        "--size",
        "16x16",
        "--out",
        s(&under_file),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("cannot be written"), "{}", r.stderr);
    let r = crex(&[
        "bench",
        "--crex",
        "(DGSTRM)*",
        "--size",
        "16x16",
        "--out",
        s(&file),
    ]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("is not a folder"), "{}", r.stderr);
}

#[test]
fn selective_rows_report_the_map_time_they_include() {
    let out = tmp("map-time");
    let table = out.join("table.md");
    let o = crex(&[
        "bench",
        "--scene",
        "cbox",
        "--gold",
        "TT(TTMRSGD)2",
        "--crex",
        "TT{TTMRSGD}2",
        "--importance",
        "saliency",
        "--spp-list",
        "1,2",
        "--size",
        "16x16",
        "--repeat",
        "2",
        "--table",
        s(&table),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let (header, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(rows.len(), 4);
    let md = std::fs::read_to_string(&table).unwrap();
    assert!(md.contains("| time (s) | map (s) |"), "{md}");
    for r in &rows {
        let (seconds, map) = (num(&header, r, "seconds"), num(&header, r, "map_seconds"));
        match cell(&header, r, "role") {
            "gold" => assert_eq!(map, 0.0, "gold reads no map"),
            _ => assert!(map > 0.0 && seconds > map, "{seconds} s, map {map} s"),
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(json["rows"][2]["map_seconds"].as_f64().unwrap() > 0.0);
    assert!(o.stdout.contains("map s"), "{}", o.stdout);
}

#[test]
fn the_results_record_the_command_line_as_given() {
    let out = tmp("command");
    let table = out.join("table.md");
    let args = [
        "bench",
        "--crex",
        "(DGSTRM)*",
        "--spp-list",
        "1",
        "--size",
        "16x16",
        "--threads",
        "1",
        "--max-depth",
        "4",
        "--quiet",
        "--repeat",
        "1",
        "--table",
        s(&table),
        "--out",
        s(&out),
    ];
    let o = crex(&args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let quoted: Vec<String> = std::iter::once("crex")
        .chain(args)
        .map(|a| {
            if a.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./=,:".contains(c))
            {
                a.to_string()
            } else {
                format!("'{a}'")
            }
        })
        .collect();
    let command = quoted.join(" ");
    assert!(command.contains("--threads 1 --max-depth 4 --quiet"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["command"], command.as_str());
    let md = std::fs::read_to_string(&table).unwrap();
    assert!(md.contains(&format!("```sh\n{command}\n```")), "{md}");
}
