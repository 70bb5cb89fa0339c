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
use crate::cost::RayTimes;
use crate::film::{Film, Image};
use crate::importance::ImportanceMap;
use crate::sampling::Sampler;
use crate::scene::camera::Camera;
use crate::scene::{MAX_DEPTH, Scene};
use crate::scene_plan::{SceneMismatch, ScenePlan};
use crate::tiles::Rect;
use crate::wavefront::{HitObserver, TraceStats, Tracer, Unobserved};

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
    /// Tile edge in pixels (fixed tiles), and the smallest side of balanced ones.
    pub tile: u32,
    /// Instead of fixed tiles, this many tiles of equal predicted cost
    /// ([`crate::tiles::balanced`] of [`predicted_cost`]).
    pub balanced_tiles: Option<u32>,
    /// Balanced tiles cut in levels of halving cost instead ([`crate::tiles::guided`]).
    pub guided: bool,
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
    /// The measured relative cost of one sample at each pixel (row-major, mean 1; see
    /// [`sample_costs`]), from the snapshot: with it [`predicted_cost`] weighs each pixel's
    /// samples by what its paths cost, not by their count alone. It changes which tiles a
    /// render cuts and the order a farm hands them out in, never the image.
    pub sample_cost: Option<Arc<[f32]>>,
}

impl fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RenderOptions")
            .field("seed", &self.seed)
            .field("threads", &self.threads)
            .field("tile", &self.tile)
            .field("balanced_tiles", &self.balanced_tiles)
            .field("guided", &self.guided)
            .field("max_rays_per_pass", &self.max_rays_per_pass)
            .field("sampler", &self.sampler)
            .field("size", &self.size)
            .field("max_depth", &self.max_depth)
            .field("progress", &self.progress.is_some())
            .field("sample_cost", &self.sample_cost.is_some())
            .finish()
    }
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions {
            seed: 0,
            threads: None,
            tile: 16,
            balanced_tiles: None,
            guided: false,
            max_rays_per_pass: 4096,
            sampler: Sampler::default(),
            size: None,
            max_depth: None,
            progress: None,
            sample_cost: None,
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

/// Which sample indices each pixel renders: the same count everywhere, one count per pixel
/// (a q-buffer), or one range per pixel (an increment of a q-buffer: from the samples a pixel
/// has to the samples it should have).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SampleBudget {
    /// Sample indices `0..N` in every pixel.
    Uniform(u32),
    /// Pixel `p` renders indices `0..counts[p]`, row-major over the image.
    PerPixel(Vec<u32>),
    /// Pixel `p` renders indices `ranges[p]`, row-major over the image.
    Ranges(Vec<Range<u32>>),
}

impl SampleBudget {
    /// The sample indices of a row-major pixel index.
    pub fn range(&self, pixel: u32) -> Range<u32> {
        match self {
            SampleBudget::Uniform(n) => 0..*n,
            SampleBudget::PerPixel(counts) => 0..counts[pixel as usize],
            SampleBudget::Ranges(ranges) => ranges[pixel as usize].clone(),
        }
    }

    /// The end of the sample indices of a row-major pixel index.
    pub fn of(&self, pixel: u32) -> u32 {
        self.range(pixel).end
    }

    /// The largest end of any pixel's sample indices.
    pub fn max(&self) -> u32 {
        match self {
            SampleBudget::Uniform(n) => *n,
            SampleBudget::PerPixel(counts) => counts.iter().copied().max().unwrap_or(0),
            SampleBudget::Ranges(ranges) => ranges.iter().map(|r| r.end).max().unwrap_or(0),
        }
    }

    /// How many of the sample indices `samples` pixel `pixel` renders.
    pub fn rendered(&self, pixel: u32, samples: &Range<u32>) -> u32 {
        let r = self.range(pixel);
        r.end
            .min(samples.end)
            .saturating_sub(r.start.max(samples.start))
    }

    /// Counts of a per-pixel budget (`None` for a uniform one).
    fn pixels(&self) -> Option<usize> {
        match self {
            SampleBudget::Uniform(_) => None,
            SampleBudget::PerPixel(counts) => Some(counts.len()),
            SampleBudget::Ranges(ranges) => Some(ranges.len()),
        }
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
    /// A tile that is empty or not inside the image.
    Tile {
        /// The tile.
        rect: Rect,
        /// The image's width and height.
        image: (u32, u32),
    },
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
            RenderError::Tile { rect, image } => write!(
                f,
                "tile {}x{} at ({}, {}) is not inside the {}x{} image",
                rect.2, rect.3, rect.0, rect.1, image.0, image.1
            ),
        }
    }
}

impl std::error::Error for RenderError {}

/// Renders `plan` on `scene`: for every pixel, the sample indices of `samples` within its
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
    render_traced(
        scene,
        plan,
        importance,
        budget,
        samples,
        options,
        options.tracer(scene),
    )
}

/// [`render`] with `tracer` (the options' tracer with an irradiance cache, say).
pub(crate) fn render_traced(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    tracer: Tracer<'_>,
) -> Result<Rendered, RenderError> {
    let pass = render_pass_traced(
        scene,
        plan,
        importance,
        budget,
        samples.clone(),
        options,
        tracer,
        &|| Unobserved,
    )?;
    let (w, h) = options.image_size(scene);
    let mut image = Image::new(w as usize, h as usize);
    for film in &pass.films {
        // A uniform budget is the per-pixel rule with one count everywhere.
        film.resolve_counted(&mut image, |pixel| {
            f64::from(budget.rendered(pixel, &samples).max(1))
        });
    }
    Ok(Rendered {
        image,
        stats: pass.stats,
        plan_stats: pass.plan_stats,
        seconds: pass.seconds,
    })
}

/// One render call before its sums are divided by the sample counts, with what each tile's
/// observer saw: the unit an incremental renderer (the q-buffer passes of
/// [`crate::osd`]) adds up across calls, in an [`Accumulation`].
#[derive(Debug)]
pub struct Pass<O> {
    /// Per tile, the sums of its pixels' samples, in [`tile_rects`] order.
    pub films: Vec<Film>,
    /// Per tile, in the same order, the observer that saw its rays' hits.
    pub observers: Vec<O>,
    /// Closest-hit and shadow rays traced.
    pub stats: TraceStats,
    /// Rays per component and rays dropped at the end of the plan.
    pub plan_stats: PlanStats,
    /// Rays and thread-seconds per kind of ray, summed over the tiles (for the cost model).
    pub times: RayTimes,
    /// Wall-clock seconds of the call.
    pub seconds: f64,
}

/// [`render`] with an observer of every closest hit: `observer()` makes one per tile, which
/// sees the hits of that tile's rays in a fixed order (so what it gathers does not depend on
/// the thread count). The films are returned unresolved.
pub fn render_pass<O: HitObserver + Send>(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    observer: &(dyn Fn() -> O + Sync),
) -> Result<Pass<O>, RenderError> {
    render_pass_traced(
        scene,
        plan,
        importance,
        budget,
        samples,
        options,
        options.tracer(scene),
        observer,
    )
}

#[allow(clippy::too_many_arguments)]
fn render_pass_traced<O: HitObserver + Send>(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    tracer: Tracer<'_>,
    observer: &(dyn Fn() -> O + Sync),
) -> Result<Pass<O>, RenderError> {
    let start = Instant::now();
    validate(scene, plan, importance, budget, options)?;
    let tiles = in_pool(options.threads, || {
        render_tiles(
            scene, importance, budget, samples, options, tracer, plan, observer,
        )
    });
    let mut pass = Pass {
        films: Vec::with_capacity(tiles.len()),
        observers: Vec::with_capacity(tiles.len()),
        stats: TraceStats::default(),
        plan_stats: PlanStats::default(),
        times: RayTimes::default(),
        seconds: 0.0,
    };
    for (film, o, s, p, t) in tiles {
        pass.films.push(film);
        pass.observers.push(o);
        pass.stats.add(s);
        pass.plan_stats.add(&p);
        pass.times.add(&t);
    }
    pass.seconds = start.elapsed().as_secs_f64();
    Ok(pass)
}

/// Per-pixel sums and sample counts over any number of render calls: the image of the union
/// of their samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulation {
    width: u32,
    height: u32,
    sums: Vec<[f64; 3]>,
    counts: Vec<u32>,
}

impl Accumulation {
    /// No samples yet, for an image of `width` × `height`.
    pub fn new(width: u32, height: u32) -> Accumulation {
        let n = width as usize * height as usize;
        Accumulation {
            width,
            height,
            sums: vec![[0.0; 3]; n],
            counts: vec![0; n],
        }
    }

    /// Adds a render call of `budget` and `samples` on an image of this size.
    pub fn add<O>(&mut self, pass: &Pass<O>, budget: &SampleBudget, samples: &Range<u32>) {
        for film in &pass.films {
            for y in 0..film.height {
                for x in 0..film.width {
                    let pixel = (film.y0 + y) * self.width + film.x0 + x;
                    let s = film.sums[(y * film.width + x) as usize];
                    let sum = &mut self.sums[pixel as usize];
                    for c in 0..3 {
                        sum[c] += s[c];
                    }
                    self.counts[pixel as usize] += budget.rendered(pixel, samples);
                }
            }
        }
    }

    /// Samples per pixel so far, row-major.
    pub fn counts(&self) -> &[u32] {
        &self.counts
    }

    /// The mean of every pixel's samples (0 where it has none).
    pub fn image(&self) -> Image {
        let mut image = Image::new(self.width as usize, self.height as usize);
        for ((p, s), &n) in image.pixels.iter_mut().zip(&self.sums).zip(&self.counts) {
            let n = f64::from(n.max(1));
            *p = s.map(|v| (v / n) as f32);
        }
        image
    }
}

/// Every refusal of [`render`], before any ray is traced.
pub(crate) fn validate(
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
    if let Some(counts) = budget.pixels() {
        if counts as u64 != pixels {
            return Err(RenderError::BudgetSize { counts, pixels });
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

/// The smallest side of a balanced tile (at most the fixed tile edge): narrower tiles cost
/// more to hand out than they balance.
pub const BALANCED_MIN_SIDE: u32 = 4;

/// The predicted cost of each pixel of a render, row-major: its samples times the plan's
/// steps its importance band runs (the `{ }` items it receives, plus one for the rest of the
/// plan) — the seed paper's importance map as a cost predictor, extended from primary rays to
/// components — times, with `sample_cost` (one value per pixel, else ignored), the measured
/// relative cost of a sample there: what a path costs depends on what it hits (a pixel that
/// sees the light ends at once, one that sees glass branches), which the importance map does
/// not know.
#[allow(clippy::too_many_arguments)]
pub fn predicted_cost(
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: &Range<u32>,
    width: u32,
    height: u32,
    sample_cost: Option<&[f32]>,
) -> Vec<f64> {
    let groups = plan.plan().brace_groups();
    let bands = plan.plan().brace_bands();
    let items =
        |band: crex::plan::Band| -> f64 { groups.iter().map(|g| g.received(band) as f64).sum() };
    let per_band: Vec<f64> = bands.iter().map(|&b| 1.0 + items(b)).collect();
    let n = width as usize * height as usize;
    let sample_cost = sample_cost.filter(|c| c.len() == n);
    (0..width * height)
        .map(|p| {
            let i = importance.map_or(1.0, |m| m.values()[p as usize]);
            let band = crate::aov::band_of(&bands, i);
            let weight = sample_cost.map_or(1.0, |c| {
                let v = f64::from(c[p as usize]);
                if v.is_finite() && v > 0.0 { v } else { 0.0 }
            });
            f64::from(budget.rendered(p, samples)) * per_band[band] * weight
        })
        .collect()
}

/// Per pixel, the closest hits of the paths its samples started: an observer of a render
/// (the snapshot, a time budget's base pass) whose counts measure what a sample costs where.
#[derive(Clone, Debug, Default)]
pub struct PixelHits {
    first: u32,
    counts: Vec<u32>,
}

impl HitObserver for PixelHits {
    fn hit(&mut self, ray: &crate::wavefront::PathRay, _: &crate::geometry::Hit) {
        if self.counts.is_empty() {
            self.first = ray.pixel;
        }
        if ray.pixel < self.first {
            let shift = (self.first - ray.pixel) as usize;
            self.counts.splice(0..0, std::iter::repeat_n(0, shift));
            self.first = ray.pixel;
        }
        let i = (ray.pixel - self.first) as usize;
        if i >= self.counts.len() {
            self.counts.resize(i + 1, 0);
        }
        self.counts[i] += 1;
    }
}

/// Per pixel of a `width` × `height` pass observed by [`PixelHits`], the cost of its
/// samples relative to the mean pixel: one (its camera ray) plus the hits its paths made,
/// over the image's mean of that.
pub fn sample_costs(pass: &Pass<PixelHits>, width: u32, height: u32) -> Vec<f64> {
    let n = width as usize * height as usize;
    let mut rays = vec![1.0f64; n];
    for o in &pass.observers {
        for (i, &c) in o.counts.iter().enumerate() {
            let p = o.first as usize + i;
            if p < n {
                rays[p] += f64::from(c);
            }
        }
    }
    let mean = rays.iter().sum::<f64>() / n.max(1) as f64;
    rays.iter().map(|r| r / mean.max(1e-12)).collect()
}

/// One tile of a render, as a farm's worker renders it.
#[derive(Clone, Debug)]
pub struct RenderedTile {
    /// The sums of the tile's pixels' samples, unresolved.
    pub film: Film,
    /// Closest-hit and shadow rays traced.
    pub stats: TraceStats,
    /// Rays per component and rays dropped at the end of the plan.
    pub plan_stats: PlanStats,
}

/// The tile `rect` of the render `render(scene, plan, importance, budget, samples, options)`:
/// exactly the film that render makes for that rectangle whatever the other tiles are (each
/// pixel's samples are keyed by the pixel and the sample index alone), so that tiles rendered
/// anywhere assemble into the same image. `rect` must lie inside the image.
pub fn render_rect(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    rect: Rect,
    options: &RenderOptions,
) -> Result<RenderedTile, RenderError> {
    render_rect_traced(
        scene,
        plan,
        importance,
        budget,
        samples,
        rect,
        options,
        options.tracer(scene),
    )
}

/// [`render_rect`] with `tracer` (the options' tracer with an irradiance cache, say).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_rect_traced(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    rect: Rect,
    options: &RenderOptions,
    tracer: Tracer<'_>,
) -> Result<RenderedTile, RenderError> {
    validate(scene, plan, importance, budget, options)?;
    let (w, h) = options.image_size(scene);
    let (x, y, rw, rh) = rect;
    if rw == 0
        || rh == 0
        || u64::from(x) + u64::from(rw) > u64::from(w)
        || u64::from(y) + u64::from(rh) > u64::from(h)
    {
        return Err(RenderError::Tile {
            rect,
            image: (w, h),
        });
    }
    let (film, _, stats, plan_stats, _) = render_tile(
        tracer, plan, importance, budget, &samples, rect, w, options, Unobserved,
    );
    Ok(RenderedTile {
        film,
        stats,
        plan_stats,
    })
}

/// The tiles of a render with `options`: fixed squares, or balanced or guided ones from
/// [`predicted_cost`]; a farm hands out the same tiles the render would run.
pub fn tiles_of(
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: &Range<u32>,
    (w, h): (u32, u32),
    options: &RenderOptions,
) -> Vec<Rect> {
    match options.balanced_tiles {
        None => tile_rects(w, h, options.tile),
        Some(n) => {
            let cost = predicted_cost(
                plan,
                importance,
                budget,
                samples,
                w,
                h,
                options.sample_cost.as_deref(),
            );
            let min_side = options.tile.clamp(1, BALANCED_MIN_SIDE);
            if options.guided {
                crate::tiles::guided(&cost, w, h, n, min_side)
            } else {
                crate::tiles::balanced(&cost, w, h, n, min_side)
            }
        }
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

type TileResult<O> = (Film, O, TraceStats, PlanStats, RayTimes);

#[allow(clippy::too_many_arguments)]
fn render_tiles<O: HitObserver + Send>(
    scene: &Scene,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    tracer: Tracer<'_>,
    plan: &ScenePlan,
    observer: &(dyn Fn() -> O + Sync),
) -> Vec<TileResult<O>> {
    let (w, h) = options.image_size(scene);
    let rects = tiles_of(plan, importance, budget, &samples, (w, h), options);
    let done = AtomicU64::new(0);
    let total = rects.len() as u64;
    // One job per tile: rayon otherwise runs runs of neighbouring tiles as one job that no
    // idle thread can take a part of, and where the work sits in a few neighbouring tiles
    // (an attended object at many rays per pixel) one thread renders them all while the
    // other waits.
    rects
        .par_iter()
        .with_max_len(1)
        .map(|&rect| {
            let tile = render_tile(
                tracer,
                plan,
                importance,
                budget,
                &samples,
                rect,
                w,
                options,
                observer(),
            );
            if let Some(progress) = &options.progress {
                let done = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Tiles { done, total });
            }
            tile
        })
        .collect()
}

/// One tile: its samples in passes of at most `max_rays_per_pass` camera rays, each pass
/// under its own plan interpreter.
#[allow(clippy::too_many_arguments)]
fn render_tile<O: HitObserver>(
    tracer: Tracer<'_>,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: &Range<u32>,
    rect: (u32, u32, u32, u32),
    image_width: u32,
    options: &RenderOptions,
    mut observer: O,
) -> TileResult<O> {
    let (x0, y0, rw, rh) = rect;
    let mut film = Film::new(image_width, x0, y0, rw, rh);
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    let mut times = RayTimes::default();
    let per_pass = (options.max_rays_per_pass / (rw * rh)).max(1);
    let within = tile_range(budget, rect, image_width);
    let end = samples.end.min(within.end);
    let mut s = samples.start.max(within.start);
    while s < end {
        let e = (s + per_pass).min(end);
        let mut backend =
            TileBackend::observed(tracer, &mut film, s..e, budget, importance, observer);
        // The maximum depth bounds every loop of the plan (`Plan::bound`).
        let run = crex::machine::run_to_end(plan.plan(), &mut backend);
        stats.add(backend.stats);
        plan_stats.add(&backend.plan_stats(run.dropped as u64));
        times.add(&backend.times);
        observer = backend.into_observer();
        s = e;
    }
    (film, observer, stats, plan_stats, times)
}

/// The smallest start and the largest end of the sample indices of the tile's pixels.
fn tile_range(
    budget: &SampleBudget,
    (x0, y0, w, h): (u32, u32, u32, u32),
    image_width: u32,
) -> Range<u32> {
    if let SampleBudget::Uniform(n) = budget {
        return 0..*n;
    }
    let (mut start, mut end) = (u32::MAX, 0);
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let r = budget.range(y * image_width + x);
            if r.start < r.end {
                start = start.min(r.start);
                end = end.max(r.end);
            }
        }
    }
    if start > end { 0..0 } else { start..end }
}
