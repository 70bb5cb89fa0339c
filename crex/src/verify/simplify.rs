//! `fmt --simplify`: shorter equivalent expressions by local rewrites.
//!
//! Every rewrite below is sound at every depth (the reason is next to it);
//! `equiv` is the second line of defence, not the search: a candidate is
//! taken only when it is shorter, passes the checker, and `equiv` at depth
//! [`SIMPLIFY_DEPTH`] finds no difference. Equivalence at a finite depth is
//! not a proof, which is why no rewrite is proposed on that evidence alone.

use super::{Verdict, equiv};
use crate::check::{Checked, check_bytes};
use crate::machine::Graph;
use crate::syntax::{Atom, GroupKind, Item, Limits, Mult, MultKind, Seq, Span, print};

/// The depth every rewrite is re-checked at.
pub const SIMPLIFY_DEPTH: u32 = 6;

/// The shortest form the rewrites reach (the input's canonical form when
/// none applies). Fails only when `equiv` hits a limit.
pub fn simplify(checked: &Checked, limits: Limits) -> Result<Checked, super::Error> {
    let mut current = checked.clone();
    'search: loop {
        let len = current.canonical().len();
        let mut candidates = Vec::new();
        rewrites(&current.ast().seq, Parent::Top, limits, &mut candidates);
        for seq in candidates {
            let text = print(&crate::syntax::Ast { seq });
            if text.len() >= len {
                continue;
            }
            let Ok(candidate) = check_bytes(text.as_bytes(), limits) else {
                continue;
            };
            if let Verdict::Equivalent { .. } =
                equiv(&current, &candidate, &Graph::UNIVERSAL, SIMPLIFY_DEPTH)?
            {
                current = candidate;
                continue 'search;
            }
        }
        return Ok(current);
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Parent {
    Top,
    Group(GroupKind),
}

fn count(item: &Item) -> Option<u32> {
    item.count()
}

fn with_mult(mut item: Item, mult: Option<MultKind>) -> Item {
    item.mult = mult.map(|kind| Mult {
        kind,
        span: Span::default(),
    });
    item
}

fn times(k: u32) -> Option<MultKind> {
    (k > 1).then_some(MultKind::Count {
        value: k,
        leading_zeros: false,
    })
}

/// Every sequence one rewrite away from `seq` (at this level or inside).
fn rewrites(seq: &Seq, parent: Parent, limits: Limits, out: &mut Vec<Seq>) {
    let items = &seq.items;
    let replace = |at: usize, len: usize, with: Vec<Item>| {
        let mut items = items.clone();
        items.splice(at..at + len, with);
        Seq {
            items,
            span: seq.span,
        }
    };
    let in_braces = parent == Parent::Group(GroupKind::Brace);
    for (i, item) in items.iter().enumerate() {
        // `x1` is `x`.
        if count(item) == Some(1) && item.mult.is_some() {
            out.push(replace(i, 1, vec![with_mult(item.clone(), None)]));
        }
        // In `< >` the first run of an item takes every ray it can from the
        // parent's view and its children go to the buffer, which no view
        // holds; a second run finds nothing. So `<x k>` and `<x*>` are `<x>`.
        if parent == Parent::Group(GroupKind::Angle) && item.mult.is_some() {
            out.push(replace(i, 1, vec![with_mult(item.clone(), None)]));
        }
        if let Atom::Group(g) = &item.atom {
            if g.kind != GroupKind::Brace && g.seq.items.len() == 1 {
                let inner = &g.seq.items[0];
                // `(x)` and `<x>` around one unrepeated item run it once, and
                // it sees what it would see outside (the parent's view) and
                // spawns into what ends in the parent's sink: `(x)k` is `x k`.
                if inner.mult.is_none() {
                    let mut unwrapped = item.clone();
                    unwrapped.atom = inner.atom.clone();
                    out.push(replace(i, 1, vec![unwrapped]));
                }
                // `(x k)` is `x k`: the overlay is in the view of every run —
                // but not directly in `< >`, whose buffer no later run sees, so
                // there `(D3)` chains three bounces and `D3` only one.
                if g.kind == GroupKind::Paren
                    && item.mult.is_none()
                    && parent != Parent::Group(GroupKind::Angle)
                {
                    out.push(replace(i, 1, vec![inner.clone()]));
                }
            }
            // `( )` at the top level or directly in `( )` adds an overlay whose
            // rays are in the same view as the parent's sink, and hands them
            // there at the end: splicing its items in changes no step's view.
            if g.kind == GroupKind::Paren
                && item.mult.is_none()
                && matches!(parent, Parent::Top | Parent::Group(GroupKind::Paren))
            {
                out.push(replace(i, 1, g.seq.items.clone()));
            }
        }
        // `x a x b` is `x (a+b)` outside `{ }` (where it would change the
        // item count): both run `x` in the same scope, one run after another.
        // A whole run of equal atoms merges at once (`DDD` → `D3`).
        if !in_braces {
            let run = items[i..]
                .iter()
                .take_while(|next| same_atom(item, next) && count(next).is_some())
                .count();
            if run >= 2 && count(item).is_some() {
                let k = items[i..i + run]
                    .iter()
                    .map(|it| u64::from(count(it).expect("checked above")))
                    .sum::<u64>();
                if k <= u64::from(limits.max_multiplier) {
                    let merged = with_mult(item.clone(), times(k as u32));
                    out.push(replace(i, run, vec![merged]));
                }
            }
        }
        if let Atom::Group(g) = &item.atom {
            let mut inner = Vec::new();
            rewrites(&g.seq, Parent::Group(g.kind), limits, &mut inner);
            for new_seq in inner {
                let mut new_item = item.clone();
                let mut group = (**g).clone();
                group.seq = new_seq;
                new_item.atom = Atom::Group(Box::new(group));
                out.push(replace(i, 1, vec![new_item]));
            }
        }
    }
}

fn single(item: &Item) -> Seq {
    Seq {
        items: vec![item.clone()],
        span: item.span,
    }
}

/// The same atom, whatever the multipliers.
fn same_atom(a: &Item, b: &Item) -> bool {
    crate::syntax::Ast {
        seq: single(&with_mult(a.clone(), None)),
    }
    .same_shape(&crate::syntax::Ast {
        seq: single(&with_mult(b.clone(), None)),
    })
}
