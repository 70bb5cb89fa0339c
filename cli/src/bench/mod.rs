//! `crex bench`: run time against error ([`crex_runtime::bench`] measures; this module turns
//! the arguments into a [`BenchSpec`], shows the progress bar and prints the table).

mod table;

use crate::lint::LimitArgs;
use crate::render::{ImportanceArgs, OsdArgs, check_crex, parse_size};
use crate::{CliError, EXIT_OK, Io};
use crex_runtime::bench::ReferenceChoice;
use crex_runtime::bench::levels::{MAX_BUDGET_SECONDS, MAX_SPP};
use crex_runtime::bench::spec::shell_quote;
use crex_runtime::bench::{self, BenchError, BenchSpec, Event, Importance, Level, Outcome};
use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenes: built-in names, `.toml`, Mitsuba 3 `.xml` or `.json` scene files, bare
    /// `.obj`/`.ply` models, or folders holding one (repeatable).
    #[arg(long, default_value = "cbox")]
    pub scene: Vec<String>,
    /// Crexes to measure (repeatable).
    #[arg(long, allow_hyphen_values = true)]
    pub crex: Vec<String>,
    /// The baseline crex (first row; speed-up = its time / a row's time at the same spp).
    /// Without it the first `--crex` is the baseline.
    #[arg(long, allow_hyphen_values = true)]
    pub gold: Option<String>,
    /// Samples per pixel of the levels, comma-separated.
    #[arg(
        long,
        value_name = "N,N,...",
        conflicts_with = "time_list",
        allow_hyphen_values = true
    )]
    pub spp_list: Option<String>,
    /// Wall-clock budgets in seconds, comma-separated: each level renders sample passes until
    /// its budget is spent and reports the spp reached.
    #[arg(long, value_name = "S,S,...", allow_hyphen_values = true)]
    pub time_list: Option<String>,
    /// Image size `WxH` (default: the scene's own).
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Renders per configuration; the median wall and CPU time are reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Reference EXR (linear RGB of the render's size); its variance is read from
    /// `STEM_var.exr` beside it when that exists. Default for scenes that ship one (the
    /// built-ins; a scene file with `ref.exr` in its folder or in `ref-STEM/` beside it):
    /// their Mitsuba `ref.exr`.
    #[arg(long, value_name = "REF.exr", conflicts_with = "reference_spp")]
    pub reference: Option<PathBuf>,
    /// Use a render of our own with N spp (gold crex, or `(DGSTRM)*`) as the reference,
    /// cached under a hash of its inputs.
    #[arg(long, value_name = "N")]
    pub reference_spp: Option<u32>,
    /// Where `--reference-spp` renders are cached (default OUT/cache).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    #[command(flatten)]
    pub importance: ImportanceArgs,
    /// ꟻLIP's viewing condition, in pixels per degree of visual angle (default: those of
    /// --viewing-distance and --screen-width, the image filling the screen's width, as the
    /// task maps assume).
    #[arg(long, value_name = "PPD")]
    pub flip_ppd: Option<f32>,
    /// Report the time each crex needs to reach this RMSE (log–log interpolation between
    /// the levels that bracket it).
    #[arg(long, value_name = "X")]
    pub target_rmse: Option<f64>,
    /// A peer renderer's images: `NAME=DIR` holding `NAME.json` (timings) and
    /// `NAME_sppN.exr` (as `bench/mitsuba_render.py` writes them). Repeatable.
    #[arg(long, value_name = "NAME=DIR")]
    pub peer: Vec<String>,
    /// Also write the gold-against-selective Markdown table here.
    #[arg(long, value_name = "PATH.md")]
    pub table: Option<PathBuf>,
    /// Stress mode: render the scene scaled by 1e-4 and 1e4, with a tiny very bright emitter
    /// and with grazing light, and report NaN/Inf, fireflies and energy against the unscaled
    /// render (at the largest --spp-list level).
    #[arg(long, conflicts_with_all = ["time_list", "peer", "table", "reference", "reference_spp", "target_rmse", "osd"])]
    pub stress: bool,
    #[command(flatten)]
    pub osd: OsdArgs,
    /// With `--osd`: also a row with rays per pixel from `--importance`, MIN to MAX (the gold
    /// crex; see `crex render --rpp`).
    #[arg(long, value_name = "MIN..MAX", requires = "osd")]
    pub rpp: Option<String>,
    /// How `--rpp` turns importance into rays: `linear` or `steps:N`.
    #[arg(long, value_name = "MAP", default_value = "linear", requires = "rpp")]
    pub rpp_map: String,
    /// With `--osd` and `--rpp`: a selective crex whose `{ }` and rays per pixel both follow
    /// `--importance` (the combined renderer), and the same crex at `--osd-rpp` everywhere.
    #[arg(
        long,
        value_name = "CREX",
        allow_hyphen_values = true,
        requires = "rpp"
    )]
    pub combined: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The output folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Parses a comma-separated list with `parse`, refusing empty items.
fn parse_list<T>(
    flag: &str,
    text: &str,
    parse: impl Fn(&str) -> Option<T>,
    expected: &str,
) -> Result<Vec<T>, CliError> {
    let items: Vec<&str> = text.split(',').map(str::trim).collect();
    if items.iter().all(|s| s.is_empty()) {
        return Err(CliError::usage(format!("{flag} `{text}`: empty list")));
    }
    items
        .iter()
        .map(|s| {
            parse(s)
                .ok_or_else(|| CliError::usage(format!("{flag} `{text}`: `{s}` is not {expected}")))
        })
        .collect()
}

/// The levels of `--spp-list` or `--time-list`.
fn levels(args: &Args) -> Result<Vec<Level>, CliError> {
    if let Some(text) = &args.time_list {
        let list = parse_list(
            "--time-list",
            text,
            |s| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0 && *v <= MAX_BUDGET_SECONDS)
            },
            &format!("a number of seconds above 0 and at most {MAX_BUDGET_SECONDS}"),
        )?;
        return Ok(list.into_iter().map(Level::Seconds).collect());
    }
    let text = args.spp_list.as_deref().unwrap_or("1,4,16,64");
    let list = parse_list(
        "--spp-list",
        text,
        |s| s.parse::<u32>().ok().filter(|v| (1..=MAX_SPP).contains(v)),
        &format!("a sample count from 1 to {MAX_SPP}"),
    )?;
    Ok(list.into_iter().map(Level::Spp).collect())
}

/// The crexes checked (diagnostics on stderr), gold first, none twice.
fn crexes(
    args: &Args,
    stderr: &mut dyn std::io::Write,
) -> Result<(Option<crex::Checked>, Vec<crex::Checked>), CliError> {
    let mut labels: Vec<String> = Vec::new();
    let mut check = |text: &String| -> Result<crex::Checked, CliError> {
        let checked = check_crex(text, &args.limits, stderr)?;
        let label = checked.canonical();
        if labels.contains(&label) {
            return Err(CliError::usage(format!(
                "crex `{text}` is given twice (as `{label}`)"
            )));
        }
        labels.push(label);
        Ok(checked)
    };
    let gold = args.gold.as_ref().map(&mut check).transpose()?;
    let crexes = args.crex.iter().map(check).collect::<Result<_, _>>()?;
    Ok((gold, crexes))
}

/// The command line as given (program name first), shell-quoted.
/// The program is named by its file name: the records go into tables in `docs/`, which name
/// no folder of the machine that measured them.
fn command_line(argv: &[OsString]) -> String {
    argv.iter()
        .enumerate()
        .map(|(i, a)| {
            let text = a.to_string_lossy();
            let text = if i == 0 {
                std::path::Path::new(&*text)
                    .file_name()
                    .map_or(text.to_string(), |n| n.to_string_lossy().into_owned())
            } else {
                text.into_owned()
            };
            shell_quote(&text)
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The bench the arguments describe: lists, size, crexes and the importance source parsed;
/// the rest is checked by [`BenchSpec::validate`].
fn spec(
    args: &Args,
    argv: &[OsString],
    stderr: &mut dyn std::io::Write,
) -> Result<BenchSpec, CliError> {
    let levels = levels(args)?;
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let (gold, crexes) = crexes(args, stderr)?;
    let source = args.importance.source()?;
    let importance = args
        .importance
        .importance
        .clone()
        .zip(source)
        .map(|(text, source)| Importance { text, source });
    let reference = match (&args.reference, args.reference_spp) {
        (_, Some(spp)) => ReferenceChoice::Render { spp },
        (Some(path), None) => ReferenceChoice::File(path.clone()),
        (None, None) => ReferenceChoice::Shipped,
    };
    Ok(BenchSpec {
        scenes: args.scene.clone(),
        gold,
        crexes,
        levels,
        size,
        max_depth: args.max_depth,
        seed: args.seed,
        threads: args.threads,
        repeat: args.repeat,
        reference,
        cache: args.cache.clone(),
        importance,
        viewing: args.importance.viewing(),
        flip_ppd: args.flip_ppd,
        target_rmse: args.target_rmse,
        peers: args.peer.clone(),
        table: args.table.clone(),
        stress: args.stress,
        rays: rays_spec(args, stderr)?,
        out: args.out.clone(),
        command: command_line(argv),
    })
}

/// The rays-per-pixel bench of `--osd`, `--rpp` and `--combined`, if asked.
fn rays_spec(
    args: &Args,
    stderr: &mut dyn std::io::Write,
) -> Result<Option<bench::rays::RaysSpec>, CliError> {
    if !args.osd.osd {
        return Ok(None);
    }
    if args.spp_list.is_some() || args.time_list.is_some() {
        return Err(CliError::usage(
            "--osd measures at --osd-rpp (gold) and its own rays per pixel: --spp-list and \
             --time-list do not apply"
                .into(),
        ));
    }
    if !args.peer.is_empty() || args.target_rmse.is_some() {
        return Err(CliError::usage(
            "--osd does not take --peer or --target-rmse".into(),
        ));
    }
    let osd = args.osd.options(&args.importance)?;
    let rpp = args
        .rpp
        .as_deref()
        .map(|r| {
            crex_runtime::rays::RaysPerPixel::parse(r, &args.rpp_map, MAX_SPP)
                .map_err(|e| CliError::usage(format!("--rpp {e}")))
        })
        .transpose()?;
    let combined = args
        .combined
        .as_ref()
        .map(|c| check_crex(c, &args.limits, stderr))
        .transpose()?;
    let spec = bench::rays::RaysSpec { osd, rpp, combined };
    spec.validate(args.importance.importance.is_some())
        .map_err(usage)?;
    Ok(Some(spec))
}

/// A progress bar over all renders, hidden when stderr is not a terminal or with --quiet.
fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(0);
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    } else if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} renders {msg}",
    ) {
        bar.set_style(style);
    }
    bar
}

fn usage(e: BenchError) -> CliError {
    CliError::usage(e.0)
}

pub fn run(args: Args, argv: &[OsString], io: &mut Io<'_>) -> Result<u8, CliError> {
    let spec = spec(&args, argv, io.stderr)?;
    // A failed bench leaves no folder it created empty behind.
    let created = bench::CreatedFolders::missing(&spec.out);
    let result = run_spec(&args, &spec, io);
    if result.is_err() {
        created.remove_empty();
    }
    result
}

fn run_spec(args: &Args, spec: &BenchSpec, io: &mut Io<'_>) -> Result<u8, CliError> {
    let bar = progress_bar(args.quiet);
    let mut stderr_failed = None;
    let stderr = &mut *io.stderr;
    let outcome = bench::run(spec, &mut |event| match event {
        Event::Start { renders } => bar.set_length(renders),
        Event::Working(what) => bar.set_message(what),
        Event::Rendered => bar.inc(1),
        Event::Warning(w) => {
            if let Err(e) = writeln!(
                stderr,
                "warning: {}",
                crate::diagnostics::escape_controls(&w.to_string())
            ) {
                stderr_failed.get_or_insert(e);
            }
        }
    });
    bar.finish_and_clear();
    if let Some(e) = stderr_failed {
        return Err(e.into());
    }
    match outcome.map_err(usage)? {
        Outcome::Levels(results) => {
            let written = results
                .write(&spec.out, spec.table.as_deref())
                .map_err(usage)?;
            for r in &results.references {
                writeln!(io.stderr, "reference of {}", r.describe())?;
            }
            io.stdout.write_all(table::levels(&results).as_bytes())?;
            io.stdout.write_all(table::targets(&results).as_bytes())?;
            if !args.quiet {
                let line = format!(
                    "wrote {}, {}{}{}",
                    written.csv.display(),
                    written.json.display(),
                    written
                        .plots
                        .iter()
                        .map(|p| format!(", {}.svg/.png", p.display()))
                        .collect::<String>(),
                    written
                        .table
                        .as_ref()
                        .map(|t| format!(", {}", t.display()))
                        .unwrap_or_default()
                );
                writeln!(io.stderr, "{}", crate::diagnostics::escape_controls(&line))?;
            }
        }
        Outcome::Rays(results) => {
            let written = results
                .write(&spec.out, spec.table.as_deref())
                .map_err(usage)?;
            io.stdout.write_all(results.markdown().as_bytes())?;
            if !args.quiet {
                writeln!(
                    io.stderr,
                    "wrote {}, {}{}",
                    written.csv.display(),
                    written.json.display(),
                    written
                        .table
                        .as_ref()
                        .map(|t| format!(", {}", t.display()))
                        .unwrap_or_default()
                )?;
            }
        }
        Outcome::Stress(results) => {
            let csv = results.write(&spec.out).map_err(usage)?;
            io.stdout.write_all(table::stress(&results).as_bytes())?;
            if !args.quiet {
                writeln!(
                    io.stderr,
                    "wrote {}",
                    crate::diagnostics::escape_controls(&csv.display().to_string())
                )?;
            }
        }
    }
    Ok(EXIT_OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recorded_command_names_the_program_without_its_folder() {
        let argv: Vec<OsString> = ["/opt/build/release/crex", "bench", "--out", "a b"]
            .iter()
            .map(OsString::from)
            .collect();
        assert_eq!(command_line(&argv), "crex bench --out 'a b'");
    }
}
