//! Random valid expressions, transition graphs and depths decoded from bytes.
//!
//! Shared (by `#[path]`) between the `semantics` fuzz target and the
//! differential property test, so a fuzzer input kept under
//! `fuzz/regressions/semantics/` decodes to the same case in the test that
//! replays it. Every decoded expression is valid by construction: no `*`
//! inside `{ }`, no `{ }` inside `{ }`, at most four levels of brackets.

use crex::machine::Graph;
use crex::plan::ComponentSet;
use crex::syntax::Component;

/// Reads bytes in order; past the end it reads zeros, which decode to the
/// smallest choices, so decoding always ends.
struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bytes<'_> {
    fn next(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    fn below(&mut self, n: u8) -> u8 {
        self.next() % n
    }

    fn set(&mut self) -> ComponentSet {
        let bits = self.next();
        Component::ALL
            .into_iter()
            .filter(|c| bits & (1 << c.index()) != 0)
            .collect()
    }
}

/// One differential case.
pub struct Case {
    pub src: String,
    pub graph: Graph,
    pub depth: u32,
}

pub fn case(data: &[u8]) -> Case {
    let mut b = Bytes { data, pos: 0 };
    let depth = u32::from(b.below(5));
    let graph = if b.below(2) == 0 {
        Graph::UNIVERSAL
    } else {
        let first = b.set();
        let mut next = [ComponentSet::EMPTY; 6];
        for n in &mut next {
            *n = b.set();
        }
        Graph::new(first, next)
    };
    let mut src = String::new();
    seq(&mut b, &mut src, 0, false);
    Case { src, graph, depth }
}

fn seq(b: &mut Bytes<'_>, out: &mut String, nesting: u32, in_braces: bool) {
    for _ in 0..=b.below(4) {
        item(b, out, nesting, in_braces);
    }
}

fn item(b: &mut Bytes<'_>, out: &mut String, nesting: u32, in_braces: bool) {
    let kind = if nesting >= 4 { 0 } else { b.below(6) };
    let brackets = match kind {
        0..=2 => None,
        3 => Some(('(', ')')),
        4 => Some(('<', '>')),
        _ if in_braces => Some(('(', ')')),
        _ => Some(('{', '}')),
    };
    match brackets {
        None => out.push(Component::ALL[usize::from(b.below(6))].as_char()),
        Some((open, close)) => {
            out.push(open);
            seq(b, out, nesting + 1, in_braces || open == '{');
            out.push(close);
        }
    }
    match b.below(10) {
        0..=5 => {}
        6 | 7 => out.push_str(&(1 + b.below(4)).to_string()),
        8 if !in_braces => out.push('*'),
        // Now and then a huge count: the interpreter must stay fast on it.
        _ => out.push_str(if b.below(4) == 0 { "4096" } else { "2" }),
    }
}
