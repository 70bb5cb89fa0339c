//! `crex dry-run`: the plan run on expected ray counts, per instruction.

use crate::diagnostics::Color;
use crate::lint::LimitArgs;
use crate::plan::{GraphArg, OutFormat, check_arg, depth_parser, json_error};
use crate::{EXIT_FAIL, EXIT_OK, Io, UsageError};
use crex::verify::{self, dry_run};
use std::ffi::OsString;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "CREX")]
    pub expr: OsString,
    /// Maximum depth (path length).
    #[arg(long, default_value_t = 4, value_name = "N", value_parser = depth_parser())]
    pub depth: u32,
    /// Expected children per executed ray, per component: `D=1,G=0.5`
    /// (components not named: 1).
    #[arg(long, value_name = "C=X,…", value_parser = dry_run::Branching::parse)]
    pub branching: Option<dry_run::Branching>,
    /// Camera rays (pixels × samples).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub pixels: u64,
    /// Every pixel's importance (`1`, `0.5`, `1/3`), or `uniform` over [0, 1].
    #[arg(long, default_value = "1", value_name = "X|uniform", value_parser = parse_importance)]
    pub importance: dry_run::Importance,
    #[arg(long, value_enum, default_value_t = OutFormat::Text)]
    pub format: OutFormat,
    #[command(flatten)]
    pub graph: GraphArg,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

fn parse_importance(s: &str) -> Result<dry_run::Importance, String> {
    if s == "uniform" {
        return Ok(dry_run::Importance::Uniform);
    }
    crate::coverage::parse_importance(s).map(dry_run::Importance::Fixed)
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, UsageError> {
    let Some(checked) = check_arg(&args.expr, 0, &args.limits, args.color, io)? else {
        return Ok(EXIT_FAIL);
    };
    let graph = args.graph.graph;
    let result = verify::optimise(&checked, &graph, args.depth).and_then(|o| {
        dry_run::dry_run(
            &o.plan,
            &graph,
            args.depth,
            args.branching.unwrap_or_default(),
            args.pixels,
            args.importance,
        )
    });
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            writeln!(io.stderr, "error: {e}")?;
            return Ok(EXIT_FAIL);
        }
    };
    match args.format {
        OutFormat::Json => {
            serde_json::to_writer(&mut *io.stdout, &report).map_err(json_error)?;
            writeln!(io.stdout)?;
        }
        OutFormat::Text => write!(io.stdout, "{report}")?,
    }
    Ok(EXIT_OK)
}
