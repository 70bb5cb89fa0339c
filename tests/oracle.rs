//! An independent recogniser of the grammar and static rules of `spec/grammar.md`,
//! written separately from the parser (recursive, no nom, no spans),
//! against which the checker's verdict is compared on random strings over
//! the grammar's alphabet. It decides only valid / invalid.

use proptest::prelude::*;

const MAX_MULT: u64 = 4096;
const MAX_DEPTH: usize = 1024;

struct Oracle<'a> {
    s: &'a [u8],
    i: usize,
}

impl Oracle<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && b" \t\n\r".contains(&self.s[self.i]) {
            self.i += 1;
        }
    }

    /// seq := item+ ; returns false on any violation. `in_brace`: some
    /// enclosing group is `{ }`.
    fn seq(&mut self, depth: usize, in_brace: bool, close: Option<u8>) -> bool {
        let mut items = 0;
        loop {
            self.ws();
            let Some(&c) = self.s.get(self.i) else {
                return close.is_none() && items > 0;
            };
            if Some(c) == close {
                self.i += 1;
                return items > 0;
            }
            match c {
                b'D' | b'G' | b'S' | b'T' | b'R' | b'M' => self.i += 1,
                b'(' | b'<' | b'{' => {
                    if depth + 1 > MAX_DEPTH || (c == b'{' && in_brace) {
                        return false;
                    }
                    self.i += 1;
                    let closer = match c {
                        b'(' => b')',
                        b'<' => b'>',
                        _ => b'}',
                    };
                    if !self.seq(depth + 1, in_brace || c == b'{', Some(closer)) {
                        return false;
                    }
                }
                _ => return false,
            }
            items += 1;
            // At most one multiplier.
            self.ws();
            match self.s.get(self.i) {
                Some(b'*') => {
                    if in_brace {
                        return false;
                    }
                    self.i += 1;
                }
                Some(d) if d.is_ascii_digit() => {
                    let start = self.i;
                    while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                        self.i += 1;
                    }
                    let digits = std::str::from_utf8(&self.s[start..self.i]).unwrap();
                    let sig = digits.trim_start_matches('0');
                    if sig.is_empty() || sig.len() > 4 || sig.parse::<u64>().unwrap() > MAX_MULT {
                        return false;
                    }
                }
                _ => continue,
            }
            self.ws();
            if matches!(self.s.get(self.i), Some(b'*' | b'0'..=b'9')) {
                return false;
            }
        }
    }
}

fn oracle_valid(s: &[u8]) -> bool {
    Oracle { s, i: 0 }.seq(0, false, None)
}

fn checker_valid(s: &[u8]) -> bool {
    crex::check_bytes(s, crex::Limits::default()).is_ok()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn verdict_matches_the_oracle_on_random_strings(s in "[DGSTRM(){}<>*0-9 ]{1,24}") {
        prop_assert_eq!(checker_valid(s.as_bytes()), oracle_valid(s.as_bytes()), "{:?}", s);
    }

    #[test]
    fn verdict_matches_the_oracle_on_grammar_shaped_strings(
        parts in prop::collection::vec(prop::sample::select(vec![
            "D", "T", "M", "(", ")", "<", ">", "{", "}", "*", "2", "0", "1", "4096", "4097",
            "01", " ", "\t", "x",
        ]), 1..20)
    ) {
        let s = parts.concat();
        prop_assert_eq!(checker_valid(s.as_bytes()), oracle_valid(s.as_bytes()), "{:?}", s);
    }

    #[test]
    fn verdict_matches_the_oracle_on_generated_expressions(s in crex_tests::arb::source()) {
        prop_assert_eq!(checker_valid(s.as_bytes()), oracle_valid(s.as_bytes()), "{:?}", s);
    }
}

#[test]
fn the_oracle_agrees_on_the_corpus() {
    for case in crex_tests::corpus::load("front-end.txt") {
        let has_error = case.expected.iter().any(|c| c.starts_with('E'));
        assert_eq!(
            oracle_valid(&case.bytes),
            !has_error,
            "{}:{}",
            case.file,
            case.line
        );
    }
}
