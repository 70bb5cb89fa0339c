//! Diagnostics: a stable code, a severity, a message, a primary span with a
//! label, secondary spans, and a help line. Codes never change meaning; a
//! retired code is never reused.

use crate::syntax::{Error, ErrorKind, GroupKind, Span};
use std::fmt;

/// Whether a diagnostic fails the check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Severity {
    /// The expression is rejected: no [`Checked`](super::Checked) is made.
    Error,
    /// A lint: the expression is accepted with it.
    Warning,
}

impl Severity {
    /// Its name in messages and JSON: `error` or `warning`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

macro_rules! codes {
    ($( $variant:ident = $code:literal, $sev:ident, $title:literal; )*) => {
        /// Every diagnostic code. `E` codes are errors, `W` codes lints.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $( #[doc = concat!("`", $code, "`: ", $title, ".")] $variant, )* }

        impl Code {
            /// Every code, in the order of their numbers, errors first.
            pub const ALL: &'static [Code] = &[ $( Code::$variant, )* ];

            /// The code as written in messages and the spec: `E0012`.
            pub fn as_str(self) -> &'static str {
                match self { $( Code::$variant => $code, )* }
            }

            /// Whether a diagnostic with this code fails the check or only warns; fixed
            /// per code.
            pub fn severity(self) -> Severity {
                match self { $( Code::$variant => Severity::$sev, )* }
            }

            /// A short name for the rule, as in the spec's headings.
            pub fn title(self) -> &'static str {
                match self { $( Code::$variant => $title, )* }
            }
        }
    };
}

codes! {
    ExpressionEmpty = "E0001", Error, "empty expression";
    CharacterUnknown = "E0002", Error, "unknown character";
    BracketUnclosed = "E0003", Error, "unclosed bracket";
    BracketUnmatched = "E0004", Error, "unmatched closing bracket";
    BracketMismatched = "E0005", Error, "mismatched brackets";
    GroupEmpty = "E0006", Error, "empty group";
    MultiplierMissingAtom = "E0007", Error, "multiplier without an atom";
    MultiplierZero = "E0008", Error, "multiplier zero";
    MultiplierRepeated = "E0009", Error, "second multiplier on one atom";
    MultiplierTooLarge = "E0010", Error, "multiplier above the limit";
    NestingTooDeep = "E0011", Error, "brackets nested too deeply";
    StarInBraces = "E0012", Error, "`*` inside `{ }`";
    BracesNested = "E0013", Error, "`{ }` inside `{ }`";
    MultiplierRedundant = "W0001", Warning, "redundant multiplier `1`";
    BracketsRedundant = "W0002", Warning, "redundant brackets";
    MultiplierLeadingZeros = "W0003", Warning, "leading zeros in a multiplier";
    ComponentStarved = "W0004", Warning, "component starved in `< >`";
    StarCannotFeed = "W0005", Warning, "`*` whose body cannot feed itself";
    ComponentUnproducible = "W0006", Warning, "component the scene cannot produce";
}

impl std::str::FromStr for Code {
    type Err = ();

    fn from_str(s: &str) -> Result<Code, ()> {
        Code::ALL
            .iter()
            .copied()
            .find(|c| c.as_str().eq_ignore_ascii_case(s))
            .ok_or(())
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A secondary location of a diagnostic and what to say under it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    /// The bytes it points at.
    pub span: Span,
    /// The text under them.
    pub message: String,
}

/// One error or warning about an expression, ready to render.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The rule broken; decides the severity.
    pub code: Code,
    /// The headline: a short lower-case phrase without a full stop.
    pub message: String,
    /// The primary location and what to say under it.
    pub span: Span,
    /// The text under the primary location; may be empty.
    pub label: String,
    /// Related locations: the opening bracket of a mismatched close, the enclosing `{`.
    pub secondary: Vec<Label>,
    /// How to fix it, if there is a usual fix.
    pub help: Option<String>,
}

impl Diagnostic {
    /// Its code's severity.
    pub fn severity(&self) -> Severity {
        self.code.severity()
    }

    /// Whether it rejects the expression.
    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
    }

    pub(crate) fn new(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            message: message.into(),
            span,
            label: String::new(),
            secondary: Vec::new(),
            help: None,
        }
    }

    pub(crate) fn label(mut self, label: impl Into<String>) -> Diagnostic {
        self.label = label.into();
        self
    }

    pub(crate) fn secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.secondary.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub(crate) fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    /// The diagnostic for a syntax error.
    pub fn from_syntax(e: &Error) -> Diagnostic {
        let d = |code, msg: String| Diagnostic::new(code, e.span, msg);
        match e.kind {
            ErrorKind::ExpressionEmpty => d(Code::ExpressionEmpty, "empty expression".into())
                .label("expected a component, `(`, `<` or `{`")
                .help("a crex names at least one component, e.g. `D` or `(DGSTRM)*`"),
            ErrorKind::CharacterUnknown { ch } => {
                let diag = match ch {
                    Some(c) => d(
                        Code::CharacterUnknown,
                        format!("unknown character {}", describe_char(c)),
                    ),
                    None => d(
                        Code::CharacterUnknown,
                        "unknown character: the input is not valid UTF-8 here".into(),
                    ),
                }
                .label("not part of the crex grammar");
                match ch
                    .map(|c| c.to_ascii_uppercase())
                    .and_then(crate::syntax::Component::from_char)
                {
                    Some(comp) if ch != Some(comp.as_char()) => diag.help(format!(
                        "components are upper case: did you mean `{comp}` ({})?",
                        comp.name()
                    )),
                    _ => diag.help(
                        "a crex is made of the components D G S T R M, the brackets ( ) < > { }, \
                         integers, `*` and white space (space, tab, line feed, carriage return)",
                    ),
                }
            }
            ErrorKind::BracketUnclosed { kind } => {
                d(Code::BracketUnclosed, format!("unclosed `{}`", kind.open()))
                    .label(format!("this `{}` is never closed", kind.open()))
                    .help(format!("add `{}` where the group ends", kind.close()))
            }
            ErrorKind::BracketUnmatched { found } => d(
                Code::BracketUnmatched,
                format!("unmatched `{}`", found.close()),
            )
            .label(format!("no `{}` is open here", found.open()))
            .help(format!(
                "remove it, or open the group with `{}`",
                found.open()
            )),
            ErrorKind::BracketMismatched { expected, found } => {
                let diag = d(
                    Code::BracketMismatched,
                    format!(
                        "mismatched brackets: expected `{}`, found `{}`",
                        expected.close(),
                        found.close()
                    ),
                )
                .label(format!("expected `{}`", expected.close()))
                .help(format!(
                    "a `{}` group closes with `{}`",
                    expected.open(),
                    expected.close()
                ));
                match e.aux {
                    Some(open) => {
                        diag.secondary(open, format!("`{}` opened here", expected.open()))
                    }
                    None => diag,
                }
            }
            ErrorKind::GroupEmpty { kind } => d(
                Code::GroupEmpty,
                format!("empty group `{}{}`", kind.open(), kind.close()),
            )
            .label("a group holds at least one item")
            .help("remove the group, or put a component in it"),
            ErrorKind::MultiplierMissingAtom => d(
                Code::MultiplierMissingAtom,
                "multiplier with nothing to repeat".into(),
            )
            .label("no component or group before this")
            .help("a multiplier follows the component or group it repeats, as in `D2` or `(DS)*`"),
            ErrorKind::MultiplierZero => d(Code::MultiplierZero, "multiplier zero".into())
                .label("an item cannot run zero times")
                .help("use a count of at least 1, or remove the item"),
            ErrorKind::MultiplierRepeated => {
                let diag = d(
                    Code::MultiplierRepeated,
                    "second multiplier on the same atom".into(),
                )
                .label("second multiplier")
                .help("group the repeated item first, as in `(D2)*`");
                match e.aux {
                    Some(first) => diag.secondary(first, "first multiplier"),
                    None => diag,
                }
            }
            ErrorKind::MultiplierTooLarge { limit } => d(
                Code::MultiplierTooLarge,
                format!("multiplier above the limit of {limit}"),
            )
            .label(format!("larger than {limit}"))
            .help(format!(
                "use a count of at most {limit}, `*` to repeat until no rays remain, \
                 or raise the limit (`--max-multiplier`)"
            )),
            ErrorKind::NestingTooDeep { limit } => d(
                Code::NestingTooDeep,
                format!("brackets nested deeper than {limit} levels"),
            )
            .label(format!("level {} opens here", u64::from(limit) + 1))
            .help("flatten the expression: `((D))` is `D`"),
        }
    }
}

fn describe_char(c: char) -> String {
    if c.is_control() || c.is_whitespace() {
        format!("U+{:04X}", c as u32)
    } else {
        format!("`{c}` (U+{:04X})", c as u32)
    }
}

impl GroupKind {
    pub(crate) fn pair(self) -> &'static str {
        match self {
            GroupKind::Paren => "( )",
            GroupKind::Angle => "< >",
            GroupKind::Brace => "{ }",
        }
    }
}
