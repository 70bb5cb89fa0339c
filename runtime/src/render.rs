//! The one render entry point: a scene, a plan bound to it, an optional importance map and
//! a per-pixel sample budget → an image.
//!
//! ```text
//! Scene (shared, never mutated) + Checked ──ScenePlan::bind──▶ ScenePlan
//! Source::evaluate(&Scene, &ScenePlan, …, &RenderOptions) ──▶ ImportanceMap
//! render(&Scene, &ScenePlan, Option<&ImportanceMap>, &SampleBudget, samples, &RenderOptions)
//!     ──▶ Rendered { image, stats, … }
//! ```
//!
//! The image is cut into tiles and each tile's samples into passes of a bounded number of
//! camera rays (so memory stays bounded whatever the sample count); tiles run in parallel
//! with rayon, each pass under one plan interpreter ([`crate::backend`] says why that is
//! exact). Every pixel's sum is accumulated in the same order (its tile, pass by pass)
//! whatever the thread count, and random numbers are keyed by ray identity, so the image is
//! bit-identical for any number of threads.
//!
//! A pixel renders the sample indices of `samples` below its budget. The samples of a pixel
//! are keyed by their index alone, so a pixel given `q` samples renders exactly what it
//! renders in a uniform `q`-sample render, and disjoint ranges give independent images whose
//! count-weighted mean is the image of their union: a render can be continued or split.

use rayon::prelude::*;
use std::fmt;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use crate::backend::{PlanStats, TileBackend};
use crate::film::{Film, Image};
use crate::importance::ImportanceMap;
use crate::sampling::Sampler;
use crate::scene::camera::Camera;
use crate::scene::{MAX_DEPTH, Scene};
use crate::scene_plan::{SceneMismatch, ScenePlan};
use crate::wavefront::{TraceStats, Tracer};

/// The version of the tracer's output: bump it whenever a change makes the tracer render a
/// different image from the same inputs (sampling, a lobe, light transport, the film).
/// Renders cached across runs (the bench's references) are keyed by it together with the
/// crate's version, so that a cache made by an older tracer is not taken for this one's.
pub const RENDERER_VERSION: u32 = 1;

/// Called from a render's worker threads as tiles finish.
pub type Progress = Arc<dyn Fn(Tiles) + Send + Sync>;

/// How far a render is: tiles done of the render call's total.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tiles {
    /// Tiles finished so far, this one included.
    pub done: u64,
    /// Tiles of the render call.
    pub total: u64,
}

/// How to render; every stage of a render (the snapshot, importance maps, probes) takes the
/// same options, so that every part honours the thread count.
#[derive(Clone)]
pub struct RenderOptions {
    /// Seed of the keyed random numbers.
    pub seed: u64,
    /// Worker threads; `None` uses rayon's global pool (all cores).
    pub threads: Option<usize>,
    /// Tile edge in pixels.
    pub tile: u32,
    /// Upper bound on camera rays in flight per tile and pass.
    pub max_rays_per_pass: u32,
    /// How random numbers are drawn.
    pub sampler: Sampler,
    /// Image size instead of the scene camera's; the field of view stays on its axis.
    pub size: Option<(u32, u32)>,
    /// Maximum path segments instead of the scene's.
    pub max_depth: Option<u32>,
    /// Called as tiles finish.
    pub progress: Option<Progress>,
}

impl fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RenderOptions")
            .field("seed", &self.seed)
            .field("threads", &self.threads)
            .field("tile", &self.tile)
            .field("max_rays_per_pass", &self.max_rays_per_pass)
            .field("sampler", &self.sampler)
            .field("size", &self.size)
            .field("max_depth", &self.max_depth)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions {
            seed: 0,
            threads: None,
            tile: 16,
            max_rays_per_pass: 4096,
            sampler: Sampler::default(),
            size: None,
            max_depth: None,
            progress: None,
        }
    }
}

impl RenderOptions {
    /// The camera a render with these options sees `scene` through.
    pub fn camera(&self, scene: &Scene) -> Camera {
        match self.size {
            Some((w, h)) => scene.camera.with_size(w, h),
            None => scene.camera,
        }
    }

    /// The maximum path segments of a render of `scene`.
    pub fn max_depth(&self, scene: &Scene) -> u32 {
        self.max_depth.unwrap_or(scene.settings.max_depth)
    }

    /// Image width and height of a render of `scene`.
    pub fn image_size(&self, scene: &Scene) -> (u32, u32) {
        let camera = self.camera(scene);
        (camera.width, camera.height)
    }

    /// The tracer of a render of `scene` with these options.
    pub fn tracer<'a>(&self, scene: &'a Scene) -> Tracer<'a> {
        Tracer::new(scene, self.seed)
            .with_sampler(self.sampler)
            .with_camera(self.camera(scene))
            .with_max_depth(self.max_depth(scene))
    }
}

/// Samples per pixel: the same count everywhere, or one count per pixel (a q-buffer).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SampleBudget {
    /// `N` samples in every pixel.
    Uniform(u32),
    /// One count per pixel, row-major over the image.
    PerPixel(Vec<u32>),
}

impl SampleBudget {
    /// The budget of a row-major pixel index.
    pub fn of(&self, pixel: u32) -> u32 {
        match self {
            SampleBudget::Uniform(n) => *n,
            SampleBudget::PerPixel(counts) => counts[pixel as usize],
        }
    }

    /// The largest budget of any pixel.
    pub fn max(&self) -> u32 {
        match self {
            SampleBudget::Uniform(n) => *n,
            SampleBudget::PerPixel(counts) => counts.iter().copied().max().unwrap_or(0),
        }
    }

    /// How many of the sample indices `samples` pixel `pixel` renders.
    pub fn rendered(&self, pixel: u32, samples: &Range<u32>) -> u32 {
        self.of(pixel)
            .min(samples.end)
            .saturating_sub(samples.start)
    }
}

/// A rendered image and what it cost.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Per pixel, the mean of its samples (0 where it rendered none).
    pub image: Image,
    /// Closest-hit and shadow rays traced.
    pub stats: TraceStats,
    /// Rays per component and rays dropped at the end of the plan.
    pub plan_stats: PlanStats,
    /// Wall-clock seconds of the render call.
    pub seconds: f64,
}

/// Why a render cannot run.
#[derive(Debug)]
pub enum RenderError {
    /// The plan is bound to another scene.
    Scene(SceneMismatch),
    /// The importance map does not have the image's size.
    ImportanceSize {
        /// The map's width and height.
        map: (u32, u32),
        /// The image's.
        image: (u32, u32),
    },
    /// A per-pixel budget of another pixel count than the image's.
    BudgetSize {
        /// Counts given.
        counts: usize,
        /// Pixels of the image.
        pixels: u64,
    },
    /// A maximum depth the tracer cannot follow.
    Depth(u32),
    /// A thread count of 0.
    Threads,
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::Scene(e) => e.fmt(f),
            RenderError::ImportanceSize { map, image } => write!(
                f,
                "the importance map is {}x{} but the image is {}x{}",
                map.0, map.1, image.0, image.1
            ),
            RenderError::BudgetSize { counts, pixels } => write!(
                f,
                "a per-pixel sample budget of {counts} counts for an image of {pixels} pixels"
            ),
            RenderError::Depth(d) => write!(
                f,
                "maximum depth {d}: the tracer follows 1 to {MAX_DEPTH} path segments"
            ),
            RenderError::Threads => f.write_str("a render needs at least one thread"),
        }
    }
}

impl std::error::Error for RenderError {}

/// Renders `plan` on `scene`: for every pixel, the sample indices of `samples` below its
/// budget. `importance`, if given, has the image's size; without it every pixel has
/// importance 1.
pub fn render(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
) -> Result<Rendered, RenderError> {
    let start = Instant::now();
    validate(scene, plan, importance, budget, options)?;
    let (image, stats, plan_stats) = in_pool(options.threads, || {
        render_tiles(scene, plan, importance, budget, samples, options)
    });
    Ok(Rendered {
        image,
        stats,
        plan_stats,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Every refusal of [`render`], before any ray is traced.
fn validate(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    options: &RenderOptions,
) -> Result<(), RenderError> {
    plan.check_scene(scene).map_err(RenderError::Scene)?;
    let (w, h) = options.image_size(scene);
    if let Some(map) = importance {
        if (map.width(), map.height()) != (w, h) {
            return Err(RenderError::ImportanceSize {
                map: (map.width(), map.height()),
                image: (w, h),
            });
        }
    }
    let pixels = u64::from(w) * u64::from(h);
    if let SampleBudget::PerPixel(counts) = budget {
        if counts.len() as u64 != pixels {
            return Err(RenderError::BudgetSize {
                counts: counts.len(),
                pixels,
            });
        }
    }
    let depth = options.max_depth(scene);
    if depth == 0 || depth > MAX_DEPTH {
        return Err(RenderError::Depth(depth));
    }
    if options.threads == Some(0) {
        return Err(RenderError::Threads);
    }
    Ok(())
}

/// Runs `f` on a pool of `threads` workers, or on rayon's global pool when
/// `threads` is `None` (or a pool cannot be built).
pub fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> T {
    match threads.map(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build()) {
        Some(Ok(pool)) => pool.install(f),
        _ => f(),
    }
}

/// The image cut into tiles of `tile` × `tile` pixels (smaller at the right
/// and bottom edges), row by row: (x0, y0, width, height).
pub fn tile_rects(width: u32, height: u32, tile: u32) -> Vec<(u32, u32, u32, u32)> {
    let tile = tile.max(1);
    (0..height.div_ceil(tile))
        .flat_map(|ty| {
            (0..width.div_ceil(tile)).map(move |tx| {
                let (x0, y0) = (tx * tile, ty * tile);
                (x0, y0, tile.min(width - x0), tile.min(height - y0))
            })
        })
        .collect()
}

type TileResult = (Film, TraceStats, PlanStats);

fn render_tiles(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
) -> (Image, TraceStats, PlanStats) {
    let (w, h) = options.image_size(scene);
    let rects = tile_rects(w, h, options.tile);
    let tracer = options.tracer(scene);
    let done = AtomicU64::new(0);
    let total = rects.len() as u64;
    let results: Vec<TileResult> = rects
        .par_iter()
        .map(|&rect| {
            let tile = render_tile(tracer, plan, importance, budget, &samples, rect, w, options);
            if let Some(progress) = &options.progress {
                let done = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Tiles { done, total });
            }
            tile
        })
        .collect();
    let mut image = Image::new(w as usize, h as usize);
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    for (film, s, p) in results {
        // A uniform budget is the per-pixel rule with one count everywhere.
        film.resolve_counted(&mut image, |pixel| {
            f64::from(budget.rendered(pixel, &samples).max(1))
        });
        stats.add(s);
        plan_stats.add(&p);
    }
    (image, stats, plan_stats)
}

/// One tile: its samples in passes of at most `max_rays_per_pass` camera rays, each pass
/// under its own plan interpreter.
#[allow(clippy::too_many_arguments)]
fn render_tile(
    tracer: Tracer<'_>,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: &Range<u32>,
    rect: (u32, u32, u32, u32),
    image_width: u32,
    options: &RenderOptions,
) -> TileResult {
    let (x0, y0, rw, rh) = rect;
    let mut film = Film::new(image_width, x0, y0, rw, rh);
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    let per_pass = (options.max_rays_per_pass / (rw * rh)).max(1);
    let end = samples.end.min(tile_max(budget, rect, image_width));
    let mut s = samples.start;
    while s < end {
        let e = (s + per_pass).min(end);
        let mut backend = TileBackend::new(tracer, &mut film, s..e, budget, importance);
        // The maximum depth bounds every loop of the plan (`Plan::bound`).
        let run = crex::machine::run_to_end(plan.plan(), &mut backend);
        stats.add(backend.stats);
        plan_stats.add(&backend.plan_stats(run.dropped as u64));
        s = e;
    }
    (film, stats, plan_stats)
}

/// The largest budget of the tile's pixels.
fn tile_max(budget: &SampleBudget, (x0, y0, w, h): (u32, u32, u32, u32), image_width: u32) -> u32 {
    match budget {
        SampleBudget::Uniform(n) => *n,
        SampleBudget::PerPixel(counts) => (y0..y0 + h)
            .flat_map(|y| (x0..x0 + w).map(move |x| counts[(y * image_width + x) as usize]))
            .max()
            .unwrap_or(0),
    }
}
