//! `crex coverage`: the path strings an expression executes, by length, and
//! the classes of paths it never computes.

use crate::diagnostics::Color;
use crate::lint::LimitArgs;
use crate::plan::{GraphArg, OutFormat, check_arg, depth_parser, json_error};
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use crex::plan::Ratio;
use crex::verify;
use std::ffi::OsString;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "CREX")]
    pub expr: OsString,
    /// Maximum depth (path length).
    #[arg(long, default_value_t = 4, value_name = "N", value_parser = depth_parser())]
    pub depth: u32,
    /// The pixel's importance, exactly: `1`, `0.25`, `1/3`, with any number of digits.
    #[arg(long, default_value = "1", value_name = "X", value_parser = parse_importance_arg)]
    pub importance: ImportanceArg,
    #[arg(long, value_enum, default_value_t = OutFormat::Text)]
    pub format: OutFormat,
    #[command(flatten)]
    pub graph: GraphArg,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

pub fn parse_importance(s: &str) -> Result<Ratio, String> {
    Ratio::parse(s).ok_or_else(|| {
        format!("`{s}` is not an importance in [0, 1]: write a decimal such as 0.5 or a fraction such as 1/3")
    })
}

/// An importance as given on the command line.
#[derive(Clone, Debug)]
pub struct ImportanceArg {
    /// Its value, or (for a value of more digits than a ratio of `u64` holds) the ratio
    /// in the same place among every threshold.
    pub ratio: Ratio,
    /// As written.
    pub written: String,
}

impl std::fmt::Display for ImportanceArg {
    /// The ratio when it is a threshold's kind of fraction, else the value as written.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.ratio.den() <= Ratio::MAX_THRESHOLD_DEN {
            self.ratio.fmt(f)
        } else {
            f.write_str(self.written.trim())
        }
    }
}

fn parse_importance_arg(s: &str) -> Result<ImportanceArg, String> {
    parse_importance(s).map(|ratio| ImportanceArg {
        ratio,
        written: s.to_string(),
    })
}

/// An importance as a JSON number (an integer when it is one).
pub fn json_importance(i: Ratio) -> serde_json::Value {
    if i.den() == 1 {
        serde_json::Value::from(i.num())
    } else {
        serde_json::Value::from(i.to_f64())
    }
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let Some(checked) = check_arg(&args.expr, 0, &args.limits, args.color, io)? else {
        return Ok(EXIT_FAIL);
    };
    let graph = args.graph.graph;
    let cov = match verify::coverage(&checked, &graph, args.depth, args.importance.ratio) {
        Ok(c) => c,
        Err(e) => {
            writeln!(io.stderr, "error: {e}")?;
            return Ok(EXIT_FAIL);
        }
    };
    match args.format {
        OutFormat::Json => {
            let doc = serde_json::json!({
                "depth": args.depth,
                "importance": json_importance(args.importance.ratio),
                "paths": cov.paths,
            });
            serde_json::to_writer(&mut *io.stdout, &doc).map_err(json_error)?;
            writeln!(io.stdout)?;
        }
        OutFormat::Text => {
            let thresholds = crex::plan::lower(&checked).thresholds();
            writeln!(
                io.stdout,
                "coverage of `{}` at depth {}, importance {} ({}), {} graph: {} path{}",
                checked.canonical(),
                args.depth,
                args.importance,
                verify::Band::of(&thresholds, args.importance.ratio),
                graph,
                cov.paths.len(),
                if cov.paths.len() == 1 { "" } else { "s" }
            )?;
            for len in 1..=args.depth {
                let of_len: Vec<String> = cov
                    .paths
                    .iter()
                    .filter(|p| p.len() == len)
                    .map(|p| p.to_string())
                    .collect();
                if !of_len.is_empty() {
                    writeln!(
                        io.stdout,
                        "length {len} ({}): {}",
                        of_len.len(),
                        of_len.join(" ")
                    )?;
                }
            }
            if !cov.never.is_empty() {
                writeln!(io.stdout, "never computed:")?;
                for n in &cov.never {
                    writeln!(io.stdout, "  {n}")?;
                }
            }
        }
    }
    Ok(EXIT_OK)
}
