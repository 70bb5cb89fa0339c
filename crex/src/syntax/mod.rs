//! Syntax: the [`Ast`], its parser and its canonical printer.

pub mod ast;
pub mod error;
pub mod parse;
pub mod print;

pub use ast::{Ast, Atom, Component, Group, GroupKind, Item, Mult, MultKind, Seq, Span};
pub use error::{Error, ErrorKind};
pub use parse::{Limits, Parser, parse};
pub use print::{print, print_item, print_items_within};
