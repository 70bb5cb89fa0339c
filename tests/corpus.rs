//! The front-end corpus (`tests/corpus/front-end.txt`) and generated
//! extreme inputs, run against the library and against the CLI.

use crex::{Limits, check_bytes};
use crex_tests::{corpus, crex, os};

fn library_codes(bytes: &[u8]) -> Vec<String> {
    match check_bytes(bytes, Limits::default()) {
        Ok(c) => c.warnings().iter().map(|d| d.code.to_string()).collect(),
        Err(d) => d.iter().map(|d| d.code.to_string()).collect(),
    }
}

#[test]
fn corpus_codes_match_the_library() {
    let cases = corpus::load("front-end.txt");
    assert!(cases.len() >= 150, "corpus too small: {}", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let got = library_codes(&case.bytes);
        if got != case.expected {
            failures.push(format!(
                "{}:{}: {:?} expected {:?}, got {got:?}",
                case.file,
                case.line,
                String::from_utf8_lossy(&case.bytes),
                case.expected
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn corpus_verdicts_and_codes_match_the_cli() {
    for case in corpus::load("front-end.txt") {
        let out = crex([
            os(b"lint"),
            os(b"--format=json"),
            os(b"--"),
            os(&case.bytes),
        ]);
        let has_error = case.expected.iter().any(|c| c.starts_with('E'));
        assert_eq!(out.code, u8::from(has_error), "{}:{}", case.file, case.line);
        let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON");
        let codes: Vec<String> = doc["diagnostics"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d["code"].as_str().unwrap().to_string())
            .collect();
        assert_eq!(codes, case.expected, "{}:{}", case.file, case.line);
        for d in doc["diagnostics"].as_array().unwrap() {
            let (s, e) = (
                d["span"]["start"].as_u64().unwrap(),
                d["span"]["end"].as_u64().unwrap(),
            );
            assert!(
                s <= e && e as usize <= case.bytes.len(),
                "{}:{}: span",
                case.file,
                case.line
            );
        }
        // The warnings alone fail the run under --deny-warnings.
        let denied = crex([
            os(b"lint"),
            os(b"--deny-warnings"),
            os(b"--"),
            os(&case.bytes),
        ]);
        assert_eq!(
            denied.code,
            u8::from(!case.expected.is_empty()),
            "{}:{}",
            case.file,
            case.line
        );
    }
}

/// The corpus as one `--file`, with comments and blank lines in between:
/// diagnostics name their line, and spans count bytes of that line.
#[test]
fn corpus_through_a_file_names_lines() {
    let cases: Vec<_> = corpus::load("front-end.txt")
        .into_iter()
        .filter(|c| !c.bytes.contains(&b'\n') && !c.bytes.iter().all(|b| b" \t\r".contains(b)))
        .collect();
    let mut file = Vec::new();
    let mut lines = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        if i % 3 == 0 {
            file.extend_from_slice(b"# a comment\n\n");
        }
        file.extend_from_slice(&case.bytes);
        file.push(b'\n');
        lines.push(file.iter().filter(|b| **b == b'\n').count());
    }
    let out = crex_tests::crex_stdin(["lint", "--format", "json", "--file", "-"], &file);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON");
    let mut expected_total = 0;
    for d in doc["diagnostics"].as_array().unwrap() {
        let input = d["input"].as_u64().unwrap() as usize;
        assert_eq!(d["line"].as_u64().unwrap() as usize, lines[input]);
        assert!(
            cases[input]
                .expected
                .contains(&d["code"].as_str().unwrap().to_string())
        );
    }
    for c in &cases {
        expected_total += c.expected.len();
    }
    assert_eq!(doc["diagnostics"].as_array().unwrap().len(), expected_total);
    let has_error = cases
        .iter()
        .any(|c| c.expected.iter().any(|e| e.starts_with('E')));
    assert_eq!(out.code, u8::from(has_error));
}

fn only_code(bytes: &[u8]) -> (String, crex::syntax::Span) {
    let diags = check_bytes(bytes, Limits::default()).expect_err("an error");
    assert_eq!(diags.len(), 1, "{diags:?}");
    (diags[0].code.to_string(), diags[0].span)
}

#[test]
fn nesting_at_the_limit_is_valid_and_beyond_it_is_e0011() {
    let nest = |n: usize| format!("{}D{}", "(".repeat(n), ")".repeat(n));
    assert!(check_bytes(nest(1024).as_bytes(), Limits::default()).is_ok());
    let (code, span) = only_code(nest(1025).as_bytes());
    assert_eq!((code.as_str(), span.start), ("E0011", 1024));
    // Mixed kinds count together.
    let mixed: String = "(<{".repeat(342);
    let (code, _) = only_code(format!("{mixed}D").as_bytes());
    assert_eq!(code, "E0011");
}

#[test]
fn one_hundred_thousand_open_brackets_are_a_diagnostic_not_a_crash() {
    let deep = "(".repeat(100_000);
    assert_eq!(only_code(deep.as_bytes()).0, "E0011");
    let out = crex([os(b"lint"), os(b"--"), os(deep.as_bytes())]);
    assert_eq!(out.code, 1);
    assert!(out.stderr.contains("E0011"));
}

#[test]
fn a_configured_nesting_limit_applies() {
    let limits = Limits {
        max_nesting: 2,
        ..Limits::default()
    };
    assert!(check_bytes(b"((D))", limits).is_ok());
    assert!(check_bytes(b"(((D)))", limits).is_err());
    let out = crex(["lint", "--max-nesting", "2", "(((D)))"]);
    assert_eq!(out.code, 1);
    assert_eq!(
        crex(["lint", "--max-nesting", "5000", "D"]).code,
        2,
        "above the ceiling is a usage error"
    );
}

#[test]
fn a_one_mebibyte_expression_is_checked() {
    let big = "(DGSTRM)".repeat(1 << 17);
    assert!(big.len() >= 1 << 20);
    let checked = check_bytes(big.as_bytes(), Limits::default()).expect("valid");
    assert_eq!(checked.canonical(), big);
    let mut broken = big.clone();
    broken.push('x');
    assert_eq!(
        only_code(broken.as_bytes()),
        (
            "E0002".into(),
            crex::syntax::Span::new(big.len(), big.len() + 1)
        )
    );
}

#[test]
fn sixty_digit_multipliers_are_e0010_and_leading_zeros_do_not_count() {
    let sixty = format!("D{}", "9".repeat(60));
    assert_eq!(only_code(sixty.as_bytes()).0, "E0010");
    let padded = format!("D{}1", "0".repeat(5000));
    let checked = check_bytes(padded.as_bytes(), Limits::default()).expect("D1 with zeros");
    assert_eq!(checked.canonical(), "D1");
    let limits = Limits {
        max_multiplier: u32::MAX,
        ..Limits::default()
    };
    assert!(check_bytes(b"D4294967295", limits).is_ok());
    assert!(check_bytes(b"D4294967296", limits).is_err());
    assert_eq!(crex(["lint", "--max-multiplier", "10", "D11"]).code, 1);
    assert_eq!(crex(["lint", "--max-multiplier", "10", "D10"]).code, 0);
}

#[test]
fn invalid_utf8_is_an_unknown_character_at_its_offset() {
    assert_eq!(
        only_code(b"DS\xff"),
        ("E0002".into(), crex::syntax::Span::new(2, 3))
    );
    assert_eq!(
        only_code(b"(D\xe2\x82"),
        ("E0002".into(), crex::syntax::Span::new(2, 4))
    );
    // An error in the valid text before it comes first.
    assert_eq!(only_code(b"Dx\xff").1, crex::syntax::Span::new(1, 2));
    // An unclosed bracket is only known at the end, which the bad byte is not.
    assert_eq!(only_code(b"(D\xff").1, crex::syntax::Span::new(2, 3));
    let out = crex([os(b"lint"), os(b"--"), os(b"D\xffS")]);
    assert_eq!(out.code, 1);
    assert!(out.stderr.contains("not valid UTF-8"));
}

#[test]
fn a_file_with_invalid_utf8_and_nul_names_the_line() {
    let out = crex_tests::crex_stdin(
        ["lint", "--format=json", "--file", "-"],
        b"D\nS\x00\n\xc3(\n",
    );
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let d = doc["diagnostics"].as_array().unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!(
        (d[0]["line"].as_u64(), d[0]["code"].as_str()),
        (Some(2), Some("E0002"))
    );
    assert_eq!(
        (d[1]["line"].as_u64(), d[1]["span"]["start"].as_u64()),
        (Some(3), Some(0))
    );
    assert_eq!(out.code, 1);
}
