//! Executing plans: the [`RayBackend`] seam, the plan interpreter
//! ([`run`]), the abstract path-string backend ([`PathBackend`]) and the
//! reference machine ([`reference`](mod@reference)), the oracle everything else is tested
//! against.
//!
//! The seam is the [`RayBackend`] trait: the interpreter decides *which* rays
//! run *when* (scopes, masks, repeats); a backend decides *how* a batch of
//! rays is traced, which children it spawns, and where the depth limit and
//! the component-transition graph cut them off. The abstract backend and the
//! tracer implement the same trait, so the semantics are tested once.

mod graph;
mod interp;
pub mod path;
pub mod reference;

pub use graph::{Graph, GraphError};
pub use interp::{Budget, Run, StepStats, run, run_to_end};
pub use path::{PathBackend, PathString};

use crate::plan::Ratio;
use crate::syntax::{Component, Span};
use std::fmt;

/// One queue of pending rays per component.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Queues<R> {
    queues: [Vec<R>; 6],
}

impl<R> Default for Queues<R> {
    fn default() -> Queues<R> {
        Queues {
            queues: Default::default(),
        }
    }
}

impl<R> Queues<R> {
    /// Six empty queues.
    pub fn new() -> Queues<R> {
        Queues::default()
    }

    /// The rays of component `c`, oldest first.
    pub fn get(&self, c: Component) -> &[R] {
        &self.queues[c.index()]
    }

    /// The queue of component `c`.
    pub fn get_mut(&mut self, c: Component) -> &mut Vec<R> {
        &mut self.queues[c.index()]
    }

    /// Queue `ray` as a ray of component `c`.
    pub fn push(&mut self, c: Component, ray: R) {
        self.queues[c.index()].push(ray);
    }

    /// Take every ray of component `c`, leaving its queue empty.
    pub fn take(&mut self, c: Component) -> Vec<R> {
        std::mem::take(&mut self.queues[c.index()])
    }

    /// The number of rays in all queues.
    pub fn len(&self) -> usize {
        self.queues.iter().map(Vec::len).sum()
    }

    /// Whether every queue is empty.
    pub fn is_empty(&self) -> bool {
        self.queues.iter().all(Vec::is_empty)
    }

    /// Move every ray of `other` into `self`, component by component.
    pub fn append(&mut self, other: &mut Queues<R>) {
        for (a, b) in self.queues.iter_mut().zip(other.queues.iter_mut()) {
            move_all(a, b);
        }
    }

    /// Every ray with its component, component by component in the order of
    /// [`Component::ALL`], each queue oldest first.
    pub fn iter(&self) -> impl Iterator<Item = (Component, &R)> {
        Component::ALL
            .into_iter()
            .flat_map(move |c| self.queues[c.index()].iter().map(move |r| (c, r)))
    }
}

/// Moves every element of `from` to the end of `to`. Rays move between queues at every step
/// and the destination is usually empty: then the buffers are swapped instead of copied.
pub fn move_all<R>(to: &mut Vec<R>, from: &mut Vec<R>) {
    if to.is_empty() {
        std::mem::swap(to, from);
    } else {
        to.append(from);
    }
}

/// A ray tracer as the interpreter sees it.
///
/// Generic, not a trait object: the interpreter calls [`RayBackend::admits`]
/// and [`RayBackend::weight`] once per ray, and moves rays by value, so it is
/// monomorphised for each backend rather than paying a virtual call per ray.
/// Rays are identified by (pixel, sample, path string); the backend owns that
/// identity, the interpreter only moves rays between queues keyed by
/// component.
pub trait RayBackend {
    /// The backend's ray: whatever identifies one and carries its state.
    type Ray;

    /// Trace the camera rays (the base pass) and push their children, tagged
    /// by component, into `sink`. Returns the weight of the camera rays.
    fn base(&mut self, sink: &mut Queues<Self::Ray>) -> f64;

    /// Trace one batch (rays of any components, grouped by component) and
    /// push their children into `children`. The backend drops a child whose
    /// path would be longer than its maximum depth, or whose component the
    /// scene cannot produce after its parent's.
    fn trace(&mut self, batch: Queues<Self::Ray>, children: &mut Queues<Self::Ray>);

    /// Whether the pixel of `ray` has importance strictly above `threshold`.
    fn admits(&self, ray: &Self::Ray, threshold: Ratio) -> bool;

    /// What one ray counts for in statistics (1 for a ray; an expected
    /// count for the dry run's aggregated rays).
    fn weight(&self, _ray: &Self::Ray) -> f64 {
        1.0
    }

    /// Compute the importance map; called once, at the first `{` reached.
    fn importance_map(&mut self) {}
}

/// Why a plan could not be run to the end.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// Which limit was hit.
    pub kind: ErrorKind,
    /// The source of the instruction that was running.
    pub span: Span,
}

/// The limits a run can hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The work budget (instructions dispatched plus rays moved) ran out.
    WorkLimit {
        /// The budget's [`Budget::work`].
        limit: u64,
    },
    /// A maximum depth the abstract machines cannot represent.
    DepthTooLarge {
        /// The depth asked for.
        depth: u32,
        /// The largest depth they represent, [`PathString::MAX_LEN`].
        max: u32,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            ErrorKind::WorkLimit { limit } => write!(
                f,
                "limit hit: more than {limit} units of work (instructions and ray moves), \
                 running the instruction at {}; lower the depth or the multipliers",
                self.span
            ),
            ErrorKind::DepthTooLarge { depth, max } => {
                write!(f, "limit hit: depth {depth} is above the maximum of {max}")
            }
        }
    }
}

impl std::error::Error for Error {}
