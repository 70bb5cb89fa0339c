//! The checker: the static rules the parser cannot see and the lints.
//!
//! [`check`] is the only way to make a [`Checked`] expression, and later
//! stages (the planner, the verifier, the renderer) accept nothing else, so
//! no unchecked tree ever reaches them.

pub mod diagnostic;
mod explain;
mod lints;

pub use diagnostic::{Code, Diagnostic, Label, Severity};
pub use explain::explain;

use crate::syntax::{Ast, Atom, Component, Group, GroupKind, Limits, Parser, Seq};

/// The most lints kept for one expression: a line of a million items can raise a million,
/// which nobody reads and which would take a kilobyte of memory each. The rest are counted
/// ([`Checked::omitted`]); errors are all kept.
pub const MAX_LINTS: usize = 1000;

/// A crex that passed every static rule. It may carry warnings.
#[derive(Clone, Debug)]
pub struct Checked {
    ast: Ast,
    warnings: Vec<Diagnostic>,
    omitted: usize,
}

impl Checked {
    /// The checked tree, as parsed.
    pub fn ast(&self) -> &Ast {
        &self.ast
    }

    /// The lints it raised, ordered by position: the first [`MAX_LINTS`] found.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// How many lints it raised beyond [`MAX_LINTS`], not kept.
    pub fn omitted(&self) -> usize {
        self.omitted
    }

    /// The canonical spelling.
    pub fn canonical(&self) -> String {
        crate::syntax::print(&self.ast)
    }

    /// The pre-selective guidance: the top-level items before the one that holds the
    /// first `{`, as an expression of its own (`TTM` of `TTM{RSGDTTRSG}`, `MT` of
    /// `M T(D{S})`). `None` when the expression has no `{ }` or starts with one, so
    /// that nothing comes before the importance map.
    ///
    /// A prefix of a checked sequence passes every static rule (each rule is about one
    /// item and what it contains), so the result is checked without new errors; its
    /// warnings are the lints of the prefix alone.
    pub fn pre_selective(&self) -> Option<Checked> {
        let items = &self.ast.seq.items;
        let first = items.iter().position(|item| holds_brace(&item.atom))?;
        if first == 0 {
            return None;
        }
        let prefix = Ast {
            seq: Seq {
                items: items[..first].to_vec(),
                span: items[0].span.to(items[first - 1].span),
            },
        };
        Some(check(prefix).expect("a prefix of a checked expression passes every rule"))
    }
}

/// Whether `atom` is or contains a `{ }` group.
fn holds_brace(atom: &Atom) -> bool {
    match atom {
        Atom::Component { .. } => false,
        Atom::Group(g) => {
            g.kind == GroupKind::Brace || g.seq.items.iter().any(|i| holds_brace(&i.atom))
        }
    }
}

/// Apply the static rules and lints to a parsed tree. On failure every
/// diagnostic (errors and warnings) is returned, ordered by position.
pub fn check(ast: Ast) -> Result<Checked, Vec<Diagnostic>> {
    let mut diagnostics = rules(&ast);
    let has_errors = !diagnostics.is_empty();
    let mut lints = lints::Sink::default();
    lints::lints(&ast, &mut lints);
    diagnostics.extend(lints.kept);
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end, d.code));
    if has_errors {
        Err(diagnostics)
    } else {
        Ok(Checked {
            ast,
            warnings: diagnostics,
            omitted: lints.omitted,
        })
    }
}

/// Parse and check source bytes (which need not be UTF-8).
pub fn check_bytes(src: &[u8], limits: Limits) -> Result<Checked, Vec<Diagnostic>> {
    match Parser::new(limits).parse_bytes(src) {
        Ok(ast) => check(ast),
        Err(e) => Err(vec![Diagnostic::from_syntax(&e)]),
    }
}

/// Parse and check with the default limits.
pub fn check_str(src: &str) -> Result<Checked, Vec<Diagnostic>> {
    check_bytes(src.as_bytes(), Limits::default())
}

/// Lints that need a scene: every component of the crex that no material
/// of `scene` can produce (`producible` says which can). Such a step never
/// receives a ray there; the planner removes it for that scene. The first
/// [`MAX_LINTS`], and how many more there are.
pub fn scene_lints(
    checked: &Checked,
    producible: impl Fn(Component) -> bool,
    scene: &str,
) -> (Vec<Diagnostic>, usize) {
    let mut out = lints::Sink::default();
    checked.ast.walk(|item, _| {
        if let Atom::Component { component, span } = &item.atom {
            if !producible(*component) {
                out.push(
                    Diagnostic::new(
                        Code::ComponentUnproducible,
                        *span,
                        format!("`{component}` never receives a ray in scene `{scene}`"),
                    )
                    .label(format!(
                        "no material of `{scene}` has a lobe for it ({})",
                        component.name()
                    ))
                    .help(
                        "remove it, or keep it for other scenes: rendering this scene prunes the step and costs nothing",
                    ),
                );
            }
        }
    });
    (out.kept, out.omitted)
}

/// The rules about `{ }`: no `*` and no `{ }` anywhere inside one.
fn rules(ast: &Ast) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    // Each item with the outermost `{ }` around it, if any: kept per level of an explicit
    // stack, so that the check is linear in the expression at any depth.
    let mut stack: Vec<(std::slice::Iter<'_, crate::syntax::Item>, Option<&Group>)> =
        vec![(ast.seq.items.iter(), None)];
    while let Some((items, outer)) = stack.last_mut() {
        let outer = *outer;
        let Some(item) = items.next() else {
            stack.pop();
            continue;
        };
        if let Atom::Group(g) = &item.atom {
            let inner = outer.or((g.kind == GroupKind::Brace).then_some(&**g));
            stack.push((g.seq.items.iter(), inner));
        }
        let Some(brace) = outer else {
            continue;
        };
        if let Some(star) = item.mult.filter(|_| item.is_star()) {
            out.push(
                Diagnostic::new(Code::StarInBraces, star.span, "`*` inside `{ }`")
                    .label("repeats until no rays remain")
                    .secondary(brace.open, "inside this `{`")
                    .help(
                        "the work of a `{ }` group must be bounded per importance band: use a \
                         count such as `2`, or move the `*` outside, as in `{D}*`",
                    ),
            );
        }
        if let Atom::Group(g) = &item.atom {
            if g.kind == GroupKind::Brace {
                out.push(
                    Diagnostic::new(Code::BracesNested, g.open, "`{ }` inside `{ }`")
                        .label("this `{` is inside another")
                        .secondary(brace.open, "the enclosing `{` opens here")
                        .help(
                            "importance modulates one level of items: use `( )` for the inner \
                             group, or put the two `{ }` groups one after the other",
                        ),
                );
            }
        }
    }
    out
}
