//! `crex plan`: the optimised execution plan of an expression, what each
//! pass removed, and the bound on the steps it can take.

use crate::diagnostics::{self, Color};
use crate::input::{Input, Origin};
use crate::lint::LimitArgs;
use crate::{CliError, EXIT_FAIL, EXIT_OK, Io};
use crex::machine::Graph;
use crex::syntax::{Atom, GroupKind, MultKind, Seq};
use crex::{Checked, verify};
use std::ffi::OsString;
use std::io::IsTerminal;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutFormat {
    Text,
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Dump {
    Ast,
    Plan,
}

/// Options shared by the planner and verifier subcommands.
#[derive(clap::Args, Debug, Clone)]
pub struct GraphArg {
    /// The component-transition graph: `universal`, or edges such as
    /// `>DT,D>DG,T>TM` (`>…` what the base pass spawns, `C>…` what may follow C).
    #[arg(long, value_name = "GRAPH", default_value = "universal", value_parser = parse_graph)]
    pub graph: Graph,
}

fn parse_graph(s: &str) -> Result<Graph, String> {
    Graph::parse(s).map_err(|e| e.to_string())
}

/// Maximum depths the abstract machines accept.
pub fn depth_parser() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(0..=i64::from(crex::machine::PathString::MAX_LEN))
}

/// Depths of a comparison over `1..=N`: at least 1, since at 0 nothing would be compared.
pub fn positive_depth_parser() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=i64::from(crex::machine::PathString::MAX_LEN))
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(value_name = "CREX")]
    pub expr: OsString,
    #[arg(long, value_enum, default_value_t = OutFormat::Text)]
    pub format: OutFormat,
    /// What to print: the syntax tree or the plan.
    #[arg(long, value_enum, default_value_t = Dump::Plan)]
    pub dump: Dump,
    /// The maximum depth the printed bound (and, in debug builds, the
    /// verification of each pass) is for.
    #[arg(long, default_value_t = 4, value_name = "N", value_parser = depth_parser())]
    pub depth: u32,
    /// Print the plan as lowered, before the optimisation passes.
    #[arg(long = "no-optimise")]
    pub no_optimize: bool,
    #[command(flatten)]
    pub graph: GraphArg,
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Check one expression given as an argument; on errors print them and
/// return `None`.
pub fn check_arg(
    expr: &OsString,
    index: usize,
    limits: &LimitArgs,
    color: Color,
    io: &mut Io<'_>,
) -> Result<Option<Checked>, CliError> {
    let input = Input {
        index,
        bytes: expr.as_encoded_bytes().to_vec(),
        origin: Origin::Arg,
    };
    match crex::check_bytes(&input.bytes, limits.limits()) {
        Ok(checked) => Ok(Some(checked)),
        Err(diags) => {
            let errors: Vec<_> = diags.into_iter().filter(|d| d.is_error()).collect();
            let color = color.enabled(std::io::stderr().is_terminal());
            io.stderr
                .write_all(diagnostics::render_human(&input, &errors, 0, color).as_bytes())?;
            Ok(None)
        }
    }
}

pub fn json_error(e: serde_json::Error) -> CliError {
    CliError::usage(format!("writing output: {e}"))
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let Some(checked) = check_arg(&args.expr, 0, &args.limits, args.color, io)? else {
        return Ok(EXIT_FAIL);
    };
    if args.dump == Dump::Ast {
        let mut out = String::new();
        dump_seq(&checked.ast().seq, 0, &mut out);
        match args.format {
            OutFormat::Text => io.stdout.write_all(out.as_bytes())?,
            OutFormat::Json => {
                serde_json::to_writer(&mut *io.stdout, &serde_json::json!({ "ast": out }))
                    .map_err(json_error)?;
                writeln!(io.stdout)?;
            }
        }
        return Ok(EXIT_OK);
    }
    let graph = args.graph.graph;
    let (plan, reports) = if args.no_optimize {
        (crex::plan::lower(&checked), Vec::new())
    } else {
        match verify::optimize(&checked, &graph, args.depth) {
            Ok(o) => (o.plan, o.reports),
            Err(e) => {
                writeln!(io.stderr, "error: {e}")?;
                return Ok(EXIT_FAIL);
            }
        }
    };
    let bound = plan.bound(args.depth);
    let bound64 = u64::try_from(bound).unwrap_or(u64::MAX);
    match args.format {
        OutFormat::Json => {
            let doc = serde_json::json!({
                "crex": checked.canonical(),
                "graph": graph.to_string(),
                "optimised": !args.no_optimize,
                "plan": plan,
                "bound": { "depth": args.depth, "steps": bound64, "saturated": bound64 == u64::MAX },
                "passes": reports,
            });
            serde_json::to_writer(&mut *io.stdout, &doc).map_err(json_error)?;
            writeln!(io.stdout)?;
        }
        OutFormat::Text => {
            let how = if args.no_optimize {
                "as lowered".to_string()
            } else {
                format!("optimised for the {graph} graph")
            };
            writeln!(io.stdout, "plan for `{}` ({how})", checked.canonical())?;
            io.stdout.write_all(plan.listing().as_bytes())?;
            let at_most = if bound64 == u64::MAX {
                format!("more than {}", u64::MAX)
            } else {
                bound64.to_string()
            };
            writeln!(
                io.stdout,
                "bound: at most {at_most} instructions dispatched at depth {}",
                args.depth
            )?;
            for r in &reports {
                if r.removed.is_empty() {
                    writeln!(io.stdout, "pass {}: no change", r.pass.name())?;
                } else {
                    writeln!(io.stdout, "pass {}:", r.pass.name())?;
                    for removal in &r.removed {
                        writeln!(io.stdout, "  @{}  {}", removal.span, removal.what)?;
                    }
                }
            }
        }
    }
    Ok(EXIT_OK)
}

/// The tree, one node a line, children indented.
fn dump_seq(seq: &Seq, indent: usize, out: &mut String) {
    for item in &seq.items {
        let mult = match item.mult.map(|m| m.kind) {
            None => String::new(),
            Some(MultKind::Star) => " *".to_string(),
            Some(MultKind::Count { value, .. }) => format!(" ×{value}"),
        };
        let pad = "  ".repeat(indent);
        match &item.atom {
            Atom::Component { component, .. } => {
                out.push_str(&format!("{pad}{component}{mult}  @{}\n", item.span));
            }
            Atom::Group(g) => {
                let kind = match g.kind {
                    GroupKind::Paren => "( ) overlay",
                    GroupKind::Angle => "< > deferred",
                    GroupKind::Brace => "{ } masked overlay",
                };
                out.push_str(&format!("{pad}{kind}{mult}  @{}\n", item.span));
                dump_seq(&g.seq, indent + 1, out);
            }
        }
    }
}
