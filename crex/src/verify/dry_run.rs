//! The dry run: the plan on expected ray counts instead of rays.
//!
//! A "ray" here is an aggregate: an expected number of rays of one
//! component, path length and pixel importance. Every executed ray of any
//! component is expected to spawn `branching[c]` children of component `c`
//! (where the graph allows `c` after it and the depth allows one more
//! segment); [`dry_run_with`] lets the children depend on the kind of the
//! parent (camera or component) and on its path length. The interpreter is
//! the same one that runs real rays; only the backend differs.

use super::{Error, bands};
use crate::machine::{self, Budget, Graph, Queues, RayBackend};
use crate::plan::{Plan, Ratio};
use crate::syntax::Component;
use std::fmt;

/// Expected children per executed ray, per component.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Branching(pub [f64; 6]);

impl Default for Branching {
    /// One child of every component: the abstract machine's count.
    fn default() -> Branching {
        Branching([1.0; 6])
    }
}

impl Branching {
    /// `D=1,G=0.5,…`; components not named keep 1.
    pub fn parse(spec: &str) -> Result<Branching, String> {
        let mut b = Branching::default();
        for entry in spec.split(',').filter(|e| !e.trim().is_empty()) {
            let (c, v) = entry
                .split_once('=')
                .ok_or_else(|| format!("`{entry}` is not `C=number`, e.g. `G=0.5`"))?;
            let c = Component::from_char(c.trim().chars().next().unwrap_or(' '))
                .filter(|_| c.trim().len() == 1)
                .ok_or_else(|| format!("`{}` is not a component", c.trim()))?;
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| format!("`{}` is not a count >= 0", v.trim()))?;
            b.0[c.index()] = v;
        }
        Ok(b)
    }
}

/// Expected children per executed ray by the kind of that ray: the camera ray's, and a
/// component ray's by its component. What a ray hits depends on how it left its parent (a
/// ray that entered a glass sphere hits the glass again, a camera ray sees only what the
/// camera frames), which one branching per component for every ray cannot express.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Transitions {
    /// Children of a camera ray, per component.
    pub camera: [f64; 6],
    /// Children of a ray of component `p` (`after[p]`), per component.
    pub after: [[f64; 6]; 6],
}

impl From<Branching> for Transitions {
    /// The same children after every kind of ray.
    fn from(b: Branching) -> Transitions {
        Transitions {
            camera: b.0,
            after: [b.0; 6],
        }
    }
}

/// Which importance the pixels have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Importance {
    /// Every pixel has this importance.
    Fixed(Ratio),
    /// Importance uniform on `[0, 1]` over the pixels.
    Uniform,
}

/// An expected number of rays sharing a pixel importance and a path length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Expected {
    importance: Ratio,
    len: u32,
    count: f64,
}

struct ExpectedBackend {
    graph: Graph,
    depth: u32,
    transitions: Transitions,
    /// Per parent length, a factor on its children (1 past the end).
    survival: Vec<f64>,
    /// `(importance, share of the pixels)`.
    groups: Vec<(Ratio, f64)>,
    pixels: f64,
}

impl ExpectedBackend {
    fn spawn(
        &self,
        parent: Expected,
        children: &[f64; 6],
        allowed: crate::plan::ComponentSet,
        out: &mut Queues<Expected>,
    ) {
        if parent.len >= self.depth {
            return;
        }
        let survival = self
            .survival
            .get(parent.len as usize)
            .copied()
            .unwrap_or(1.0);
        for c in allowed.iter() {
            let count = parent.count * children[c.index()] * survival;
            if count > 0.0 {
                out.push(
                    c,
                    Expected {
                        importance: parent.importance,
                        len: parent.len + 1,
                        count,
                    },
                );
            }
        }
    }
}

impl RayBackend for ExpectedBackend {
    type Ray = Expected;

    fn base(&mut self, sink: &mut Queues<Expected>) -> f64 {
        for &(importance, share) in &self.groups {
            let camera = Expected {
                importance,
                len: 0,
                count: self.pixels * share,
            };
            self.spawn(camera, &self.transitions.camera, self.graph.first(), sink);
        }
        self.pixels
    }

    fn trace(&mut self, batch: Queues<Expected>, children: &mut Queues<Expected>) {
        // Children of one trace that share a component, importance and length
        // are merged, so the number of aggregates stays at most
        // (groups × depth) per queue and trace, not one per path string.
        let mut spawned = Queues::new();
        for (c, &ray) in batch.iter() {
            let after = &self.transitions.after[c.index()];
            self.spawn(ray, after, self.graph.next(c), &mut spawned);
        }
        for c in Component::ALL {
            let mut merged: Vec<Expected> = Vec::new();
            for ray in spawned.get(c) {
                match merged
                    .iter_mut()
                    .find(|m| m.importance == ray.importance && m.len == ray.len)
                {
                    Some(m) => m.count += ray.count,
                    None => merged.push(*ray),
                }
            }
            children.get_mut(c).extend(merged);
        }
    }

    fn admits(&self, ray: &Expected, threshold: Ratio) -> bool {
        ray.importance > threshold
    }

    fn weight(&self, ray: &Expected) -> f64 {
        ray.count
    }
}

/// One line of the dry run: an instruction and what it did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Step {
    /// The instruction's index in the plan.
    pub pc: usize,
    /// The instruction as the plan listing prints it.
    pub instruction: String,
    /// What it did over the run, in expected rays.
    #[serde(flatten)]
    pub stats: machine::StepStats,
}

/// The result of a dry run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DryRun {
    /// The canonical spelling of the expression planned.
    pub crex: String,
    /// The maximum depth.
    pub depth: u32,
    /// The camera rays, one per pixel and sample.
    pub pixels: u64,
    /// One line per instruction of the plan, in plan order.
    pub steps: Vec<Step>,
    /// Rays traced after the base pass.
    pub executed: f64,
    /// Rays spawned, camera rays' children included.
    pub spawned: f64,
    /// Rays pending at the end, dropped.
    pub dropped: f64,
}

/// Run `plan` on expected counts for `pixels` camera rays.
pub fn dry_run(
    plan: &Plan,
    graph: &Graph,
    depth: u32,
    branching: Branching,
    pixels: u64,
    importance: Importance,
) -> Result<DryRun, Error> {
    dry_run_by_length(plan, graph, depth, branching, &[], pixels, importance)
}

/// [`dry_run`] with the branching varying along a path: a ray of length `k` (the camera
/// ray has length 0) spawns `branching × survival[k]` children of each component it may
/// take (`survival[k] = 1` past the end of `survival`). A renderer whose paths end by
/// Russian roulette from some depth on branches less deep in a path than near the camera,
/// which one branching per component cannot express. Factors are finite and at least 0,
/// as branching is.
pub fn dry_run_by_length(
    plan: &Plan,
    graph: &Graph,
    depth: u32,
    branching: Branching,
    survival: &[f64],
    pixels: u64,
    importance: Importance,
) -> Result<DryRun, Error> {
    dry_run_with(
        plan,
        graph,
        depth,
        &Transitions::from(branching),
        survival,
        pixels,
        importance,
    )
}

/// [`dry_run_by_length`] with the children depending on the kind of the parent ray: a ray
/// of length `k` and kind `p` spawns `transitions(p) × survival[k]` children of each
/// component it may take.
pub fn dry_run_with(
    plan: &Plan,
    graph: &Graph,
    depth: u32,
    transitions: &Transitions,
    survival: &[f64],
    pixels: u64,
    importance: Importance,
) -> Result<DryRun, Error> {
    super::check_depth(depth)?;
    let groups = match importance {
        Importance::Fixed(i) => vec![(i, 1.0)],
        // Each band's pixels stand in for their band: the share of a band is
        // its width (the band `I = 0` has none).
        Importance::Uniform => bands(&plan.thresholds())
            .into_iter()
            .map(|b| {
                let lower = b.lower.unwrap_or(Ratio::ZERO);
                (b.representative(), b.upper.to_f64() - lower.to_f64())
            })
            .filter(|(_, share)| *share > 0.0)
            .collect(),
    };
    let mut backend = ExpectedBackend {
        graph: *graph,
        depth,
        transitions: *transitions,
        survival: survival.to_vec(),
        groups,
        pixels: pixels as f64,
    };
    let run = machine::run(plan, &mut backend, Budget::default())?;
    let steps: Vec<Step> = plan
        .instrs()
        .iter()
        .zip(&run.stats)
        .enumerate()
        .map(|(pc, (i, s))| Step {
            pc,
            instruction: i.op.to_string(),
            stats: *s,
        })
        .collect();
    let spawned = run.stats.iter().map(|s| s.spawned).sum();
    Ok(DryRun {
        crex: plan.source().to_string(),
        depth,
        pixels,
        steps,
        executed: run.executed,
        spawned,
        dropped: run.dropped,
    })
}

impl fmt::Display for DryRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "dry run of {} at depth {}, {} camera rays",
            self.crex, self.depth, self.pixels
        )?;
        writeln!(
            f,
            "{:>4}  {:<36} {:>6} {:>14} {:>14} {:>14}",
            "pc", "instruction", "runs", "executed", "spawned", "pending"
        )?;
        for s in &self.steps {
            writeln!(
                f,
                "{:>4}  {:<36} {:>6} {:>14.2} {:>14.2} {:>14.2}",
                s.pc,
                s.instruction,
                s.stats.runs,
                s.stats.executed,
                s.stats.spawned,
                s.stats.pending
            )?;
        }
        writeln!(
            f,
            "total: executed {:.2}, spawned {:.2}, dropped at the end {:.2}",
            self.executed, self.spawned, self.dropped
        )
    }
}
