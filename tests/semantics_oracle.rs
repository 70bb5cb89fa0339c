//! An independent implementation of the ray-queue machine of `spec/semantics.md`
//! (§2–4), written straight from its text over concrete sets of path
//! strings for one pixel, compared with `crex coverage` and `crex equiv`
//! through their documented command-line contract. It shares nothing with
//! the planner but the parser.

use crex::syntax::{Ast, Atom, GroupKind, Item, MultKind};
use proptest::prelude::*;
use std::collections::BTreeSet;

/// An importance value or threshold as an exact fraction `num/den`.
#[derive(Clone, Copy, Debug)]
struct Frac(u64, u64);

impl Frac {
    fn gt(self, t: Frac) -> bool {
        u128::from(self.0) * u128::from(t.1) > u128::from(t.0) * u128::from(self.1)
    }
}

type Path = Vec<u8>;

struct Machine {
    depth: usize,
    importance: Frac,
    /// Every queue ever opened; a scope names queues by index.
    queues: Vec<BTreeSet<Path>>,
    executed: BTreeSet<Path>,
}

#[derive(Clone)]
struct Scope {
    view: Vec<usize>,
    sink: usize,
    /// The threshold of the enclosing `{ }` item, if any.
    mask: Option<Frac>,
}

const COMPONENTS: &[u8] = b"DGSTRM";

impl Machine {
    fn spawn(&mut self, parent: &[u8], sink: usize) {
        if parent.len() < self.depth {
            for &c in COMPONENTS {
                let mut p = parent.to_vec();
                p.push(c);
                self.queues[sink].insert(p);
            }
        }
    }

    fn admits(&self, scope: &Scope) -> bool {
        scope.mask.is_none_or(|t| self.importance.gt(t))
    }

    /// Execute component `c`: every ray of `c` in the view when the step
    /// starts; children go to the sink. Returns the number executed.
    fn execute(&mut self, c: u8, scope: &Scope) -> usize {
        if !self.admits(scope) {
            return 0;
        }
        let mut taken = Vec::new();
        for &q in &scope.view {
            let rays: Vec<Path> = self.queues[q]
                .iter()
                .filter(|p| p.last() == Some(&c))
                .cloned()
                .collect();
            for r in rays {
                self.queues[q].remove(&r);
                taken.push(r);
            }
        }
        for r in &taken {
            self.executed.insert(r.clone());
            self.spawn(r, scope.sink);
        }
        taken.len()
    }

    fn run_seq(&mut self, items: &[Item], scope: &Scope) -> usize {
        items.iter().map(|i| self.run_item(i, scope)).sum()
    }

    fn run_item(&mut self, item: &Item, scope: &Scope) -> usize {
        match item.mult.map(|m| m.kind) {
            None => self.run_atom(&item.atom, scope),
            Some(MultKind::Count { value, .. }) => {
                let mut total = 0;
                for _ in 0..value {
                    let n = self.run_atom(&item.atom, scope);
                    total += n;
                    // A run that executed nothing changed nothing, so every
                    // later run would do the same.
                    if n == 0 {
                        break;
                    }
                }
                total
            }
            Some(MultKind::Star) => {
                let comps = components_of(&item.atom);
                let mut total = 0;
                loop {
                    let n = self.run_atom(&item.atom, scope);
                    total += n;
                    let holds = scope.view.iter().any(|&q| {
                        self.queues[q]
                            .iter()
                            .any(|p| comps.contains(p.last().unwrap()))
                    });
                    if n == 0 || !holds {
                        break total;
                    }
                }
            }
        }
    }

    fn run_atom(&mut self, atom: &Atom, scope: &Scope) -> usize {
        match atom {
            Atom::Component { component, .. } => self.execute(component.as_char() as u8, scope),
            Atom::Group(g) => {
                self.queues.push(BTreeSet::new());
                let local = self.queues.len() - 1;
                let inner = |view: Vec<usize>| Scope {
                    view,
                    sink: local,
                    mask: scope.mask,
                };
                let n = match g.kind {
                    GroupKind::Paren => {
                        let mut view = scope.view.clone();
                        view.push(local);
                        self.run_seq(&g.seq.items, &inner(view))
                    }
                    GroupKind::Angle => self.run_seq(&g.seq.items, &inner(scope.view.clone())),
                    GroupKind::Brace => {
                        let mut view = scope.view.clone();
                        view.push(local);
                        let n_items = g.seq.items.len() as u64;
                        let mut total = 0;
                        for (k, item) in g.seq.items.iter().enumerate() {
                            let s = Scope {
                                view: view.clone(),
                                sink: local,
                                mask: Some(Frac(k as u64, n_items)),
                            };
                            total += self.run_item(item, &s);
                        }
                        total
                    }
                };
                let rays = std::mem::take(&mut self.queues[local]);
                self.queues[scope.sink].extend(rays);
                n
            }
        }
    }
}

fn components_of(atom: &Atom) -> BTreeSet<u8> {
    let mut out = BTreeSet::new();
    let ast = Ast {
        seq: crex::syntax::Seq {
            items: vec![Item {
                atom: atom.clone(),
                mult: None,
                span: Default::default(),
            }],
            span: Default::default(),
        },
    };
    ast.walk(|i, _| {
        if let Atom::Component { component, .. } = &i.atom {
            out.insert(component.as_char() as u8);
        }
    });
    out
}

/// The executed-path language of `src` at maximum depth `depth` for a
/// pixel of importance `importance`.
fn language(src: &str, depth: usize, importance: Frac) -> BTreeSet<String> {
    let ast = crex::parse(src).expect("valid");
    let mut m = Machine {
        depth,
        importance,
        queues: vec![BTreeSet::new()],
        executed: BTreeSet::new(),
    };
    m.spawn(b"", 0);
    let top = Scope {
        view: vec![0],
        sink: 0,
        mask: None,
    };
    m.run_seq(&ast.seq.items, &top);
    m.executed
        .into_iter()
        .map(|p| String::from_utf8(p).unwrap())
        .collect()
}

fn set(paths: &[&str]) -> BTreeSet<String> {
    paths.iter().map(|s| s.to_string()).collect()
}

const ONE: Frac = Frac(1, 1);

#[test]
fn the_oracle_computes_the_design_notes_consequences() {
    assert_eq!(language("TTM", 3, ONE), set(&["T", "TT", "M", "TM", "TTM"]));
    assert_eq!(language("<DS>", 3, ONE), set(&["D", "S"]));
    assert_eq!(language("(DS)", 3, ONE), set(&["D", "S", "DS"]));
    for d in 1..=4 {
        assert_eq!(language("D2", d, ONE), language("DD", d, ONE));
        assert_eq!(language("(D)", d, ONE), language("D", d, ONE));
        assert_eq!(language("<D>", d, ONE), language("D", d, ONE));
        assert_eq!(language("<D>2", d, ONE), language("DD", d, ONE));
    }
    assert_eq!(language("<DD>", 3, ONE), set(&["D"]));
    assert_eq!(language("D*", 3, ONE), set(&["D", "DD", "DDD"]));
    // Item k of n runs for I > (k-1)/n, strictly.
    assert_eq!(language("{DMT}", 2, Frac(0, 1)), set(&[]));
    assert_eq!(language("{DMT}", 2, Frac(1, 3)), set(&["D"]));
    assert_eq!(language("{DMT}", 2, Frac(2, 3)), set(&["D", "M", "DM"]));
    assert_eq!(
        language("{DMT}", 2, ONE),
        set(&["D", "M", "DM", "T", "DT", "MT"])
    );
}

fn coverage_cli(src: &str, depth: usize, importance: &str) -> BTreeSet<String> {
    let out = crex_tests::crex([
        "coverage",
        "--format",
        "json",
        "--depth",
        &depth.to_string(),
        "--importance",
        importance,
        "--",
        src,
    ]);
    assert_eq!(out.code, 0, "coverage {src}: {}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("coverage JSON");
    assert_eq!(doc["depth"].as_u64(), Some(depth as u64));
    doc["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect()
}

/// Importance values as written on the command line and as exact fractions.
const IMPORTANCES: &[(&str, Frac)] = &[
    ("0", Frac(0, 1)),
    ("0.05", Frac(5, 100)),
    ("0.25", Frac(25, 100)),
    ("0.37", Frac(37, 100)),
    ("0.5", Frac(1, 2)),
    ("0.61", Frac(61, 100)),
    ("0.75", Frac(3, 4)),
    ("0.93", Frac(93, 100)),
    ("1", ONE),
];

fn valid_source() -> impl Strategy<Value = String> {
    crex_tests::arb::source()
        .prop_filter("valid", |s| crex::check_str(s).is_ok())
        .prop_map(|s| crex::print(&crex::parse(&s).unwrap()))
        // Huge counts are exercised by the limit tests; keep the oracle quick.
        .prop_filter("short", |s| s.len() <= 40)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn coverage_equals_the_oracle(src in valid_source(), depth in 1usize..=4, i in 0usize..IMPORTANCES.len()) {
        let (text, frac) = IMPORTANCES[i];
        prop_assert_eq!(coverage_cli(&src, depth, text), language(&src, depth, frac), "{} depth {} importance {}", src, depth, text);
    }

    #[test]
    fn equiv_verdict_equals_the_oracle(a in valid_source(), b in valid_source(), depth in 1usize..=3) {
        let thresholds = |s: &str| -> Vec<Frac> {
            let mut out = vec![Frac(0, 1), ONE];
            crex::parse(s).unwrap().walk(|item, _| {
                if let Atom::Group(g) = &item.atom
                    && g.kind == GroupKind::Brace
                {
                    let n = g.seq.items.len() as u64;
                    out.extend((0..n).map(|k| Frac(k, n)));
                }
            });
            out
        };
        // The language is constant between consecutive thresholds and the
        // mask is `I > t`, so the thresholds themselves (and 1) are enough.
        let points: Vec<Frac> = thresholds(&a).into_iter().chain(thresholds(&b)).collect();
        let same = (1..=depth).all(|d| points.iter().all(|&p| language(&a, d, p) == language(&b, d, p)));
        let out = crex_tests::crex(["equiv", "--depth", &depth.to_string(), "--", &a, &b]);
        prop_assert_eq!(out.code, if same { 0 } else { 1 }, "equiv {} {} at depth {}: {}", a, b, depth, out.stdout);
    }

    /// Pairs that are often equivalent: an expression and a rewrite of it.
    #[test]
    fn equiv_verdict_equals_the_oracle_on_near_pairs(a in valid_source(), depth in 1usize..=3) {
        for b in [a.replace("(", "<").replace(")", ">"), a.replacen('D', "DD", 1), format!("({a})"), a.replace("2", "")] {
            if crex::check_str(&b).is_err() {
                continue;
            }
            let mut points = vec![Frac(0, 1), ONE];
            for s in [&a, &b] {
                crex::parse(s).unwrap().walk(|item, _| {
                    if let Atom::Group(g) = &item.atom
                        && g.kind == GroupKind::Brace
                    {
                        let n = g.seq.items.len() as u64;
                        points.extend((0..n).map(|k| Frac(k, n)));
                    }
                });
            }
            let same = (1..=depth).all(|d| points.iter().all(|&p| language(&a, d, p) == language(&b, d, p)));
            let out = crex_tests::crex(["equiv", "--depth", &depth.to_string(), "--", &a, &b]);
            prop_assert_eq!(out.code, if same { 0 } else { 1 }, "equiv {} {} at depth {}: {}", a, b, depth, out.stdout);
        }
    }
}
