//! `crex bench`: run time against error. Every configuration (crex × samples per pixel, or ×
//! wall-clock budget) is rendered `--repeat` times; the median wall and CPU time and the
//! error against a reference (RMSE, relMSE, ꟻLIP, noise-corrected MSE, each also inside and
//! outside the importance mask) go to `results.csv`, `results.json`, a table on stdout and a
//! log–log plot. Peer renderers' images (`--peer NAME=DIR`) join the same table; `--table`
//! writes the paper-style gold-against-selective table; `--stress` renders hostile variants of
//! the scene instead.
//!
//! Everything that can be refused is refused before the first ray, and nothing is written
//! then: the output folder is only created once all inputs have been checked.

mod peer;
mod plot;
mod reference;
mod report;
mod stress;

use crate::lint::LimitArgs;
use crate::render::{ImportanceArgs, MAX_SPP, check_crex, load_scene, parse_size};
use crate::{EXIT_OK, Io, UsageError};
use crex_runtime::film::Image;
use crex_runtime::metrics::{self, Errors};
use crex_runtime::render::{RenderOptions, SampleBudget, render};
use crex_runtime::scene::Scene;
use crex_runtime::{ImportanceMap, ScenePlan};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The crex a `--reference-spp` render uses when there is no `--gold`: every component.
pub const FULL_CREX: &str = "(DGSTRM)*";
/// Repeats above this are refused (a typo, not a request).
pub const MAX_REPEAT: usize = 1000;
/// Time budgets above a day are refused.
pub const MAX_BUDGET_SECONDS: f64 = 86_400.0;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenes: built-in names, `.toml` or `.json` scene files or folders (repeatable).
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
    /// built-ins): their Mitsuba `ref.exr`.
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
    /// ꟻLIP's viewing condition, in pixels per degree of visual angle.
    #[arg(long, value_name = "PPD", default_value_t = metrics::DEFAULT_PPD)]
    pub flip_ppd: f32,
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
    #[arg(long, conflicts_with_all = ["time_list", "peer", "table", "reference", "reference_spp", "target_rmse"])]
    pub stress: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// The output folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// What a level is: a sample count, or a wall-clock budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Level {
    Spp(u32),
    Seconds(f64),
}

/// One measured crex (or the gold one).
pub struct Config {
    /// The canonical crex.
    pub label: String,
    pub role: Role,
    checked: crex::Checked,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Gold,
    Crex,
    Peer,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Gold => "gold",
            Role::Crex => "crex",
            Role::Peer => "peer",
        }
    }
}

/// One row of the results: a configuration at a level.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: String,
    pub label: String,
    pub role: Role,
    /// The time budget of the level, in time mode.
    pub budget: Option<f64>,
    /// Samples per pixel (reached, in time mode).
    pub spp: u32,
    /// Median wall-clock seconds.
    pub seconds: f64,
    /// Median CPU seconds of the process (all threads).
    pub cpu_seconds: f64,
    /// Renders measured.
    pub repeats: usize,
    pub errors: Errors,
    /// Gold time over this row's time at the same level (spp mode).
    pub speedup: Option<f64>,
}

/// What the run measured, for the reports.
pub struct Outcome {
    pub rows: Vec<Row>,
    pub references: Vec<reference::Loaded>,
    pub importance: Option<String>,
    pub masked: bool,
    /// Image size of each scene.
    pub sizes: Vec<(usize, usize)>,
    pub time_mode: bool,
}

/// Parses a comma-separated list with `parse`, refusing empty items.
fn parse_list<T>(
    flag: &str,
    text: &str,
    parse: impl Fn(&str) -> Option<T>,
    expected: &str,
) -> Result<Vec<T>, UsageError> {
    let items: Vec<&str> = text.split(',').map(str::trim).collect();
    if items.iter().all(|s| s.is_empty()) {
        return Err(UsageError(format!("{flag} `{text}`: empty list")));
    }
    items
        .iter()
        .map(|s| {
            parse(s).ok_or_else(|| UsageError(format!("{flag} `{text}`: `{s}` is not {expected}")))
        })
        .collect()
}

/// The levels, checked.
fn levels(args: &Args) -> Result<Vec<Level>, UsageError> {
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

/// Fails unless `dir` can be created and written, without creating anything: probes `dir`
/// if it exists, else its nearest existing ancestor.
fn check_out_dir(dir: &Path) -> Result<(), UsageError> {
    if dir.exists() && !dir.is_dir() {
        return Err(UsageError(format!(
            "--out `{}` is not a folder",
            dir.display()
        )));
    }
    let mut probe_in = dir;
    while !probe_in.exists() {
        match probe_in.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe_in = p,
            _ => {
                probe_in = Path::new(".");
                break;
            }
        }
    }
    let probe = probe_in.join(format!(".crex-probe-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| UsageError(format!("--out `{}` cannot be written: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A rendered image and what it cost.
struct Timed {
    image: Image,
    spp: u32,
    seconds: f64,
    cpu_seconds: f64,
}

/// Renders one configuration at one level: `spp` samples in one call, or, for a budget,
/// passes of 1, 1, 2, 4, … (at most 64) samples until the next pass would overrun it. The
/// pass boundaries do not depend on timing, so the image at a given spp is the same whatever
/// the machine's speed; only how many passes fit does.
fn render_level(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
    importance: Option<&ImportanceMap>,
    level: Level,
) -> Result<Timed, UsageError> {
    let wall = Instant::now();
    let cpu = cpu_time::ProcessTime::try_now().ok();
    let fail = |e: crex_runtime::RenderError| UsageError(format!("render: {e}"));
    let (image, spp) = match level {
        Level::Spp(spp) => {
            let budget = SampleBudget::Uniform(spp);
            let out = render(scene, plan, importance, &budget, 0..spp, options).map_err(fail)?;
            (out.image, spp)
        }
        Level::Seconds(budget) => {
            let (w, h) = options.image_size(scene);
            let (w, h) = (w as usize, h as usize);
            let mut sums = vec![[0.0f64; 3]; w * h];
            let mut done = 0u32;
            loop {
                let pass = done.clamp(1, 64).min(MAX_SPP - done);
                let elapsed = wall.elapsed().as_secs_f64();
                let per_sample = elapsed / f64::from(done.max(1));
                if done > 0 && (pass == 0 || elapsed + per_sample * f64::from(pass) > budget) {
                    break;
                }
                let all = SampleBudget::Uniform(MAX_SPP);
                let out = render(scene, plan, importance, &all, done..done + pass, options)
                    .map_err(fail)?;
                for (s, p) in sums.iter_mut().zip(&out.image.pixels) {
                    for c in 0..3 {
                        s[c] += f64::from(p[c]) * f64::from(pass);
                    }
                }
                done += pass;
            }
            let mut image = Image::new(w, h);
            for (p, s) in image.pixels.iter_mut().zip(&sums) {
                *p = s.map(|v| (v / f64::from(done)) as f32);
            }
            (image, done)
        }
    };
    let seconds = wall.elapsed().as_secs_f64();
    let cpu_seconds = cpu.map_or(f64::NAN, |c| c.elapsed().as_secs_f64());
    Ok(Timed {
        image,
        spp,
        seconds,
        cpu_seconds,
    })
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// A progress bar over all renders, hidden when stderr is not a terminal or with --quiet.
pub(crate) fn progress(total: u64, quiet: bool) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    } else if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} renders {msg}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// The crexes to render, gold first, checked (diagnostics on stderr).
fn configs(args: &Args, stderr: &mut dyn std::io::Write) -> Result<Vec<Config>, UsageError> {
    if args.crex.is_empty() && args.gold.is_none() {
        return Err(UsageError(
            "give at least one --crex (or a --gold) to measure".into(),
        ));
    }
    let mut out = Vec::new();
    let all = args
        .gold
        .iter()
        .map(|g| (g, Role::Gold))
        .chain(args.crex.iter().map(|c| (c, Role::Crex)));
    for (text, role) in all {
        let checked = check_crex(text, &args.limits, stderr)?;
        let label = checked.canonical();
        if out.iter().any(|c: &Config| c.label == label) {
            return Err(UsageError(format!(
                "crex `{text}` is given twice (as `{label}`)"
            )));
        }
        out.push(Config {
            label,
            role,
            checked,
        });
    }
    Ok(out)
}

/// Creates the output folder (once everything else has been checked) and returns the render
/// options every configuration shares.
fn create_out(args: &Args, size: Option<(u32, u32)>) -> Result<RenderOptions, UsageError> {
    std::fs::create_dir_all(&args.out).map_err(|e| {
        UsageError(format!(
            "--out `{}` cannot be created: {e}",
            args.out.display()
        ))
    })?;
    Ok(bench_options(args, size))
}

/// The render options of every render of a bench run.
pub(crate) fn bench_options(args: &Args, size: Option<(u32, u32)>) -> RenderOptions {
    RenderOptions {
        seed: args.seed,
        threads: args.threads,
        size,
        max_depth: args.max_depth,
        ..RenderOptions::default()
    }
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, UsageError> {
    // Everything that can be refused is refused before any ray is traced, and before the
    // output folder is created.
    let levels = levels(&args)?;
    if args.repeat == 0 || args.repeat > MAX_REPEAT {
        return Err(UsageError(format!(
            "--repeat {}: must be 1 to {MAX_REPEAT}",
            args.repeat
        )));
    }
    crate::render::check_depth_and_threads(args.max_depth, args.threads)?;
    if !(args.flip_ppd.is_finite() && args.flip_ppd > 0.0) {
        return Err(UsageError(format!(
            "--flip-ppd {}: must be a positive number",
            args.flip_ppd
        )));
    }
    if let Some(x) = args.target_rmse {
        if !(x.is_finite() && x > 0.0) {
            return Err(UsageError(format!(
                "--target-rmse {x}: must be a positive number"
            )));
        }
    }
    if let Some(n) = args.reference_spp {
        if !(2..=MAX_SPP).contains(&n) {
            return Err(UsageError(format!(
                "--reference-spp {n}: must be 2 to {MAX_SPP} (it is rendered in two halves)"
            )));
        }
    }
    if args.scene.is_empty() {
        return Err(UsageError("give a --scene".into()));
    }
    if args.scene.len() > 1 && (args.reference.is_some() || !args.peer.is_empty()) {
        return Err(UsageError(
            "--reference and --peer describe one scene: give exactly one --scene with them".into(),
        ));
    }
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let configs = configs(&args, io.stderr)?;
    let source = args.importance.source()?;
    check_out_dir(&args.out)?;
    if let Some(t) = &args.table {
        if t.is_dir() {
            return Err(UsageError(format!("--table `{}` is a folder", t.display())));
        }
        if let Some(parent) = t.parent().filter(|p| !p.as_os_str().is_empty()) {
            check_out_dir(parent)?;
        }
    }

    if args.stress {
        let spp = levels
            .iter()
            .map(|l| match l {
                Level::Spp(n) => *n,
                Level::Seconds(_) => 1,
            })
            .max()
            .unwrap_or(16);
        return stress::run(&args, &configs, size, spp, io);
    }

    // Scenes, references and peers, all checked before the first render.
    let mut scenes = Vec::new();
    for name in &args.scene {
        let (scene, tags) = load_scene(name)?;
        for w in &scene.warnings {
            writeln!(io.stderr, "warning: {name}: {w}")?;
        }
        let plan =
            reference::Plan::new(&args, name, &scene, &bench_options(&args, size), &configs)?;
        scenes.push((name.clone(), scene, tags, plan));
    }
    let peers = match scenes.first() {
        Some((_, scene, _, _)) => args
            .peer
            .iter()
            .map(|p| peer::Peer::load(p, bench_options(&args, size).image_size(scene)))
            .collect::<Result<Vec<_>, _>>()?,
        None => Vec::new(),
    };

    let options = create_out(&args, size)?;
    let total = (scenes.len() * configs.len() * levels.len() * args.repeat) as u64;
    let bar = progress(total, args.quiet);
    let mut rows = Vec::new();
    let mut references = Vec::new();
    let mut masked = false;
    let mut sizes = Vec::new();
    for (name, scene, tags, ref_plan) in scenes {
        let reference = ref_plan.resolve(&args, &scene, &tags, &source, &options, io.stderr)?;
        let (w, h) = options.image_size(&scene);
        let (w, h) = (w as usize, h as usize);
        if (reference.image.width, reference.image.height) != (w, h) {
            return Err(UsageError(format!(
                "the reference is {}x{} but the render is {w}x{h}",
                reference.image.width, reference.image.height
            )));
        }
        // The mask of the masked metrics is one map for every row, so that rows compare the
        // same pixels: the map of the first --crex (the selective one), or of the gold.
        let mut mask: Option<Vec<f32>> = None;
        let mut scene_rows = Vec::new();
        let mask_from = configs
            .iter()
            .position(|c| c.role == Role::Crex)
            .unwrap_or(0);
        for (i, config) in configs.iter().enumerate() {
            let plan = ScenePlan::bind(&scene, &config.checked);
            let map = args
                .importance
                .evaluate(source.as_ref(), &scene, &plan, &tags, &options, io.stderr)?
                .map(|e| e.map);
            if i == mask_from {
                mask = map.as_ref().map(|m| m.values().to_vec());
            }
            for &level in &levels {
                bar.set_message(format!("{name} {} {}", config.label, level_name(level)));
                let mut runs = Vec::new();
                for _ in 0..args.repeat {
                    runs.push(render_level(&scene, &plan, &options, map.as_ref(), level)?);
                    bar.inc(1);
                }
                // The repeat with the median samples reached (all equal in spp mode) gives
                // the image; times are medians over all repeats in spp mode, that repeat's
                // own in time mode (where time is the level, not the measurement).
                runs.sort_by_key(|r| r.spp);
                let mid = runs.len() / 2;
                let (seconds, cpu_seconds) = match level {
                    Level::Spp(_) => (
                        median(&mut runs.iter().map(|r| r.seconds).collect::<Vec<_>>()),
                        median(&mut runs.iter().map(|r| r.cpu_seconds).collect::<Vec<_>>()),
                    ),
                    Level::Seconds(_) => (runs[mid].seconds, runs[mid].cpu_seconds),
                };
                let run = runs.swap_remove(mid);
                if !run.image.all_finite() {
                    writeln!(
                        io.stderr,
                        "warning: {name} {} {}: non-finite pixels (errors will be NaN)",
                        config.label,
                        level_name(level)
                    )?;
                }
                scene_rows.push((
                    Row {
                        scene: name.clone(),
                        label: config.label.clone(),
                        role: config.role,
                        budget: match level {
                            Level::Seconds(s) => Some(s),
                            Level::Spp(_) => None,
                        },
                        spp: run.spp,
                        seconds,
                        cpu_seconds,
                        repeats: args.repeat,
                        errors: placeholder_errors(),
                        speedup: None,
                    },
                    run.image,
                ));
            }
        }
        if name == args.scene[0] {
            for p in &peers {
                for (spp, seconds, cpu_seconds, image) in &p.levels {
                    scene_rows.push((
                        Row {
                            scene: name.clone(),
                            label: p.name.clone(),
                            role: Role::Peer,
                            budget: None,
                            spp: *spp,
                            seconds: *seconds,
                            cpu_seconds: *cpu_seconds,
                            repeats: p.repeats,
                            errors: placeholder_errors(),
                            speedup: None,
                        },
                        image.clone(),
                    ));
                }
            }
        }
        masked |= mask.is_some();
        sizes.push((w, h));
        for (row, image) in &mut scene_rows {
            row.errors = metrics::compare(
                image,
                &reference.image,
                reference.variance.as_ref(),
                mask.as_deref(),
                args.flip_ppd,
            )
            .map_err(|e| UsageError(format!("{} {}: {e}", row.scene, row.label)))?;
        }
        rows.extend(scene_rows.into_iter().map(|(r, _)| r));
        references.push(reference);
    }
    bar.finish_and_clear();
    report::speedups(&mut rows, &configs);
    let outcome = Outcome {
        rows,
        references,
        importance: args.importance.importance.clone(),
        masked,
        sizes,
        time_mode: matches!(levels[0], Level::Seconds(_)),
    };
    report::write_all(&args, &outcome, io)?;
    Ok(EXIT_OK)
}

fn placeholder_errors() -> Errors {
    let zero = metrics::RegionErrors {
        pixels: 0,
        mse: f64::NAN,
        rmse: f64::NAN,
        relmse: f64::NAN,
        flip: f64::NAN,
        corrected_mse: None,
    };
    Errors {
        overall: zero,
        attended: None,
        elsewhere: None,
    }
}

pub fn level_name(level: Level) -> String {
    match level {
        Level::Spp(n) => format!("{n} spp"),
        Level::Seconds(s) => format!("{s} s"),
    }
}
