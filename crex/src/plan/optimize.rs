//! Plan optimisations. Each pass keeps the executed-path language; the
//! verifier ([`crate::verify::optimize`]) checks that in debug builds and
//! in the tests, pass by pass.

use super::{ComponentSet, Instr, Mask, Op, Plan, Repeat, ScopeKind};
use crate::machine::Graph;
use crate::syntax::Span;

/// The passes, in the order [`optimize`] runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pass {
    /// `< >` groups of plain steps become one `Exec` of all their components.
    BatchBuffers,
    /// Steps of components the transition graph cannot produce are removed.
    RemoveUnproducible,
    /// A loop whose body cannot feed itself runs its body once.
    CollapseRepeats,
}

impl Pass {
    /// Every pass, in the order [`optimize`] runs them.
    pub const ALL: [Pass; 3] = [
        Pass::BatchBuffers,
        Pass::RemoveUnproducible,
        Pass::CollapseRepeats,
    ];

    /// Its name in the `plan` listing and JSON: `batch-buffers`.
    pub fn name(self) -> &'static str {
        match self {
            Pass::BatchBuffers => "batch-buffers",
            Pass::RemoveUnproducible => "remove-unproducible",
            Pass::CollapseRepeats => "collapse-repeats",
        }
    }

    /// Apply the pass alone to `plan` for scenes with transition graph `graph`: the new plan,
    /// with its loops relinked, and what the pass changed.
    pub fn run(self, plan: &Plan, graph: &Graph) -> (Plan, PassReport) {
        let mut removed = Vec::new();
        let instrs = match self {
            Pass::BatchBuffers => batch_buffers(&plan.instrs, &mut removed),
            Pass::RemoveUnproducible => remove_unproducible(&plan.instrs, graph, &mut removed),
            Pass::CollapseRepeats => collapse_repeats(&plan.instrs, graph, &mut removed),
        };
        let plan = Plan::from_parts(plan.source.clone(), relink(instrs), plan.braces.clone());
        (
            plan,
            PassReport {
                pass: self,
                removed,
            },
        )
    }
}

/// What one pass changed: one line per rewrite, naming the source span.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PassReport {
    /// The pass.
    pub pass: Pass,
    /// Its rewrites in plan order; empty when it changed nothing.
    pub removed: Vec<Removal>,
}

/// One rewrite of a pass.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Removal {
    /// The source of the instructions it removed or merged.
    pub span: Span,
    /// What it did, in words, for the listing.
    pub what: String,
}

/// Run every pass in order. The plan is specific to `graph` afterwards.
pub fn optimize(plan: &Plan, graph: &Graph) -> (Plan, Vec<PassReport>) {
    let mut plan = plan.clone();
    let mut reports = Vec::new();
    for pass in Pass::ALL {
        let (next, report) = pass.run(&plan, graph);
        plan = next;
        reports.push(report);
    }
    (plan, reports)
}

/// Recompute every loop's `end`/`start` after instructions moved.
fn relink(mut instrs: Vec<Instr>) -> Vec<Instr> {
    let mut open = Vec::new();
    for pc in 0..instrs.len() {
        match instrs[pc].op {
            Op::Repeat { .. } => open.push(pc),
            Op::EndRepeat { .. } => {
                let start = open.pop().expect("loops are balanced");
                instrs[pc].op = Op::EndRepeat { start };
                if let Op::Repeat { repeat, .. } = instrs[start].op {
                    instrs[start].op = Op::Repeat { repeat, end: pc };
                }
            }
            _ => {}
        }
    }
    instrs
}

/// The index of the instruction that closes the scope or loop opened at `pc`.
fn matching(instrs: &[Instr], pc: usize) -> usize {
    let mut depth = 0usize;
    for (i, instr) in instrs.iter().enumerate().skip(pc) {
        match instr.op {
            Op::Open(_) | Op::Repeat { .. } => depth += 1,
            Op::Close | Op::EndRepeat { .. } => {
                depth -= 1;
                if depth == 0 {
                    return i;
                }
            }
            _ => {}
        }
    }
    unreachable!("a well-formed plan closes every scope and loop")
}

/// `< s >` where `s` holds only steps (and loops around single steps) under
/// one mask → one `Exec` of the union, without the buffer.
///
/// Why it is exact: every item of `s` takes from the parent's view and puts
/// into the buffer, which no step of `s` sees; so the first step of `c` takes
/// every admitted `c` ray of the view at the group's start, and every later
/// step of `c` (a repeat, or `c` written twice) finds none — nothing of `s`
/// adds to the view. One step of the union taking from the same view takes
/// the same rays; its children, put straight into the parent's sink, are
/// where closing the buffer would have moved them, and the one step does not
/// take its own children.
fn batch_buffers(instrs: &[Instr], removed: &mut Vec<Removal>) -> Vec<Instr> {
    let mut out = Vec::with_capacity(instrs.len());
    let mut pc = 0;
    while pc < instrs.len() {
        if instrs[pc].op == Op::Open(ScopeKind::Buffer) {
            let close = matching(instrs, pc);
            if let Some((components, mask)) = plain_steps(&instrs[pc + 1..close]) {
                let span = instrs[pc].span.to(instrs[close].span);
                out.push(Instr {
                    op: Op::Exec { components, mask },
                    span,
                });
                removed.push(Removal {
                    span,
                    what: format!(
                        "buffer of {} instructions → one exec {components}",
                        close + 1 - pc
                    ),
                });
                pc = close + 1;
                continue;
            }
        }
        out.push(instrs[pc]);
        pc += 1;
    }
    out
}

/// The union of the components, when `body` is only `Exec`s and loops
/// around `Exec`s, all under one mask.
fn plain_steps(body: &[Instr]) -> Option<(ComponentSet, Mask)> {
    let mut set = ComponentSet::EMPTY;
    let mut mask = None;
    for i in body {
        match i.op {
            Op::Exec {
                components,
                mask: m,
            } => {
                if *mask.get_or_insert(m) != m {
                    return None;
                }
                set = set.union(components);
            }
            Op::Repeat { .. } | Op::EndRepeat { .. } => {}
            _ => return None,
        }
    }
    mask.map(|m| (set, m))
}

/// Components no ray can have under `graph` are never in any queue, so a
/// step of them takes nothing. Loops and scopes left empty go too: an empty
/// scope moves nothing, and an empty loop body executes nothing.
fn remove_unproducible(instrs: &[Instr], graph: &Graph, removed: &mut Vec<Removal>) -> Vec<Instr> {
    let producible = graph.producible();
    let mut out: Vec<Instr> = Vec::with_capacity(instrs.len());
    for i in instrs {
        match i.op {
            Op::Exec { components, mask } => {
                let kept = components.intersection(producible);
                let gone = ComponentSet(components.0 & !producible.0);
                if !gone.is_empty() {
                    removed.push(Removal {
                        span: i.span,
                        what: format!("exec {gone}: the graph never produces {gone}"),
                    });
                }
                if !kept.is_empty() {
                    out.push(Instr {
                        op: Op::Exec {
                            components: kept,
                            mask,
                        },
                        span: i.span,
                    });
                }
            }
            Op::Repeat {
                repeat: Repeat::UntilEmpty { components },
                end,
            } => out.push(Instr {
                op: Op::Repeat {
                    repeat: Repeat::UntilEmpty {
                        components: components.intersection(producible),
                    },
                    end,
                },
                span: i.span,
            }),
            Op::Close | Op::EndRepeat { .. } => {
                let empty = out.last().is_some_and(|last| {
                    matches!(
                        (last.op, i.op),
                        (Op::Open(_), Op::Close) | (Op::Repeat { .. }, Op::EndRepeat { .. })
                    )
                });
                if empty {
                    let opened = out.pop().expect("checked above");
                    removed.push(Removal {
                        span: opened.span.to(i.span),
                        what: format!("`{}` left with nothing to run", opened.op),
                    });
                } else {
                    out.push(*i);
                }
            }
            _ => out.push(*i),
        }
    }
    out
}

/// A loop whose body cannot feed itself runs once: after the first run the
/// view holds no ray the body would take (see `Plan::bound` for why a run
/// takes every admitted ray of its components that was in view), and the
/// body's children do not reach the view either, because
/// - the loop is directly inside a `< >` buffer (its sink is in no view), or
/// - the graph lets no component of the body follow a component of the body.
///
/// So the second run executes nothing, and nothing after it either.
fn collapse_repeats(instrs: &[Instr], graph: &Graph, removed: &mut Vec<Removal>) -> Vec<Instr> {
    let mut drop = vec![false; instrs.len()];
    let mut scopes: Vec<ScopeKind> = Vec::new();
    for (pc, i) in instrs.iter().enumerate() {
        match i.op {
            Op::Open(kind) => scopes.push(kind),
            Op::Close => {
                scopes.pop();
            }
            Op::Repeat { repeat, end } => {
                let body = &instrs[pc + 1..end];
                let comps = body
                    .iter()
                    .filter_map(|b| match b.op {
                        Op::Exec { components, .. } => Some(components),
                        _ => None,
                    })
                    .fold(ComponentSet::EMPTY, ComponentSet::union);
                let in_buffer = scopes.last() == Some(&ScopeKind::Buffer);
                let feeds = comps
                    .iter()
                    .any(|c| !graph.next(c).intersection(comps).is_empty());
                if in_buffer || !feeds {
                    drop[pc] = true;
                    drop[end] = true;
                    let why = if in_buffer {
                        "its sink is a `< >` buffer"
                    } else {
                        "no component of its body follows one of its body"
                    };
                    let what = match repeat {
                        Repeat::Times(k) => format!("repeat {k} → once: {why}"),
                        Repeat::UntilEmpty { .. } => format!("repeat until empty → once: {why}"),
                    };
                    removed.push(Removal { span: i.span, what });
                }
            }
            _ => {}
        }
    }
    instrs
        .iter()
        .zip(&drop)
        .filter(|(_, d)| !**d)
        .map(|(i, _)| *i)
        .collect()
}
