//! `crex render`: a checked crex, lowered and pruned for the scene, executed
//! by the component tracer; the image written atomically as EXR or PNG.

use crate::diagnostics;
use crate::lint::LimitArgs;
use crate::{CliError, EXIT_OK, Io};
use crex_runtime::ScenePlan;
use crex_runtime::aov::{self, Aovs, OutputFormat};
use crex_runtime::importance::{Context, Evaluated, Source, Viewing};
use crex_runtime::render::{RenderOptions, SampleBudget, Tiles, render};
use crex_runtime::scene::Scene;
use crex_runtime::scene::camera::image_size;
use crex_runtime::scene::file::ObjectTags;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Samples per pixel above this are refused: a render that would take
/// days is a typo, not a request.
pub const MAX_SPP: u32 = crex_runtime::bench::levels::MAX_SPP;
/// The largest `--max-depth`: the segments the tracer can follow.
pub const MAX_DEPTH: u32 = crex_runtime::scene::MAX_DEPTH;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in scene (`cbox`, `cbox-spheres`) or a `.toml` scene file.
    #[arg(long, default_value = "cbox")]
    pub scene: String,
    /// The component regular expression to render.
    #[arg(long, default_value = "(DGSTRM)*", allow_hyphen_values = true)]
    pub crex: String,
    /// Samples (camera rays) per pixel.
    #[arg(long, default_value_t = 16)]
    pub spp: u32,
    /// Image size `WxH`; the field of view stays on the scene's axis.
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    /// Maximum path segments (the scene's own by default; 8 for the built-ins).
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar and no summary.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub importance: ImportanceArgs,
    /// Execute the plan as written, without removing the steps for
    /// components the scene cannot produce (for measuring what pruning saves).
    #[arg(long)]
    pub no_prune: bool,
    /// Extra outputs, comma-separated: `importance` (the map) and
    /// `components` (which `{ }` items each pixel received, colour-coded).
    /// An EXR output gets them as layers (`importance.Y`,
    /// `components.R/G/B`); either way PNGs are written beside the output:
    /// `NAME.importance.png` and `NAME.components.png` (with a legend).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub aov: Vec<String>,
    /// The output image: `.exr` (linear float RGB) or `.png` (sRGB, 8 bit).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Where the `{ }` masks' per-pixel importance comes from (shared by
/// `render` and `bench`).
#[derive(clap::Args, Debug, Clone)]
pub struct ImportanceArgs {
    /// Per-pixel importance for the `{ }` masks: `saliency` (of a 1-spp
    /// snapshot of the crex's part before its first `{`, or of direct light
    /// when it starts with `{`), `task` or `task:TAG` (objects with that tag
    /// in the scene file, 1 on them, falling off over the foveal angle),
    /// `file:PATH` (a grey PNG of 8 or 16 bits or an EXR, resampled to the
    /// image, clamped to [0, 1]), `max:A,B,...` or `mix:A=w,B=w,...`.
    /// Without it every pixel has importance 1.
    #[arg(long, value_name = "SOURCE")]
    pub importance: Option<String>,
    /// Task maps: the angle in degrees over which importance falls from 1 at
    /// a task object's border to 0.
    #[arg(long, value_name = "DEG", default_value_t = Viewing::default().foveal_angle)]
    pub foveal_angle: f64,
    /// Task maps: eye to screen, in metres.
    #[arg(long, value_name = "M", default_value_t = Viewing::default().viewing_distance)]
    pub viewing_distance: f64,
    /// Task maps: the width of the displayed image, in metres.
    #[arg(long, value_name = "M", default_value_t = Viewing::default().screen_width)]
    pub screen_width: f64,
}

impl ImportanceArgs {
    /// The source, parsed, and the viewing conditions checked — before any
    /// rendering.
    pub fn source(&self) -> Result<Option<Source>, CliError> {
        self.viewing()
            .validate()
            .map_err(|e| CliError::usage(format!("task maps: {e}")))?;
        self.importance
            .as_deref()
            .map(|s| {
                s.parse::<Source>()
                    .map_err(|e| CliError::usage(format!("--importance {e}")))
            })
            .transpose()
    }

    pub fn viewing(&self) -> Viewing {
        Viewing {
            foveal_angle: self.foveal_angle,
            viewing_distance: self.viewing_distance,
            screen_width: self.screen_width,
        }
    }

    /// The map for the render's view (warnings to `stderr`), or `None` when no source
    /// was given.
    pub fn evaluate(
        &self,
        source: Option<&Source>,
        scene: &Scene,
        plan: &ScenePlan,
        tags: &ObjectTags,
        options: &RenderOptions,
        stderr: &mut dyn std::io::Write,
    ) -> Result<Option<Evaluated>, CliError> {
        let Some(source) = source else {
            return Ok(None);
        };
        let cx = Context {
            scene,
            plan,
            tags,
            viewing: self.viewing(),
            options,
        };
        let out = source
            .evaluate(&cx)
            .map_err(|e| CliError::usage(format!("--importance: {e}")))?;
        for w in &out.warnings {
            writeln!(stderr, "warning: --importance: {w}")?;
        }
        Ok(Some(out))
    }
}

fn parse_aovs(list: &[String]) -> Result<Aovs, CliError> {
    let mut aovs = Aovs::default();
    for name in list {
        match name.trim() {
            "importance" => aovs.importance = true,
            "components" => aovs.components = true,
            other => {
                return Err(CliError::usage(format!(
                    "--aov `{other}`: the AOVs are `importance` and `components`"
                )));
            }
        }
    }
    Ok(aovs)
}

fn output_format(path: &Path) -> Result<OutputFormat, CliError> {
    OutputFormat::of(path).ok_or_else(|| {
        CliError::usage(format!(
            "output `{}`: the file name must end in .exr or .png",
            path.display()
        ))
    })
}

/// Fail before rendering if an output cannot be written: every file's name fits the file
/// system, none is a folder, and a temporary can be created beside each.
pub(crate) fn check_writable(files: &[PathBuf]) -> Result<(), CliError> {
    for f in files {
        crex_runtime::output::check_target(f).map_err(|e| CliError::usage(e.to_string()))?;
    }
    Ok(())
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), CliError> {
    let bad = || CliError::usage(format!("--size `{s}`: expected WIDTHxHEIGHT, e.g. 512x384"));
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u64 = w.trim().parse().map_err(|_| bad())?;
    let h: u64 = h.trim().parse().map_err(|_| bad())?;
    image_size(w, h).map_err(|e| CliError::usage(format!("--size {w}x{h}: {e}")))
}

/// The crex checked, or its diagnostics written to `stderr` and an error: nothing is
/// rendered for an expression with errors.
pub(crate) fn check_crex(
    text: &str,
    limits: &LimitArgs,
    stderr: &mut dyn std::io::Write,
) -> Result<crex::Checked, CliError> {
    crex::check_bytes(text.as_bytes(), limits.limits()).map_err(|diags| {
        let input = crate::input::Input {
            index: 0,
            bytes: text.as_bytes().to_vec(),
            origin: crate::input::Origin::Arg,
        };
        let rendered = diagnostics::render_human(
            &input,
            &diags,
            diagnostics::Color::Auto.enabled(std::io::stderr().is_terminal()),
        );
        match stderr.write_all(rendered.as_bytes()) {
            Ok(()) => CliError::invalid(format!(
                "the crex `{text}` has errors; nothing was rendered"
            )),
            Err(e) => CliError::from(e),
        }
    })
}

/// A built-in scene by name, a `.toml` scene file, a `.json` scene
/// description (the reference renderer's export), or a folder holding one.
pub fn load_scene(name: &str) -> Result<(Scene, ObjectTags), CliError> {
    crex_runtime::scene::json::resolve(name).map_err(|e| CliError::usage(e.to_string()))
}

/// The limits on `--max-depth` and `--threads`.
pub(crate) fn check_depth_and_threads(
    max_depth: Option<u32>,
    threads: Option<usize>,
) -> Result<(), CliError> {
    if let Some(d) = max_depth {
        if d == 0 || d > MAX_DEPTH {
            return Err(CliError::usage(format!(
                "--max-depth {d}: must be 1 to {MAX_DEPTH}"
            )));
        }
    }
    if threads == Some(0) {
        return Err(CliError::usage(
            "--threads 0: need at least one thread".into(),
        ));
    }
    if let Some(n) = threads {
        crex_runtime::limits::check_threads(n).map_err(|e| CliError::usage(e.to_string()))?;
    }
    Ok(())
}

/// A progress bar over the tiles of each render call (the snapshot's, then the image's),
/// hidden under `--quiet` or when stderr is not a terminal.
pub(crate) fn tile_bar(quiet: bool) -> (indicatif::ProgressBar, crex_runtime::render::Progress) {
    let bar = indicatif::ProgressBar::new(0);
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    } else if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} {elapsed_precise} [{wide_bar}] {pos}/{len} tiles, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    let shown = bar.clone();
    let progress = Arc::new(move |t: Tiles| {
        if t.done == 1 {
            shown.reset();
            shown.set_length(t.total);
        }
        shown.set_position(t.done);
    });
    (bar, progress)
}

/// The options of `--size`, `--max-depth`, `--seed` and `--threads`, with a progress
/// callback.
pub(crate) fn render_options(
    size: Option<(u32, u32)>,
    max_depth: Option<u32>,
    seed: u64,
    threads: Option<usize>,
    progress: Option<crex_runtime::render::Progress>,
) -> RenderOptions {
    RenderOptions {
        seed,
        threads,
        size,
        max_depth,
        progress,
        ..RenderOptions::default()
    }
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    // Everything that can be refused is refused before any ray is traced.
    if args.spp == 0 || args.spp > MAX_SPP {
        return Err(CliError::usage(format!(
            "--spp {}: must be 1 to {MAX_SPP}",
            args.spp
        )));
    }
    check_depth_and_threads(args.max_depth, args.threads)?;
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let format = output_format(&args.output)?;
    let aovs = parse_aovs(&args.aov)?;
    check_writable(&aov::output_files(&args.output, format, aovs))?;
    let checked = check_crex(&args.crex, &args.limits, io.stderr)?;
    let source = args.importance.source()?;
    // The user waits for everything from here on: loading, the map, the render, the files.
    let start = Instant::now();
    let (scene, tags) = load_scene(&args.scene)?;
    for w in &scene.warnings {
        writeln!(io.stderr, "warning: {}: {w}", args.scene)?;
    }
    let plan = if args.no_prune {
        ScenePlan::bind_unpruned(&scene, &checked)
    } else {
        ScenePlan::bind(&scene, &checked)
    };
    let (bar, progress) = tile_bar(args.quiet);
    let options = render_options(
        size,
        args.max_depth,
        args.seed,
        args.threads,
        Some(progress),
    );
    let importance =
        args.importance
            .evaluate(source.as_ref(), &scene, &plan, &tags, &options, io.stderr)?;
    let map = importance.as_ref().map(|e| &e.map);
    let out = render(
        &scene,
        &plan,
        map,
        &SampleBudget::Uniform(args.spp),
        0..args.spp,
        &options,
    )
    .map_err(|e| CliError::usage(format!("render: {e}")))?;
    bar.finish_and_clear();
    if !out.image.all_finite() {
        return Err(CliError::usage(
            "the render produced non-finite pixels; nothing was written".into(),
        ));
    }
    let written = aov::write_outputs(&args.output, format, aovs, &out.image, map, plan.plan())
        .map_err(|e| CliError::usage(e.to_string()))?;
    let total_seconds = start.elapsed().as_secs_f64();
    if !args.quiet {
        let (w, h) = options.image_size(&scene);
        let camera = u64::from(w) * u64::from(h) * u64::from(args.spp);
        let total = out.stats.total();
        writeln!(
            io.stderr,
            "rendered {} {w}x{h}, {} spp, crex {} in {total_seconds:.2} s (render {:.2} s, {:.2} Mrays/s{})",
            scene.name,
            args.spp,
            checked.canonical(),
            out.seconds,
            total as f64 / out.seconds.max(1e-9) / 1e6,
            match &importance {
                Some(e) => format!("; importance map {:.2} s", e.seconds),
                None => String::new(),
            }
        )?;
        let per: Vec<String> = crex::Component::ALL
            .iter()
            .zip(out.plan_stats.per_component)
            .filter(|(_, n)| *n > 0)
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        let pruned = plan.pruned_steps();
        writeln!(
            io.stderr,
            "rays: camera {camera}, {}, shadow {}; total {total}; {} pending rays dropped at the end{}",
            if per.is_empty() {
                "no component rays".to_string()
            } else {
                per.join(", ")
            },
            out.stats.shadow_rays,
            out.plan_stats.dropped,
            if pruned > 0 {
                format!("; {pruned} plan steps pruned for this scene")
            } else {
                String::new()
            }
        )?;
        for path in &written {
            writeln!(io.stderr, "wrote {}", path.display())?;
        }
    }
    Ok(EXIT_OK)
}
