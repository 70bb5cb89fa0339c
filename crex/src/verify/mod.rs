//! The verifier: the executed-path language (`spec/semantics.md` §4), and what is built on it —
//! coverage, equivalence, the check that each optimisation pass keeps the
//! language, the differential check of the three machines, the dry run, and
//! `fmt --simplify`.
//!
//! `[[crex]](I)` at maximum depth `N` is the set of path strings the crex
//! executes for a pixel of importance `I`. It only changes where `I` crosses
//! a threshold `(k-1)/n` of some `{ }` item, so the finitely many
//! [`Band`]s between thresholds (exact rationals) cover every `I`.

pub mod dry_run;
pub mod simplify;

use crate::check::Checked;
use crate::machine::{self, Budget, Graph, PathBackend, PathString, reference};
use crate::plan::{self, Pass, PassReport, Plan, Ratio};
pub use crate::plan::{Band, bands};
use crate::syntax::Span;
use std::collections::BTreeSet;
use std::fmt;

/// Why verification could not finish, or found a fault.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// What went wrong.
    pub kind: ErrorKind,
    /// The source of the instruction running when a limit was hit; empty when no instruction
    /// is to blame.
    pub span: Span,
}

/// The ways verification fails.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Running a plan failed (a limit was hit).
    Run(machine::ErrorKind),
    /// An optimisation pass changed the language: a bug in the pass.
    PassChangedLanguage {
        /// The pass.
        pass: Pass,
        /// A path executed before the pass and not after it, or the reverse.
        witness: Witness,
    },
    /// The rewrites of `fmt --simplify` made an invalid or a different expression: a bug in
    /// a rewrite.
    SimplifyChangedLanguage {
        /// The canonical input.
        from: String,
        /// What the rewrites made of it.
        to: String,
        /// What is wrong with it: the checker's message or the witness of a difference.
        what: String,
    },
}

impl From<machine::Error> for Error {
    fn from(e: machine::Error) -> Error {
        Error {
            kind: ErrorKind::Run(e.kind),
            span: e.span,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ErrorKind::Run(kind) => machine::Error {
                kind: *kind,
                span: self.span,
            }
            .fmt(f),
            ErrorKind::PassChangedLanguage { pass, witness } => write!(
                f,
                "internal error: optimisation pass `{}` changed the language: {witness}",
                pass.name()
            ),
            ErrorKind::SimplifyChangedLanguage { from, to, what } => write!(
                f,
                "internal error: the rewrites of `fmt --simplify` turned `{from}` into `{to}`: \
                 {what}"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// A path in one language and not the other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Witness {
    /// The path string.
    pub path: PathString,
    /// Whether the first of the two has it (the second does not).
    pub in_first: bool,
    /// The maximum depth at which the languages differ (the first, counting up).
    pub depth: u32,
    /// The importance band at which they differ.
    pub band: Band,
}

impl fmt::Display for Witness {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (has, lacks) = if self.in_first {
            ("the first", "the second")
        } else {
            ("the second", "the first")
        };
        write!(
            f,
            "`{}` is executed by {has} and not by {lacks} at depth {}, importance {} ({})",
            self.path,
            self.depth,
            self.band.representative(),
            self.band
        )
    }
}

fn check_depth(depth: u32) -> Result<(), Error> {
    if depth > PathString::MAX_LEN {
        return Err(Error {
            kind: ErrorKind::Run(machine::ErrorKind::DepthTooLarge {
                depth,
                max: PathString::MAX_LEN,
            }),
            span: Span::default(),
        });
    }
    Ok(())
}

/// `[[plan]](importance)` at maximum depth `depth` under `graph`.
pub fn language(
    plan: &Plan,
    graph: &Graph,
    depth: u32,
    importance: Ratio,
    budget: Budget,
) -> Result<BTreeSet<PathString>, Error> {
    check_depth(depth)?;
    let mut backend = PathBackend::new(*graph, depth, importance);
    machine::run(plan, &mut backend, budget)?;
    Ok(backend.into_executed().into_iter().collect())
}

/// The shortest path (then the first in component order) in one language
/// and not the other.
fn difference(a: &BTreeSet<PathString>, b: &BTreeSet<PathString>) -> Option<(PathString, bool)> {
    let first_a = a.difference(b).next().copied();
    let first_b = b.difference(a).next().copied();
    match (first_a, first_b) {
        (Some(p), Some(q)) if q < p => Some((q, false)),
        (Some(p), _) => Some((p, true)),
        (None, Some(q)) => Some((q, false)),
        (None, None) => None,
    }
}

/// Compare two plans at every maximum depth `1..=depth` and every band of
/// both plans' thresholds; the first difference, by depth then band.
pub fn compare(
    a: (&Plan, &[Ratio]),
    b: (&Plan, &[Ratio]),
    graph: &Graph,
    depth: u32,
    budget: Budget,
) -> Result<Option<Witness>, Error> {
    check_depth(depth)?;
    let mut thresholds: Vec<Ratio> = a.1.iter().chain(b.1).copied().collect();
    thresholds.sort();
    thresholds.dedup();
    for d in 1..=depth {
        for band in bands(&thresholds) {
            let i = band.representative();
            let la = language(a.0, graph, d, i, budget)?;
            let lb = language(b.0, graph, d, i, budget)?;
            if let Some((path, in_first)) = difference(&la, &lb) {
                return Ok(Some(Witness {
                    path,
                    in_first,
                    depth: d,
                    band,
                }));
            }
        }
    }
    Ok(None)
}

/// A plan after the optimisation passes, with what each removed.
#[derive(Clone, Debug)]
pub struct Optimized {
    /// The plan after every pass.
    pub plan: Plan,
    /// One report per pass, in the order they ran.
    pub reports: Vec<PassReport>,
}

/// Lower and optimise for `graph`. In debug builds every pass that changed
/// the plan is checked against the plan before it at depths `1..=depth`.
pub fn optimize(checked: &Checked, graph: &Graph, depth: u32) -> Result<Optimized, Error> {
    let lowered = plan::lower(checked);
    let thresholds = lowered.thresholds();
    let mut current = lowered;
    let mut reports = Vec::new();
    for pass in Pass::ALL {
        let (next, report) = pass.run(&current, graph);
        if cfg!(debug_assertions) && !report.removed.is_empty() {
            check_pass(pass, &current, &next, &thresholds, graph, depth)?;
        }
        current = next;
        reports.push(report);
    }
    Ok(Optimized {
        plan: current,
        reports,
    })
}

/// The verifier's check of one pass: `before` and `after` have the same
/// language at every depth `1..=depth` and every band of `thresholds`.
pub fn check_pass(
    pass: Pass,
    before: &Plan,
    after: &Plan,
    thresholds: &[Ratio],
    graph: &Graph,
    depth: u32,
) -> Result<(), Error> {
    match compare(
        (before, thresholds),
        (after, thresholds),
        graph,
        depth,
        Budget::default(),
    )? {
        None => Ok(()),
        Some(witness) => Err(Error {
            kind: ErrorKind::PassChangedLanguage { pass, witness },
            span: Span::default(),
        }),
    }
}

/// What `crex coverage` reports.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Coverage {
    /// The maximum depth the paths were executed at.
    pub depth: u32,
    /// The executed paths, shortest first, then in component order.
    pub paths: Vec<PathString>,
    /// The path classes never executed, as sentences.
    pub never: Vec<String>,
}

/// The executed paths at maximum depth `depth` for a pixel of importance
/// `importance`, and the classes of paths the crex never computes.
pub fn coverage(
    checked: &Checked,
    graph: &Graph,
    depth: u32,
    importance: Ratio,
) -> Result<Coverage, Error> {
    let optimised = optimize(checked, graph, depth)?;
    let paths: Vec<PathString> =
        language(&optimised.plan, graph, depth, importance, Budget::default())?
            .into_iter()
            .collect();
    let mut present = plan::ComponentSet::EMPTY;
    let mut first = plan::ComponentSet::EMPTY;
    let mut pairs = [[false; 6]; 6];
    for p in &paths {
        let cs: Vec<_> = p.components().collect();
        present = present.union(cs.iter().copied().collect());
        first.insert(cs[0]);
        for w in cs.windows(2) {
            pairs[w[0].index()][w[1].index()] = true;
        }
    }
    let mut never = Vec::new();
    if paths.is_empty() {
        never.push("no path at all: the crex executes nothing".to_string());
    }
    for c in crate::syntax::Component::ALL {
        if !present.contains(c) {
            never.push(format!("no path containing {c}"));
        } else if !first.contains(c) {
            never.push(format!("no path starting with {c}"));
        }
    }
    if depth >= 2 {
        for a in present.iter() {
            for b in present.iter() {
                if graph.next(a).contains(b) && !pairs[a.index()][b.index()] {
                    never.push(format!("no path with {b} right after {a}"));
                }
            }
        }
    }
    if let Some(longest) = paths.last().map(|p| p.len()) {
        if longest < depth {
            never.push(format!("no path longer than {longest}"));
        }
    }
    Ok(Coverage {
        depth,
        paths,
        never,
    })
}

/// The verdict of [`equiv`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Equal at every depth `1..=depth` in each of `bands` bands.
    Equivalent {
        /// The number of importance bands compared.
        bands: usize,
    },
    /// A path one executes and the other does not, at the smallest depth where they differ.
    Different(Witness),
}

/// Whether `a` and `b` execute the same paths at every maximum depth
/// `1..=depth` and every importance band of their thresholds, under `graph`.
pub fn equiv(a: &Checked, b: &Checked, graph: &Graph, depth: u32) -> Result<Verdict, Error> {
    let (pa, pb) = (optimize(a, graph, depth)?, optimize(b, graph, depth)?);
    // The bands come from the unoptimised plans: a pass may remove a masked
    // step, but the language is the same either way.
    let (ta, tb) = (plan::lower(a).thresholds(), plan::lower(b).thresholds());
    let mut all: Vec<Ratio> = ta.iter().chain(&tb).copied().collect();
    all.sort();
    all.dedup();
    Ok(
        match compare(
            (&pa.plan, &ta),
            (&pb.plan, &tb),
            graph,
            depth,
            Budget::default(),
        )? {
            None => Verdict::Equivalent {
                bands: bands(&all).len(),
            },
            Some(w) => Verdict::Different(w),
        },
    )
}

/// How many cases [`agree`] compared, and how many the reference machine
/// gave up on (its step budget).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Agreement {
    /// The (depth, band) cases compared.
    pub cases: usize,
    /// The cases the reference machine was not run for, having given up on the expression.
    pub skipped: usize,
}

/// The differential check: for every depth `0..=depth` and every band, the
/// reference machine, the interpreter on the lowered plan and on the
/// optimised plan execute the same paths; the language is prefix-closed and
/// cut at the depth; each run stays within its plan's printed bound.
pub fn agree(checked: &Checked, graph: &Graph, depth: u32) -> Result<Agreement, String> {
    let lowered = plan::lower(checked);
    let thresholds = lowered.thresholds();
    let optimised = plan::optimize(&lowered, graph).0;
    let mut agreement = Agreement::default();
    // The literal reference machine gives up past this many component steps
    // (it runs `x 4096` 4096 times). Once it has, it is not asked again for
    // this expression, which keeps every fuzz input fast; the two plans are
    // still compared with each other.
    const REFERENCE_STEPS: u64 = 20_000;
    let mut reference_gave_up = false;
    for d in 0..=depth {
        for band in bands(&thresholds) {
            let i = band.representative();
            let case = || format!("`{}` at depth {d}, {band}", checked.canonical());
            // Large multipliers are beyond the literal reference machine; the
            // lowered and optimised plans are still compared with each other.
            let oracle = if reference_gave_up {
                None
            } else {
                reference::executed(checked, graph, d, i, REFERENCE_STEPS)
            };
            if oracle.is_none() {
                reference_gave_up = true;
                agreement.skipped += 1;
            }
            let mut first: Option<BTreeSet<String>> = None;
            for (name, plan) in [("lowered", &lowered), ("optimised", &optimised)] {
                let mut backend = PathBackend::new(*graph, d, i);
                let run = machine::run(plan, &mut backend, Budget::default())
                    .map_err(|e| format!("{}: {name} plan: {e}", case()))?;
                if u128::from(run.steps) > plan.bound(d) {
                    return Err(format!(
                        "{}: {name} plan ran {} steps, above its bound {}",
                        case(),
                        run.steps,
                        plan.bound(d)
                    ));
                }
                let executed = backend.into_executed();
                let set: BTreeSet<PathString> = executed.iter().copied().collect();
                if set.len() != executed.len() {
                    return Err(format!("{}: {name} plan executed a ray twice", case()));
                }
                let got: BTreeSet<String> = set.iter().map(PathString::to_string).collect();
                let expected = oracle.as_ref().or(first.as_ref());
                if let Some(expected) = expected.filter(|e| **e != got) {
                    let extra: Vec<_> = got.difference(expected).take(5).collect();
                    let missing: Vec<_> = expected.difference(&got).take(5).collect();
                    let against = if oracle.is_some() {
                        "the reference machine"
                    } else {
                        "the lowered plan"
                    };
                    return Err(format!(
                        "{}: {name} plan differs from {against}: extra {extra:?}, missing {missing:?}",
                        case()
                    ));
                }
                first.get_or_insert(got);
                for p in &set {
                    if p.len() > d
                        || p.parent()
                            .is_some_and(|q| !q.is_empty() && !set.contains(&q))
                    {
                        return Err(format!("{}: {name}: `{p}` breaks prefix closure", case()));
                    }
                }
            }
            agreement.cases += 1;
        }
    }
    Ok(agreement)
}
