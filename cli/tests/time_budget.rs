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
