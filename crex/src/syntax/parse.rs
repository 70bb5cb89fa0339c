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
        let mut parse = Parse::new(self.limits, src);
        while let Some((c, span)) = parse.peek() {
            parse.step(c, span)?;
        }
        parse.finish()
    }
}

/// One parse in progress: the text not yet read and the groups still open. Each method is
/// one step of the grammar, so that [`Parser::parse`] reads as the loop over tokens it is.
struct Parse<'s> {
    limits: Limits,
    src: &'s str,
    /// The text after the last token read.
    rest: &'s str,
    /// The open groups, innermost last, above the top level, which is never popped.
    stack: Vec<Frame>,
}

impl<'s> Parse<'s> {
    fn new(limits: Limits, src: &'s str) -> Parse<'s> {
        Parse {
            limits,
            src,
            rest: src,
            stack: vec![Frame {
                kind: None,
                open: Span::new(0, 0),
                items: Vec::new(),
                last: Last::Start,
            }],
        }
    }

    /// The byte offset of `rest`, a tail of the source.
    fn offset(&self, rest: &str) -> usize {
        self.src.len() - rest.len()
    }

    /// Skips white space; then the next character and its span, not yet consumed, or
    /// `None` at the end of the text.
    fn peek(&mut self) -> Option<(char, Span)> {
        self.rest = white_space(self.rest).map_or(self.rest, |(rest, _)| rest);
        let (after, c) = anychar::<_, nom::error::Error<&str>>(self.rest).ok()?;
        Some((c, Span::new(self.offset(self.rest), self.offset(after))))
    }

    /// Consumes the one-character token at `span`.
    fn bump(&mut self, span: Span) {
        self.rest = &self.src[span.end..];
    }

    /// The innermost open group, or the top level.
    fn frame(&mut self) -> &mut Frame {
        self.stack
            .last_mut()
            .expect("the top-level frame is never popped")
    }

    /// Reads the token that starts with `c` at `span` into the tree.
    fn step(&mut self, c: char, span: Span) -> Result<(), Error> {
        if let Some(component) = Component::from_char(c) {
            self.bump(span);
            self.push_atom(Atom::Component { component, span });
        } else if let Some(kind) = GroupKind::from_open(c) {
            self.bump(span);
            self.push_group(kind, span)?;
        } else if let Some(kind) = GroupKind::from_close(c) {
            self.bump(span);
            let group = self.pop_group(kind, span)?;
            self.push_atom(Atom::Group(Box::new(group)));
        } else if c == '*' || c.is_ascii_digit() {
            let mult = self.parse_multiplier()?;
            self.push_multiplier(mult)?;
        } else {
            return Err(Error::new(
                ErrorKind::CharacterUnknown { ch: Some(c) },
                span,
            ));
        }
        Ok(())
    }

    /// Appends an atom, without a multiplier yet, to the innermost group.
    fn push_atom(&mut self, atom: Atom) {
        let frame = self.frame();
        frame.items.push(Item {
            span: atom.span(),
            atom,
            mult: None,
        });
        frame.last = Last::Atom;
    }

    /// Opens a group at the bracket `open`, unless that nests too deeply.
    fn push_group(&mut self, kind: GroupKind, open: Span) -> Result<(), Error> {
        // The top-level frame is not a bracket, so the new group's depth is the stack's
        // length before it is pushed.
        let depth = self.stack.len() as u32;
        if depth > self.limits.max_nesting {
            return Err(Error::new(
                ErrorKind::NestingTooDeep {
                    limit: self.limits.max_nesting,
                },
                open,
            ));
        }
        self.stack.push(Frame {
            kind: Some(kind),
            open,
            items: Vec::new(),
            last: Last::Start,
        });
        Ok(())
    }

    /// Closes the innermost group at the bracket `close` and returns it, if `close`
    /// matches its opening bracket and the group is not empty.
    fn pop_group(&mut self, kind: GroupKind, close: Span) -> Result<Group, Error> {
        let frame = self.frame();
        let Some(open_kind) = frame.kind else {
            return Err(Error::new(
                ErrorKind::BracketUnmatched { found: kind },
                close,
            ));
        };
        if open_kind != kind {
            return Err(Error::with_aux(
                ErrorKind::BracketMismatched {
                    expected: open_kind,
                    found: kind,
                },
                close,
                frame.open,
            ));
        }
        let frame = self.stack.pop().expect("checked above: not the top level");
        let span = frame.open.to(close);
        if frame.items.is_empty() {
            return Err(Error::new(ErrorKind::GroupEmpty { kind }, span));
        }
        Ok(Group {
            kind,
            seq: seq_of(frame.items),
            span,
            open: frame.open,
        })
    }

    /// Attaches a multiplier to the atom just read, if there is one and it has none yet.
    fn push_multiplier(&mut self, mult: Mult) -> Result<(), Error> {
        let frame = self.frame();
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
        Ok(())
    }

    /// Reads a `*` or an integer, validated against the limits, from the start of the
    /// unread text.
    fn parse_multiplier(&mut self) -> Result<Mult, Error> {
        let start = self.offset(self.rest);
        if let Some(after) = self.rest.strip_prefix('*') {
            self.rest = after;
            return Ok(Mult {
                kind: MultKind::Star,
                span: Span::new(start, start + 1),
            });
        }
        let (after, digits) =
            digit1::<_, nom::error::Error<&str>>(self.rest).expect("called on an ASCII digit");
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
        self.rest = after;
        Ok(Mult {
            kind: MultKind::Count {
                value: value as u32,
                leading_zeros: significant.len() != digits.len(),
            },
            span,
        })
    }

    /// Ends the parse: every group must be closed and the expression not empty.
    fn finish(mut self) -> Result<Ast, Error> {
        if self.stack.len() > 1 {
            let frame = self.stack.pop().expect("len > 1");
            return Err(Error::new(
                ErrorKind::BracketUnclosed {
                    kind: frame.kind.expect("only the top level has no kind"),
                },
                frame.open,
            ));
        }
        let top = self.stack.pop().expect("the top level");
        if top.items.is_empty() {
            return Err(Error::new(
                ErrorKind::ExpressionEmpty,
                Span::new(0, self.src.len()),
            ));
        }
        Ok(Ast {
            seq: seq_of(top.items),
        })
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
