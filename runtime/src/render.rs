//! Whole-image rendering: the image is cut into tiles, each tile's samples into passes of a
//! bounded number of camera rays (so memory stays bounded whatever the spp), and tiles run in
//! parallel with rayon. Every pixel's sum is accumulated in the same order (its tile, pass by
//! pass) whatever the thread count, and random numbers are keyed by ray identity, so the
//! image is bit-identical for any number of threads.

use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

use crate::film::{Film, Image};
use crate::sampling::Sampler;
use crate::scene::Scene;
use crate::wavefront::{TraceStats, Tracer};

/// How to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the keyed random numbers.
    pub seed: u64,
    /// Worker threads; `None` uses rayon's global pool.
    pub threads: Option<usize>,
    /// Tile edge in pixels.
    pub tile: u32,
    /// Upper bound on camera rays in flight per tile and pass.
    pub max_rays_per_pass: u32,
    /// How random numbers are drawn.
    pub sampler: Sampler,
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions {
            spp: 16,
            seed: 0,
            threads: None,
            tile: 16,
            max_rays_per_pass: 4096,
            sampler: Sampler::default(),
        }
    }
}

/// A rendered image and what it cost.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// Mean of the samples in each pixel.
    pub image: Image,
    /// Rays traced.
    pub stats: TraceStats,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Renders samples `0..options.spp`.
pub fn render(scene: &Scene, options: &RenderOptions) -> RenderOutput {
    render_samples(scene, options, 0..options.spp)
}

/// Renders the given sample indices only: disjoint ranges give independent images whose
/// average is the image of the union (used to estimate per-pixel variance).
pub fn render_samples(scene: &Scene, options: &RenderOptions, samples: Range<u32>) -> RenderOutput {
    let start = Instant::now();
    let (image, stats) = in_pool(options.threads, || {
        render_tiles(scene, options, samples.clone())
    });
    RenderOutput {
        image,
        stats,
        seconds: start.elapsed().as_secs_f64(),
    }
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

fn render_tiles(
    scene: &Scene,
    options: &RenderOptions,
    samples: Range<u32>,
) -> (Image, TraceStats) {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let rects = tile_rects(w, h, options.tile);
    let tracer = Tracer::new(scene, options.seed).with_sampler(options.sampler);
    let results: Vec<(Film, TraceStats)> = rects
        .par_iter()
        .map(|&rect| {
            let (x0, y0, rw, rh) = rect;
            let mut film = Film::new(w, x0, y0, rw, rh);
            let mut stats = TraceStats::default();
            let per_pass = (options.max_rays_per_pass / (rw * rh)).max(1);
            let mut camera = Vec::new();
            let mut s = samples.start;
            while s < samples.end {
                let e = (s + per_pass).min(samples.end);
                camera.clear();
                tracer.camera_rays(rect, s..e, &mut camera);
                stats.add(tracer.trace_all(&camera, &mut film));
                s = e;
            }
            (film, stats)
        })
        .collect();
    let mut image = Image::new(w as usize, h as usize);
    let mut stats = TraceStats::default();
    let count = f64::from(samples.end.saturating_sub(samples.start).max(1));
    for (film, s) in &results {
        film.resolve_into(&mut image, count);
        stats.add(*s);
    }
    (image, stats)
}
