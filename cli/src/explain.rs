//! `crex explain CODE`: the long explanation of a diagnostic.

use crate::{EXIT_OK, Io, UsageError};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A code such as `E0012` or `W0004`.
    pub code: String,
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, UsageError> {
    let code: crex::Code = args.code.parse().map_err(|()| {
        UsageError(format!(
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
