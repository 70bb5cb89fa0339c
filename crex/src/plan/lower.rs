//! Lowering: the checked tree → the instruction list, one item at a time.

use super::{BraceGroup, ComponentSet, Instr, Mask, Op, Plan, Ratio, Repeat, ScopeKind};
use crate::check::Checked;
use crate::syntax::{Atom, GroupKind, Item, MultKind, Seq, Span};

/// Lower a checked expression. Never unrolls: the plan is linear in the
/// expression's size. Recursion depth is the bracket nesting, which the
/// parser bounds (see `Limits::NESTING_CEILING`).
pub fn lower(checked: &Checked) -> Plan {
    let mut l = Lowering {
        out: vec![Instr {
            op: Op::Base,
            span: Span::default(),
        }],
        importance_emitted: false,
        braces: Vec::new(),
    };
    l.seq(&checked.ast().seq, Mask::All);
    let end = checked.ast().seq.span.end;
    l.out.push(Instr {
        op: Op::DropPending,
        span: Span::new(end, end),
    });
    Plan::from_parts(checked.canonical(), l.out, l.braces)
}

struct Lowering {
    out: Vec<Instr>,
    importance_emitted: bool,
    braces: Vec<BraceGroup>,
}

impl Lowering {
    fn push(&mut self, op: Op, span: Span) -> usize {
        self.out.push(Instr { op, span });
        self.out.len() - 1
    }

    fn seq(&mut self, seq: &Seq, mask: Mask) {
        for item in &seq.items {
            self.item(item, mask);
        }
    }

    fn item(&mut self, item: &Item, mask: Mask) {
        let repeat = match item.mult.map(|m| m.kind) {
            None | Some(MultKind::Count { value: 1, .. }) => None,
            Some(MultKind::Count { value, .. }) => Some(Repeat::Times(value)),
            Some(MultKind::Star) => Some(Repeat::UntilEmpty {
                components: components(item),
            }),
        };
        let Some(repeat) = repeat else {
            return self.atom(&item.atom, mask);
        };
        let start = self.push(Op::Repeat { repeat, end: 0 }, item.span);
        self.atom(&item.atom, mask);
        let end = self.push(Op::EndRepeat { start }, item.span);
        self.out[start].op = Op::Repeat { repeat, end };
    }

    fn atom(&mut self, atom: &Atom, mask: Mask) {
        match atom {
            Atom::Component { component, span } => {
                self.push(
                    Op::Exec {
                        components: ComponentSet::of(*component),
                        mask,
                    },
                    *span,
                );
            }
            Atom::Group(g) => {
                let kind = match g.kind {
                    GroupKind::Paren | GroupKind::Brace => ScopeKind::Overlay,
                    GroupKind::Angle => ScopeKind::Buffer,
                };
                if g.kind == GroupKind::Brace && !self.importance_emitted {
                    self.importance_emitted = true;
                    self.push(Op::ImportanceMap, g.open);
                }
                self.push(Op::Open(kind), g.open);
                if g.kind == GroupKind::Brace {
                    self.braces.push(BraceGroup {
                        items: g.seq.items.iter().map(crate::syntax::print_item).collect(),
                    });
                    let n = g.seq.items.len() as u64;
                    for (k, item) in g.seq.items.iter().enumerate() {
                        let t = Ratio::new(k as u64, n).expect("a group has items");
                        self.item(item, Mask::Above(t));
                    }
                } else {
                    self.seq(&g.seq, mask);
                }
                let close = Span::new(g.span.end - 1, g.span.end);
                self.push(Op::Close, close);
            }
        }
    }
}

/// The components an item executes, at any depth.
pub(crate) fn components(item: &Item) -> ComponentSet {
    let mut set = ComponentSet::EMPTY;
    let mut stack = vec![item];
    while let Some(i) = stack.pop() {
        match &i.atom {
            Atom::Component { component, .. } => set.insert(*component),
            Atom::Group(g) => stack.extend(&g.seq.items),
        }
    }
    set
}
