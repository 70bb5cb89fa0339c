//! Abstract rays: path strings, and the backend that traces them.

use super::{Graph, Queues, RayBackend};
use crate::plan::Ratio;
use crate::syntax::Component;
use std::fmt;

/// A path string of at most [`Path::MAX_LEN`] components, packed three bits
/// a component under a leading 1 bit. The integer order is the order the
/// tools print in: shorter first, then by component (`D G S T R M`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Path(u64);

impl Path {
    /// The most components a path holds: three bits each and a marker bit fit a `u64`
    /// with room to spare.
    pub const MAX_LEN: u32 = 20;
    /// The camera ray's (empty) path.
    pub const EMPTY: Path = Path(1);

    /// Its number of components.
    pub fn len(self) -> u32 {
        (63 - self.0.leading_zeros()) / 3
    }

    /// Whether it is the camera ray's path, with no component.
    pub fn is_empty(self) -> bool {
        self == Path::EMPTY
    }

    /// Its last component: the lobe the ray was sampled from.
    pub fn last(self) -> Option<Component> {
        (!self.is_empty()).then(|| Component::ALL[(self.0 & 7) as usize])
    }

    /// `self` followed by `c`; `None` past [`Path::MAX_LEN`].
    pub fn child(self, c: Component) -> Option<Path> {
        (self.len() < Path::MAX_LEN).then(|| Path(self.0 << 3 | c.index() as u64))
    }

    /// Without its last component.
    pub fn parent(self) -> Option<Path> {
        (!self.is_empty()).then_some(Path(self.0 >> 3))
    }

    /// Its components, first to last.
    pub fn components(self) -> impl Iterator<Item = Component> {
        let len = self.len();
        (0..len)
            .rev()
            .map(move |i| Component::ALL[((self.0 >> (3 * i)) & 7) as usize])
    }

    /// The path spelled by component letters (`""` is the empty path); `None` for another
    /// character or more than [`Path::MAX_LEN`] letters.
    pub fn parse(s: &str) -> Option<Path> {
        s.chars()
            .try_fold(Path::EMPTY, |p, ch| p.child(Component::from_char(ch)?))
    }
}

impl fmt::Display for Path {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.components() {
            write!(f, "{c}")?;
        }
        Ok(())
    }
}

impl serde::Serialize for Path {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One pixel of importance `importance`, under `graph`, at maximum depth
/// `depth`: every executed ray spawns one child of every component the graph
/// allows after it, unless the child's path would be longer than `depth`.
/// Each path string is one ray, so the queues hold sets of path strings.
#[derive(Clone, Debug)]
pub struct PathBackend {
    graph: Graph,
    depth: u32,
    importance: Ratio,
    executed: Vec<Path>,
}

impl PathBackend {
    /// `depth` is capped at [`Path::MAX_LEN`]; callers check it first
    /// (`ErrorKind::DepthTooLarge`).
    pub fn new(graph: Graph, depth: u32, importance: Ratio) -> PathBackend {
        PathBackend {
            graph,
            depth: depth.min(Path::MAX_LEN),
            importance,
            executed: Vec::new(),
        }
    }

    /// The executed path strings, in execution order (the camera ray's empty
    /// path is not one of them).
    pub fn executed(&self) -> &[Path] {
        &self.executed
    }

    /// The executed path strings, in execution order, without copying them.
    pub fn into_executed(self) -> Vec<Path> {
        self.executed
    }

    fn spawn(&self, parent: Path, allowed: crate::plan::ComponentSet, out: &mut Queues<Path>) {
        if parent.len() >= self.depth {
            return;
        }
        for c in allowed.iter() {
            out.push(c, parent.child(c).expect("depth <= MAX_LEN"));
        }
    }
}

impl RayBackend for PathBackend {
    type Ray = Path;

    fn base(&mut self, sink: &mut Queues<Path>) -> f64 {
        self.spawn(Path::EMPTY, self.graph.first(), sink);
        1.0
    }

    fn trace(&mut self, batch: Queues<Path>, children: &mut Queues<Path>) {
        for (c, &p) in batch.iter() {
            self.executed.push(p);
            self.spawn(p, self.graph.next(c), children);
        }
    }

    fn admits(&self, _ray: &Path, threshold: Ratio) -> bool {
        self.importance > threshold
    }
}
