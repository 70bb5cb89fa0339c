//! Snapshots of every diagnostic as people and tools see it. Review a
//! changed snapshot like code: the text is the product.

use crex::Code;
use crex_tests::{crex, os};

/// One expression per code that shows it with its secondary spans.
const SHOWCASE: &[(&str, &[u8])] = &[
    ("E0001", b"  "),
    ("E0002", b"T{rSGM}"),
    ("E0003", b"T{RS(GM)"),
    ("E0004", b"(DS))"),
    ("E0005", b"T{RSGM)"),
    ("E0006", b"TT{}"),
    ("E0007", b"T(*RS)"),
    ("E0008", b"(DS)00"),
    ("E0009", b"TT{TTMRSGD}2*"),
    (
        "E0010",
        b"D99999999999999999999999999999999999999999999999999999999999",
    ),
    ("E0012", b"T{R(SG)*M}"),
    ("E0013", b"{D<S{M}>}"),
    ("W0001", b"TTM1"),
    ("W0002", b"T((DS))"),
    ("W0003", b"TT{TTMRSGD}02"),
    ("W0004", b"<TRT>"),
    ("W0005", b"<S(DG)*>"),
    ("utf8", b"TT\xffM"),
    ("multiline", b"TT\n{RSG\n  D*}"),
];

#[test]
fn every_code_is_showcased() {
    for &code in Code::ALL {
        // E0011 needs 1025 brackets and W0006 a scene: both have tests below.
        if code != Code::NestingTooDeep && code != Code::ComponentUnproducible {
            assert!(SHOWCASE.iter().any(|(c, _)| *c == code.as_str()), "{code}");
        }
    }
}

#[test]
fn human_diagnostics() {
    for (name, expr) in SHOWCASE {
        let out = crex([os(b"lint"), os(b"--color=never"), os(b"--"), os(expr)]);
        insta::assert_snapshot!(format!("human_{name}"), out.stderr);
    }
    let deep = format!("{}D", "<".repeat(1025));
    let out = crex(["lint", "--color=never", "--max-nesting", "3", "(<{(D)}>)"]);
    insta::assert_snapshot!("human_E0011", out.stderr);
    assert_eq!(crex(["lint", "--color=never", &deep]).code, 1);
}

#[test]
fn json_diagnostics() {
    for (name, expr) in SHOWCASE {
        let out = crex([os(b"lint"), os(b"--format=json"), os(b"--"), os(expr)]);
        let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON");
        insta::assert_json_snapshot!(format!("json_{name}"), doc);
    }
}

#[test]
fn file_mode_names_the_file_and_line() {
    let out = crex_tests::crex_stdin(
        ["lint", "--color=never", "--file", "-"],
        b"# the paper's examples\nTTM\n\nT{RSGM\nMT{TRSGD}3\n",
    );
    assert_eq!(out.code, 1);
    insta::assert_snapshot!("human_file_mode", out.stderr);
}

#[test]
fn scene_lints_name_the_scene_and_the_component() {
    let out = crex([
        "lint",
        "--color=never",
        "--scene",
        "cbox-spheres",
        "TT{TTMRSGD}2",
    ]);
    assert_eq!(out.code, 0, "warnings only");
    insta::assert_snapshot!("human_W0006", out.stderr);
    let json = crex(["lint", "--format=json", "--scene", "cbox", "D*G"]);
    let doc: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(doc["diagnostics"][0]["code"], "W0006");
    assert_eq!(doc["diagnostics"][0]["span"]["start"], 2);
    assert_eq!(doc["warnings"], 1);
    assert_eq!(
        crex(["lint", "--deny-warnings", "--scene", "cbox", "D*G"]).code,
        1
    );
    assert_eq!(
        crex(["lint", "--deny-warnings", "--scene", "cbox", "D*"]).code,
        0
    );
    assert_eq!(crex(["lint", "--scene", "no-such-scene", "D"]).code, 2);
}
