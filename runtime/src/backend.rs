//! The tracer as a crex ray backend: plans executed on real rays.
//!
//! [`TileBackend`] implements [`crex::machine::RayBackend`] over
//! [`Tracer`]: the plan interpreter decides which queue of which scope runs
//! under which importance mask; the backend traces a batch, splats its
//! emission and direct light into the tile's film, and hands back the
//! children tagged by the component of the lobe they were sampled from.
//!
//! [`render_plan`] runs one interpreter per tile and sample pass, in
//! parallel. That is exact, not an approximation of one global run: rays of
//! different pixels or samples never meet (a step takes *every* admissible
//! ray of its component, and masks read only the ray's own pixel), and a
//! `*` loop that keeps running globally after a tile's view has no rays of
//! its body's components only executes nothing in that tile. So every tile
//! executes exactly the rays a whole-image run would, and with random numbers
//! keyed by ray identity the image is the same for any tiling and any
//! thread count.

use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

use crex::machine::{Budget, Graph, Queues as PlanQueues, RayBackend};
use crex::plan::{ComponentSet, Plan, Ratio};

use crate::film::{Film, Image};
use crate::render::{RenderOptions, RenderOutput, in_pool, tile_rects};
use crate::scene::Scene;
use crate::wavefront::{PathRay, TraceStats, Tracer};

/// The scene's component-transition graph: any ray may hit any surface, so
/// the camera and every component can be followed by any lobe of any
/// material the scene has, and by nothing else.
pub fn transition_graph(scene: &Scene) -> Graph {
    let all = scene
        .materials
        .iter()
        .fold(ComponentSet::default(), |acc, m| {
            acc.union(m.bsdf.components())
        });
    Graph::new(all, [all; 6])
}

/// Per-pixel importance in [0, 1], row-major over the whole image.
#[derive(Clone, Copy)]
pub struct Importance<'a>(pub &'a [f32]);

/// One tile and sample range of a render, as a ray backend.
pub struct TileBackend<'a, 'f> {
    tracer: Tracer<'a>,
    film: &'f mut Film,
    rect: (u32, u32, u32, u32),
    samples: Range<u32>,
    importance: Option<Importance<'a>>,
    /// Rays traced so far, per component of the batch.
    pub stats: TraceStats,
    pub per_component: [u64; 6],
}

impl<'a, 'f> TileBackend<'a, 'f> {
    pub fn new(
        tracer: Tracer<'a>,
        film: &'f mut Film,
        samples: Range<u32>,
        importance: Option<Importance<'a>>,
    ) -> TileBackend<'a, 'f> {
        let rect = (film.x0, film.y0, film.width, film.height);
        TileBackend {
            tracer,
            film,
            rect,
            samples,
            importance,
            stats: TraceStats::default(),
            per_component: [0; 6],
        }
    }
}

impl RayBackend for TileBackend<'_, '_> {
    type Ray = PathRay;

    fn base(&mut self, sink: &mut PlanQueues<PathRay>) -> f64 {
        // Sized up front: growing it by doubling copies every ray about twice.
        let (_, _, w, h) = self.rect;
        let mut camera = Vec::with_capacity((w * h) as usize * self.samples.len());
        self.tracer
            .camera_rays(self.rect, self.samples.clone(), &mut camera);
        self.stats.add(self.tracer.trace(&camera, self.film, sink));
        camera.len() as f64
    }

    fn trace(&mut self, batch: PlanQueues<PathRay>, children: &mut PlanQueues<PathRay>) {
        for c in crex::Component::ALL {
            let rays = batch.get(c);
            if !rays.is_empty() {
                self.per_component[c.index()] += rays.len() as u64;
                self.stats.add(self.tracer.trace(rays, self.film, children));
            }
        }
    }

    fn admits(&self, ray: &PathRay, threshold: Ratio) -> bool {
        let importance = match self.importance {
            Some(Importance(map)) => map[ray.pixel as usize],
            None => 1.0,
        };
        threshold.below_f32(importance)
    }
}

/// What a plan render cost, beyond [`RenderOutput`].
#[derive(Clone, Debug, Default)]
pub struct PlanStats {
    /// Rays traced after the camera rays, per component (D G S T R M).
    pub per_component: [u64; 6],
    /// Rays still pending when the plan ended: the selective truncation.
    pub dropped: u64,
}

/// Renders `plan` (lowered from a checked crex, optimised for this scene or
/// not) with the options' spp, tiles and seed. `importance`, if given, has
/// one value in [0, 1] per pixel; without it every pixel has importance 1.
pub fn render_plan(
    scene: &Scene,
    plan: &Plan,
    options: &RenderOptions,
    importance: Option<Importance<'_>>,
) -> Result<(RenderOutput, PlanStats), crex::machine::Error> {
    render_plan_with_progress(scene, plan, options, importance, &|| {})
}

/// How many tiles [`render_plan`] cuts the image into.
pub fn tile_count(scene: &Scene, options: &RenderOptions) -> u64 {
    tile_rects(scene.camera.width, scene.camera.height, options.tile).len() as u64
}

/// [`render_plan`], calling `tile_done` (from any thread) as each tile ends.
pub fn render_plan_with_progress(
    scene: &Scene,
    plan: &Plan,
    options: &RenderOptions,
    importance: Option<Importance<'_>>,
    tile_done: &(dyn Fn() + Sync),
) -> Result<(RenderOutput, PlanStats), crex::machine::Error> {
    render_plan_samples(scene, plan, options, importance, 0..options.spp, tile_done)
}

/// [`render_plan_with_progress`] of the sample indices `samples` only (`options.spp` is
/// ignored): disjoint ranges give independent images, and the count-weighted mean of the
/// images of consecutive ranges is the image of their union (up to rounding), so a render can
/// be continued pass by pass (time budgets) or split in halves (variance estimates).
pub fn render_plan_samples(
    scene: &Scene,
    plan: &Plan,
    options: &RenderOptions,
    importance: Option<Importance<'_>>,
    samples: Range<u32>,
    tile_done: &(dyn Fn() + Sync),
) -> Result<(RenderOutput, PlanStats), crex::machine::Error> {
    let start = Instant::now();
    let (image, stats, plan_stats) = in_pool(options.threads, || {
        render_tiles(scene, plan, options, importance, samples, tile_done)
    })?;
    Ok((
        RenderOutput {
            image,
            stats,
            seconds: start.elapsed().as_secs_f64(),
        },
        plan_stats,
    ))
}

type TileResult = (Film, TraceStats, PlanStats);

fn render_tiles(
    scene: &Scene,
    plan: &Plan,
    options: &RenderOptions,
    importance: Option<Importance<'_>>,
    samples: Range<u32>,
    tile_done: &(dyn Fn() + Sync),
) -> Result<(Image, TraceStats, PlanStats), crex::machine::Error> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let rects = tile_rects(w, h, options.tile);
    let tracer = Tracer::new(scene, options.seed).with_sampler(options.sampler);
    // The depth bounds every loop; the budget only guards against a plan
    // the interpreter's own bound would not stop.
    let budget = Budget { work: u64::MAX };
    let results: Vec<Result<TileResult, crex::machine::Error>> = rects
        .par_iter()
        .map(|&(x0, y0, rw, rh)| {
            let mut film = Film::new(w, x0, y0, rw, rh);
            let mut stats = TraceStats::default();
            let mut plan_stats = PlanStats::default();
            let per_pass = (options.max_rays_per_pass / (rw * rh)).max(1);
            let mut s = samples.start;
            while s < samples.end {
                let e = (s + per_pass).min(samples.end);
                let mut backend = TileBackend::new(tracer, &mut film, s..e, importance);
                let run = crex::machine::run(plan, &mut backend, budget)?;
                stats.add(backend.stats);
                for (a, b) in plan_stats
                    .per_component
                    .iter_mut()
                    .zip(backend.per_component)
                {
                    *a += b;
                }
                plan_stats.dropped += run.dropped as u64;
                s = e;
            }
            tile_done();
            Ok((film, stats, plan_stats))
        })
        .collect();
    let mut image = Image::new(w as usize, h as usize);
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    let count = f64::from(samples.end.saturating_sub(samples.start).max(1));
    for r in results {
        let (film, s, p) = r?;
        film.resolve_into(&mut image, count);
        stats.add(s);
        for (a, b) in plan_stats.per_component.iter_mut().zip(p.per_component) {
            *a += b;
        }
        plan_stats.dropped += p.dropped;
    }
    Ok((image, stats, plan_stats))
}

/// Expected children of each component (D G S T R M) per executed ray, as
/// the dry run models branching: measured by a small full render
/// (`(DGSTRM)*` at no more than 64 × 64 pixels, `spp` samples). Each child a
/// full render spawns is traced, so the children of component `c` are the
/// rays of `c` it traced, and every ray traced — camera rays included — is
/// one executed ray.
/// The scene's camera is swapped for a small one during the probe and
/// restored afterwards.
pub fn probe_branching(scene: &mut Scene, spp: u32, seed: u64) -> [f64; 6] {
    let (w, h) = (scene.camera.width.min(64), scene.camera.height.min(64));
    let small = scene.camera.with_size(w, h);
    let full = std::mem::replace(&mut scene.camera, small);
    let checked = crex::check_str("(DGSTRM)*").expect("the full crex is valid");
    let plan = crex::plan::lower(&checked);
    let options = RenderOptions {
        spp: spp.max(1),
        seed,
        ..RenderOptions::default()
    };
    let probed = render_plan(scene, &plan, &options, None);
    scene.camera = full;
    let (_, stats) = probed.expect("the full crex runs on any scene");
    let camera = f64::from(w) * f64::from(h) * f64::from(spp.max(1));
    let executed = camera + stats.per_component.iter().map(|&n| n as f64).sum::<f64>();
    stats.per_component.map(|n| n as f64 / executed)
}
