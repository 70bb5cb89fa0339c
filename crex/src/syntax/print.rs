//! The canonical printer: no white space, multipliers in plain decimal.
//! `parse(print(ast))` has the same shape as `ast` for every tree.

use super::ast::{Ast, Atom, Item, MultKind, Seq};
use std::fmt::Write;

/// The canonical text of a tree: no white space, brackets as written, counts in plain
/// decimal without leading zeros.
pub fn print(ast: &Ast) -> String {
    let mut out = String::new();
    print_seq(&ast.seq, &mut out);
    out
}

/// One item (an atom and its multiplier) in canonical spelling.
pub fn print_item(item: &Item) -> String {
    let mut out = String::new();
    write_item(item, &mut out);
    out
}

/// The canonical text of `items` one after another when it has at most `max` characters;
/// `None` when it is longer. It stops at `max`, so it takes time O(`max`) on any tree.
pub fn print_items_within(items: &[Item], max: usize) -> Option<String> {
    let mut out = String::new();
    items
        .iter()
        .all(|item| write_item_within(item, &mut out, max))
        .then_some(out)
}

fn write_item_within(item: &Item, out: &mut String, max: usize) -> bool {
    match &item.atom {
        Atom::Component { component, .. } => out.push(component.as_char()),
        Atom::Group(g) => {
            out.push(g.kind.open());
            if out.len() > max
                || !g
                    .seq
                    .items
                    .iter()
                    .all(|item| write_item_within(item, out, max))
            {
                return false;
            }
            out.push(g.kind.close());
        }
    }
    match item.mult.map(|m| m.kind) {
        None => {}
        Some(MultKind::Star) => out.push('*'),
        Some(MultKind::Count { value, .. }) => {
            write!(out, "{value}").expect("writing to a String cannot fail");
        }
    }
    out.len() <= max
}

fn print_seq(seq: &Seq, out: &mut String) {
    for item in &seq.items {
        write_item(item, out);
    }
}

fn write_item(item: &Item, out: &mut String) {
    match &item.atom {
        Atom::Component { component, .. } => out.push(component.as_char()),
        Atom::Group(g) => {
            out.push(g.kind.open());
            print_seq(&g.seq, out);
            out.push(g.kind.close());
        }
    }
    match item.mult.map(|m| m.kind) {
        None => {}
        Some(MultKind::Star) => out.push('*'),
        Some(MultKind::Count { value, .. }) => {
            write!(out, "{value}").expect("writing to a String cannot fail");
        }
    }
}

impl std::fmt::Display for Ast {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&print(self))
    }
}
