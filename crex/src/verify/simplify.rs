//! `fmt --simplify`: shorter equivalent expressions by local rewrites.
//!
//! Every rewrite below is sound at every depth (the reason is next to it), and each
//! shortens the canonical text, so applying them wherever they match reaches a shorter
//! equivalent. They are applied in passes over the tree, bottom up: each pass visits
//! every item a bounded number of times and compares each item's atom with its
//! neighbour's only, so a pass takes time linear in the expression (times the nesting for
//! the comparisons of equal groups), and at most [`MAX_PASSES`] passes run. The tree is
//! walked with an explicit stack, so any nesting the parser accepts is safe.
//!
//! `equiv` is the second line of defence, not the search: the result must pass the
//! checker and `equiv` at depth [`SIMPLIFY_DEPTH`] must find no difference from the
//! input, else simplification fails with an internal error. Equivalence at a finite depth
//! is not a proof, which is why no rewrite is proposed on that evidence alone.

use super::{Error, ErrorKind, Verdict, equiv};
use crate::check::{Checked, check_bytes};
use crate::machine::Graph;
use crate::syntax::{Ast, Atom, Group, GroupKind, Item, Limits, Mult, MultKind, Seq, Span, print};

/// The depth the result is re-checked at.
pub const SIMPLIFY_DEPTH: u32 = 6;

/// The most passes of the rewrites. One pass reaches the fixed point on every expression
/// the tests know; the later ones catch a rewrite that enables another one level up.
pub const MAX_PASSES: usize = 4;

/// The shortest form the rewrites reach (the input's canonical form when none applies).
/// Fails when `equiv` hits a limit, or (a bug in a rewrite) when the result is not a valid
/// expression equivalent to the input.
pub fn simplify(checked: &Checked, limits: Limits) -> Result<Checked, Error> {
    let original = checked.canonical();
    let mut ast = checked.ast().clone();
    let mut text = original.clone();
    for _ in 0..MAX_PASSES {
        let next = Ast {
            seq: pass(ast.seq.clone(), limits),
        };
        let printed = print(&next);
        if printed.len() >= text.len() {
            break;
        }
        (ast, text) = (next, printed);
    }
    if text.len() == original.len() {
        return Ok(checked.clone());
    }
    let internal = |what: String| Error {
        kind: ErrorKind::SimplifyChangedLanguage {
            from: original.clone(),
            to: text.clone(),
            what,
        },
        span: Span::default(),
    };
    let candidate = check_bytes(text.as_bytes(), limits).map_err(|diags| {
        internal(diags.first().map_or_else(
            || "the checker rejected it".to_string(),
            |d| d.message.clone(),
        ))
    })?;
    match equiv(checked, &candidate, &Graph::UNIVERSAL, SIMPLIFY_DEPTH)? {
        Verdict::Equivalent { .. } => Ok(candidate),
        Verdict::Different(w) => Err(internal(w.to_string())),
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Parent {
    Top,
    Group(GroupKind),
}

/// A group being rebuilt: what its item keeps while its items are simplified.
struct Shell {
    kind: GroupKind,
    group_span: Span,
    open: Span,
    seq_span: Span,
    mult: Option<Mult>,
    span: Span,
}

/// One level of the walk: the items still to visit and those done.
struct Frame {
    parent: Parent,
    pending: std::vec::IntoIter<Item>,
    done: Vec<Item>,
    shell: Option<Shell>,
}

/// One pass of every rewrite over `seq`, children before their group.
fn pass(seq: Seq, limits: Limits) -> Seq {
    let top_span = seq.span;
    let mut stack = vec![Frame {
        parent: Parent::Top,
        pending: seq.items.into_iter(),
        done: Vec::new(),
        shell: None,
    }];
    loop {
        let frame = stack.last_mut().expect("the top frame is popped last");
        if let Some(item) = frame.pending.next() {
            match item.atom {
                Atom::Group(g) => {
                    let g = *g;
                    stack.push(Frame {
                        parent: Parent::Group(g.kind),
                        pending: g.seq.items.into_iter(),
                        done: Vec::new(),
                        shell: Some(Shell {
                            kind: g.kind,
                            group_span: g.span,
                            open: g.open,
                            seq_span: g.seq.span,
                            mult: item.mult,
                            span: item.span,
                        }),
                    });
                }
                atom => {
                    let parent = frame.parent;
                    emit(
                        Item {
                            atom,
                            mult: item.mult,
                            span: item.span,
                        },
                        parent,
                        &mut frame.done,
                    );
                }
            }
            continue;
        }
        let frame = stack.pop().expect("a frame is on the stack");
        let items = merge_runs(frame.done, frame.parent, limits);
        let Some(shell) = frame.shell else {
            return Seq {
                items,
                span: top_span,
            };
        };
        let item = Item {
            atom: Atom::Group(Box::new(Group {
                kind: shell.kind,
                seq: Seq {
                    items,
                    span: shell.seq_span,
                },
                span: shell.group_span,
                open: shell.open,
            })),
            mult: shell.mult,
            span: shell.span,
        };
        let parent = stack.last_mut().expect("a group has a parent frame");
        emit(item, parent.parent, &mut parent.done);
    }
}

/// Pushes `item`, whose own items are simplified already, onto `out` after the rewrites
/// of one item in `parent`.
fn emit(mut item: Item, parent: Parent, out: &mut Vec<Item>) {
    loop {
        // `x1` is `x`.
        if item.count() == Some(1) {
            item.mult = None;
        }
        // In `< >` the first run of an item takes every ray it can from the parent's view
        // and its children go to the buffer, which no view holds; a second run finds
        // nothing. So `<x k>` and `<x*>` are `<x>`.
        if parent == Parent::Group(GroupKind::Angle) {
            item.mult = None;
        }
        let Atom::Group(g) = &mut item.atom else {
            out.push(item);
            return;
        };
        if g.kind != GroupKind::Brace && g.seq.items.len() == 1 {
            // `(x)` and `<x>` around one unrepeated item run it once, and it sees what it
            // would see outside (the parent's view) and spawns into what ends in the
            // parent's sink: `(x)k` is `x k`.
            if g.seq.items[0].mult.is_none() {
                let inner = g.seq.items.pop().expect("one item");
                item.atom = inner.atom;
                continue;
            }
            // `(x k)` is `x k`: the overlay is in the view of every run — but not directly
            // in `< >`, whose buffer no later run sees, so there `(D3)` chains three
            // bounces and `D3` only one.
            if g.kind == GroupKind::Paren
                && item.mult.is_none()
                && parent != Parent::Group(GroupKind::Angle)
            {
                item = g.seq.items.pop().expect("one item");
                continue;
            }
        }
        // `( )` at the top level or directly in `( )` adds an overlay whose rays are in the
        // same view as the parent's sink, and hands them there at the end: splicing its
        // items in changes no step's view. They were simplified as items of a `( )`, whose
        // rewrites are those of the top level.
        if g.kind == GroupKind::Paren
            && item.mult.is_none()
            && matches!(parent, Parent::Top | Parent::Group(GroupKind::Paren))
        {
            out.append(&mut g.seq.items);
            return;
        }
        out.push(item);
        return;
    }
}

/// `x a x b` is `x (a+b)` outside `{ }` (where it would change the item count): both run
/// `x` in the same scope, one run after another. A run of equal atoms with counts becomes
/// as few items as the multiplier limit allows, when that is shorter; in `< >` it becomes
/// one item (`<x k>` is `<x>`).
fn merge_runs(items: Vec<Item>, parent: Parent, limits: Limits) -> Vec<Item> {
    if parent == Parent::Group(GroupKind::Brace) || items.len() < 2 {
        return items;
    }
    let mut out: Vec<Item> = Vec::with_capacity(items.len());
    let mut run: Vec<Item> = Vec::new();
    for item in items {
        let joins = run
            .last()
            .is_some_and(|last| item.count().is_some() && last.atom.same_shape(&item.atom));
        if !joins {
            flush(&mut run, parent, limits, &mut out);
        }
        if item.count().is_some() {
            run.push(item);
        } else {
            out.push(item);
        }
    }
    flush(&mut run, parent, limits, &mut out);
    out
}

/// Moves the run of equal atoms `run` onto `out`, merged when that is shorter.
fn flush(run: &mut Vec<Item>, parent: Parent, limits: Limits, out: &mut Vec<Item>) {
    if run.len() < 2 {
        out.append(run);
        return;
    }
    let total: u64 = run
        .iter()
        .map(|it| u64::from(it.count().expect("runs hold counts")))
        .sum();
    let mut items = std::mem::take(run).into_iter();
    let first = items.next().expect("two items");
    if parent == Parent::Group(GroupKind::Angle) {
        out.push(with_mult(first, None));
        return;
    }
    let max = u64::from(limits.max_multiplier.max(1));
    let atom = atom_len(&first.atom) as u64;
    let digits = |k: u64| if k > 1 { k.to_string().len() as u64 } else { 0 };
    let written: u64 = std::iter::once(&first)
        .chain(items.as_slice())
        .map(|it| atom + digits(u64::from(it.count().expect("runs hold counts"))))
        .sum();
    let (full, rest) = (total / max, total % max);
    let merged = full * (atom + digits(max)) + if rest > 0 { atom + digits(rest) } else { 0 };
    if merged >= written {
        out.push(first);
        out.extend(items);
        return;
    }
    let chunks = (0..full).map(|_| max).chain((rest > 0).then_some(rest));
    for k in chunks {
        out.push(with_mult(first.clone(), times(k as u32)));
    }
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

/// The length of an atom's canonical text.
fn atom_len(atom: &Atom) -> usize {
    match atom {
        Atom::Component { .. } => 1,
        Atom::Group(g) => {
            2 + g
                .seq
                .items
                .iter()
                .map(|it| {
                    atom_len(&it.atom)
                        + match it.mult.map(|m| m.kind) {
                            None => 0,
                            Some(MultKind::Star) => 1,
                            Some(MultKind::Count { value, .. }) => value.to_string().len(),
                        }
                })
                .sum::<usize>()
        }
    }
}
