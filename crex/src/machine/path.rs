//! Abstract rays: path strings, and the backend that traces them.

use super::{Graph, Queues, RayBackend};
use crate::plan::Ratio;
use crate::syntax::Component;
use std::cmp::Ordering;
use std::fmt;

/// A path string: the components from the camera to a ray, at most [`PathString::MAX_LEN`] of
/// them, packed into 64 bits. Component `i` (0 = the one taken at the camera ray's hit)
/// occupies bits `3i..3i+3` as its index plus one, so no stored digit is zero: the length is
/// where the digits end, and a string never equals its own prefix. Cheap to copy, compare and
/// hash, which matters to a tracer where every ray carries one and every random number is keyed
/// by its [`PathString::code`].
///
/// The order is the order the tools print in: shorter first, then by component (`D G S T R
/// M`) from the first one.
///
/// The length is stored beside the digits, although the digits determine it: a tracer asks
/// for it at every ray (its depth, its child), and a stored byte is cheaper than counting
/// leading zeros each time (callgrind, in docs/perf.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct PathString {
    code: u64,
    len: u8,
}

impl PathString {
    /// The longest path string: as many 3-bit digits as fit in 64 bits.
    pub const MAX_LEN: u32 = u64::BITS / 3;
    /// The camera ray's (empty) path.
    pub const EMPTY: PathString = PathString { code: 0, len: 0 };

    /// Number of components.
    pub fn len(self) -> u32 {
        u32::from(self.len)
    }

    /// Whether it is the camera ray's path, with no component.
    pub fn is_empty(self) -> bool {
        self == PathString::EMPTY
    }

    /// The packed bits (unique per path string): the tracer's random-number key.
    pub fn code(self) -> u64 {
        self.code
    }

    /// Component `i` (0 = the first, spawned at the camera ray's hit).
    pub fn get(self, i: u32) -> Option<Component> {
        (i < self.len()).then(|| Component::ALL[((self.code >> (3 * i)) & 7) as usize - 1])
    }

    /// The last component: the queue the ray waits in. `None` for the camera ray.
    pub fn last(self) -> Option<Component> {
        self.len().checked_sub(1).and_then(|i| self.get(i))
    }

    /// `self` followed by `c`; `None` past [`PathString::MAX_LEN`].
    pub fn child(self, c: Component) -> Option<PathString> {
        let len = self.len();
        (len < PathString::MAX_LEN).then(|| PathString {
            code: self.code | (c.index() as u64 + 1) << (3 * len),
            len: self.len + 1,
        })
    }

    /// Without its last component.
    pub fn parent(self) -> Option<PathString> {
        let len = self.len();
        (len > 0).then(|| PathString {
            code: self.code & !(7 << (3 * (len - 1))),
            len: self.len - 1,
        })
    }

    /// Components from first to last.
    pub fn components(self) -> impl Iterator<Item = Component> {
        (0..self.len()).filter_map(move |i| self.get(i))
    }

    /// A string of component letters, e.g. `"TTM"`.
    pub fn parse(s: &str) -> Option<PathString> {
        s.chars().try_fold(PathString::EMPTY, |p, ch| {
            p.child(Component::from_char(ch)?)
        })
    }
}

impl Ord for PathString {
    fn cmp(&self, other: &PathString) -> Ordering {
        // Of two strings of one length, the first component where they differ decides: the
        // lowest differing digit, since the first component is the lowest.
        self.len().cmp(&other.len()).then_with(|| {
            let diff = self.code ^ other.code;
            if diff == 0 {
                return Ordering::Equal;
            }
            let shift = diff.trailing_zeros() / 3 * 3;
            ((self.code >> shift) & 7).cmp(&((other.code >> shift) & 7))
        })
    }
}

impl PartialOrd for PathString {
    fn partial_cmp(&self, other: &PathString) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl fmt::Display for PathString {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.components().try_for_each(|c| write!(f, "{c}"))
    }
}

impl serde::Serialize for PathString {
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
    executed: Vec<PathString>,
}

impl PathBackend {
    /// `depth` is capped at [`PathString::MAX_LEN`]; callers check it first
    /// (`ErrorKind::DepthTooLarge`).
    pub fn new(graph: Graph, depth: u32, importance: Ratio) -> PathBackend {
        PathBackend {
            graph,
            depth: depth.min(PathString::MAX_LEN),
            importance,
            executed: Vec::new(),
        }
    }

    /// The executed path strings, in execution order (the camera ray's empty
    /// path is not one of them).
    pub fn executed(&self) -> &[PathString] {
        &self.executed
    }

    /// The executed paths, taken out of the backend.
    pub fn into_executed(self) -> Vec<PathString> {
        self.executed
    }

    fn spawn(
        &self,
        parent: PathString,
        allowed: crate::plan::ComponentSet,
        out: &mut Queues<PathString>,
    ) {
        if parent.len() >= self.depth {
            return;
        }
        for c in allowed.iter() {
            out.push(c, parent.child(c).expect("depth <= MAX_LEN"));
        }
    }
}

impl RayBackend for PathBackend {
    type Ray = PathString;

    fn base(&mut self, sink: &mut Queues<PathString>) -> f64 {
        self.spawn(PathString::EMPTY, self.graph.first(), sink);
        1.0
    }

    fn trace(&mut self, batch: Queues<PathString>, children: &mut Queues<PathString>) {
        for (c, &p) in batch.iter() {
            self.executed.push(p);
            self.spawn(p, self.graph.next(c), children);
        }
    }

    fn admits(&self, _ray: &PathString, threshold: Ratio) -> bool {
        self.importance > threshold
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every path string of length 0 to `n`, in no particular order.
    fn all_up_to(n: u32) -> Vec<PathString> {
        let mut out = vec![PathString::EMPTY];
        let mut frontier = out.clone();
        for _ in 0..n {
            frontier = frontier
                .iter()
                .flat_map(|p| Component::ALL.map(|c| p.child(c).unwrap()))
                .collect();
            out.extend(&frontier);
        }
        out
    }

    #[test]
    fn the_packed_bits_are_the_digits_index_plus_one_from_the_low_end() {
        // The tracer hashes these bits into every random number: they must not change.
        let p = PathString::parse("TTMD").unwrap();
        assert_eq!(p.code(), 4 | 4 << 3 | 6 << 6 | 1 << 9);
        assert_eq!(PathString::EMPTY.code(), 0);
        assert_eq!(PathString::default(), PathString::EMPTY);
        let full = PathString::parse(&"M".repeat(21)).unwrap();
        assert_eq!(full.code(), (0..21).map(|i| 6u64 << (3 * i)).sum::<u64>());
    }

    #[test]
    fn round_trip_prefixes_and_capacity() {
        let p = PathString::parse("TTMD").unwrap();
        assert_eq!(p.to_string(), "TTMD");
        assert_eq!(p.len(), 4);
        assert_eq!(p.get(2), Some(Component::M));
        assert_eq!(p.get(4), None);
        assert_eq!(p.last(), Some(Component::D));
        let q = PathString::parse("TTM").unwrap();
        assert_ne!(p.code(), q.code());
        assert_eq!(q.child(Component::D), Some(p));
        assert_eq!(p.parent(), Some(q));
        assert_eq!(PathString::EMPTY.parent(), None);
        assert_eq!(PathString::EMPTY.last(), None);
        assert!(PathString::EMPTY.is_empty() && !q.is_empty());
        assert_eq!(PathString::MAX_LEN, 21);
        let max = "R".repeat(PathString::MAX_LEN as usize);
        let full = PathString::parse(&max).unwrap();
        assert_eq!((full.len(), full.to_string()), (PathString::MAX_LEN, max));
        assert_eq!(full.child(Component::D), None);
        assert_eq!(full.parent().map(PathString::len), Some(20));
        assert!(PathString::parse(&"D".repeat(22)).is_none());
        assert!(PathString::parse("X").is_none());
    }

    #[test]
    fn order_is_shorter_first_then_by_component_from_the_first() {
        let letters = |p: &PathString| {
            let digits: Vec<usize> = p.components().map(Component::index).collect();
            (p.len(), digits)
        };
        let mut paths = all_up_to(3);
        paths.push(PathString::parse(&"M".repeat(21)).unwrap());
        paths.push(PathString::parse(&format!("{}D", "M".repeat(20))).unwrap());
        paths.push(PathString::parse(&format!("D{}", "M".repeat(20))).unwrap());
        for a in &paths {
            for b in &paths {
                assert_eq!(a.cmp(b), letters(a).cmp(&letters(b)), "{a} vs {b}");
                assert_eq!(a == b, letters(a) == letters(b));
            }
        }
    }
}
