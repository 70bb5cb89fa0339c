//! Long explanations of diagnostic codes, read from the language reference
//! (`spec/diagnostics.md`) so that `crex explain` and the spec cannot differ.

use super::Code;

const REFERENCE: &str = include_str!("../../../spec/diagnostics.md");

/// The spec's section for a code: from its heading to the next heading of
/// the same level.
pub fn explain(code: Code) -> &'static str {
    let heading = format!("### {}", code.as_str());
    let start = REFERENCE
        .find(&heading)
        .unwrap_or_else(|| panic!("spec/diagnostics.md has no section for {code}"));
    let rest = &REFERENCE[start..];
    let end = rest[heading.len()..]
        .find("\n### ")
        .or_else(|| rest[heading.len()..].find("\n## "))
        .map(|i| i + heading.len() + 1)
        .unwrap_or(rest.len());
    rest[..end].trim_end()
}
