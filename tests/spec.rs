//! The language reference's examples are executed: every `- verdict: "…"`
//! line of `spec/*.md` must hold, and every diagnostic code has a section
//! with examples on both sides.

use crex::{Code, check_bytes};
use crex_tests::root;
use std::collections::BTreeMap;

#[derive(Debug)]
struct Example {
    file: String,
    line: usize,
    /// The `### CODE` section the line is in, if any.
    section: Option<Code>,
    verdict: String,
    expr: String,
}

fn examples() -> Vec<Example> {
    let mut out = Vec::new();
    let dir = root().join("spec");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("spec/ exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    files.sort();
    for path in files {
        let text = std::fs::read_to_string(&path).expect("spec file is text");
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let mut section = None;
        for (i, line) in text.lines().enumerate() {
            if let Some(h) = line.strip_prefix("### ") {
                section = h.split_whitespace().next().and_then(|c| c.parse().ok());
            } else if line.starts_with("## ") || line.starts_with("# ") {
                section = None;
            }
            let Some(rest) = line.strip_prefix("- ") else {
                continue;
            };
            let Some((verdict, lit)) = rest.split_once(": \"") else {
                continue;
            };
            let verdict = verdict.trim().to_string();
            let known = ["valid", "fails", "passes"].contains(&verdict.as_str())
                || verdict.starts_with("invalid ");
            if !known {
                continue;
            }
            let lit = format!("\"{lit}");
            let expr: String = serde_json::from_str(&lit)
                .unwrap_or_else(|e| panic!("{name}:{}: bad JSON string {lit}: {e}", i + 1));
            out.push(Example {
                file: name.clone(),
                line: i + 1,
                section,
                verdict,
                expr,
            });
        }
    }
    out
}

fn codes_of(expr: &str) -> (bool, Vec<Code>) {
    match check_bytes(expr.as_bytes(), crex::Limits::default()) {
        Ok(c) => (true, c.warnings().iter().map(|d| d.code).collect()),
        Err(d) => (false, d.iter().map(|d| d.code).collect()),
    }
}

/// Codes with a scene whose only material is diffuse (as `cbox`): what the
/// W0006 section's examples are stated against.
fn codes_in_diffuse_scene(expr: &str) -> (bool, Vec<Code>) {
    match check_bytes(expr.as_bytes(), crex::Limits::default()) {
        Ok(c) => {
            let mut codes: Vec<Code> = c.warnings().iter().map(|d| d.code).collect();
            codes.extend(
                crex::check::scene_lints(&c, |k| k == crex::Component::D, "diffuse")
                    .0
                    .iter()
                    .map(|d| d.code),
            );
            (true, codes)
        }
        Err(d) => (false, d.iter().map(|d| d.code).collect()),
    }
}

#[test]
fn every_example_in_the_spec_has_its_stated_verdict() {
    let examples = examples();
    assert!(
        examples.len() > 80,
        "only {} examples found",
        examples.len()
    );
    let mut failures = Vec::new();
    for ex in &examples {
        let (valid, codes) = if ex.section == Some(Code::ComponentUnproducible) {
            codes_in_diffuse_scene(&ex.expr)
        } else {
            codes_of(&ex.expr)
        };
        let ok = match ex.verdict.as_str() {
            "valid" => valid,
            "fails" => {
                let code = ex.section.expect("`fails` only inside a code's section");
                codes.contains(&code)
            }
            "passes" => {
                let code = ex.section.expect("`passes` only inside a code's section");
                valid && !codes.contains(&code)
            }
            v => {
                let code: Code = v["invalid ".len()..]
                    .parse()
                    .expect("a code after `invalid`");
                !valid && codes.contains(&code)
            }
        };
        if !ok {
            failures.push(format!(
                "{}:{}: {} {:?} but got valid={valid} {codes:?}",
                ex.file, ex.line, ex.verdict, ex.expr
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "spec examples disagree with the checker:\n{}",
        failures.join("\n")
    );
}

#[test]
fn the_paper_examples_are_valid_without_warnings() {
    for expr in [
        "TTM",
        "T{RSGM}",
        "TTM{RSGDTTRSG}",
        "TT{TTMRSGD}2",
        "MT{TRSGD}3",
    ] {
        assert_eq!(codes_of(expr), (true, vec![]), "{expr}");
    }
}

#[test]
fn every_code_has_a_section_with_failing_and_passing_examples() {
    let mut sides: BTreeMap<Code, (usize, usize)> = BTreeMap::new();
    for ex in examples() {
        if let Some(code) = ex.section {
            let e = sides.entry(code).or_default();
            match ex.verdict.as_str() {
                "fails" => e.0 += 1,
                "passes" => e.1 += 1,
                _ => {}
            }
        }
    }
    for &code in Code::ALL {
        let (fails, passes) = sides.get(&code).copied().unwrap_or_default();
        // E0011 needs 1025 brackets: the corpus test generates its failing case.
        let needs_fail = code != Code::NestingTooDeep;
        assert!(
            passes > 0,
            "{code} has no passing example in spec/diagnostics.md"
        );
        assert!(fails > 0 || !needs_fail, "{code} has no failing example");
    }
}

#[test]
fn explain_prints_the_spec_section_of_every_code() {
    for &code in Code::ALL {
        let text = crex::check::explain(code);
        assert!(text.starts_with(&format!("### {code}")), "{code}");
        assert!(
            text.contains(code.title()),
            "{code}'s section names its title `{}`",
            code.title()
        );
        let out = crex_tests::crex(["explain", code.as_str()]);
        assert_eq!(out.code, 0);
        assert_eq!(out.stdout.trim_end(), text);
    }
    assert_eq!(crex_tests::crex(["explain", "E9999"]).code, 2);
}
