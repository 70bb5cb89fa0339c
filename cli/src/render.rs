//! `crex render`: a checked crex, lowered and pruned for the scene, executed
//! by the component tracer; the image written atomically as EXR or PNG.

use crate::diagnostics;
use crate::diagnostics::escape_controls;
use crate::lint::LimitArgs;
use crate::{CliError, EXIT_OK, Io};
use crex_runtime::ScenePlan;
use crex_runtime::aov::{self, Aovs, OutputFormat};
use crex_runtime::importance::{Context, Evaluated, Source, Viewing};
use crex_runtime::osd::{OsdOptions, render_osd};
use crex_runtime::rays::RaysPerPixel;
use crex_runtime::render::{RenderOptions, SampleBudget, Tiles};
use crex_runtime::scene::Scene;
use crex_runtime::scene::camera::image_size;
use crex_runtime::scene::file::ObjectTags;
use crex_runtime::tiles::Tiling;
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
    /// A built-in scene (`cbox`, `cbox-spheres`), a `.toml` scene file, a Mitsuba 3 `.xml`
    /// scene, or a bare `.obj`/`.ply` model (framed by a default camera).
    #[arg(long, default_value = "cbox")]
    pub scene: String,
    /// The component regular expression to render.
    #[arg(long, default_value = "(DGSTRM)*", allow_hyphen_values = true)]
    pub crex: String,
    /// Samples (camera rays) per pixel [default: the scene's (a Mitsuba sampler's
    /// sample_count), else 16].
    #[arg(long, conflicts_with = "osd")]
    pub spp: Option<u32>,
    /// Rays per pixel from importance: each pixel gets MIN to MAX samples by its importance
    /// (of `--importance`) instead of `--spp` everywhere; a pixel given q samples renders
    /// exactly its first q samples of a uniform render.
    #[arg(long, value_name = "MIN..MAX", conflicts_with_all = ["spp", "osd"])]
    pub rpp: Option<String>,
    /// How `--rpp` turns importance into rays: `linear` (MIN + round(I·(MAX−MIN))) or
    /// `steps:N` (N equal levels of importance, each one count).
    #[arg(long, value_name = "MAP", default_value = "linear", requires = "rpp")]
    pub rpp_map: String,
    #[command(flatten)]
    pub osd: OsdArgs,
    #[command(flatten)]
    pub timed: crate::timed::TimeArgs,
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
    /// How the image is cut into the tiles the threads take: `fixed:N` (squares of N
    /// pixels, default `fixed:16`), `balanced[:N]` (N tiles of equal predicted cost, from
    /// each pixel's samples, the `{ }` items its importance receives and, with a saliency
    /// map, what the snapshot's paths cost there; default 256) or `guided[:N]` (about N
    /// tiles cut by the same cost in levels of halving cost, so that the last tiles a farm
    /// hands out are the cheapest). The image is the same either way.
    #[arg(long, value_name = "TILING", default_value = "fixed:16")]
    pub tiles: String,
    /// Extra outputs, comma-separated: `importance` (the map), `components`
    /// (which `{ }` items each pixel received, colour-coded), `qbuffer` (rays
    /// per pixel), `osd` (the on-screen-distractor map, with `--osd`),
    /// `snapshot` (the pre-selective snapshot the saliency map is made from) and
    /// `irradiance` (the irradiance cache's records and search radii, with
    /// `--irradiance-cache`).
    /// An EXR output gets them as layers (`importance.Y`, `components.R/G/B`,
    /// `qbuffer.Y`, `osd.Y`, `snapshot.R/G/B`); either way PNGs are written
    /// beside the output: `NAME.importance.png`, `NAME.components.png`,
    /// `NAME.qbuffer.png`, `NAME.osd.png` (with legends) and `NAME.snapshot.png`.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub aov: Vec<String>,
    /// The output image: `.exr` (linear float RGB) or `.png` (sRGB, 8 bit).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    #[command(flatten)]
    pub limits: LimitArgs,
    #[command(flatten)]
    pub cache: crate::irradiance::CacheArgs,
    #[command(flatten)]
    pub farm: crate::farm::FarmArgs,
}

/// The on-screen-distractor renderer's settings.
#[derive(clap::Args, Debug, Clone)]
pub struct OsdArgs {
    /// Render with on-screen distractors (the seed paper's §3.1): every pixel at
    /// `--osd-base` rays, pixels that show a distractor (directly or through the
    /// `--osd-detect` components) at `--osd-rpp`, falling off over `--osd-radius` around them,
    /// refined until no pixel changes. `--importance`, if given, still drives `{ }`.
    #[arg(long)]
    pub osd: bool,
    /// The tag that marks distractors in the scene file.
    #[arg(
        long,
        value_name = "TAG",
        default_value = "distractor",
        requires = "osd"
    )]
    pub osd_tag: String,
    /// Only these tagged objects distract (comma-separated object names; default all).
    #[arg(long, value_name = "LIST", value_delimiter = ',', requires = "osd")]
    pub osd_objects: Option<Vec<String>>,
    /// Rays of every pixel in the base pass.
    #[arg(long, value_name = "N", default_value_t = 1, requires = "osd")]
    pub osd_base: u32,
    /// Rays of a pixel that shows a distractor.
    #[arg(long, value_name = "N", default_value_t = 16, requires = "osd")]
    pub osd_rpp: u32,
    /// The components whose purely specular paths detect distractors, besides camera rays
    /// (`MSTR` by default; `none` for camera rays only; add `G` to count glossy reflections).
    #[arg(
        long,
        value_name = "COMPONENTS",
        default_value = "MSTR",
        requires = "osd"
    )]
    pub osd_detect: String,
    /// Degrees of visual angle over which quality falls from `--osd-rpp` at a distractor to
    /// `--osd-base` (default: `--foveal-angle`).
    #[arg(long, value_name = "DEG", requires = "osd")]
    pub osd_radius: Option<f64>,
}

impl OsdArgs {
    /// The renderer's options, checked, with the viewing conditions of `importance`.
    pub fn options(&self, importance: &ImportanceArgs) -> Result<OsdOptions, CliError> {
        let detect = crex_runtime::osd::parse_detect(&self.osd_detect)
            .map_err(|m| CliError::usage(format!("--osd-detect `{}`: {m}", self.osd_detect)))?;
        let mut viewing = importance.viewing();
        if let Some(r) = self.osd_radius {
            viewing.foveal_angle = r;
        }
        let options = OsdOptions {
            tag: self.osd_tag.clone(),
            active: self.osd_objects.clone(),
            base: self.osd_base,
            distractor: self.osd_rpp,
            detect,
            viewing,
            ..OsdOptions::default()
        };
        options
            .validate(MAX_SPP)
            .map_err(|e| CliError::usage(format!("--osd: {e}")))?;
        Ok(options)
    }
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
    /// image, clamped to [0, 1]), `depth` (near surfaces 1, far ones 0),
    /// `max:A,B,...` or `mix:A=w,B=w,...` (`motion` and `habituation` are
    /// animation features: see `crex animate`). Without it every pixel has
    /// importance 1.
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
            history: None,
        };
        let out = source
            .evaluate(&cx)
            .map_err(|e| CliError::usage(format!("--importance: {e}")))?;
        for w in &out.warnings {
            writeln!(stderr, "warning: --importance: {}", escape_controls(w))?;
        }
        Ok(Some(out))
    }
}

pub(crate) fn parse_aovs(list: &[String]) -> Result<Aovs, CliError> {
    let mut aovs = Aovs::default();
    for name in list {
        match name.trim() {
            "importance" => aovs.importance = true,
            "components" => aovs.components = true,
            "qbuffer" => aovs.qbuffer = true,
            "osd" => aovs.osd = true,
            "snapshot" => aovs.snapshot = true,
            "irradiance" => aovs.irradiance = true,
            other => {
                return Err(CliError::usage(format!(
                    "--aov `{other}`: the AOVs are `importance`, `components`, `qbuffer`, `osd`, \
                     `snapshot` and `irradiance`"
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
            0,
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
/// description (the reference renderer's export), a Mitsuba 3 `.xml` scene, a
/// bare `.obj`/`.ply` model, or a folder holding a scene file.
pub fn load_scene(name: &str) -> Result<(Scene, ObjectTags), CliError> {
    crex_runtime::scene::json::resolve(name).map_err(|e| CliError::usage(e.to_string()))
}

/// [`load_scene`] on `threads` threads (`--threads`; `None`: rayon's global pool, one thread
/// per core): the BVH is built on the threads the render is given, and comes out the same on
/// any number of them.
pub fn load_scene_on(name: &str, threads: Option<usize>) -> Result<(Scene, ObjectTags), CliError> {
    crex_runtime::render::in_pool(threads, || load_scene(name))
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

/// The limit on samples per pixel, from `--spp` or the scene (`what` names which).
fn check_spp(spp: u32, what: &str) -> Result<(), CliError> {
    if spp == 0 || spp > MAX_SPP {
        return Err(CliError::usage(format!(
            "{what} {spp}: must be 1 to {MAX_SPP}"
        )));
    }
    Ok(())
}

/// How many rays each pixel gets.
enum Rays {
    /// `--spp` everywhere (`None`: the scene's sample count, else 16).
    Uniform(Option<u32>),
    /// `--rpp` from the importance map.
    ByImportance(RaysPerPixel),
    /// `--osd`.
    Osd(OsdOptions),
    /// `--time-budget`.
    Timed(crate::timed::Timed),
    /// `--osd --time-budget S`.
    OsdTimed(OsdOptions, f64),
}

impl Rays {
    fn of(args: &Args, source: Option<&Source>, format: OutputFormat) -> Result<Rays, CliError> {
        if let Some(timed) = args.timed.parse(format)? {
            if args.osd.osd {
                let osd = args.osd.options(&args.importance)?;
                return Ok(Rays::OsdTimed(osd, timed.seconds));
            }
            return Ok(Rays::Timed(timed));
        }
        if args.osd.osd {
            return Ok(Rays::Osd(args.osd.options(&args.importance)?));
        }
        if let Some(range) = &args.rpp {
            let rays = RaysPerPixel::parse(range, &args.rpp_map, MAX_SPP)
                .map_err(|e| CliError::usage(format!("--rpp {e}")))?;
            if source.is_none() {
                return Err(CliError::usage(
                    "--rpp needs an --importance source to turn into rays per pixel".into(),
                ));
            }
            return Ok(Rays::ByImportance(rays));
        }
        if let Some(spp) = args.spp {
            check_spp(spp, "--spp")?;
        }
        Ok(Rays::Uniform(args.spp))
    }
}

/// A finished render of any of the three kinds.
struct Done {
    image: crex_runtime::Image,
    stats: crex_runtime::wavefront::TraceStats,
    plan_stats: crex_runtime::backend::PlanStats,
    seconds: f64,
    qbuffer: Vec<u32>,
    osd: Option<(Vec<Option<u32>>, Vec<String>)>,
    rays: String,
    /// The importance the masks saw, where it is not the map's (a budgeted render's).
    seen: Option<crex_runtime::ImportanceMap>,
    /// Lines of the summary beyond the common ones.
    notes: Vec<String>,
}

/// An OSD render (within `budget` seconds, if given) as the summary reports it, its warnings
/// printed.
fn osd_done(
    out: crex_runtime::osd::OsdRender,
    o: &OsdOptions,
    scene: &Scene,
    budget: Option<f64>,
    io: &mut Io<'_>,
) -> Result<Done, CliError> {
    for w in &out.warnings {
        writeln!(io.stderr, "warning: --osd: {}", escape_controls(w))?;
    }
    let pixels = out.qbuffer.len().max(1) as f64;
    let osd_pixels = out.osd.iter().filter(|&&b| b).count();
    let mean = out.qbuffer.iter().map(|&c| f64::from(c)).sum::<f64>() / pixels;
    let share = 100.0 * osd_pixels as f64 / pixels;
    let (rays, notes) = match budget {
        None => (
            format!(
                "on-screen distractors: {} to {} rays per pixel, mean {mean:.2}; {osd_pixels} OSD pixels ({share:.1}%) after {} passes",
                o.base,
                o.distractor,
                out.passes.len()
            ),
            Vec::new(),
        ),
        Some(seconds) => {
            let lo = out.qbuffer.iter().copied().min().unwrap_or(0);
            let hi = out.qbuffer.iter().copied().max().unwrap_or(0);
            (
                format!(
                    "on-screen distractors within {seconds} s: {lo} to {hi} rays per pixel (of {} to {}), mean {mean:.2}; {osd_pixels} OSD pixels ({share:.1}%)",
                    o.base, o.distractor
                ),
                vec![format!(
                    "time budget: the base pass and {} rounds{}",
                    out.passes.len().saturating_sub(1),
                    if out.complete {
                        " (complete: every pixel at its q-buffer target)"
                    } else {
                        " (not every pixel at its q-buffer target: see the warnings)"
                    }
                )],
            )
        }
    };
    let distractors = out.distractor_map(scene);
    Ok(Done {
        rays,
        notes,
        image: out.image,
        stats: out.stats,
        plan_stats: out.plan_stats,
        seconds: out.seconds,
        qbuffer: out.qbuffer,
        osd: Some(distractors),
        seen: None,
    })
}

/// A render of a fixed sample budget: on the farm if this process is its master, else here;
/// through an irradiance cache built for it if `cache` asks for one (on the farm the master
/// builds it and its time and rays count in the render's).
#[allow(clippy::too_many_arguments)]
fn render_budget(
    farm: Option<&mut crate::farm::FarmMaster>,
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&crex_runtime::ImportanceMap>,
    budget: &SampleBudget,
    samples: std::ops::Range<u32>,
    options: &RenderOptions,
    cache: Option<&crex_runtime::irradiance::CacheSettings>,
    io: &mut Io<'_>,
) -> Result<
    (
        crex_runtime::Rendered,
        Option<crex_runtime::irradiance::IrradianceCache>,
        Option<crex_runtime::farm::FarmStats>,
    ),
    CliError,
> {
    let Some(m) = farm else {
        let (out, c) = crate::irradiance::render_maybe_cached(
            scene, plan, map, budget, samples, options, cache, io,
        )?;
        return Ok((out, c, None));
    };
    let started = Instant::now();
    let c = crate::irradiance::build_for_farm(scene, plan, map, budget, options, cache, io)?;
    let (mut out, stats) = m
        .render(scene, plan, map, budget, samples, options, c.as_ref())
        .map_err(crate::farm::error)?;
    if let Some(c) = &c {
        out.stats.add(c.stats.rays);
        out.seconds = started.elapsed().as_secs_f64();
    }
    Ok((out, c, Some(stats)))
}

/// What a farm's worker renders with: the scene, the plan and the options of the command,
/// made as the master makes them.
fn worker_inputs(args: &Args) -> Result<(Scene, ScenePlan, RenderOptions), CliError> {
    check_depth_and_threads(args.max_depth, args.threads)?;
    let size = args.size.as_deref().map(parse_size).transpose()?;
    // The master prints the crex's diagnostics; a worker only reports that it failed.
    let checked = check_crex(&args.crex, &args.limits, &mut std::io::sink())?;
    let (scene, _) = load_scene_on(&args.scene, args.threads)?;
    let plan = if args.no_prune {
        ScenePlan::bind_unpruned(&scene, &checked)
    } else {
        ScenePlan::bind(&scene, &checked)
    };
    let options = render_options(size, args.max_depth, args.seed, args.threads, None);
    Ok((scene, plan, options))
}

pub fn run(args: Args, io: &mut Io<'_>) -> Result<u8, CliError> {
    let mut farm = match crate::farm::join(&args.farm)? {
        crate::farm::Role::Alone => None,
        crate::farm::Role::Master(m) => Some(m),
        crate::farm::Role::Worker(link) => {
            let threads = args.threads.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
            });
            return crate::farm::work(link, worker_inputs(&args), threads);
        }
    };
    // Everything that can be refused is refused before any ray is traced.
    check_depth_and_threads(args.max_depth, args.threads)?;
    let max = crex_runtime::limits::max_threads();
    if args.farm.master_threads > max {
        return Err(CliError::usage(format!(
            "--master-threads {}: at most {max} (the limit of --threads)",
            args.farm.master_threads
        )));
    }
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let format = output_format(&args.output)?;
    let aovs = parse_aovs(&args.aov)?;
    if aovs.osd && !args.osd.osd {
        return Err(CliError::usage("--aov osd needs --osd".into()));
    }
    let tiling: Tiling = args
        .tiles
        .parse()
        .map_err(|e| CliError::usage(format!("--tiles {e}")))?;
    let cache = args.cache.settings()?;
    if aovs.irradiance && cache.is_none() {
        return Err(CliError::usage(
            "--aov irradiance needs --irradiance-cache".into(),
        ));
    }
    let checked = check_crex(&args.crex, &args.limits, io.stderr)?;
    let source = args.importance.source()?;
    let rays = Rays::of(&args, source.as_ref(), format)?;
    if farm.is_some() {
        let other = match &rays {
            Rays::Osd(_) | Rays::OsdTimed(..) => Some("--osd"),
            Rays::Timed(_) => Some("--time-budget"),
            _ => None,
        };
        if let Some(flag) = other {
            return Err(CliError::usage(format!(
                "--mpi renders a fixed budget of samples (--spp or --rpp); {flag} is not farmed"
            )));
        }
    }
    let mut outputs = aov::output_files(&args.output, aovs);
    outputs.extend(args.farm.stats.iter().cloned());
    check_writable(&outputs)?;
    // The user waits for everything from here on: loading, the map, the render, the files.
    let start = Instant::now();
    let (scene, tags) = load_scene_on(&args.scene, args.threads)?;
    for w in &scene.warnings {
        writeln!(
            io.stderr,
            "warning: {}",
            escape_controls(&format!("{}: {w}", args.scene))
        )?;
    }
    let rays = match rays {
        Rays::Uniform(given) => {
            let spp = given.or(scene.default_spp).unwrap_or(16);
            check_spp(spp, "the scene's sample count")?;
            Rays::Uniform(Some(spp))
        }
        other => other,
    };
    let plan = if args.no_prune {
        ScenePlan::bind_unpruned(&scene, &checked)
    } else {
        ScenePlan::bind(&scene, &checked)
    };
    let (bar, progress) = tile_bar(args.quiet);
    let mut options = render_options(
        size,
        args.max_depth,
        args.seed,
        args.threads,
        Some(progress),
    );
    match tiling {
        Tiling::Fixed(edge) => options.tile = edge,
        Tiling::Balanced(n) => options.balanced_tiles = Some(n),
        Tiling::Guided(n) => {
            options.balanced_tiles = Some(n);
            options.guided = true;
        }
    }
    if let Some(m) = farm.as_mut() {
        m.agree(crex_runtime::farm::inputs_hash(&scene, &plan, &options))
            .map_err(crate::farm::error)?;
        for w in m.warnings() {
            writeln!(io.stderr, "warning: --mpi: {w}")?;
        }
    }
    let mut importance =
        args.importance
            .evaluate(source.as_ref(), &scene, &plan, &tags, &options, io.stderr)?;
    // The snapshot's measured cost per sample weighs the balanced tiles and the farm's order
    // (never the image).
    options.sample_cost = importance
        .as_mut()
        .and_then(|e| e.sample_cost.take())
        .map(Into::into);
    let map = importance.as_ref().map(|e| &e.map);
    // The snapshot a saliency map was computed from, or one rendered for the AOV alone,
    // before the image: its time counts in the total (and in a time budget).
    let rendered_shot;
    let snapshot = match importance.as_ref().and_then(|e| e.snapshot.as_ref()) {
        _ if !aovs.snapshot => None,
        Some(shot) => Some(shot),
        None => {
            rendered_shot = crex_runtime::importance::snapshot(&scene, &plan, &options)
                .map_err(|e| CliError::usage(format!("--aov snapshot: {e}")))?;
            Some(&rendered_shot)
        }
    };
    let (w, h) = options.image_size(&scene);
    let pixels = w as usize * h as usize;
    let mut built = None;
    let mut farm_stats = None;
    let out = match &rays {
        Rays::Uniform(spp) => {
            let spp = &spp.expect("resolved against the scene above");
            let budget = SampleBudget::Uniform(*spp);
            let (out, c, f) = render_budget(
                farm.as_mut(),
                &scene,
                &plan,
                map,
                &budget,
                0..*spp,
                &options,
                cache.as_ref(),
                io,
            )?;
            farm_stats = f;
            built = c;
            Done {
                image: out.image,
                stats: out.stats,
                plan_stats: out.plan_stats,
                seconds: out.seconds,
                qbuffer: vec![*spp; pixels],
                osd: None,
                rays: format!("{spp} spp"),
                seen: None,
                notes: Vec::new(),
            }
        }
        Rays::ByImportance(r) => {
            let map = map.expect("--rpp is refused without a source");
            let budget = r.budget(map);
            let (out, c, f) = render_budget(
                farm.as_mut(),
                &scene,
                &plan,
                Some(map),
                &budget,
                0..r.max,
                &options,
                cache.as_ref(),
                io,
            )?;
            farm_stats = f;
            built = c;
            let SampleBudget::PerPixel(counts) = budget else {
                unreachable!("a budget from importance is per pixel")
            };
            let mean = counts.iter().map(|&c| f64::from(c)).sum::<f64>() / pixels.max(1) as f64;
            Done {
                image: out.image,
                stats: out.stats,
                plan_stats: out.plan_stats,
                seconds: out.seconds,
                qbuffer: counts,
                osd: None,
                seen: None,
                notes: Vec::new(),
                rays: format!(
                    "{}..{} rays per pixel ({}), mean {mean:.2}",
                    r.min, r.max, r.mapping
                ),
            }
        }
        Rays::Osd(o) => {
            let out = render_osd(&scene, &plan, map, &tags, o, &options)
                .map_err(|e| CliError::usage(format!("--osd: {e}")))?;
            osd_done(out, o, &scene, None, io)?
        }
        Rays::OsdTimed(o, seconds) => {
            let files = aov::output_files(&args.output, aovs).len();
            let budget = crex_runtime::schedule::TimeBudget {
                start,
                seconds: *seconds,
                reserve: crate::timed::reserve(files, pixels),
            };
            let (spin, mut on_piece) = crate::timed::spinner(args.quiet);
            let out = crex_runtime::osd::render_osd_timed(
                &scene,
                &plan,
                map,
                &tags,
                o,
                &options,
                &budget,
                &mut on_piece,
            )
            .map_err(|e| match e {
                crex_runtime::osd::OsdError::Schedule(e) => {
                    CliError::usage(format!("--time-budget: {e}"))
                }
                e => CliError::usage(format!("--osd: {e}")),
            })?;
            spin.finish_and_clear();
            osd_done(out, o, &scene, Some(*seconds), io)?
        }
        Rays::Timed(t) => {
            let files = aov::output_files(&args.output, aovs).len();
            let reserve = crate::timed::reserve(files, pixels);
            let out = crate::timed::render(
                t, &scene, &plan, map, &options, start, reserve, format, args.quiet,
            )?;
            let mean = out.counts.iter().map(|&c| f64::from(c)).sum::<f64>() / pixels.max(1) as f64;
            Done {
                rays: format!("{} s budget, mean {mean:.2} rays per pixel", t.seconds),
                notes: crate::timed::summary(&out, &plan, t.policy),
                image: out.image,
                stats: out.stats,
                plan_stats: out.plan_stats,
                seconds: out.seconds,
                qbuffer: out.counts,
                osd: None,
                seen: Some(out.seen),
            }
        }
    };
    bar.finish_and_clear();
    if !out.image.all_finite() {
        return Err(CliError::usage(
            "the render produced non-finite pixels; nothing was written".into(),
        ));
    }
    let irradiance_layer = built.as_ref().map(|c| c.layer());
    let aov_rays = aov::AovData {
        qbuffer: Some(&out.qbuffer),
        osd: out.osd.as_ref().map(|(m, _)| m.as_slice()),
        names: out.osd.as_ref().map_or(&[], |(_, n)| n.as_slice()),
        snapshot,
        irradiance: irradiance_layer.as_deref(),
    };
    let mut staged = crex_runtime::output::Outputs::new();
    aov::stage_outputs(
        &mut staged,
        &args.output,
        format,
        aovs,
        &out.image,
        out.seen.as_ref().or(map),
        plan.plan(),
        aov_rays,
    )
    .map_err(|e| CliError::usage(e.to_string()))?;
    if let (Some(path), Some(stats)) = (&args.farm.stats, &farm_stats) {
        staged
            .stage(path, |w| {
                serde_json::to_writer_pretty(&mut *w, stats).map_err(|e| e.to_string())?;
                std::io::Write::write_all(w, b"\n").map_err(|e| e.to_string())
            })
            .map_err(|e| CliError::usage(e.to_string()))?;
    }
    let written = staged
        .commit()
        .map_err(|e| CliError::usage(e.to_string()))?;
    let total_seconds = start.elapsed().as_secs_f64();
    if !args.quiet {
        let camera: u64 = out.qbuffer.iter().map(|&q| u64::from(q)).sum();
        let total = out.stats.total();
        let line = format!(
            "rendered {} {w}x{h}, {}, crex {} in {total_seconds:.2} s (render {:.2} s, {:.2} Mrays/s{})",
            scene.name,
            out.rays,
            checked.canonical(),
            out.seconds,
            total as f64 / out.seconds.max(1e-9) / 1e6,
            match &importance {
                Some(e) => format!("; importance map {:.2} s", e.seconds),
                None => String::new(),
            }
        );
        writeln!(io.stderr, "{}", escape_controls(&line))?;
        if let Some(c) = &built {
            writeln!(io.stderr, "{}", crate::irradiance::summary(c))?;
        }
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
        if let Some(stats) = &farm_stats {
            writeln!(io.stderr, "{}", crate::farm::summary(stats))?;
        }
        for note in &out.notes {
            writeln!(io.stderr, "{note}")?;
        }
        for path in &written {
            writeln!(
                io.stderr,
                "wrote {}",
                escape_controls(&path.display().to_string())
            )?;
        }
    }
    Ok(EXIT_OK)
}
