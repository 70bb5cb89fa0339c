//! Syntax errors: a kind, the primary span, and where useful a second span.

use super::ast::{GroupKind, Span};
use std::fmt;

/// The first syntax error of an expression: the parser stops there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// What is wrong.
    pub kind: ErrorKind,
    /// Where: the offending character or token, or the whole input when it is empty.
    pub span: Span,
    /// A related location: the opening bracket of a mismatched close, the
    /// first of two multipliers.
    pub aux: Option<Span>,
}

/// What went wrong, named noun first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Nothing but white space.
    ExpressionEmpty,
    /// A character outside the grammar; `None` for bytes that are not UTF-8.
    CharacterUnknown {
        /// The character.
        ch: Option<char>,
    },
    /// An opening bracket with no closing one.
    BracketUnclosed {
        /// The kind of the unclosed bracket.
        kind: GroupKind,
    },
    /// A closing bracket with no opening one.
    BracketUnmatched {
        /// The kind of the stray closing bracket.
        found: GroupKind,
    },
    /// A closing bracket of another kind than the open one.
    BracketMismatched {
        /// The kind of the innermost open bracket.
        expected: GroupKind,
        /// The kind of the closing bracket found.
        found: GroupKind,
    },
    /// `()`, `<>`, `{}`.
    GroupEmpty {
        /// The kind of the empty group.
        kind: GroupKind,
    },
    /// `2D`, `(*)`: a multiplier with nothing to repeat.
    MultiplierMissingAtom,
    /// `D0`, `D00`.
    MultiplierZero,
    /// `D2*`, `D**`, `D1 2`.
    MultiplierRepeated,
    /// A count above the limit.
    MultiplierTooLarge {
        /// The largest count allowed ([`Limits::max_multiplier`](super::Limits::max_multiplier)).
        limit: u32,
    },
    /// Brackets nested deeper than the limit.
    NestingTooDeep {
        /// The deepest nesting allowed ([`Limits::max_nesting`](super::Limits::max_nesting)).
        limit: u32,
    },
}

impl ErrorKind {
    /// Errors that the parser only knows once the input has ended.
    pub fn found_at_end(self) -> bool {
        matches!(
            self,
            ErrorKind::ExpressionEmpty | ErrorKind::BracketUnclosed { .. }
        )
    }
}

impl Error {
    /// An error at `span` with no related location.
    pub fn new(kind: ErrorKind, span: Span) -> Error {
        Error {
            kind,
            span,
            aux: None,
        }
    }

    /// An error at `span` that also points at the related location `aux`.
    pub fn with_aux(kind: ErrorKind, span: Span, aux: Span) -> Error {
        Error {
            kind,
            span,
            aux: Some(aux),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = crate::check::Diagnostic::from_syntax(self);
        write!(f, "{} at {}: {}", d.code, self.span, d.message)
    }
}

impl std::error::Error for Error {}
