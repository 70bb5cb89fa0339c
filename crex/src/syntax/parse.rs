//! The parser: source text → [`Ast`].
//!
//! Lexemes (white space, components, integers, brackets) are nom parsers.
//! The bracket structure is kept on an explicit stack rather than in
//! recursive calls, so that nesting is bounded by [`Limits::max_nesting`]
//! and never by the thread's stack: 100 000 open brackets are an error, not
//! a crash. The parser stops at the first syntax error, as regex-syntax
//! does: later errors in a malformed expression are usually consequences of
//! the first.

use nom::IResult;
use nom::Parser as _;
use nom::bytes::complete::take_while;
use nom::character::complete::{anychar, digit1};

use super::ast::{Ast, Atom, Component, Group, GroupKind, Item, Mult, MultKind, Seq, Span};
use super::error::{Error, ErrorKind};

/// Limits the parser enforces. Both are inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The largest integer multiplier accepted (default 4096).
    pub max_multiplier: u32,
    /// The deepest bracket nesting accepted, counting every kind (default 1024).
    pub max_nesting: u32,
}

impl Limits {
    /// The hard ceiling on [`Limits::max_nesting`]: later stages walk the
    /// tree recursively, and this depth is safe on a 2 MiB thread stack.
    pub const NESTING_CEILING: u32 = 4096;
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_multiplier: 4096,
            max_nesting: 1024,
        }
    }
}

/// Parse with the default limits.
pub fn parse(src: &str) -> Result<Ast, Error> {
    Parser::new(Limits::default()).parse(src)
}

/// A configured parser.
#[derive(Clone, Copy, Debug, Default)]
pub struct Parser {
    limits: Limits,
}

/// One open group (or the top level, `kind == None`).
struct Frame {
    kind: Option<GroupKind>,
    open: Span,
    items: Vec<Item>,
    /// What the previous token of this frame was: a multiplier must follow an atom.
    last: Last,
}

#[derive(Clone, Copy)]
enum Last {
    Start,
    Atom,
    Mult(Span),
}

impl Parser {
    /// A parser enforcing `limits`, with [`Limits::max_nesting`] capped at
    /// [`Limits::NESTING_CEILING`].
    pub fn new(limits: Limits) -> Parser {
        let limits = Limits {
            max_nesting: limits.max_nesting.min(Limits::NESTING_CEILING),
            ..limits
        };
        Parser { limits }
    }

    /// The limits it enforces (after the cap).
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// Parse raw bytes: invalid UTF-8 is an unknown character at its offset
    /// (unless the valid text before it already has an error).
    pub fn parse_bytes(&self, src: &[u8]) -> Result<Ast, Error> {
        match std::str::from_utf8(src) {
            Ok(s) => self.parse(s),
            Err(e) => {
                let valid = e.valid_up_to();
                let prefix = std::str::from_utf8(&src[..valid]).expect("valid prefix");
                match self.parse(prefix) {
                    // An error found before the end of the valid text stands;
                    // errors that are only known at the end do not, because
                    // the text goes on.
                    Err(err) if !err.kind.found_at_end() => Err(err),
                    _ => {
                        let len = e.error_len().unwrap_or(src.len() - valid);
                        Err(Error::new(
                            ErrorKind::CharacterUnknown { ch: None },
                            Span::new(valid, valid + len),
                        ))
                    }
                }
            }
        }
    }

    /// Parse text: the tree, or the first syntax error in reading order (errors known only
    /// at the end, an unclosed bracket or an empty expression, come last).
    pub fn parse(&self, src: &str) -> Result<Ast, Error> {
        let at = |rest: &str| src.len() - rest.len();
        let mut stack: Vec<Frame> = vec![Frame {
            kind: None,
            open: Span::new(0, 0),
            items: Vec::new(),
            last: Last::Start,
        }];
        let mut rest = src;
        loop {
            rest = white_space(rest).map(|(r, _)| r).unwrap_or(rest);
            let start = at(rest);
            let Ok((after, c)) = anychar::<_, nom::error::Error<&str>>(rest) else {
                break;
            };
            let char_span = Span::new(start, at(after));
            let frame = stack
                .last_mut()
                .expect("the top-level frame is never popped");
            if let Some(component) = Component::from_char(c) {
                frame.items.push(Item {
                    atom: Atom::Component {
                        component,
                        span: char_span,
                    },
                    mult: None,
                    span: char_span,
                });
                frame.last = Last::Atom;
                rest = after;
            } else if let Some(kind) = GroupKind::from_open(c) {
                // The top-level frame is not a bracket.
                let depth = stack.len() as u32;
                if depth > self.limits.max_nesting {
                    return Err(Error::new(
                        ErrorKind::NestingTooDeep {
                            limit: self.limits.max_nesting,
                        },
                        char_span,
                    ));
                }
                stack.push(Frame {
                    kind: Some(kind),
                    open: char_span,
                    items: Vec::new(),
                    last: Last::Start,
                });
                rest = after;
            } else if let Some(kind) = GroupKind::from_close(c) {
                let Some(open_kind) = frame.kind else {
                    return Err(Error::new(
                        ErrorKind::BracketUnmatched { found: kind },
                        char_span,
                    ));
                };
                if open_kind != kind {
                    return Err(Error::with_aux(
                        ErrorKind::BracketMismatched {
                            expected: open_kind,
                            found: kind,
                        },
                        char_span,
                        frame.open,
                    ));
                }
                let frame = stack.pop().expect("checked above");
                let span = frame.open.to(char_span);
                if frame.items.is_empty() {
                    return Err(Error::new(ErrorKind::GroupEmpty { kind }, span));
                }
                let seq = seq_of(frame.items);
                let parent = stack.last_mut().expect("a group has a parent");
                parent.items.push(Item {
                    atom: Atom::Group(Box::new(Group {
                        kind,
                        seq,
                        span,
                        open: frame.open,
                    })),
                    mult: None,
                    span,
                });
                parent.last = Last::Atom;
                rest = after;
            } else if c == '*' || c.is_ascii_digit() {
                let (after, mult) = self.multiplier(src, rest)?;
                match frame.last {
                    Last::Start => {
                        return Err(Error::new(ErrorKind::MultiplierMissingAtom, mult.span));
                    }
                    Last::Mult(previous) => {
                        return Err(Error::with_aux(
                            ErrorKind::MultiplierRepeated,
                            mult.span,
                            previous,
                        ));
                    }
                    Last::Atom => {}
                }
                let item = frame.items.last_mut().expect("an atom came before");
                item.span = item.span.to(mult.span);
                item.mult = Some(mult);
                frame.last = Last::Mult(mult.span);
                rest = after;
            } else {
                return Err(Error::new(
                    ErrorKind::CharacterUnknown { ch: Some(c) },
                    char_span,
                ));
            }
        }
        if stack.len() > 1 {
            let frame = stack.pop().expect("len > 1");
            return Err(Error::new(
                ErrorKind::BracketUnclosed {
                    kind: frame.kind.expect("only the top level has no kind"),
                },
                frame.open,
            ));
        }
        let top = stack.pop().expect("the top level");
        if top.items.is_empty() {
            return Err(Error::new(
                ErrorKind::ExpressionEmpty,
                Span::new(0, src.len()),
            ));
        }
        Ok(Ast {
            seq: seq_of(top.items),
        })
    }

    /// A `*` or an integer, validated against the limits. `rest` starts at it.
    fn multiplier<'a>(&self, src: &str, rest: &'a str) -> Result<(&'a str, Mult), Error> {
        let start = src.len() - rest.len();
        if let Some(after) = rest.strip_prefix('*') {
            let span = Span::new(start, start + 1);
            return Ok((
                after,
                Mult {
                    kind: MultKind::Star,
                    span,
                },
            ));
        }
        let (after, digits) =
            digit1::<_, nom::error::Error<&str>>(rest).expect("called on an ASCII digit");
        let span = Span::new(start, start + digits.len());
        let significant = digits.trim_start_matches('0');
        if significant.is_empty() {
            return Err(Error::new(ErrorKind::MultiplierZero, span));
        }
        // More than ten significant digits cannot fit in a u32, whatever the
        // limit: decide on the length first so no digit string can overflow.
        let value = if significant.len() > 10 {
            None
        } else {
            significant
                .parse::<u64>()
                .ok()
                .filter(|v| *v <= u64::from(self.limits.max_multiplier))
        };
        let Some(value) = value else {
            return Err(Error::new(
                ErrorKind::MultiplierTooLarge {
                    limit: self.limits.max_multiplier,
                },
                span,
            ));
        };
        Ok((
            after,
            Mult {
                kind: MultKind::Count {
                    value: value as u32,
                    leading_zeros: significant.len() != digits.len(),
                },
                span,
            },
        ))
    }
}

/// The four white-space characters of the grammar, and no other.
fn white_space(input: &str) -> IResult<&str, &str> {
    take_while(|c| matches!(c, ' ' | '\t' | '\n' | '\r')).parse(input)
}

fn seq_of(items: Vec<Item>) -> Seq {
    let span = items
        .first()
        .expect("a sequence is never empty")
        .span
        .to(items.last().expect("non-empty").span);
    Seq { items, span }
}
