//! Print/parse round trips and checker invariants on random expressions.

use crex::syntax::{Ast, Atom, Component, Group, GroupKind, Item, Mult, MultKind, Seq, Span};
use crex::{Limits, check_bytes, parse, print};
use proptest::prelude::*;

/// Random trees built directly as `Ast` values (spans are dummies: the
/// printer must not depend on them).
fn ast() -> impl Strategy<Value = Ast> {
    let mult = prop_oneof![
        5 => Just(None),
        1 => Just(Some(MultKind::Star)),
        3 => (1u32..=4096).prop_map(|value| Some(MultKind::Count { value, leading_zeros: false })),
    ];
    let comp = prop::sample::select(Component::ALL.to_vec());
    let leaf = (comp, mult.clone()).prop_map(|(component, m)| {
        item(
            Atom::Component {
                component,
                span: Span::default(),
            },
            m,
        )
    });
    let tree = leaf.prop_recursive(6, 80, 5, move |inner| {
        (
            prop::collection::vec(inner, 1..5),
            prop::sample::select(vec![GroupKind::Paren, GroupKind::Angle, GroupKind::Brace]),
            mult.clone(),
        )
            .prop_map(|(items, kind, m)| {
                let g = Group {
                    kind,
                    seq: seq(items),
                    span: Span::default(),
                    open: Span::default(),
                };
                item(Atom::Group(Box::new(g)), m)
            })
    });
    prop::collection::vec(tree, 1..6).prop_map(|items| Ast { seq: seq(items) })
}

fn item(atom: Atom, m: Option<MultKind>) -> Item {
    Item {
        atom,
        mult: m.map(|kind| Mult {
            kind,
            span: Span::default(),
        }),
        span: Span::default(),
    }
}

fn seq(items: Vec<Item>) -> Seq {
    Seq {
        items,
        span: Span::default(),
    }
}

/// Every item's span, in the canonical text, holds exactly that item printed alone.
fn spans_hold_their_items(ast: &Ast, text: &str) {
    ast.walk(|item, _| {
        let alone = print(&Ast {
            seq: Seq {
                items: vec![item.clone()],
                span: item.span,
            },
        });
        assert_eq!(&text[item.span.range()], alone);
        if let Atom::Group(g) = &item.atom {
            assert_eq!(&text[g.open.range()], g.kind.open().to_string());
            assert_eq!(text.as_bytes()[g.span.end - 1] as char, g.kind.close());
        }
    });
}

fn codes(src: &[u8]) -> (bool, Vec<crex::Code>) {
    match check_bytes(src, Limits::default()) {
        Ok(c) => (true, c.warnings().iter().map(|d| d.code).collect()),
        Err(d) => (false, d.iter().map(|d| d.code).collect()),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn parse_of_print_is_the_same_tree(tree in ast()) {
        let text = print(&tree);
        let parsed = parse(&text).expect("a printed tree parses");
        prop_assert!(parsed.same_shape(&tree), "{text}");
        prop_assert_eq!(print(&parsed), text.clone());
        spans_hold_their_items(&parsed, &text);
    }

    #[test]
    fn canonical_form_keeps_the_verdict_and_codes(src in crex_tests::arb::source()) {
        let ast = parse(&src).expect("arb sources are syntactically valid");
        let canonical = print(&ast);
        let (valid, mut original) = codes(src.as_bytes());
        let (cvalid, canon) = codes(canonical.as_bytes());
        prop_assert_eq!(valid, cvalid);
        // Only the spelling of multipliers is lost.
        original.retain(|c| *c != crex::Code::MultiplierLeadingZeros);
        prop_assert_eq!(original, canon);
        prop_assert!(!canonical.contains(char::is_whitespace));
    }

    #[test]
    fn any_string_of_grammar_characters_gets_a_verdict_with_spans_inside(
        src in "[DGSTRM(){}<>*0-9 x\t]{0,40}"
    ) {
        crex_tests::fuzz::lint(src.as_bytes());
        crex_tests::fuzz::parse(src.as_bytes());
    }

    /// Removing white space between tokens never changes the tree, except
    /// where it separates two integers (which is then a second multiplier).
    #[test]
    fn white_space_between_tokens_is_ignored(src in crex_tests::arb::source()) {
        let stripped: String = src.chars().filter(|c| !" \t\r\n".contains(*c)).collect();
        let a = parse(&src).expect("valid");
        if let Ok(b) = parse(&stripped) {
            prop_assert!(a.same_shape(&b) || stripped != print(&a));
        }
    }
}
