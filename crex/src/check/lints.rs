//! Lints: valid expressions that are probably not what was meant.

use super::{Code, Diagnostic};
use crate::syntax::{Ast, Atom, Component, Group, GroupKind, Item, MultKind, Span, print::print};

pub(super) fn lints(ast: &Ast) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    ast.walk(|item, groups| {
        let parent = groups.last().map(|g| g.kind);
        multiplier(item, &mut out);
        if let Atom::Group(g) = &item.atom {
            redundant_brackets(item, g, parent, &mut out);
            if g.kind == GroupKind::Angle {
                starved(g, &mut out);
            }
        }
        if item.is_star() && parent == Some(GroupKind::Angle) {
            let star = item.mult.expect("a star item has a multiplier").span;
            out.push(
                Diagnostic::new(
                    Code::StarCannotFeed,
                    star,
                    "this `*` runs its body once: the body cannot feed itself",
                )
                .label("repeats only while the body finds rays")
                .secondary(
                    groups.last().expect("parent is a group").open,
                    "rays spawned in this `< >` are held back until it ends",
                )
                .help("remove the `*`, or move it outside the `< >` group"),
            );
        }
    });
    out
}

fn multiplier(item: &Item, out: &mut Vec<Diagnostic>) {
    let Some(m) = item.mult else { return };
    let MultKind::Count {
        value,
        leading_zeros,
    } = m.kind
    else {
        return;
    };
    if leading_zeros {
        out.push(
            Diagnostic::new(
                Code::MultiplierLeadingZeros,
                m.span,
                "leading zeros in a multiplier",
            )
            .label(format!("this is {value}"))
            .help(format!("write `{value}`")),
        );
    }
    if value == 1 {
        out.push(
            Diagnostic::new(
                Code::MultiplierRedundant,
                m.span,
                "redundant multiplier `1`",
            )
            .label("an item runs once without a multiplier")
            .help("remove the `1`"),
        );
    }
}

/// `(X)` and `<X>` around one item without a multiplier are `X`; a `( )`
/// without a multiplier directly in a `( )` or at the top level can be
/// flattened into it.
fn redundant_brackets(
    item: &Item,
    g: &Group,
    parent: Option<GroupKind>,
    out: &mut Vec<Diagnostic>,
) {
    let single =
        g.kind != GroupKind::Brace && g.seq.items.len() == 1 && g.seq.items[0].mult.is_none();
    let flattens = g.kind == GroupKind::Paren
        && item.mult.is_none()
        && matches!(parent, None | Some(GroupKind::Paren));
    if !(single || flattens) {
        return;
    }
    let inner: String = g
        .seq
        .items
        .iter()
        .map(|i| {
            print(&Ast {
                seq: crate::syntax::Seq {
                    items: vec![i.clone()],
                    span: i.span,
                },
            })
        })
        .collect();
    let why = if single {
        format!("`{}` around one item is that item", g.kind.pair())
    } else {
        "a `( )` group at this level computes the same as its items written out".to_string()
    };
    out.push(
        Diagnostic::new(Code::BracketsRedundant, g.open, "redundant brackets")
            .label(why)
            .secondary(Span::new(g.span.end - 1, g.span.end), "closed here")
            .help(format!("write `{inner}` without the brackets")),
    );
}

/// In `< >` every item reads the queues of the enclosing scope, so once one
/// item has run component `c` without a `{ }` mask, a later direct `c`
/// finds nothing: `<DD>`, `<D2>`, `<(SD)D>`.
fn starved(g: &Group, out: &mut Vec<Diagnostic>) {
    let mut taken: [Option<Span>; 6] = [None; 6];
    for item in &g.seq.items {
        match &item.atom {
            Atom::Component { component, span } => {
                let c = component.index();
                if let Some(first) = taken[c] {
                    out.push(starved_diag(*component, *span, first));
                } else if item.count().is_some_and(|k| k >= 2) {
                    let m = item.mult.expect("count >= 2 has a multiplier");
                    out.push(starved_diag(*component, m.span, *span).label(format!(
                        "runs `{component}` again, after the first run took every `{component}` ray"
                    )));
                }
                taken[c].get_or_insert(*span);
            }
            Atom::Group(inner) => unmasked_components(inner, &mut taken),
        }
    }
}

fn starved_diag(c: Component, span: Span, first: Span) -> Diagnostic {
    Diagnostic::new(
        Code::ComponentStarved,
        span,
        format!("`{c}` never receives a ray here"),
    )
    .label(format!(
        "every `{c}` ray of the enclosing scope is already taken"
    ))
    .secondary(
        first,
        format!("`{c}` runs here first; what it spawns is held back until the `< >` ends"),
    )
    .help(format!(
        "use `( )` if the second `{c}` should trace the first one's children, or remove it"
    ))
}

/// Components a group executes outside any `{ }` (which would mask them).
fn unmasked_components(g: &Group, taken: &mut [Option<Span>; 6]) {
    if g.kind == GroupKind::Brace {
        return;
    }
    for item in &g.seq.items {
        match &item.atom {
            Atom::Component { component, span } => {
                taken[component.index()].get_or_insert(*span);
            }
            Atom::Group(inner) => unmasked_components(inner, taken),
        }
    }
}
