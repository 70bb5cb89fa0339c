//! `crex explain CODE`: the long explanation of a diagnostic.

use crate::{CliError, EXIT_OK, Io};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A code such as `E0012` or `W0004`.
    pub code: String,
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let code: crex::Code = args.code.parse().map_err(|()| {
        CliError::usage(format!(
            "unknown diagnostic code `{}`; codes are E0001…E{:04} and W0001…W{:04}",
            args.code,
            crex::Code::ALL
                .iter()
                .filter(|c| c.as_str().starts_with('E'))
                .count(),
            crex::Code::ALL
                .iter()
                .filter(|c| c.as_str().starts_with('W'))
                .count(),
        ))
    })?;
    writeln!(io.stdout, "{}", crex::check::explain(code))?;
    Ok(EXIT_OK)
}
