//! `crex equiv`: whether two expressions execute the same paths at every
//! maximum depth up to N and every importance band; exit 0 when they do,
//! 1 with a witness when they do not, and 1 too for an invalid expression or a
//! limit hit (the one contract of every subcommand: 1 the input failed a check,
//! 2 a usage or I/O error).

use crate::diagnostics::Color;
use crate::lint::LimitArgs;
use crate::plan::{GraphArg, check_arg, positive_depth_parser};
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use crex::verify::{self, Verdict};
use std::ffi::OsString;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "A")]
    pub a: OsString,
    #[arg(value_name = "B")]
    pub b: OsString,
    /// Compare at every maximum depth from 1 to N (N at least 1).
    #[arg(long, default_value_t = 6, value_name = "N", value_parser = positive_depth_parser())]
    pub depth: u32,
    #[command(flatten)]
    pub graph: GraphArg,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let a = check_arg(&args.a, 0, &args.limits, args.color, io)?;
    let b = check_arg(&args.b, 1, &args.limits, args.color, io)?;
    let (Some(a), Some(b)) = (a, b) else {
        return Ok(EXIT_FAIL);
    };
    let graph = args.graph.graph;
    match verify::equiv(&a, &b, &graph, args.depth) {
        Err(e) => {
            writeln!(io.stderr, "error: {e}")?;
            Ok(EXIT_FAIL)
        }
        Ok(Verdict::Equivalent { bands }) => {
            writeln!(
                io.stdout,
                "equivalent: `{}` and `{}` execute the same paths at every depth 1..={} \
                 in all {bands} importance band{} ({graph} graph)",
                a.canonical(),
                b.canonical(),
                args.depth,
                if bands == 1 { "" } else { "s" }
            )?;
            Ok(EXIT_OK)
        }
        Ok(Verdict::Different(w)) => {
            let (has, lacks) = if w.in_first { (&a, &b) } else { (&b, &a) };
            writeln!(
                io.stdout,
                "not equivalent: `{}` is executed by `{}` and not by `{}` \
                 at depth {}, importance {} ({}) ({graph} graph)",
                w.path,
                has.canonical(),
                lacks.canonical(),
                w.depth,
                w.band.representative(),
                w.band
            )?;
            Ok(EXIT_FAIL)
        }
    }
}
