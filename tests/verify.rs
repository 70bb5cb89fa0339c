//! The verifier: coverage and equivalence, the differential test of the
//! three machines, the fuzz regressions, the dry run, `fmt --simplify`, and
//! the command line.

use crex::machine::Graph;
use crex::plan::Ratio;
use crex::verify::{self, Verdict, dry_run};
use proptest::prelude::*;

#[path = "gen_crex.rs"]
mod gen_crex;

use crex_tests::PAPER;

fn checked(src: &str) -> crex::Checked {
    crex::check_str(src).unwrap_or_else(|e| panic!("`{src}`: {e:?}"))
}

fn cli(args: &[&str]) -> (u8, String, String) {
    let mut argv = vec!["crex".into()];
    argv.extend(args.iter().map(std::ffi::OsString::from));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = crex_cli::run(argv, &mut std::io::empty(), &mut out, &mut err);
    (
        code,
        String::from_utf8(out).unwrap(),
        String::from_utf8(err).unwrap(),
    )
}

fn coverage_text(src: &str, importance: &str) -> String {
    let (code, out, err) = cli(&["coverage", src, "--importance", importance]);
    assert_eq!(code, 0, "{err}");
    out
}

#[test]
fn paper_examples_coverage() {
    for (i, src) in PAPER.iter().enumerate() {
        // Full importance, and the lowest band above 0 (only each group's first item).
        let text = format!(
            "{}\n{}",
            coverage_text(src, "1"),
            coverage_text(src, "0.01")
        );
        insta::assert_snapshot!(format!("paper_coverage_{i}"), text);
    }
}

#[test]
fn coverage_json_has_the_documented_shape() {
    let (code, out, _) = cli(&["coverage", "(DS)", "--depth", "2", "--format", "json"]);
    assert_eq!(code, 0);
    assert_eq!(
        out.trim(),
        r#"{"depth":2,"importance":1,"paths":["D","S","DS"]}"#
    );
    let (_, out, _) = cli(&[
        "coverage",
        "{DS}",
        "--importance",
        "0.5",
        "--format",
        "json",
    ]);
    assert_eq!(out.trim(), r#"{"depth":4,"importance":0.5,"paths":["D"]}"#);
}

#[test]
fn ttm_never_computes_a_path_containing_d() {
    let cov = verify::coverage(&checked("TTM"), &Graph::UNIVERSAL, 6, Ratio::ONE).unwrap();
    assert!(cov.paths.iter().all(|p| !p.to_string().contains('D')));
    assert!(cov.never.contains(&"no path containing D".to_string()));
}

#[test]
fn the_design_notes_equivalences() {
    let eq =
        |a: &str, b: &str| verify::equiv(&checked(a), &checked(b), &Graph::UNIVERSAL, 6).unwrap();
    for (a, b) in [
        ("D2", "DD"),
        ("(D)", "D"),
        ("<D>", "D"),
        ("<(DS)>", "(DS)"),
        ("<D>2", "DD"),
    ] {
        assert!(matches!(eq(a, b), Verdict::Equivalent { .. }), "{a} = {b}");
    }
    let Verdict::Different(w) = eq("<DS>", "(DS)") else {
        panic!("<DS> != (DS)")
    };
    assert_eq!(
        (w.path.to_string(), w.in_first, w.depth),
        ("DS".into(), false, 2)
    );
    assert!(matches!(eq("<DD>", "DD"), Verdict::Different(_)));
}

#[test]
fn equiv_checks_every_band_exactly() {
    // `{DS}` and `{D}{S}`: the `S` needs I > 1/2 in one and I > 0 in the other.
    let Verdict::Different(w) =
        verify::equiv(&checked("{DS}"), &checked("{D}{S}"), &Graph::UNIVERSAL, 2).unwrap()
    else {
        panic!("they differ in (0, 1/2]")
    };
    assert_eq!(w.path.to_string(), "S");
    assert_eq!(w.band.to_string(), "0 < I <= 1/2");
    // Thresholds 1/3 and 2/6 are the same point: no spurious band between.
    let plan = crex::plan::lower(&checked("{DSG}{DDDDDD}"));
    let cut: Vec<String> = plan.thresholds().iter().map(|t| t.to_string()).collect();
    assert_eq!(cut, ["0", "1/6", "1/3", "1/2", "2/3", "5/6"]);
    assert_eq!(verify::bands(&plan.thresholds()).len(), 7);
    let v = verify::equiv(&checked("{DSG}"), &checked("{DSG}D"), &Graph::UNIVERSAL, 3).unwrap();
    let Verdict::Different(w) = v else {
        panic!("the trailing D runs for I = 0 too")
    };
    assert_eq!(w.band.to_string(), "I = 0");
}

#[test]
fn equiv_under_a_scene_graph() {
    // Without dielectrics `TTM` and `M` execute the same paths, not universally.
    let scene = Graph::parse(">DM,D>DM,M>DM").unwrap();
    let (a, b) = (checked("TTM"), checked("M"));
    assert!(matches!(
        verify::equiv(&a, &b, &scene, 5).unwrap(),
        Verdict::Equivalent { .. }
    ));
    assert!(matches!(
        verify::equiv(&a, &b, &Graph::UNIVERSAL, 5).unwrap(),
        Verdict::Different(_)
    ));
}

#[test]
fn equiv_exit_codes_and_witness() {
    let (code, out, _) = cli(&["equiv", "(DS)", "<DS>"]);
    assert_eq!(code, 1);
    assert!(
        out.contains("`DS` is executed by `(DS)` and not by `<DS>` at depth 2"),
        "{out}"
    );
    assert_eq!(cli(&["equiv", "D2", "DD"]).0, 0);
    // One contract for every subcommand: an invalid expression is 1, a usage error 2.
    assert_eq!(cli(&["equiv", "D2", "D("]).0, 1);
    assert_eq!(cli(&["equiv", "{D*}", "D"]).0, 1);
    let (code, out, err) = cli(&["equiv", "D", "D", "--depth", "0"]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(!out.contains("1..=0"), "{out}");
}

#[test]
fn huge_multipliers_do_not_hang_any_command() {
    let huge = "((D4096)4096)4096";
    let start = std::time::Instant::now();
    assert_eq!(cli(&["plan", huge]).0, 0);
    assert_eq!(cli(&["coverage", huge, "--depth", "8"]).0, 0);
    assert_eq!(cli(&["equiv", huge, "D*"]).0, 0);
    assert_eq!(
        cli(&["dry-run", huge, "--depth", "8", "--pixels", "1000000"]).0,
        0
    );
    let deep = format!("{}D{}", "(".repeat(200), ")4096".repeat(200));
    assert_eq!(cli(&["coverage", &deep]).0, 0);
    assert!(start.elapsed().as_secs() < 60, "took {:?}", start.elapsed());
}

#[test]
fn a_limit_hit_is_said_clearly() {
    let (code, _, err) = cli(&["coverage", "(DGSTRM)*", "--depth", "12"]);
    assert_eq!(code, 1);
    assert!(err.contains("limit hit"), "{err}");
    let too_deep = (crex::machine::PathString::MAX_LEN + 1).to_string();
    let (code, _, err) = cli(&["coverage", "D", "--depth", &too_deep]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn invalid_expressions_exit_1_except_equiv() {
    for cmd in ["plan", "coverage", "dry-run"] {
        let (code, _, err) = cli(&[cmd, "{D*}"]);
        assert_eq!(code, 1, "{cmd}");
        assert!(err.contains("E0012"), "{err}");
    }
}

#[test]
fn plan_json_and_ast_dump() {
    let (code, out, _) = cli(&["plan", "<DS>", "--format", "json"]);
    assert_eq!(code, 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["plan"][1]["op"], "exec");
    assert_eq!(doc["plan"][1]["components"], "DS");
    assert_eq!(doc["passes"][0]["pass"], "batch-buffers");
    let (code, out, _) = cli(&["plan", "T{RS}2", "--dump", "ast"]);
    assert_eq!(code, 0);
    assert!(out.contains("{ } masked overlay ×2"), "{out}");
}

#[test]
fn dry_run_by_length_scales_each_lengths_children() {
    let plan = crex::plan::lower(&checked("(DS)"));
    let b = dry_run::Branching::parse("D=1,G=0,S=0.5,T=0,R=0,M=0").unwrap();
    let go = |survival: &[f64]| {
        dry_run::dry_run_by_length(
            &plan,
            &Graph::UNIVERSAL,
            2,
            b,
            survival,
            100,
            dry_run::Importance::Fixed(Ratio::ONE),
        )
        .unwrap()
    };
    // No factor is the plain dry run.
    let plain = dry_run::dry_run(
        &plan,
        &Graph::UNIVERSAL,
        2,
        b,
        100,
        dry_run::Importance::Fixed(Ratio::ONE),
    )
    .unwrap();
    assert_eq!(go(&[]), plain);
    // Camera rays spawn at full branching (100 D, 50 S), rays of length 1 at half: the
    // 100 D spawn 50 DD and 25 DS, the 50 S 25 SD and 12.5 SS.
    let r = go(&[1.0, 0.5]);
    assert_eq!(r.steps[0].stats.spawned, 150.0);
    assert_eq!(r.executed, 150.0 + 25.0);
    assert_eq!(r.dropped, 50.0 + 25.0 + 12.5);
}

#[test]
fn dry_run_with_transitions_spawns_by_the_kind_of_the_parent() {
    let plan = crex::plan::lower(&checked("(DS)"));
    let mut after = [[0.0; 6]; 6];
    // A D ray spawns one S, an S ray a quarter D; the camera only D.
    after[0][2] = 1.0;
    after[2][0] = 0.25;
    let t = dry_run::Transitions {
        camera: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        after,
    };
    let r = dry_run::dry_run_with(
        &plan,
        &Graph::UNIVERSAL,
        3,
        &t,
        &[],
        100,
        dry_run::Importance::Fixed(Ratio::ONE),
    )
    .unwrap();
    // The D step runs the camera's 100 D, which spawn 100 DS; the S step runs those, which
    // spawn 25 DSD, pending when the plan ends.
    assert_eq!(r.executed, 200.0);
    assert_eq!(r.dropped, 25.0);
    // Equal rows are the plain dry run.
    let b = dry_run::Branching::parse("D=1,G=0,S=0.5,T=0,R=0,M=0").unwrap();
    let plain = dry_run::dry_run(
        &plan,
        &Graph::UNIVERSAL,
        3,
        b,
        100,
        dry_run::Importance::Fixed(Ratio::ONE),
    )
    .unwrap();
    let same = dry_run::dry_run_with(
        &plan,
        &Graph::UNIVERSAL,
        3,
        &dry_run::Transitions::from(b),
        &[],
        100,
        dry_run::Importance::Fixed(Ratio::ONE),
    )
    .unwrap();
    assert_eq!(same, plain);
}

#[test]
fn dry_run_counts_expected_rays() {
    let plan = crex::plan::lower(&checked("(DS)"));
    let b = dry_run::Branching::parse("D=1,G=0,S=0.5,T=0,R=0,M=0").unwrap();
    let r = dry_run::dry_run(
        &plan,
        &Graph::UNIVERSAL,
        2,
        b,
        100,
        dry_run::Importance::Fixed(Ratio::ONE),
    )
    .unwrap();
    // Base: 100 D and 50 S rays. `exec D` runs the 100 D, spawning 100 DD
    // and 50 DS; `exec S` runs the 50 S and the 50 DS (DS is at the depth,
    // so it spawns nothing; S spawns 50 SD and 25 SS).
    assert_eq!(r.steps[0].stats.spawned, 150.0);
    assert_eq!(r.steps[2].stats.executed, 100.0);
    assert_eq!(r.steps[3].stats.executed, 100.0);
    assert_eq!(r.executed, 200.0);
    // Dropped at the end: 100 DD, 50 SD, 25 SS.
    assert_eq!(r.dropped, 175.0);
    let (code, out, _) = cli(&[
        "dry-run",
        "TT{TTMRSGD}2",
        "--format",
        "json",
        "--importance",
        "uniform",
    ]);
    assert_eq!(code, 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(doc["steps"].as_array().unwrap().len() > 5);
}

#[test]
fn simplify_finds_shorter_equivalents() {
    for (src, want) in [
        ("(D)", "D"),
        ("<D>", "D"),
        ("D1", "D"),
        ("(DS)", "DS"),
        ("((DS))2", "(DS)2"),
        ("DDD", "D3"),
        ("<D3S>", "<DS>"),
        ("(D)(D)", "DD"),
        ("T{RSGM}", "T{RSGM}"),
        ("{DD}", "{DD}"),
        // In `< >` a `( )` keeps its chain: `(D3)` bounces three times, `D3` once.
        ("<(DDD)D>", "<(D3)D>"),
        ("G(<(DDD)D>DDD)DD", "G<(D3)D>D5"),
    ] {
        let (code, out, err) = cli(&["fmt", "--simplify", src]);
        assert_eq!((code, out.trim()), (0, want), "{src}: {err}");
        let v = verify::equiv(&checked(src), &checked(want), &Graph::UNIVERSAL, 7).unwrap();
        assert!(
            matches!(v, Verdict::Equivalent { .. }),
            "{src} vs {want} at depth 7"
        );
    }
}

#[test]
fn fuzz_regressions_replay() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions/semantics");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for entry in entries {
        let path = entry.unwrap().path();
        let case = gen_crex::case(&std::fs::read(&path).unwrap());
        let c = checked(&case.src);
        if let Err(e) = verify::agree(&c, &case.graph, case.depth) {
            panic!("{}: {e}", path.display());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Reference machine = interpreter on the lowered plan = interpreter on
    /// the optimised plan, in every band, at depths 0..=4, under random graphs.
    #[test]
    fn the_three_machines_agree(data in proptest::collection::vec(any::<u8>(), 0..64)) {
        let case = gen_crex::case(&data);
        let c = crex::check_str(&case.src).unwrap();
        let r = verify::agree(&c, &case.graph, case.depth.max(3));
        prop_assert!(r.is_ok(), "{} (graph {})", r.unwrap_err(), case.graph);
    }

    /// An expression is equivalent to itself and to its simplification.
    #[test]
    fn simplify_keeps_the_language(data in proptest::collection::vec(any::<u8>(), 0..24)) {
        let case = gen_crex::case(&data);
        let c = crex::check_str(&case.src).unwrap();
        let s = verify::simplify::simplify(&c, crex::Limits::default()).unwrap();
        prop_assert!(s.canonical().len() <= c.canonical().len());
        let v = verify::equiv(&c, &s, &Graph::UNIVERSAL, 7).unwrap();
        prop_assert!(matches!(v, Verdict::Equivalent { .. }), "`{}` → `{}`", c.canonical(), s.canonical());
    }
}
