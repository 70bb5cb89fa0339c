//! `crex render --time-budget` as a user runs it: a budgeted render with its summary and
//! progressive images, and every bad budget or policy refused with exit code 2 before
//! rendering, nothing written.

use std::path::PathBuf;

mod common;

use common::{crex, stderr};

fn folder(name: &str) -> PathBuf {
    let dir = common::tmp("time-budget", name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn files(dir: &PathBuf) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_budgeted_render_writes_its_rounds_and_says_what_it_did() {
    let dir = folder("rounds");
    let rounds = dir.join("rounds");
    std::fs::create_dir_all(&rounds).unwrap();
    let out = dir.join("out.png");
    let o = crex(&[
        "render",
        "--scene",
        "cbox-spheres",
        "--size",
        "24x16",
        "--crex",
        "MT{TRSGD}3",
        "--importance",
        "saliency",
        "--time-budget",
        "30",
        "--policy",
        "components",
        "--policy-rpp",
        "2",
        "--threads",
        "2",
        "--aov",
        "components",
        "--progressive",
        rounds.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("policy components (2 rays per pixel)"), "{e}");
    assert!(e.contains("complete"), "a generous budget finishes: {e}");
    assert!(e.contains("items received by share of pixels"), "{e}");
    assert!(e.contains("rays per pixel reached 2 to 2"), "{e}");
    assert!(out.exists() && dir.join("out.components.png").exists());
    let written = files(&rounds);
    assert!(
        written.len() >= 2
            && written
                .iter()
                .all(|f| f.starts_with("round-") && f.ends_with(".png")),
        "{written:?}"
    );
    assert_eq!(written[0], "round-000.png");
}

#[test]
fn bad_budgets_and_policies_exit_2_with_nothing_written() {
    let dir = folder("bad");
    let out = dir.join("never.exr");
    let o = out.to_str().unwrap();
    let missing = dir.join("no-such-folder");
    let base = [
        "render",
        "--scene",
        "cbox-spheres",
        "--size",
        "24x16",
        "--crex",
        "MT{TRSGD}3",
    ];
    for (extra, says) in [
        (vec!["--time-budget", "0"], "above 0"),
        (vec!["--time-budget", "-1"], "above 0"),
        (vec!["--time-budget", "NaN"], "above 0"),
        (vec!["--time-budget", "inf"], "above 0"),
        (
            vec!["--time-budget", "1", "--policy", "pixels"],
            "the policies are",
        ),
        (
            vec!["--time-budget", "1", "--policy-rpp", "0"],
            "must be 1 to",
        ),
        (
            vec!["--time-budget", "1", "--spp", "4"],
            "cannot be used with",
        ),
        (
            vec!["--time-budget", "1", "--rpp", "1..4"],
            "cannot be used with",
        ),
        // The scheduler's cost model has no term for the cache's record pass.
        (
            vec!["--time-budget", "1", "--irradiance-cache"],
            "cannot be used with",
        ),
        (vec!["--policy", "rays"], "--time-budget"),
        (vec!["--time-budget", "0.000001"], "smallest"),
        (
            vec![
                "--time-budget",
                "5",
                "--progressive",
                missing.to_str().unwrap(),
            ],
            "not an existing folder",
        ),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(&extra);
        args.extend(["-o", o]);
        let r = crex(&args);
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains(says), "{extra:?}: {e}");
        assert!(files(&dir).is_empty(), "{extra:?} wrote {:?}", files(&dir));
    }
    // The component policy needs a `{ }` group to raise.
    let r = crex(&[
        "render",
        "--scene",
        "cbox-spheres",
        "--size",
        "24x16",
        "--crex",
        "MT(TRSGD)3",
        "--time-budget",
        "5",
        "--policy",
        "components",
        "-o",
        o,
    ]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("no `{ }` group"), "{}", stderr(&r));
    assert!(files(&dir).is_empty());
}

#[test]
fn an_osd_render_under_a_budget_ends_on_time_with_its_distractors_ahead() {
    let dir = folder("osd");
    let out = dir.join("out.exr");
    let seconds = 0.8;
    let started = std::time::Instant::now();
    let o = crex(&[
        "render",
        "--scene",
        "corridor",
        "--size",
        "64x48",
        "--osd",
        "--osd-rpp",
        "1048576",
        "--time-budget",
        "0.8",
        "--threads",
        "2",
        "--aov",
        "qbuffer,osd",
        "-o",
        out.to_str().unwrap(),
    ]);
    let elapsed = started.elapsed().as_secs_f64();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    // The whole command, process start and scene loading included; a loaded machine can
    // stretch the last piece, never by a whole budget's worth.
    assert!(elapsed < seconds * 1.25, "{elapsed:.3} s for {seconds} s");
    assert!(e.contains("time budget ended before every pixel"), "{e}");
    assert!(e.contains("on-screen distractors within 0.8 s"), "{e}");
    // The q-buffer layer: OSD pixels have more rays than any other pixel.
    let q = crex_runtime::aov::read_exr_channel(&out, "qbuffer.Y").unwrap();
    let osd = crex_runtime::aov::read_exr_channel(&out, "osd.Y").unwrap();
    // OSD pixels found late (at a sign's edge, by a neighbour's rays) start their climb
    // late, so compare the groups, not every pixel.
    let mean = |osd_pixel: bool| {
        let v: Vec<f32> = q
            .iter()
            .zip(&osd)
            .filter(|(_, d)| (**d > 0.0) == osd_pixel)
            .map(|(q, _)| *q)
            .collect();
        assert!(!v.is_empty(), "no pixel with osd = {osd_pixel}");
        v.iter().sum::<f32>() / v.len() as f32
    };
    let (on, off) = (mean(true), mean(false));
    assert!(on > 8.0 && on > 2.0 * off, "OSD pixels {on}, others {off}");
    assert!(q.iter().all(|&c| (1.0..1048576.0).contains(&c)));
}

#[test]
fn an_osd_budget_refuses_policies_and_a_budget_below_its_base_pass() {
    let dir = folder("osd-bad");
    let out = dir.join("never.png");
    for (extra, says) in [
        (vec!["--policy", "rays"], "cannot be used with"),
        (vec!["--policy-rpp", "4"], "cannot be used with"),
        (vec!["--time-budget", "0.000001"], "smallest"),
        (vec!["--time-budget", "-2"], "above 0"),
    ] {
        let mut args = vec!["render", "--scene", "corridor", "--size", "32x24", "--osd"];
        if !extra.contains(&"--time-budget") {
            args.extend(["--time-budget", "1"]);
        }
        args.extend(&extra);
        args.extend(["-o", out.to_str().unwrap()]);
        let r = crex(&args);
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains(says), "{extra:?}: {e}");
        assert!(files(&dir).is_empty(), "{extra:?} wrote {:?}", files(&dir));
    }
}
