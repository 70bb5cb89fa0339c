//! The reference machine: the machine of `spec/semantics.md` §2, as plainly as possible.
//!
//! It walks the checked tree directly (not the plan), keeps every ray as its
//! own `String` path, runs `x k` exactly `k` times and `x*` by the letter of
//! the rule, and knows nothing of the interpreter's early exits or of the
//! optimisation passes. It is the oracle of the differential tests, so it is
//! slow on purpose: a step budget makes it give up (`None`) rather than hang
//! on large multipliers.

use super::Graph;
use crate::check::Checked;
use crate::plan::Ratio;
use crate::syntax::{Atom, Component, GroupKind, Item, MultKind, Seq};
use std::collections::BTreeSet;

/// The path strings executed for one pixel of importance `importance`, at
/// maximum depth `depth`, under `graph`; `None` when more than `max_steps`
/// component steps would run.
pub fn executed(
    checked: &Checked,
    graph: &Graph,
    depth: u32,
    importance: Ratio,
    max_steps: u64,
) -> Option<BTreeSet<String>> {
    let mut m = Machine {
        graph,
        depth: depth as usize,
        importance,
        scopes: vec![Scope {
            deferred: false,
            rays: Vec::new(),
        }],
        executed: BTreeSet::new(),
        steps_left: max_steps,
    };
    // The base pass: the camera ray's hit spawns the length-1 rays.
    let base = m.children("");
    m.scopes[0].rays.extend(base);
    m.seq(&checked.ast().seq, None)?;
    // The rest stays pending and is dropped.
    Some(m.executed)
}

/// A ray: its component and its path string (which ends with it).
type Ray = (Component, String);

struct Scope {
    /// `< >`: not part of any view.
    deferred: bool,
    rays: Vec<Ray>,
}

struct Machine<'g> {
    graph: &'g Graph,
    depth: usize,
    importance: Ratio,
    scopes: Vec<Scope>,
    executed: BTreeSet<String>,
    steps_left: u64,
}

impl Machine<'_> {
    fn children(&self, parent: &str) -> Vec<Ray> {
        if parent.len() + 1 > self.depth {
            return Vec::new();
        }
        let allowed = match parent.chars().last() {
            None => self.graph.first(),
            Some(ch) => self
                .graph
                .next(Component::from_char(ch).expect("paths hold components")),
        };
        allowed
            .iter()
            .map(|c| (c, format!("{parent}{c}")))
            .collect()
    }

    /// Run a sequence; returns how many rays it executed.
    fn seq(&mut self, seq: &Seq, mask: Option<Ratio>) -> Option<u64> {
        let mut n = 0;
        for item in &seq.items {
            n += self.item(item, mask)?;
        }
        Some(n)
    }

    fn item(&mut self, item: &Item, mask: Option<Ratio>) -> Option<u64> {
        match item.mult.map(|m| m.kind) {
            None => self.atom(&item.atom, mask),
            Some(MultKind::Count { value, .. }) => {
                let mut n = 0;
                for _ in 0..value {
                    n += self.atom(&item.atom, mask)?;
                }
                Some(n)
            }
            Some(MultKind::Star) => {
                let components = crate::plan::lower_components(item);
                let mut total = 0;
                loop {
                    let n = self.atom(&item.atom, mask)?;
                    total += n;
                    let holds = self
                        .scopes
                        .iter()
                        .filter(|s| !s.deferred)
                        .any(|s| s.rays.iter().any(|(c, _)| components.contains(*c)));
                    if !(holds && n > 0) {
                        return Some(total);
                    }
                }
            }
        }
    }

    fn atom(&mut self, atom: &Atom, mask: Option<Ratio>) -> Option<u64> {
        match atom {
            Atom::Component { component, .. } => self.step(*component, mask),
            Atom::Group(g) => {
                self.scopes.push(Scope {
                    deferred: g.kind == GroupKind::Angle,
                    rays: Vec::new(),
                });
                let mut n = 0;
                if g.kind == GroupKind::Brace {
                    let count = g.seq.items.len() as u64;
                    for (k, item) in g.seq.items.iter().enumerate() {
                        let threshold = Ratio::new(k as u64, count).expect("count >= 1");
                        n += self.item(item, Some(threshold))?;
                    }
                } else {
                    n = self.seq(&g.seq, mask)?;
                }
                let closed = self.scopes.pop().expect("pushed above");
                self.scopes
                    .last_mut()
                    .expect("the top level is never popped")
                    .rays
                    .extend(closed.rays);
                Some(n)
            }
        }
    }

    /// Execute component `c`: every admitted `c` ray in the view now.
    fn step(&mut self, c: Component, mask: Option<Ratio>) -> Option<u64> {
        self.steps_left = self.steps_left.checked_sub(1)?;
        let admitted = mask.is_none_or(|t| self.importance > t);
        if !admitted {
            return Some(0);
        }
        let mut taken = Vec::new();
        for scope in self.scopes.iter_mut().filter(|s| !s.deferred) {
            let (mine, rest): (Vec<Ray>, Vec<Ray>) = std::mem::take(&mut scope.rays)
                .into_iter()
                .partition(|(k, _)| *k == c);
            scope.rays = rest;
            taken.extend(mine);
        }
        let mut spawned = Vec::new();
        for (_, path) in &taken {
            assert!(self.executed.insert(path.clone()), "a ray runs once");
            spawned.extend(self.children(path));
        }
        self.scopes
            .last_mut()
            .expect("the top level is never popped")
            .rays
            .extend(spawned);
        Some(taken.len() as u64)
    }
}
