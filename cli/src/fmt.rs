//! `crex fmt`: print the canonical form, one expression a line.

use crate::diagnostics::{self, Color};
use crate::input;
use crate::lint::LimitArgs;
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "CREX")]
    pub exprs: Vec<OsString>,
    /// Read expressions from a file, one a line (`-` for standard input).
    #[arg(long, value_name = "PATH")]
    pub file: Vec<PathBuf>,
    /// Print nothing; exit 1 unless every expression is already canonical.
    #[arg(long)]
    pub check: bool,
    /// Print a shorter equivalent expression, found by sound rewrites and
    /// re-checked against the input by `crex equiv`.
    #[arg(long)]
    pub simplify: bool,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    if args.exprs.is_empty() && args.file.is_empty() {
        return Err(CliError::usage(
            "nothing to format: give expressions or `--file PATH`".into(),
        ));
    }
    let limits = args.limits.limits();
    let color = args.color.enabled(std::io::stderr().is_terminal());
    let mut failed = false;
    let (stdout, stderr) = (&mut *io.stdout, &mut *io.stderr);
    input::for_each(args.exprs, &args.file, io.stdin, |input| {
        match crex::check_bytes(&input.bytes, limits) {
            Ok(checked) => {
                let canonical = if args.simplify {
                    crex::verify::simplify::simplify(&checked, limits)
                        .map_err(|e| CliError::invalid(e.to_string()))?
                        .canonical()
                } else {
                    checked.canonical()
                };
                if args.check {
                    failed |= canonical.as_bytes() != input.bytes.as_slice();
                } else {
                    writeln!(stdout, "{canonical}")?;
                }
            }
            Err(diags) => {
                failed = true;
                let errors: Vec<_> = diags.into_iter().filter(|d| d.is_error()).collect();
                stderr
                    .write_all(diagnostics::render_human(&input, &errors, 0, color).as_bytes())?;
            }
        }
        Ok(())
    })?;
    Ok(if failed { EXIT_FAIL } else { EXIT_OK })
}
