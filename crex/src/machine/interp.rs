//! The plan interpreter: scopes, masks and loops over any [`RayBackend`].

use super::{Error, ErrorKind, Queues, RayBackend, move_all};
use crate::plan::{ComponentSet, Mask, Op, Plan, Repeat, ScopeKind};

/// How much work one run may do: instructions dispatched plus rays moved
/// (taken, traced, spawned, moved between scopes). Past it the run stops
/// with [`ErrorKind::WorkLimit`] rather than hang.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    /// The most units of work allowed (default 50 000 000).
    pub work: u64,
}

impl Default for Budget {
    fn default() -> Budget {
        Budget { work: 50_000_000 }
    }
}

/// What one instruction did over a whole run (summed over its executions).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepStats {
    /// How often the instruction was dispatched.
    pub runs: u64,
    /// Weight of the rays it traced.
    pub executed: f64,
    /// Weight of the children they spawned.
    pub spawned: f64,
    /// Weight of every pending ray after its last dispatch.
    pub pending: f64,
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Instructions dispatched; never more than `plan.bound(depth)`.
    pub steps: u64,
    /// One entry per instruction of the plan.
    pub stats: Vec<StepStats>,
    /// Weight of every ray traced after the base pass.
    pub executed: f64,
    /// Weight of the rays still pending at the end, dropped.
    pub dropped: f64,
}

struct Scope<R> {
    kind: Option<ScopeKind>,
    queues: Queues<R>,
}

struct Frame {
    start: usize,
    runs: u32,
    /// `executed_rays` when the current run of the body started.
    mark: u64,
}

/// Run `plan` on `backend`.
///
/// Loops stop as soon as a run of their body executes no ray: such a run
/// takes and spawns nothing and opens and closes empty scopes, so it leaves
/// the state as it found it, and every further run would do the same (the
/// importance map, if this run reached it first, is computed before the
/// steps that read it, so later runs see what this one saw). This is what
/// keeps `((D4096)4096)4096` at a handful of runs: see `Plan::bound`.
pub fn run<B: RayBackend>(plan: &Plan, backend: &mut B, budget: Budget) -> Result<Run, Error> {
    run_within(plan, backend, budget.work)
}

/// [`run`] without a work budget, for a backend whose maximum depth bounds every loop (a
/// renderer): by [`Plan::bound`] the run ends after finitely many instructions, and a run
/// without a budget has no error to report.
pub fn run_to_end<B: RayBackend>(plan: &Plan, backend: &mut B) -> Run {
    match run_within(plan, backend, u64::MAX) {
        Ok(run) => run,
        Err(e) => unreachable!("work is counted in a u64 and never exceeds u64::MAX: {e}"),
    }
}

fn run_within<B: RayBackend>(plan: &Plan, backend: &mut B, limit: u64) -> Result<Run, Error> {
    let instrs = plan.instrs();
    let mut stats = vec![StepStats::default(); instrs.len()];
    let mut scopes: Vec<Scope<B::Ray>> = vec![Scope {
        kind: None,
        queues: Queues::new(),
    }];
    let mut frames: Vec<Frame> = Vec::new();
    let mut importance_ready = false;
    let (mut executed_rays, mut work, mut steps) = (0u64, 0u64, 0u64);
    let (mut executed, mut pending, mut dropped) = (0.0f64, 0.0f64, 0.0f64);
    let mut pc = 0;
    while pc < instrs.len() {
        let instr = instrs[pc];
        steps += 1;
        work += 1;
        if work > limit {
            return Err(Error {
                kind: ErrorKind::WorkLimit { limit },
                span: instr.span,
            });
        }
        let stat = &mut stats[pc];
        stat.runs += 1;
        let mut next = pc + 1;
        match instr.op {
            Op::Base => {
                let global = &mut scopes[0].queues;
                stat.executed += backend.base(global);
                let spawned: f64 = global.iter().map(|(_, r)| backend.weight(r)).sum();
                work += global.len() as u64;
                stat.spawned += spawned;
                pending += spawned;
            }
            Op::Exec { components, mask } => {
                let (batch, scanned) = take(&mut scopes, components, mask, backend);
                work += scanned;
                if !batch.is_empty() {
                    let weight: f64 = batch.iter().map(|(_, r)| backend.weight(r)).sum();
                    executed_rays += batch.len() as u64;
                    let mut children = Queues::new();
                    backend.trace(batch, &mut children);
                    let spawned: f64 = children.iter().map(|(_, r)| backend.weight(r)).sum();
                    work += children.len() as u64;
                    stat.executed += weight;
                    stat.spawned += spawned;
                    executed += weight;
                    pending += spawned - weight;
                    let sink = scopes.last_mut().expect("the global scope is never closed");
                    sink.queues.append(&mut children);
                }
            }
            Op::Open(kind) => scopes.push(Scope {
                kind: Some(kind),
                queues: Queues::new(),
            }),
            Op::Close => {
                let mut closed = scopes.pop().expect("plans are well formed");
                debug_assert!(closed.kind.is_some(), "the global scope is never closed");
                work += closed.queues.len() as u64;
                let parent = scopes.last_mut().expect("a closed scope has a parent");
                parent.queues.append(&mut closed.queues);
            }
            Op::Repeat { .. } => frames.push(Frame {
                start: pc,
                runs: 0,
                mark: executed_rays,
            }),
            Op::EndRepeat { start } => {
                let frame = frames.last_mut().expect("plans are well formed");
                debug_assert_eq!(frame.start, start);
                frame.runs += 1;
                let productive = executed_rays > frame.mark;
                let again = productive
                    && match instrs[start].op {
                        Op::Repeat {
                            repeat: Repeat::Times(k),
                            ..
                        } => frame.runs < k,
                        Op::Repeat {
                            repeat: Repeat::UntilEmpty { components },
                            ..
                        } => view_holds(&scopes, components),
                        _ => unreachable!("EndRepeat points at its Repeat"),
                    };
                if again {
                    frame.mark = executed_rays;
                    next = start + 1;
                } else {
                    frames.pop();
                }
            }
            Op::ImportanceMap => {
                if !importance_ready {
                    importance_ready = true;
                    backend.importance_map();
                }
            }
            Op::DropPending => {
                for scope in &mut scopes {
                    let weight: f64 = scope.queues.iter().map(|(_, r)| backend.weight(r)).sum();
                    dropped += weight;
                    work += scope.queues.len() as u64;
                    scope.queues = Queues::new();
                }
                pending = 0.0;
            }
        }
        stats[pc].pending = pending.max(0.0);
        pc = next;
    }
    Ok(Run {
        steps,
        stats,
        executed,
        dropped,
    })
}

/// The rays of `components` in the view that `mask` admits, removed from
/// their queues; and how many rays were looked at.
fn take<B: RayBackend>(
    scopes: &mut [Scope<B::Ray>],
    components: ComponentSet,
    mask: Mask,
    backend: &B,
) -> (Queues<B::Ray>, u64) {
    let mut batch = Queues::new();
    let mut scanned = 0u64;
    // The view: the global queues and every overlay; buffers are in none.
    for scope in scopes
        .iter_mut()
        .filter(|s| s.kind != Some(ScopeKind::Buffer))
    {
        for c in components.iter() {
            let queue = scope.queues.get_mut(c);
            scanned += queue.len() as u64;
            match mask {
                Mask::All => move_all(batch.get_mut(c), queue),
                Mask::Above(t) => {
                    let (admitted, kept): (Vec<_>, Vec<_>) = std::mem::take(queue)
                        .into_iter()
                        .partition(|r| backend.admits(r, t));
                    *queue = kept;
                    batch.get_mut(c).extend(admitted);
                }
            }
        }
    }
    (batch, scanned)
}

fn view_holds<R>(scopes: &[Scope<R>], components: ComponentSet) -> bool {
    scopes
        .iter()
        .filter(|s| s.kind != Some(ScopeKind::Buffer))
        .any(|s| components.iter().any(|c| !s.queues.get(c).is_empty()))
}
