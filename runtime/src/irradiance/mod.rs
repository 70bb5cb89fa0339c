//! Ward's irradiance cache for the `D` component, with Yee et al.'s importance-modulated
//! accuracy: what a cached value stands for is spec/semantics.md §6.
//!
//! ```text
//! render_cached(scene, plan, importance, budget, samples, options, settings)
//!   pass 1 (build): camera hits at pixel centres, level by level from a coarse grid of
//!     pixels to every pixel; a hit no record of its band answers at its pixel's accuracy
//!     gets a record; a level's new records are computed in parallel (each record's
//!     hemisphere rays run through the crex's own plan) and then added in pixel order
//!   pass 2 (render): the render, its camera hits' D children answered by the frozen cache
//! ```
//!
//! Placement depends only on the lookups against the records of the coarser levels, never
//! on which thread ran what, and each record's rays are keyed by its pixel and stratum, so
//! the cache and the image are bit-identical for any thread count.
//!
//! The accuracy of a lookup is `a(I) = accuracy · spread^(1 − I)` for the pixel's
//! importance `I` ([`CacheSettings::accuracy_at`]): `accuracy` where the viewer looks
//! (`I = 1`), `spread` times looser where importance is 0; `spread = 1` is a uniform cache.

mod build;
pub mod octree;
pub mod record;

use glam::Vec3;
use std::fmt;
use std::ops::Range;

use crate::importance::ImportanceMap;
use crate::render::{RenderError, RenderOptions, Rendered, SampleBudget};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;
use crate::shading::Bsdf;
use crate::wavefront::TraceStats;

pub use octree::Octree;
pub use record::{Record, Strata};

/// The accuracy of `--irradiance-cache` given without a value (Ward's `a`; Radiance's
/// default `-aa` is 0.1 to 0.2).
pub const DEFAULT_ACCURACY: f32 = 0.2;
/// How many times looser the accuracy is at importance 0 than at importance 1.
pub const DEFAULT_SPREAD: f32 = 3.0;
/// Hemisphere rays per record.
pub const DEFAULT_RAYS: u32 = 256;
/// The pixel stride of the first placement level.
pub const DEFAULT_STRIDE: u32 = 16;
/// The smallest search radius of a record at its own pixel's accuracy, in pixels.
pub const DEFAULT_MIN_RADIUS_PIXELS: f32 = 4.0;
/// The largest hemisphere ray count per record.
pub const MAX_RAYS: u32 = 1 << 16;

/// How the cache is built and read.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CacheSettings {
    /// Ward's accuracy `a` at importance 1: a record answers a point where its weight
    /// exceeds `1/a`.
    pub accuracy: f32,
    /// `a(0) / a(1)`, at least 1.
    pub spread: f32,
    /// Hemisphere rays per record (stratified; rounded to rings × sectors).
    pub rays: u32,
    /// Pixel stride of the first placement level (a power of two, at least 1).
    pub stride: u32,
    /// The smallest search radius `a·R` of a record at its own pixel's accuracy, in pixels
    /// of the image at the record (Tabellion & Lamorlette's clamp of `R` from below): near
    /// edges and corners the harmonic mean distance goes to 0, and records there would
    /// otherwise answer only their own pixel and be as many as the pixels. `R` stays at most
    /// the scene's diagonal, so as the accuracy goes to 0 the reach still does.
    pub min_radius_pixels: f32,
}

impl Default for CacheSettings {
    fn default() -> CacheSettings {
        CacheSettings {
            accuracy: DEFAULT_ACCURACY,
            spread: DEFAULT_SPREAD,
            rays: DEFAULT_RAYS,
            stride: DEFAULT_STRIDE,
            min_radius_pixels: DEFAULT_MIN_RADIUS_PIXELS,
        }
    }
}

/// A setting the cache cannot use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SettingsError {
    /// Not a positive finite accuracy.
    Accuracy(f32),
    /// Not a finite spread of at least 1.
    Spread(f32),
    /// No rays, or more than [`MAX_RAYS`].
    Rays(u32),
    /// Not a power of two.
    Stride(u32),
    /// Not a finite number of pixels of at least 0.
    MinRadius(f32),
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingsError::Accuracy(a) => write!(
                f,
                "irradiance-cache {a}: the accuracy must be a positive finite number (smaller is more accurate; 0.1 to 0.3 is usual)"
            ),
            SettingsError::Spread(s) => write!(
                f,
                "irradiance-spread {s}: the spread must be a finite number of at least 1 (1 is a uniform cache)"
            ),
            SettingsError::Rays(n) => write!(
                f,
                "irradiance-rays {n}: a record needs 6 to {MAX_RAYS} hemisphere rays"
            ),
            SettingsError::Stride(s) => {
                write!(f, "irradiance-cache stride {s}: it must be a power of two")
            }
            SettingsError::MinRadius(r) => write!(
                f,
                "irradiance-min-radius {r}: the radius must be a finite number of pixels, at least 0"
            ),
        }
    }
}

impl std::error::Error for SettingsError {}

impl CacheSettings {
    /// The default settings with accuracy `accuracy`.
    pub fn with_accuracy(accuracy: f32) -> CacheSettings {
        CacheSettings {
            accuracy,
            ..CacheSettings::default()
        }
    }

    /// `Ok` when the cache can be built with these settings.
    pub fn check(&self) -> Result<(), SettingsError> {
        // Written as "not positive" so that NaN is refused too.
        if !(self.accuracy > 0.0 && self.accuracy.is_finite()) {
            return Err(SettingsError::Accuracy(self.accuracy));
        }
        if !(self.spread >= 1.0
            && self.spread.is_finite()
            && (self.accuracy * self.spread).is_finite())
        {
            return Err(SettingsError::Spread(self.spread));
        }
        if !(6..=MAX_RAYS).contains(&self.rays) {
            return Err(SettingsError::Rays(self.rays));
        }
        if !(self.min_radius_pixels >= 0.0 && self.min_radius_pixels.is_finite()) {
            return Err(SettingsError::MinRadius(self.min_radius_pixels));
        }
        if !self.stride.is_power_of_two() {
            return Err(SettingsError::Stride(self.stride));
        }
        Ok(())
    }

    /// The accuracy of a lookup for a pixel of importance `importance` (clamped to
    /// `[0, 1]`): `accuracy · spread^(1 − I)`, geometric between the two ends so that
    /// equal steps of importance scale the search radius by equal factors.
    pub fn accuracy_at(&self, importance: f32) -> f32 {
        let i = if importance.is_nan() {
            0.0
        } else {
            importance.clamp(0.0, 1.0)
        };
        self.accuracy * self.spread.powf(1.0 - i)
    }

    /// The loosest accuracy any pixel gets (at importance 0).
    pub fn loosest(&self) -> f32 {
        self.accuracy * self.spread
    }

    /// The stratification of a record's hemisphere.
    pub fn strata(&self) -> Strata {
        Strata::about(self.rays)
    }
}

/// The records of one importance band (spec/semantics.md §6: a band's records stand for
/// its residual language only).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct BandCache {
    records: Vec<Record>,
    tree: Octree,
    /// Whether the plan executes the `D` children of camera hits in this band; without,
    /// the band has no cache.
    active: bool,
}

impl BandCache {
    /// The band's records, in the order they were placed.
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Whether the band's camera hits' `D` children are executed, hence cached.
    pub fn active(&self) -> bool {
        self.active
    }
}

/// One level of the placement pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Level {
    /// Pixel stride of the level.
    pub stride: u32,
    /// Camera hits on purely diffuse surfaces looked up.
    pub candidates: usize,
    /// Of those, the ones no record answered, which became records.
    pub placed: usize,
}

/// What building the cache cost.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CacheStats {
    /// The placement levels, coarsest first.
    pub levels: Vec<Level>,
    /// Rays traced for the records (camera hits of the placement not counted).
    pub rays: TraceStats,
    /// Wall-clock seconds of the placement pass.
    pub seconds: f64,
}

/// A frozen irradiance cache for one render: the records of every band, and every pixel's
/// band and accuracy.
#[derive(Clone, Debug)]
pub struct IrradianceCache {
    settings: CacheSettings,
    bands: Vec<BandCache>,
    pixel_band: Vec<u16>,
    pixel_accuracy: Vec<f32>,
    width: u32,
    height: u32,
    /// What building it cost.
    pub stats: CacheStats,
}

impl IrradianceCache {
    /// The irradiance at `p` with normal `n` for a camera hit of `pixel`, interpolated from
    /// the records of the pixel's band whose weight exceeds `1 / a(I)`; `None` when the band
    /// has no cache or no record answers.
    pub fn lookup(&self, pixel: u32, p: Vec3, n: Vec3) -> Option<Vec3> {
        let band = *self.pixel_band.get(pixel as usize)? as usize;
        self.lookup_in(band, self.pixel_accuracy[pixel as usize], p, n)
    }

    /// [`IrradianceCache::lookup`] in band `band` at accuracy `accuracy`.
    pub fn lookup_in(&self, band: usize, accuracy: f32, p: Vec3, n: Vec3) -> Option<Vec3> {
        let b = self.bands.get(band)?;
        if !b.active {
            return None;
        }
        let min_weight = 1.0 / accuracy;
        let mut sum_w = 0.0f32;
        let mut sum_e = Vec3::ZERO;
        b.tree.visit(p, |i| {
            let r = &b.records[i as usize];
            // |p − pᵢ|/Rᵢ < a is needed for wᵢ > 1/a: the cheap test first.
            let reach = accuracy * r.r;
            if (p - r.p).length_squared() >= reach * reach {
                return;
            }
            let w = r.weight(p, n);
            if w > min_weight {
                sum_w += w;
                sum_e += r.extrapolate(p, n) * w;
            }
        });
        (sum_w > 0.0).then(|| sum_e / sum_w)
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &CacheSettings {
        &self.settings
    }

    /// Per importance band (ascending), its records.
    pub fn bands(&self) -> &[BandCache] {
        &self.bands
    }

    /// Records of every band.
    pub fn record_count(&self) -> usize {
        self.bands.iter().map(|b| b.records.len()).sum()
    }

    /// The accuracy of a pixel's lookups.
    pub fn accuracy_of(&self, pixel: u32) -> f32 {
        self.pixel_accuracy[pixel as usize]
    }

    /// The AOV of the records: at the pixel whose camera hit made a record, its search
    /// radius at that pixel's accuracy, `a(I)·R` in scene units (a point closer than that,
    /// with the record's normal, is answered by it); 0 at every other pixel. Row-major.
    pub fn layer(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.width as usize * self.height as usize];
        for b in &self.bands {
            for r in &b.records {
                out[r.pixel as usize] = self.pixel_accuracy[r.pixel as usize] * r.r;
            }
        }
        out
    }
}

/// The part of a cache every tile of a render reads, whoever renders it: the settings and
/// the records of every band with their index (what a farm's master sends its workers; the
/// per-pixel bands and accuracies follow from the importance of each tile's pixels).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SharedCache {
    settings: CacheSettings,
    bands: Vec<BandCache>,
    stats: CacheStats,
}

impl IrradianceCache {
    /// The records and settings, to rebuild the cache elsewhere ([`IrradianceCache::for_tiles`]).
    pub fn shared(&self) -> SharedCache {
        SharedCache {
            settings: self.settings,
            bands: self.bands.clone(),
            stats: self.stats.clone(),
        }
    }

    /// The cache of `shared` for a `width` × `height` render whose pixels' bands and
    /// accuracies are set tile by tile ([`IrradianceCache::set_pixels`]) before the tile
    /// renders.
    pub fn for_tiles(shared: SharedCache, width: u32, height: u32) -> IrradianceCache {
        let n = width as usize * height as usize;
        IrradianceCache {
            settings: shared.settings,
            bands: shared.bands,
            pixel_band: vec![0; n],
            pixel_accuracy: vec![shared.settings.accuracy; n],
            width,
            height,
            stats: shared.stats,
        }
    }

    /// Sets the band and accuracy of the pixels of `rect` from their importance (1 without
    /// a map), as the cache built for the whole render has them.
    pub fn set_pixels(
        &mut self,
        plan: &ScenePlan,
        rect: (u32, u32, u32, u32),
        importance: Option<&ImportanceMap>,
    ) {
        let bands = plan.bands();
        let (x, y, w, h) = rect;
        for j in y..y + h {
            for i in x..x + w {
                let p = j * self.width + i;
                let v = importance.map_or(1.0, |m| m.get(p));
                self.pixel_band[p as usize] = crate::aov::band_of(&bands, v) as u16;
                self.pixel_accuracy[p as usize] = self.settings.accuracy_at(v);
            }
        }
    }
}

/// Why a cached render cannot run.
#[derive(Debug)]
pub enum CacheError {
    /// The settings.
    Settings(SettingsError),
    /// The crex has no `D` step: there is nothing to cache.
    NoDiffuse {
        /// The crex, canonical.
        crex: String,
    },
    /// The render itself.
    Render(RenderError),
}

impl fmt::Display for CacheError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CacheError::Settings(e) => e.fmt(f),
            CacheError::NoDiffuse { crex } => write!(
                f,
                "the irradiance cache stands for the D component, and crex `{crex}` has no D step: drop --irradiance-cache or add D to the crex"
            ),
            CacheError::Render(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for CacheError {}

impl From<RenderError> for CacheError {
    fn from(e: RenderError) -> CacheError {
        CacheError::Render(e)
    }
}

/// A render with an irradiance cache, and the cache.
#[derive(Debug)]
pub struct CachedRender {
    /// The image and what the render pass cost (the cache's build not included: see
    /// `cache.stats`).
    pub rendered: Rendered,
    /// The frozen cache the render read.
    pub cache: IrradianceCache,
    /// Why the cache may answer nothing (a scene without purely diffuse surfaces, a crex
    /// that never executes the `D` child of a camera hit).
    pub warnings: Vec<String>,
    /// Wall-clock seconds of both passes.
    pub seconds: f64,
}

/// Whether the crex the plan was lowered from has a `D` step (before any pruning for the
/// scene).
pub fn crex_has_d(plan: &ScenePlan) -> bool {
    crex::plan::lower(plan.checked())
        .components()
        .contains(crex::Component::D)
}

/// Whether some material of `scene` is purely diffuse (the surfaces the cache answers).
pub fn scene_has_diffuse(scene: &Scene) -> bool {
    scene
        .materials
        .iter()
        .any(|m| matches!(m.bsdf, Bsdf::Diffuse { .. }))
}

/// [`crate::render()`] with the `D` children of camera hits on purely diffuse surfaces
/// answered by an irradiance cache built for this render (spec/semantics.md §6).
pub fn render_cached(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    options: &RenderOptions,
    settings: &CacheSettings,
) -> Result<CachedRender, CacheError> {
    let start = std::time::Instant::now();
    let (cache, warnings) = build_cache(scene, plan, importance, budget, options, settings)?;
    let tracer = options.tracer(scene).with_irradiance_cache(&cache);
    let rendered =
        crate::render::render_traced(scene, plan, importance, budget, samples, options, tracer)?;
    Ok(CachedRender {
        rendered,
        cache,
        warnings,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The cache [`render_cached`] builds for a render, and why it may answer nothing.
pub fn build_cache(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    options: &RenderOptions,
    settings: &CacheSettings,
) -> Result<(IrradianceCache, Vec<String>), CacheError> {
    settings.check().map_err(CacheError::Settings)?;
    if !crex_has_d(plan) {
        return Err(CacheError::NoDiffuse {
            crex: plan.checked().canonical(),
        });
    }
    crate::render::validate(scene, plan, importance, budget, options)?;
    let mut warnings = Vec::new();
    if !scene_has_diffuse(scene) {
        warnings.push(format!(
            "scene `{}` has no purely diffuse surface: the irradiance cache answers nothing and every D ray is path-traced",
            scene.name
        ));
    }
    let cache = build::build(scene, plan, importance, options, settings);
    if warnings.is_empty() && cache.bands.iter().all(|b| !b.active) {
        warnings.push(format!(
            "crex `{}` executes no D child of a camera hit (path D) at any importance: the irradiance cache answers nothing",
            plan.checked().canonical()
        ));
    }
    Ok((cache, warnings))
}

/// The tile `rect` of [`render_cached`] with `cache`: the film that render makes for it
/// (see [`crate::render::render_rect`]). The cache's bands and accuracies must hold for the
/// tile's pixels ([`IrradianceCache::set_pixels`]).
#[allow(clippy::too_many_arguments)]
pub fn render_rect_cached(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
    samples: Range<u32>,
    rect: (u32, u32, u32, u32),
    options: &RenderOptions,
    cache: &IrradianceCache,
) -> Result<crate::render::RenderedTile, RenderError> {
    let tracer = options.tracer(scene).with_irradiance_cache(cache);
    crate::render::render_rect_traced(
        scene, plan, importance, budget, samples, rect, options, tracer,
    )
}
