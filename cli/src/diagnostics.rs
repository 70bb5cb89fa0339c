//! Rendering diagnostics: like rustc for people, one JSON document for tools.

use crate::input::Input;
use annotate_snippets::{AnnotationKind, Level, Renderer, Snippet};
use crex::{Diagnostic, Severity};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Human,
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Color {
    Auto,
    Always,
    Never,
}

impl Color {
    pub fn enabled(self, stream_is_terminal: bool) -> bool {
        match self {
            Color::Always => true,
            Color::Never => false,
            Color::Auto => stream_is_terminal && std::env::var_os("NO_COLOR").is_none(),
        }
    }
}

/// The text a diagnostic is drawn under. The JSON spans count bytes of the
/// raw input; to keep the caret under the same bytes, every byte that cannot
/// be shown as it is (invalid UTF-8, control characters) becomes one `?`.
fn displayable(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len());
    for chunk in bytes.utf8_chunks() {
        for c in chunk.valid().chars() {
            match c {
                '\n' | '\t' => out.push(c),
                '\r' => out.push(' '),
                // C0 and C1 controls (ESC, CSI) would drive the terminal: one `?` a byte.
                c if c.is_control() => out.extend(std::iter::repeat_n('?', c.len_utf8())),
                c => out.push(c),
            }
        }
        out.extend(std::iter::repeat_n('?', chunk.invalid().len()));
    }
    out
}

/// One-line text for a terminal: control characters (C0, DEL, C1 — ESC and CSI among them)
/// written as `\u{..}` escapes, so that a file name or message cannot drive the terminal.
pub fn escape_controls(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_string();
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                format!("\\u{{{:x}}}", u32::from(c))
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// The most diagnostics drawn for one expression: each draws the expression's line, so
/// drawing them all would make the output of one line quadratic in its length. The rest
/// are counted in a note (and listed by `crex lint --format json`).
pub const MAX_SHOWN: usize = 20;

/// The diagnostics of one expression for a terminal, at most [`MAX_SHOWN`] of them, then a
/// count of the rest and of the `omitted` warnings the checker did not keep.
pub fn render_human(input: &Input, diags: &[Diagnostic], omitted: usize, color: bool) -> String {
    let source = displayable(&input.bytes);
    let name = escape_controls(&input.name());
    let renderer = if color {
        Renderer::styled()
    } else {
        Renderer::plain()
    };
    let mut out = String::new();
    for d in diags.iter().take(MAX_SHOWN) {
        let level = match d.severity() {
            Severity::Error => Level::ERROR,
            Severity::Warning => Level::WARNING,
        };
        let mut snippet = Snippet::source(source.as_str())
            .path(name.as_str())
            .line_start(input.line().unwrap_or(1))
            .annotation(
                AnnotationKind::Primary
                    .span(d.span.range())
                    .label(d.label.as_str()),
            );
        for l in &d.secondary {
            snippet = snippet.annotation(
                AnnotationKind::Context
                    .span(l.span.range())
                    .label(l.message.as_str()),
            );
        }
        let mut group = level
            .primary_title(escape_controls(&d.message))
            .id(d.code.as_str())
            .element(snippet);
        if let Some(help) = &d.help {
            group = group.element(Level::HELP.message(help.as_str()));
        }
        out.push_str(&renderer.render(&[group]));
        out.push_str("\n\n");
    }
    let hidden = &diags[diags.len().min(MAX_SHOWN)..];
    let rest = hidden.len() + omitted;
    if rest > 0 {
        let (errors, warnings) = hidden.iter().fold((0, omitted), |(e, w), d| {
            if d.is_error() { (e + 1, w) } else { (e, w + 1) }
        });
        out.push_str(&format!(
            "note: {name}: {rest} more diagnostic{} not shown ({errors} error{}, {warnings} \
             warning{}); `crex lint --format json` lists them (the first {} warnings of an \
             expression)\n\n",
            if rest == 1 { " is" } else { "s are" },
            if errors == 1 { "" } else { "s" },
            if warnings == 1 { "" } else { "s" },
            crex::check::MAX_LINTS,
        ));
    }
    out
}

#[derive(Serialize)]
pub struct JsonSpan {
    pub start: usize,
    pub end: usize,
}

#[derive(Serialize)]
pub struct JsonLabel<'a> {
    pub span: JsonSpan,
    pub message: &'a str,
}

#[derive(Serialize)]
pub struct JsonDiagnostic<'a> {
    pub input: usize,
    pub line: Option<usize>,
    pub file: Option<&'a str>,
    pub code: &'static str,
    pub severity: &'static str,
    pub message: &'a str,
    pub span: JsonSpan,
    pub label: &'a str,
    pub labels: Vec<JsonLabel<'a>>,
    pub help: Option<&'a str>,
}

pub fn to_json<'a>(input: &'a Input, d: &'a Diagnostic) -> JsonDiagnostic<'a> {
    JsonDiagnostic {
        input: input.index,
        line: input.line(),
        file: match &input.origin {
            crate::input::Origin::Arg => None,
            crate::input::Origin::File { path, .. } => Some(path.as_str()),
        },
        code: d.code.as_str(),
        severity: d.severity().as_str(),
        message: &d.message,
        span: JsonSpan {
            start: d.span.start,
            end: d.span.end,
        },
        label: &d.label,
        labels: d
            .secondary
            .iter()
            .map(|l| JsonLabel {
                span: JsonSpan {
                    start: l.span.start,
                    end: l.span.end,
                },
                message: &l.message,
            })
            .collect(),
        help: d.help.as_deref(),
    }
}
