//! Syntax errors: a kind, the primary span, and where useful a second span.

use super::ast::{GroupKind, Span};
use std::fmt;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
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
    CharacterUnknown { ch: Option<char> },
    /// An opening bracket with no closing one.
    BracketUnclosed { kind: GroupKind },
    /// A closing bracket with no opening one.
    BracketUnmatched { found: GroupKind },
    /// A closing bracket of another kind than the open one.
    BracketMismatched {
        expected: GroupKind,
        found: GroupKind,
    },
    /// `()`, `<>`, `{}`.
    GroupEmpty { kind: GroupKind },
    /// `2D`, `(*)`: a multiplier with nothing to repeat.
    MultiplierMissingAtom,
    /// `D0`, `D00`.
    MultiplierZero,
    /// `D2*`, `D**`, `D1 2`.
    MultiplierRepeated,
    /// A count above the limit.
    MultiplierTooLarge { limit: u32 },
    /// Brackets nested deeper than the limit.
    NestingTooDeep { limit: u32 },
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
    pub fn new(kind: ErrorKind, span: Span) -> Error {
        Error {
            kind,
            span,
            aux: None,
        }
    }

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
