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
    /// Offset of the first byte.
    pub start: usize,
    /// Offset one past the last byte; `end >= start`.
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub const fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }

    /// Its length in bytes.
    pub fn len(self) -> usize {
        self.end - self.start
    }

    /// Whether it covers no byte (a position, such as the end of the input).
    pub fn is_empty(self) -> bool {
        self.start == self.end
    }

    /// The same bytes as a range, to slice the source with.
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

    /// The component a letter of the grammar names (`D G S T R M`), if it names one.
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

    /// The letter that names it in a crex.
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

    /// Its name in words, for messages (`indirect diffuse`).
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
    /// Its opening bracket.
    pub fn open(self) -> char {
        match self {
            GroupKind::Paren => '(',
            GroupKind::Angle => '<',
            GroupKind::Brace => '{',
        }
    }

    /// Its closing bracket.
    pub fn close(self) -> char {
        match self {
            GroupKind::Paren => ')',
            GroupKind::Angle => '>',
            GroupKind::Brace => '}',
        }
    }

    /// The kind a character opens, if it is an opening bracket.
    pub fn from_open(c: char) -> Option<GroupKind> {
        Some(match c {
            '(' => GroupKind::Paren,
            '<' => GroupKind::Angle,
            '{' => GroupKind::Brace,
            _ => return None,
        })
    }

    /// The kind a character closes, if it is a closing bracket.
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
    /// Its items; never empty (the parser rejects an empty expression).
    pub seq: Seq,
}

/// One or more items, run in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Seq {
    /// The items in source order; never empty.
    pub items: Vec<Item>,
    /// From the first item's start to the last item's end.
    pub span: Span,
}

/// An atom with an optional multiplier.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    /// What runs.
    pub atom: Atom,
    /// How often: `None` is once.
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

    /// Whether its multiplier is `*`.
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

/// What an item runs: one component, or a bracketed group.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Atom {
    /// A component letter.
    Component {
        /// The component it names.
        component: Component,
        /// The letter.
        span: Span,
    },
    /// A bracketed sequence.
    Group(Box<Group>),
}

impl Atom {
    /// Where it is written: the letter, or bracket to bracket.
    pub fn span(&self) -> Span {
        match self {
            Atom::Component { span, .. } => *span,
            Atom::Group(g) => g.span,
        }
    }

    /// Structural equality of atoms, as [`Ast::same_shape`] for trees.
    pub fn same_shape(&self, other: &Atom) -> bool {
        match (self, other) {
            (Atom::Component { component: c, .. }, Atom::Component { component: d, .. }) => c == d,
            (Atom::Group(g), Atom::Group(h)) => g.kind == h.kind && seq_shape_eq(&g.seq, &h.seq),
            _ => false,
        }
    }
}

/// A bracketed sequence and the kind of its brackets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Group {
    /// Which brackets, and so how its items run.
    pub kind: GroupKind,
    /// The items between the brackets; never empty (`()` is an error).
    pub seq: Seq,
    /// Opening bracket to closing bracket, inclusive.
    pub span: Span,
    /// The opening bracket alone.
    pub open: Span,
}

/// A multiplier after an atom: `*` or a count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mult {
    /// Which multiplier.
    pub kind: MultKind,
    /// The `*` or the digits.
    pub span: Span,
}

/// The two multipliers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultKind {
    /// `*`: repeat while the body can still find rays.
    Star,
    /// An integer, `value >= 1`; `leading_zeros` records a spelling like `01`.
    Count {
        /// How many times the atom runs, 1 to [`Limits::max_multiplier`](super::Limits::max_multiplier).
        value: u32,
        /// Whether it was written with leading zeros (`01`), which the checker lints.
        leading_zeros: bool,
    },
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
            mult_eq && x.atom.same_shape(&y.atom)
        })
}
