//! The abstract syntax tree of a crex, with a byte span on every node.
//!
//! The tree is exactly what was written: multipliers keep their spelling
//! (leading zeros), brackets are kept even where redundant, so that the
//! checker can lint them and diagnostics can point at them. Equality of
//! trees ignores spans (see [`Ast::same_shape`]) only where a caller asks for
//! it; the derived `PartialEq` compares spans too.

use std::fmt;

/// A half-open byte range `start..end` into the source expression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub const fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }

    pub fn len(self) -> usize {
        self.end - self.start
    }

    pub fn is_empty(self) -> bool {
        self.start == self.end
    }

    pub fn range(self) -> std::ops::Range<usize> {
        self.start..self.end
    }
}

impl fmt::Display for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// A light-transport component: the material lobe a ray was sampled from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Component {
    /// Indirect diffuse.
    D,
    /// Indirect glossy.
    G,
    /// Indirect specular.
    S,
    /// Transmission through glass or another dielectric.
    T,
    /// Reflection off glass or another dielectric.
    R,
    /// Perfect mirror.
    M,
}

impl Component {
    /// All components, in the canonical order of the paper's full crex `DGSTRM`.
    pub const ALL: [Component; 6] = [
        Component::D,
        Component::G,
        Component::S,
        Component::T,
        Component::R,
        Component::M,
    ];

    pub fn from_char(c: char) -> Option<Component> {
        Some(match c {
            'D' => Component::D,
            'G' => Component::G,
            'S' => Component::S,
            'T' => Component::T,
            'R' => Component::R,
            'M' => Component::M,
            _ => return None,
        })
    }

    pub fn as_char(self) -> char {
        match self {
            Component::D => 'D',
            Component::G => 'G',
            Component::S => 'S',
            Component::T => 'T',
            Component::R => 'R',
            Component::M => 'M',
        }
    }

    /// Position in [`Component::ALL`]; used to index per-component queues.
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Component::D => "indirect diffuse",
            Component::G => "indirect glossy",
            Component::S => "indirect specular",
            Component::T => "dielectric transmission",
            Component::R => "dielectric reflection",
            Component::M => "mirror",
        }
    }
}

impl fmt::Display for Component {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.as_char())
    }
}

/// The three kinds of group.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum GroupKind {
    /// `( )`: later items see what earlier items spawned.
    Paren,
    /// `< >`: spawned rays are held back until the group ends.
    Angle,
    /// `{ }`: like `( )`, with item `k` of `n` masked to importance `> (k-1)/n`.
    Brace,
}

impl GroupKind {
    pub fn open(self) -> char {
        match self {
            GroupKind::Paren => '(',
            GroupKind::Angle => '<',
            GroupKind::Brace => '{',
        }
    }

    pub fn close(self) -> char {
        match self {
            GroupKind::Paren => ')',
            GroupKind::Angle => '>',
            GroupKind::Brace => '}',
        }
    }

    pub fn from_open(c: char) -> Option<GroupKind> {
        Some(match c {
            '(' => GroupKind::Paren,
            '<' => GroupKind::Angle,
            '{' => GroupKind::Brace,
            _ => return None,
        })
    }

    pub fn from_close(c: char) -> Option<GroupKind> {
        Some(match c {
            ')' => GroupKind::Paren,
            '>' => GroupKind::Angle,
            '}' => GroupKind::Brace,
            _ => return None,
        })
    }
}

/// A whole expression: the top-level sequence.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ast {
    pub seq: Seq,
}

/// One or more items, run in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Seq {
    pub items: Vec<Item>,
    /// From the first item's start to the last item's end.
    pub span: Span,
}

/// An atom with an optional multiplier.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    pub atom: Atom,
    pub mult: Option<Mult>,
    /// The atom and its multiplier.
    pub span: Span,
}

impl Item {
    /// How many times the item runs when its multiplier is a count (1 without one).
    pub fn count(&self) -> Option<u32> {
        match &self.mult {
            None => Some(1),
            Some(Mult {
                kind: MultKind::Count { value, .. },
                ..
            }) => Some(*value),
            Some(Mult {
                kind: MultKind::Star,
                ..
            }) => None,
        }
    }

    pub fn is_star(&self) -> bool {
        matches!(
            self.mult,
            Some(Mult {
                kind: MultKind::Star,
                ..
            })
        )
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Atom {
    Component { component: Component, span: Span },
    Group(Box<Group>),
}

impl Atom {
    pub fn span(&self) -> Span {
        match self {
            Atom::Component { span, .. } => *span,
            Atom::Group(g) => g.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Group {
    pub kind: GroupKind,
    pub seq: Seq,
    /// Opening bracket to closing bracket, inclusive.
    pub span: Span,
    /// The opening bracket alone.
    pub open: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mult {
    pub kind: MultKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultKind {
    /// `*`: repeat while the body can still find rays.
    Star,
    /// An integer, `value >= 1`; `leading_zeros` records a spelling like `01`.
    Count { value: u32, leading_zeros: bool },
}

impl Ast {
    /// Structural equality: the same tree, whatever the spans and spellings
    /// (`D01` and `D1` have the same shape).
    pub fn same_shape(&self, other: &Ast) -> bool {
        seq_shape_eq(&self.seq, &other.seq)
    }

    /// Visit every item, depth first, with the chain of enclosing groups
    /// (innermost last). Iterative, so a tree of any depth is safe.
    pub fn walk<'a>(&'a self, mut f: impl FnMut(&'a Item, &[&'a Group])) {
        let mut groups: Vec<&'a Group> = Vec::new();
        // Each frame: the items still to visit at one nesting level.
        let mut stack: Vec<std::slice::Iter<'a, Item>> = vec![self.seq.items.iter()];
        while let Some(top) = stack.last_mut() {
            match top.next() {
                Some(item) => {
                    f(item, &groups);
                    if let Atom::Group(g) = &item.atom {
                        groups.push(g);
                        stack.push(g.seq.items.iter());
                    }
                }
                None => {
                    stack.pop();
                    groups.pop();
                }
            }
        }
    }
}

fn seq_shape_eq(a: &Seq, b: &Seq) -> bool {
    a.items.len() == b.items.len()
        && a.items.iter().zip(&b.items).all(|(x, y)| {
            let mult_eq = match (&x.mult, &y.mult) {
                (None, None) => true,
                (Some(m), Some(n)) => match (m.kind, n.kind) {
                    (MultKind::Star, MultKind::Star) => true,
                    (MultKind::Count { value: v, .. }, MultKind::Count { value: w, .. }) => v == w,
                    _ => false,
                },
                _ => false,
            };
            mult_eq
                && match (&x.atom, &y.atom) {
                    (
                        Atom::Component { component: c, .. },
                        Atom::Component { component: d, .. },
                    ) => c == d,
                    (Atom::Group(g), Atom::Group(h)) => {
                        g.kind == h.kind && seq_shape_eq(&g.seq, &h.seq)
                    }
                    _ => false,
                }
        })
}
