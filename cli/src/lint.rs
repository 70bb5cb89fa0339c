//! `crex lint`: check expressions, print diagnostics, exit 1 on errors.

use crate::diagnostics::{self, Color, Format};
use crate::input;
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Limits shared by every subcommand that parses expressions.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct LimitArgs {
    /// The largest integer multiplier accepted (at least 1: every count is at least 1).
    #[arg(long, default_value_t = crex::Limits::default().max_multiplier, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..))]
    pub max_multiplier: u32,
    /// The deepest bracket nesting accepted (at most 4096).
    #[arg(long, default_value_t = crex::Limits::default().max_nesting, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(crex::Limits::NESTING_CEILING)))]
    pub max_nesting: u32,
}

impl LimitArgs {
    pub fn limits(self) -> crex::Limits {
        crex::Limits {
            max_multiplier: self.max_multiplier,
            max_nesting: self.max_nesting,
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Expressions to check (after `--`, an expression may start with `-`).
    #[arg(value_name = "CREX")]
    pub exprs: Vec<OsString>,
    /// Read expressions from a file, one a line (`-` for standard input);
    /// blank lines and lines starting with `#` are skipped.
    #[arg(long, value_name = "PATH")]
    pub file: Vec<PathBuf>,
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
    /// Count warnings as errors for the exit code.
    #[arg(long)]
    pub deny_warnings: bool,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    /// Also warn about components this scene cannot produce (W0006): a
    /// built-in scene name, a `.toml` scene file, a Mitsuba 3 `.xml` scene, a
    /// `.json` scene description or a bare `.obj`/`.ply` model.
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Which components a scene's materials can produce.
fn producible(scene: &str) -> Result<crex::plan::ComponentSet, CliError> {
    let (scene, _) = crate::render::load_scene(scene)?;
    let graph = crex_runtime::backend::transition_graph(&scene);
    Ok(crex::Component::ALL
        .into_iter()
        .filter(|&c| {
            graph.first().contains(c)
                || crex::Component::ALL
                    .iter()
                    .any(|&p| graph.next(p).contains(c))
        })
        .fold(crex::plan::ComponentSet::default(), |mut set, c| {
            set.insert(c);
            set
        }))
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    if args.exprs.is_empty() && args.file.is_empty() {
        return Err(CliError::usage(
            "nothing to lint: give expressions or `--file PATH`".into(),
        ));
    }
    let limits = args.limits.limits();
    let scene = match &args.scene {
        Some(name) => Some((name.clone(), producible(name)?)),
        None => None,
    };
    let color = args.color.enabled(std::io::stderr().is_terminal());
    let (mut errors, mut warnings) = (0usize, 0usize);
    let json = args.format == Format::Json;
    let (stdout, stderr) = (&mut *io.stdout, &mut *io.stderr);
    if json {
        write!(stdout, "{{\"diagnostics\":[")?;
    }
    let mut first = true;
    let mut omitted_total = 0usize;
    let count = input::for_each(args.exprs, &args.file, io.stdin, |input| {
        let result = crex::check_bytes(&input.bytes, limits);
        // Borrowed unless the scene adds lints: a line can hold a million diagnostics.
        let (diags, omitted): (std::borrow::Cow<'_, [crex::Diagnostic]>, usize) = match &result {
            Ok(checked) => match &scene {
                Some((name, set)) => {
                    let mut diags = checked.warnings().to_vec();
                    let (more, more_omitted) =
                        crex::check::scene_lints(checked, |c| set.contains(c), name);
                    diags.extend(more);
                    diags.sort_by_key(|d| (d.span.start, d.span.end, d.code));
                    (diags.into(), checked.omitted() + more_omitted)
                }
                None => (checked.warnings().into(), checked.omitted()),
            },
            Err(diags) => (diags.as_slice().into(), 0),
        };
        warnings += omitted;
        omitted_total += omitted;
        for d in diags.iter() {
            if d.is_error() {
                errors += 1;
            } else {
                warnings += 1;
            }
        }
        if json {
            for d in diags.iter() {
                if !first {
                    stdout.write_all(b",")?;
                }
                first = false;
                serde_json::to_writer(&mut *stdout, &diagnostics::to_json(&input, d))
                    .map_err(|e| CliError::usage(format!("writing output: {e}")))?;
            }
        } else if !diags.is_empty() || omitted > 0 {
            stderr
                .write_all(diagnostics::render_human(&input, &diags, omitted, color).as_bytes())?;
        }
        Ok(())
    })?;
    if json {
        writeln!(
            stdout,
            "],\"errors\":{errors},\"warnings\":{warnings},\"omitted\":{omitted_total}}}"
        )?;
    } else if errors + warnings > 0 {
        writeln!(
            stderr,
            "{}: {} in {count} expression{}",
            if errors > 0 { "error" } else { "warning" },
            counts(errors, warnings),
            if count == 1 { "" } else { "s" }
        )?;
    }
    let failed = errors > 0 || (args.deny_warnings && warnings > 0);
    Ok(if failed { EXIT_FAIL } else { EXIT_OK })
}

fn counts(errors: usize, warnings: usize) -> String {
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    format!(
        "{}, {}",
        plural(errors, "error"),
        plural(warnings, "warning")
    )
}
