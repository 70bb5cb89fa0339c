//! The component-transition graph: which components a camera ray's hit may
//! spawn, and which may follow which. A scene's materials decide it; the
//! universal graph lets every component follow every component.

use crate::plan::ComponentSet;
use crate::syntax::Component;
use std::fmt;

/// Which components may start a path and which may follow each component.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Graph {
    first: ComponentSet,
    next: [ComponentSet; 6],
}

/// A graph description [`Graph::parse`] cannot read, with the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GraphError(pub String);

impl fmt::Display for GraphError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GraphError {}

impl Graph {
    /// Every component may start a path and follow every component.
    pub const UNIVERSAL: Graph = Graph {
        first: ComponentSet::ALL,
        next: [ComponentSet::ALL; 6],
    };

    /// The graph whose base pass spawns `first` and in which component `c` may be followed
    /// by `next[c.index()]`.
    pub fn new(first: ComponentSet, next: [ComponentSet; 6]) -> Graph {
        Graph { first, next }
    }

    /// What the base pass spawns.
    pub fn first(&self) -> ComponentSet {
        self.first
    }

    /// What may follow `c`.
    pub fn next(&self, c: Component) -> ComponentSet {
        self.next[c.index()]
    }

    /// Components some ray can have: reachable from [`Graph::first`].
    pub fn producible(&self) -> ComponentSet {
        let mut seen = self.first;
        loop {
            let more = seen.iter().fold(seen, |acc, c| acc.union(self.next(c)));
            if more == seen {
                return seen;
            }
            seen = more;
        }
    }

    /// `universal`, or edges separated by commas or spaces: `>DT` lists what
    /// the base pass spawns, `D>DG` what may follow `D`. A component with no
    /// entry spawns nothing; without a `>…` entry the base pass spawns all six.
    pub fn parse(spec: &str) -> Result<Graph, GraphError> {
        if spec.trim() == "universal" {
            return Ok(Graph::UNIVERSAL);
        }
        let set = |s: &str| -> Result<ComponentSet, GraphError> {
            s.chars()
                .map(|ch| {
                    Component::from_char(ch)
                        .ok_or_else(|| GraphError(format!("`{ch}` is not a component")))
                })
                .collect()
        };
        let mut first = None;
        let mut next = [ComponentSet::EMPTY; 6];
        let entries: Vec<&str> = spec.split([',', ' ']).filter(|e| !e.is_empty()).collect();
        // No edge at all is a mistake (an empty shell variable), not a graph in which
        // nothing follows anything: that one is written with its edges, `D>,G>`.
        if entries.is_empty() {
            return Err(GraphError(
                "the graph is empty: give `universal`, or edges such as `>DT,D>DG`".into(),
            ));
        }
        for entry in entries {
            let Some((from, to)) = entry.split_once('>') else {
                return Err(GraphError(format!(
                    "`{entry}` is not an edge: write `D>DG` (D may be followed by D or G) \
                     or `>DT` (the base pass spawns D and T)"
                )));
            };
            let to = set(to)?;
            match from {
                "" => first = Some(to),
                _ => {
                    for c in set(from)?.iter() {
                        next[c.index()] = next[c.index()].union(to);
                    }
                }
            }
        }
        Ok(Graph {
            first: first.unwrap_or(ComponentSet::ALL),
            next,
        })
    }
}

impl fmt::Display for Graph {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Graph::UNIVERSAL {
            return f.write_str("universal");
        }
        write!(f, ">{}", self.first)?;
        for c in Component::ALL {
            if !self.next(c).is_empty() {
                write!(f, ",{c}>{}", self.next(c))?;
            }
        }
        Ok(())
    }
}
