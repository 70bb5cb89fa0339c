//! The planner: [`Checked`](crate::check::Checked) → [`Plan`], a flat list of ray-queue instructions.
//!
//! A plan is what the interpreter ([`crate::machine::run`]) executes, over
//! abstract rays (path strings) in the verifier and over real rays in the
//! tracer. It is flat, with structured loops (`Repeat … EndRepeat`), so that
//! the interpreter needs no recursion and a printed plan reads top to bottom.
//!
//! Lowering never unrolls: `D4096` is one `Repeat` around one `Exec`, so the
//! size of a plan is linear in the size of the expression whatever its
//! multipliers. How often a loop body actually runs is bounded by the maximum
//! depth (see [`Plan::bound`]), which belongs to the ray backend, not to the
//! plan.

mod band;
mod lower;
pub mod optimize;
mod print;
mod ratio;

pub use band::{Band, BraceGroup, bands};
pub(crate) use lower::components as lower_components;
pub use lower::lower;
pub use optimize::{Pass, PassReport, optimize};
pub use ratio::Ratio;

use crate::syntax::{Component, Span};
use std::fmt;

/// A set of components, as a bit set indexed by [`Component::index`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ComponentSet(u8);

impl ComponentSet {
    /// No component.
    pub const EMPTY: ComponentSet = ComponentSet(0);
    /// All six components.
    pub const ALL: ComponentSet = ComponentSet(0b11_1111);

    /// The set of `c` alone.
    pub fn of(c: Component) -> ComponentSet {
        ComponentSet(1 << c.index())
    }

    /// Whether `c` is a member.
    pub fn contains(self, c: Component) -> bool {
        self.0 & (1 << c.index()) != 0
    }

    /// Add `c` (no change if it is a member).
    pub fn insert(&mut self, c: Component) {
        self.0 |= 1 << c.index();
    }

    /// The components of either set.
    pub fn union(self, other: ComponentSet) -> ComponentSet {
        ComponentSet(self.0 | other.0)
    }

    /// The components of both sets.
    pub fn intersection(self, other: ComponentSet) -> ComponentSet {
        ComponentSet(self.0 & other.0)
    }

    /// Whether it has no member.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Its number of members, 0 to 6.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// The members in canonical order (`D G S T R M`).
    pub fn iter(self) -> impl Iterator<Item = Component> {
        Component::ALL
            .into_iter()
            .filter(move |c| self.contains(*c))
    }
}

impl FromIterator<Component> for ComponentSet {
    fn from_iter<I: IntoIterator<Item = Component>>(iter: I) -> ComponentSet {
        let mut set = ComponentSet::EMPTY;
        for c in iter {
            set.insert(c);
        }
        set
    }
}

impl fmt::Display for ComponentSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.iter() {
            write!(f, "{c}")?;
        }
        Ok(())
    }
}

impl serde::Serialize for ComponentSet {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Which rays of a step's components the step may take, by the importance
/// `I` of their pixel: item `k` of `n` of a `{ }` group admits `I > (k-1)/n`.
/// Groups `{ }` do not nest, so a step has at most one threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mask {
    /// Every ray, whatever its pixel's importance: the mask of every step outside `{ }`.
    All,
    /// Strictly above: `I > threshold`.
    Above(Ratio),
}

impl Mask {
    /// Whether a ray of a pixel of importance `importance` may be taken.
    pub fn admits(self, importance: Ratio) -> bool {
        match self {
            Mask::All => true,
            Mask::Above(t) => importance > t,
        }
    }
}

/// The two kinds of scope the three kinds of group open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScopeKind {
    /// `( )` and `{ }`: the scope's queues join the view.
    Overlay,
    /// `< >`: spawned rays are held out of every view until the scope closes.
    Buffer,
}

/// How often a loop body runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Repeat {
    /// `x k`.
    Times(u32),
    /// `x*`: again while the view holds rays of `components` (those the body
    /// executes) and the last run executed at least one ray.
    UntilEmpty {
        /// The components the body executes.
        components: ComponentSet,
    },
}

/// One instruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// The camera rays: always first, not part of the crex; their children
    /// are the length-1 rays, put into the global queues.
    Base,
    /// Take every ray of `components` in the view, at the start of the step,
    /// that `mask` admits; trace them; put their children into the sink.
    Exec {
        /// The components it takes.
        components: ComponentSet,
        /// Which of their pixels it takes them from.
        mask: Mask,
    },
    /// Open a scope; its queues are the sink until the matching `Close`.
    Open(ScopeKind),
    /// Close the innermost scope and move its rays to the parent's sink.
    Close,
    /// Run the instructions up to `end` (the matching `EndRepeat`) as a loop body.
    Repeat {
        /// How often.
        repeat: Repeat,
        /// The index of the matching `EndRepeat`.
        end: usize,
    },
    /// The end of the loop body opened at `start`.
    EndRepeat {
        /// The index of the matching `Repeat`.
        start: usize,
    },
    /// Compute the importance map (once: at the first `{` reached).
    ImportanceMap,
    /// Drop every pending ray: the selective truncation.
    DropPending,
}

/// An instruction with the span of the source it comes from (empty for
/// `Base` and `DropPending`, which no source text writes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Instr {
    /// What it does.
    pub op: Op,
    /// Where in the source.
    pub span: Span,
}

/// A ray-queue execution plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    source: String,
    instrs: Vec<Instr>,
    braces: Vec<BraceGroup>,
}

impl Plan {
    /// The canonical spelling of the expression the plan was lowered from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The instructions in execution order; `Base` first.
    pub fn instrs(&self) -> &[Instr] {
        &self.instrs
    }

    /// The `{ }` groups of the source expression, in source order, each once however
    /// often it repeats (`{ }` never nests). Optimisation passes keep them as lowered:
    /// they describe what the expression asks of each importance band, even where a pass
    /// removed a step that a scene cannot feed.
    pub fn brace_groups(&self) -> &[BraceGroup] {
        &self.braces
    }

    /// The importance bands of the source's `{ }` groups, ascending; one band (all of
    /// `[0, 1]`) without any.
    pub fn brace_bands(&self) -> Vec<Band> {
        let thresholds: Vec<Ratio> = self
            .braces
            .iter()
            .flat_map(BraceGroup::thresholds)
            .collect();
        bands(&thresholds)
    }

    /// Every threshold of every mask, ascending, without duplicates: the
    /// boundaries of the importance bands.
    pub fn thresholds(&self) -> Vec<Ratio> {
        let mut out: Vec<Ratio> = self
            .instrs
            .iter()
            .filter_map(|i| match i.op {
                Op::Exec {
                    mask: Mask::Above(t),
                    ..
                } => Some(t),
                _ => None,
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }

    /// The components some `Exec` executes.
    pub fn components(&self) -> ComponentSet {
        self.instrs
            .iter()
            .filter_map(|i| match i.op {
                Op::Exec { components, .. } => Some(components),
                _ => None,
            })
            .fold(ComponentSet::EMPTY, ComponentSet::union)
    }

    /// An upper bound on the instructions the interpreter dispatches at
    /// maximum depth `depth`, saturating at `u128::MAX`.
    ///
    /// Why a loop body runs at most `depth + 1` times, whatever its count:
    /// fix a pixel and let `E` be the components of the body's steps whose
    /// mask admits it. Every step of the body runs at least once per run (an
    /// inner loop runs its body at least once), every step sees the loop's
    /// view (views only grow inward), and a step of component `c` takes every
    /// `c` ray in its view; so a run executes every `E` ray that was in the
    /// view when the run started. What the run leaves in the view is the
    /// children of executed rays, one longer than their parents. Hence the
    /// shortest `E` ray in view grows by one with every run that executes one
    /// of this pixel's rays; lengths lie in `1..=depth`, so at most `depth`
    /// runs execute anything. A run that executes nothing takes and spawns
    /// nothing, and its scopes open and close empty: the state after it is
    /// the state before it, so every later run executes nothing as well, and
    /// the interpreter stops the loop there (after at most `depth + 1` runs).
    pub fn bound(&self, depth: u32) -> u128 {
        let per_loop = u128::from(depth) + 1;
        let mut factors: Vec<u128> = vec![1];
        let mut total: u128 = 0;
        for instr in &self.instrs {
            let outer = *factors
                .last()
                .expect("the outermost factor is never popped");
            match instr.op {
                Op::Repeat { repeat, .. } => {
                    total = total.saturating_add(outer);
                    let runs = match repeat {
                        Repeat::Times(k) => per_loop.min(u128::from(k)),
                        Repeat::UntilEmpty { .. } => per_loop,
                    };
                    factors.push(outer.saturating_mul(runs));
                }
                Op::EndRepeat { .. } => {
                    total = total.saturating_add(outer);
                    factors.pop();
                }
                _ => total = total.saturating_add(outer),
            }
        }
        total
    }

    pub(crate) fn from_parts(source: String, instrs: Vec<Instr>, braces: Vec<BraceGroup>) -> Plan {
        let plan = Plan {
            source,
            instrs,
            braces,
        };
        debug_assert!(plan.well_formed(), "malformed plan: {plan}");
        plan
    }

    /// Scopes and loops nest, loop targets point at each other, `Base` comes
    /// first and `DropPending` last.
    pub fn well_formed(&self) -> bool {
        let mut stack: Vec<(bool, usize)> = Vec::new();
        for (pc, i) in self.instrs.iter().enumerate() {
            match i.op {
                Op::Base if pc != 0 => return false,
                Op::DropPending if pc + 1 != self.instrs.len() => return false,
                Op::Open(_) => stack.push((false, pc)),
                Op::Close if stack.pop().is_none_or(|(is_loop, _)| is_loop) => return false,
                Op::Repeat { end, .. } => {
                    if self.instrs.get(end).map(|e| e.op) != Some(Op::EndRepeat { start: pc }) {
                        return false;
                    }
                    stack.push((true, pc));
                }
                Op::EndRepeat { start } => match stack.pop() {
                    Some((true, s)) if s == start => {}
                    _ => return false,
                },
                _ => {}
            }
        }
        stack.is_empty()
            && self.instrs.first().map(|i| i.op) == Some(Op::Base)
            && self.instrs.last().map(|i| i.op) == Some(Op::DropPending)
    }
}
