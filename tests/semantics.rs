//! The worked examples of `spec/semantics.md`, run on all three machines.

use crex::machine::{Budget, Graph, PathBackend, PathString, reference, run};
use crex::plan::{Ratio, lower, optimize};

const SPEC: &str = include_str!("../spec/semantics.md");

struct Example {
    crex: String,
    graph: Graph,
    depth: u32,
    importance: Ratio,
    executed: Vec<String>,
}

fn examples() -> Vec<Example> {
    let mut out = Vec::new();
    let mut in_table = false;
    for line in SPEC.lines() {
        if line.starts_with("| crex | graph | depth | I | executed |") {
            in_table = true;
            continue;
        }
        if !line.starts_with('|') {
            in_table = false;
            continue;
        }
        if !in_table || line.starts_with("|---") {
            continue;
        }
        let cells: Vec<&str> = line
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().trim_matches('`'))
            .collect();
        assert_eq!(cells.len(), 5, "bad example row: {line}");
        out.push(Example {
            crex: cells[0].to_string(),
            graph: Graph::parse(cells[1]).expect("example graph"),
            depth: cells[2].parse().expect("example depth"),
            importance: Ratio::parse(cells[3]).expect("example importance"),
            executed: if cells[4] == "—" {
                Vec::new()
            } else {
                cells[4].split(' ').map(str::to_string).collect()
            },
        });
    }
    out
}

fn sorted(paths: impl IntoIterator<Item = String>) -> Vec<String> {
    let mut v: Vec<PathString> = paths
        .into_iter()
        .map(|p| PathString::parse(&p).expect("a path"))
        .collect();
    v.sort();
    v.iter().map(PathString::to_string).collect()
}

#[test]
fn spec_has_examples() {
    assert!(examples().len() >= 30, "the spec's tables were not found");
}

#[test]
fn reference_machine_runs_the_spec_examples() {
    for ex in examples() {
        let checked = crex::check_str(&ex.crex).expect("example is valid");
        let got = reference::executed(&checked, &ex.graph, ex.depth, ex.importance, 1_000_000);
        // The reference runs `x k` literally: 4096³ steps is beyond its budget.
        if ex.crex.contains("4096") {
            assert!(got.is_none());
            continue;
        }
        let got = got.expect("within the step budget");
        assert_eq!(
            sorted(got),
            ex.executed,
            "`{}` depth {} I {}",
            ex.crex,
            ex.depth,
            ex.importance
        );
    }
}

#[test]
fn interpreter_runs_the_spec_examples_lowered_and_optimised() {
    for ex in examples() {
        let checked = crex::check_str(&ex.crex).expect("example is valid");
        let lowered = lower(&checked);
        let optimised = optimize(&lowered, &ex.graph).0;
        for plan in [&lowered, &optimised] {
            let mut backend = PathBackend::new(ex.graph, ex.depth, ex.importance);
            let r = run(plan, &mut backend, Budget::default()).expect("within budget");
            assert!(u128::from(r.steps) <= plan.bound(ex.depth));
            let got = backend.executed().iter().map(PathString::to_string);
            assert_eq!(
                sorted(got),
                ex.executed,
                "`{}` depth {} I {}\n{plan}",
                ex.crex,
                ex.depth,
                ex.importance
            );
        }
    }
}

#[test]
fn a_step_never_takes_its_own_children() {
    // `D` at any depth executes only the length-1 ray: `D` is not `D*`.
    let checked = crex::check_str("D").unwrap();
    for depth in 1..=8 {
        let mut b = PathBackend::new(Graph::UNIVERSAL, depth, Ratio::ONE);
        run(&lower(&checked), &mut b, Budget::default()).unwrap();
        assert_eq!(b.executed(), [PathString::parse("D").unwrap()]);
    }
}

#[test]
fn huge_nested_counts_cost_a_few_runs() {
    let checked = crex::check_str("((D4096)4096)4096").unwrap();
    let plan = lower(&checked);
    let mut b = PathBackend::new(Graph::UNIVERSAL, 6, Ratio::ONE);
    let r = run(&plan, &mut b, Budget::default()).unwrap();
    assert_eq!(b.executed().len(), 6);
    assert!(r.steps < 200, "{} steps", r.steps);
    assert!(u128::from(r.steps) <= plan.bound(6));
}

#[test]
fn the_work_budget_stops_a_run_with_a_clear_error() {
    let checked = crex::check_str("(DGSTRM)*").unwrap();
    let mut b = PathBackend::new(Graph::UNIVERSAL, 8, Ratio::ONE);
    let e = run(&lower(&checked), &mut b, Budget { work: 10_000 }).unwrap_err();
    assert!(e.to_string().starts_with("limit hit"), "{e}");
}
