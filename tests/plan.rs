//! Plans: snapshots of the paper's examples, the printed bound, and the
//! optimisation passes, each checked by the verifier.

use crex::machine::{Budget, Graph, PathBackend, run};
use crex::plan::{Op, Pass, lower, optimize};
use crex::verify::{self, bands};
use proptest::prelude::*;

#[path = "gen_crex.rs"]
mod gen_crex;

use crex_tests::PAPER;

/// What `crex plan` shows: the optimised plan, its bound, each pass.
fn describe(src: &str, graph: &Graph) -> String {
    let checked = crex::check_str(src).unwrap();
    let optimised = verify::optimize(&checked, graph, 4).unwrap();
    let mut out = format!("{src}\n{}", optimised.plan);
    out.push_str(&format!("bound at depth 4: {}\n", optimised.plan.bound(4)));
    for r in &optimised.reports {
        for removal in &r.removed {
            out.push_str(&format!(
                "{}: @{} {}\n",
                r.pass.name(),
                removal.span,
                removal.what
            ));
        }
    }
    out
}

#[test]
fn paper_examples_plans() {
    for (i, src) in PAPER.iter().enumerate() {
        insta::assert_snapshot!(format!("paper_plan_{i}"), describe(src, &Graph::UNIVERSAL));
    }
}

#[test]
fn paper_examples_plans_for_a_scene_without_diffuse_or_glossy() {
    // Glass and mirrors only: D and G are never produced.
    let scene = Graph::parse(">TRM,T>TRM,R>TRM,M>TRM").unwrap();
    for (i, src) in PAPER.iter().enumerate() {
        insta::assert_snapshot!(format!("paper_plan_glass_{i}"), describe(src, &scene));
    }
}

#[test]
fn lowering_never_unrolls() {
    let checked = crex::check_str("((D4096)4096)4096").unwrap();
    let plan = lower(&checked);
    // base, 3 × (repeat, end), 2 × (open, close), exec, drop.
    assert_eq!(plan.instrs().len(), 13, "{plan}");
    assert!(plan.bound(6) < 1_000);
}

#[test]
fn the_importance_map_comes_once_at_the_first_brace() {
    let plan = lower(&crex::check_str("D{G}S{R}").unwrap());
    let at: Vec<usize> = plan
        .instrs()
        .iter()
        .enumerate()
        .filter(|(_, i)| i.op == Op::ImportanceMap)
        .map(|(pc, _)| pc)
        .collect();
    assert_eq!(at, [2], "{plan}");
}

#[test]
fn batching_turns_a_buffer_into_one_step() {
    let plan = lower(&crex::check_str("<DSD>").unwrap());
    let (opt, reports) = optimize(&plan, &Graph::UNIVERSAL);
    assert_eq!(opt.instrs().len(), 3, "{opt}");
    assert_eq!(opt.instrs()[1].op.to_string(), "exec DS");
    assert_eq!(reports[0].pass, Pass::BatchBuffers);
    assert_eq!(reports[0].removed.len(), 1);
}

#[test]
fn steps_the_graph_cannot_produce_are_removed() {
    let scene = Graph::parse(">D,D>D").unwrap();
    let plan = lower(&crex::check_str("TTM(D)*").unwrap());
    let (opt, _) = optimize(&plan, &scene);
    assert!(
        opt.instrs().iter().all(|i| !i.op.to_string().contains('T')),
        "{opt}"
    );
    assert_eq!(opt.components().to_string(), "D");
}

#[test]
fn a_star_that_cannot_feed_itself_collapses() {
    for (src, graph) in [
        ("<D*>", Graph::UNIVERSAL),
        ("D*", Graph::parse(">D,D>S").unwrap()),
    ] {
        let plan = lower(&crex::check_str(src).unwrap());
        let (opt, _) = optimize(&plan, &graph);
        assert!(
            opt.instrs()
                .iter()
                .all(|i| !matches!(i.op, Op::Repeat { .. })),
            "{src}: {opt}"
        );
    }
    // Under the universal graph `D*` feeds itself and stays a loop.
    let plan = lower(&crex::check_str("D*").unwrap());
    assert_eq!(optimize(&plan, &Graph::UNIVERSAL).0, plan);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Every plan, lowered or optimised, terminates within its printed bound,
    /// in every band, at every depth up to 4.
    #[test]
    fn every_plan_terminates_within_its_bound(data in proptest::collection::vec(any::<u8>(), 0..48)) {
        let case = gen_crex::case(&data);
        let checked = crex::check_str(&case.src).unwrap();
        let lowered = lower(&checked);
        let optimised = optimize(&lowered, &case.graph).0;
        for plan in [&lowered, &optimised] {
            prop_assert!(plan.well_formed());
            for depth in 0..=4 {
                for band in bands(&lowered.thresholds()) {
                    let mut b = PathBackend::new(case.graph, depth, band.representative());
                    let r = run(plan, &mut b, Budget::default()).unwrap();
                    prop_assert!(u128::from(r.steps) <= plan.bound(depth),
                        "`{}` depth {depth}: {} steps > bound {}", case.src, r.steps, plan.bound(depth));
                }
            }
        }
    }

    /// The verifier's check of each pass, pass by pass, under random graphs.
    #[test]
    fn every_pass_keeps_the_language(data in proptest::collection::vec(any::<u8>(), 0..48)) {
        let case = gen_crex::case(&data);
        let checked = crex::check_str(&case.src).unwrap();
        let mut plan = lower(&checked);
        let thresholds = plan.thresholds();
        for pass in Pass::ALL {
            let (next, _) = pass.run(&plan, &case.graph);
            let checked = verify::check_pass(pass, &plan, &next, &thresholds, &case.graph, case.depth.max(3));
            prop_assert!(checked.is_ok(), "`{}`: {}", case.src, checked.unwrap_err());
            plan = next;
        }
    }
}
