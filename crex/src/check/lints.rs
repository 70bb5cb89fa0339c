//! Lints: valid expressions that are probably not what was meant.

use super::{Code, Diagnostic};
use crate::syntax::{
    Ast, Atom, Component, Group, GroupKind, Item, MultKind, Span, print::print_items_within,
};

/// The longest text a help message quotes from the expression.
const QUOTE_MAX: usize = 60;

/// Lints found, the first [`super::MAX_LINTS`] kept.
#[derive(Default)]
pub(super) struct Sink {
    pub(super) kept: Vec<Diagnostic>,
    pub(super) omitted: usize,
}

impl Sink {
    pub(super) fn push(&mut self, d: Diagnostic) {
        if self.kept.len() < super::MAX_LINTS {
            self.kept.push(d);
        } else {
            self.omitted += 1;
        }
    }
}

pub(super) fn lints(ast: &Ast, out: &mut Sink) {
    // Built at the first `< >`: most expressions have none.
    let mut unmasked: Option<Unmasked<'_>> = None;
    ast.walk(|item, groups| {
        let parent = groups.last().map(|g| g.kind);
        multiplier(item, out);
        if let Atom::Group(g) = &item.atom {
            redundant_brackets(item, g, parent, out);
            if g.kind == GroupKind::Angle {
                starved(g, unmasked.get_or_insert_with(|| Unmasked::new(ast)), out);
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
}

fn multiplier(item: &Item, out: &mut Sink) {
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
fn redundant_brackets(item: &Item, g: &Group, parent: Option<GroupKind>, out: &mut Sink) {
    let single =
        g.kind != GroupKind::Brace && g.seq.items.len() == 1 && g.seq.items[0].mult.is_none();
    let flattens = g.kind == GroupKind::Paren
        && item.mult.is_none()
        && matches!(parent, None | Some(GroupKind::Paren));
    if !(single || flattens) {
        return;
    }
    // The help quotes the items when they are short: quoting every level of a deep
    // nesting would make the diagnostics quadratic in the input.
    let inner = print_items_within(&g.seq.items, QUOTE_MAX);
    let why = if single {
        format!("`{}` around one item is that item", g.kind.pair())
    } else {
        "a `( )` group at this level computes the same as its items written out".to_string()
    };
    out.push(
        Diagnostic::new(Code::BracketsRedundant, g.open, "redundant brackets")
            .label(why)
            .secondary(Span::new(g.span.end - 1, g.span.end), "closed here")
            .help(match inner {
                Some(inner) => format!("write `{inner}` without the brackets"),
                None => "write the items without these brackets".to_string(),
            }),
    );
}

/// In `< >` every item reads the queues of the enclosing scope, so once one
/// item has run component `c` without a `{ }` mask, a later direct `c`
/// finds nothing: `<DD>`, `<D2>`, `<(SD)D>`.
fn starved(g: &Group, unmasked: &Unmasked<'_>, out: &mut Sink) {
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
            Atom::Group(inner) => {
                for (t, first) in taken.iter_mut().zip(unmasked.of(inner)) {
                    *t = t.or(first);
                }
            }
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

/// Where each component first runs outside any `{ }` (which would mask it), for every
/// group: computed once for the whole tree, bottom up with an explicit stack, so that
/// nested `< >` groups cost time linear in the expression at any depth.
struct Unmasked<'a> {
    memo: std::collections::HashMap<*const Group, [Option<Span>; 6]>,
    _tree: std::marker::PhantomData<&'a Ast>,
}

impl<'a> Unmasked<'a> {
    fn new(ast: &'a Ast) -> Unmasked<'a> {
        let mut memo = std::collections::HashMap::new();
        // Each frame: a group, its next item, and what its items so far run first.
        let mut stack: Vec<(&'a Group, usize, [Option<Span>; 6])> = Vec::new();
        let mut top = ast.seq.items.iter();
        loop {
            let next = match stack.last_mut() {
                Some((g, i, first)) => match g.seq.items.get(*i) {
                    Some(item) => {
                        *i += 1;
                        if let Atom::Component { component, span } = &item.atom {
                            first[component.index()].get_or_insert(*span);
                        }
                        Some(item)
                    }
                    None => {
                        let (g, _, first) = stack.pop().expect("a frame");
                        let first = if g.kind == GroupKind::Brace {
                            [None; 6]
                        } else {
                            first
                        };
                        memo.insert(g as *const Group, first);
                        if let Some((_, _, outer)) = stack.last_mut() {
                            for (o, f) in outer.iter_mut().zip(first) {
                                *o = o.or(f);
                            }
                        }
                        continue;
                    }
                },
                None => match top.next() {
                    Some(item) => Some(item),
                    None => break,
                },
            };
            if let Some(Item {
                atom: Atom::Group(g),
                ..
            }) = next
            {
                stack.push((g, 0, [None; 6]));
            }
        }
        Unmasked {
            memo,
            _tree: std::marker::PhantomData,
        }
    }

    fn of(&self, g: &Group) -> [Option<Span>; 6] {
        self.memo
            .get(&(g as *const Group))
            .copied()
            .unwrap_or([None; 6])
    }
}
