//! Components (the lobe a ray was sampled from) and path strings (the components from the
//! camera to a ray). A ray is identified by (pixel, sample, path string), so the path string
//! is part of the random-number key and of the queue a ray waits in.

use std::fmt;

/// The material lobe a ray was sampled from: the language's own type, so
/// that queues, plans and path strings all speak of the same six
/// components (in the same order, `D G S T R M`).
pub use crex::Component;

fn component_from_index(i: u32) -> Component {
    Component::ALL[i as usize]
}

/// Longest path string that fits the packed representation (3 bits per component). A path
/// can therefore have at most `MAX_PATH_LEN + 1` segments whatever the maximum depth.
pub const MAX_PATH_LEN: usize = 21;

/// A path string packed into 64 bits: component `i` occupies bits `3i..3i+3` as `index + 1`,
/// so no stored digit is zero and a string is never equal to its own prefix. Cheap to copy
/// and to hash, which matters because every ray carries one and every random number uses it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct PathString {
    code: u64,
    len: u8,
}

impl PathString {
    /// The path string of a camera ray.
    pub const EMPTY: PathString = PathString { code: 0, len: 0 };

    /// Number of components.
    pub fn len(self) -> usize {
        self.len as usize
    }

    /// True for camera rays.
    pub fn is_empty(self) -> bool {
        self.len == 0
    }

    /// The packed code (unique per path string), used as a random-number key.
    pub fn code(self) -> u64 {
        self.code
    }

    /// This string followed by `c`, or `None` when it would exceed [`MAX_PATH_LEN`].
    pub fn push(self, c: Component) -> Option<PathString> {
        if self.len() >= MAX_PATH_LEN {
            return None;
        }
        Some(PathString {
            code: self.code | ((c.index() as u64 + 1) << (3 * u64::from(self.len))),
            len: self.len + 1,
        })
    }

    /// Component at position `i` (0 = the one spawned at the camera ray's hit).
    pub fn get(self, i: usize) -> Option<Component> {
        (i < self.len()).then(|| component_from_index(((self.code >> (3 * i)) & 7) as u32 - 1))
    }

    /// The last component: the queue this ray belongs to. `None` for camera rays.
    pub fn last(self) -> Option<Component> {
        self.len().checked_sub(1).and_then(|i| self.get(i))
    }

    /// Components from first to last.
    pub fn iter(self) -> impl Iterator<Item = Component> {
        (0..self.len()).filter_map(move |i| self.get(i))
    }

    /// Parses a string of component letters, e.g. `"TTM"`.
    pub fn parse(s: &str) -> Option<PathString> {
        s.chars().try_fold(PathString::EMPTY, |p, c| {
            Component::from_char(c).and_then(|c| p.push(c))
        })
    }
}

impl fmt::Display for PathString {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.iter().try_for_each(|c| write!(f, "{c}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_prefixes_differ() {
        let p = PathString::parse("TTMD").unwrap();
        assert_eq!(p.to_string(), "TTMD");
        assert_eq!(p.last(), Some(Component::D));
        let q = PathString::parse("TTM").unwrap();
        assert_ne!(p.code(), q.code());
        assert_eq!(q.push(Component::D), Some(p));
        assert!(PathString::parse(&"D".repeat(MAX_PATH_LEN)).is_some());
        assert!(PathString::parse(&"D".repeat(MAX_PATH_LEN + 1)).is_none());
        assert!(PathString::parse("X").is_none());
        assert_eq!(PathString::EMPTY.last(), None);
    }
}
