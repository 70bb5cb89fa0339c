//! The tracer as a crex ray backend: plans executed on real rays.
//!
//! [`TileBackend`] implements [`crex::machine::RayBackend`] over
//! [`Tracer`]: the plan interpreter decides which queue of which scope runs
//! under which importance mask; the backend traces a batch, splats its
//! emission and direct light into the tile's film, and hands back the
//! children tagged by the component of the lobe they were sampled from.
//!
//! [`crate::render()`] runs one interpreter per tile and sample pass, in
//! parallel. That is exact, not an approximation of one global run: rays of
//! different pixels or samples never meet (a step takes *every* admissible
//! ray of its component, and masks read only the ray's own pixel), and a
//! `*` loop that keeps running globally after a tile's view has no rays of
//! its body's components only executes nothing in that tile. So every tile
//! executes exactly the rays a whole-image run would, and with random numbers
//! keyed by ray identity the image is the same for any tiling and any
//! thread count.

use std::ops::Range;
use std::time::Instant;

use crex::machine::{Graph, Queues as PlanQueues, RayBackend};
use crex::plan::{ComponentSet, Ratio};

use crate::cost::RayTimes;
use crate::film::Film;
use crate::importance::ImportanceMap;
use crate::render::{RenderOptions, SampleBudget, render};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;
use crate::wavefront::{HitObserver, PathRay, TraceStats, Tracer, Unobserved};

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

/// One tile and sample range of a render, as a ray backend; `observer` sees every closest
/// hit of its rays.
pub struct TileBackend<'a, 'f, O = Unobserved> {
    tracer: Tracer<'a>,
    film: &'f mut Film,
    rect: (u32, u32, u32, u32),
    samples: Range<u32>,
    budget: &'a SampleBudget,
    importance: Option<&'a ImportanceMap>,
    /// Rays traced so far.
    pub stats: TraceStats,
    /// Rays traced after the camera rays, per component of the batch (D G S T R M).
    pub per_component: [u64; 6],
    /// Rays and seconds of this thread per kind, for the cost model.
    pub times: RayTimes,
    observer: O,
}

impl<'a, 'f> TileBackend<'a, 'f> {
    /// The backend of the film's rectangle, for the sample indices of `samples` below each
    /// pixel's budget.
    pub fn new(
        tracer: Tracer<'a>,
        film: &'f mut Film,
        samples: Range<u32>,
        budget: &'a SampleBudget,
        importance: Option<&'a ImportanceMap>,
    ) -> TileBackend<'a, 'f> {
        TileBackend::observed(tracer, film, samples, budget, importance, Unobserved)
    }
}

impl<'a, 'f, O: HitObserver> TileBackend<'a, 'f, O> {
    /// [`TileBackend::new`] with an observer of the hits.
    pub fn observed(
        tracer: Tracer<'a>,
        film: &'f mut Film,
        samples: Range<u32>,
        budget: &'a SampleBudget,
        importance: Option<&'a ImportanceMap>,
        observer: O,
    ) -> TileBackend<'a, 'f, O> {
        let rect = (film.x0, film.y0, film.width, film.height);
        TileBackend {
            tracer,
            film,
            rect,
            samples,
            budget,
            importance,
            stats: TraceStats::default(),
            per_component: [0; 6],
            times: RayTimes::default(),
            observer,
        }
    }

    /// The observer, with what it saw.
    pub fn into_observer(self) -> O {
        self.observer
    }

    /// What the pass cost, with `dropped` rays left pending when its plan ended.
    pub fn plan_stats(&self, dropped: u64) -> PlanStats {
        PlanStats {
            per_component: self.per_component,
            dropped,
        }
    }
}

impl<O: HitObserver> RayBackend for TileBackend<'_, '_, O> {
    type Ray = PathRay;

    fn base(&mut self, sink: &mut PlanQueues<PathRay>) -> f64 {
        // Sized up front: growing it by doubling copies every ray about twice.
        let (_, _, w, h) = self.rect;
        let mut camera = Vec::with_capacity((w * h) as usize * self.samples.len());
        let budget = self.budget;
        self.tracer.camera_rays_within(
            self.rect,
            self.samples.clone(),
            |pixel| budget.range(pixel),
            &mut camera,
        );
        let start = Instant::now();
        let stats = self
            .tracer
            .trace_observed(&camera, self.film, sink, &mut self.observer);
        self.times.add_camera(stats, start.elapsed().as_secs_f64());
        self.stats.add(stats);
        camera.len() as f64
    }

    fn trace(&mut self, batch: PlanQueues<PathRay>, children: &mut PlanQueues<PathRay>) {
        for c in crex::Component::ALL {
            let rays = batch.get(c);
            if !rays.is_empty() {
                self.per_component[c.index()] += rays.len() as u64;
                let start = Instant::now();
                let stats =
                    self.tracer
                        .trace_observed(rays, self.film, children, &mut self.observer);
                self.times
                    .add_component(c, stats, start.elapsed().as_secs_f64());
                self.times.add_paths(rays.iter().map(|r| r.path));
                self.stats.add(stats);
            }
        }
    }

    fn admits(&self, ray: &PathRay, threshold: Ratio) -> bool {
        let importance = match self.importance {
            Some(map) => map.get(ray.pixel),
            None => 1.0,
        };
        threshold.below_f32(importance)
    }
}

/// What a plan render cost, beyond the rays of [`TraceStats`].
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PlanStats {
    /// Rays traced after the camera rays, per component (D G S T R M).
    pub per_component: [u64; 6],
    /// Rays still pending when the plan ended: the selective truncation.
    pub dropped: u64,
}

impl PlanStats {
    /// Adds another count.
    pub fn add(&mut self, other: &PlanStats) {
        for (a, b) in self.per_component.iter_mut().zip(other.per_component) {
            *a += b;
        }
        self.dropped += other.dropped;
    }
}

/// Expected children of each component (D G S T R M) per executed ray, as
/// the dry run models branching: measured by a small full render
/// (`(DGSTRM)*` at no more than 64 × 64 pixels, `spp` samples, with the options' seed,
/// threads and depth). Each child a full render spawns is traced, so the children of
/// component `c` are the rays of `c` it traced, and every ray traced — camera rays
/// included — is one executed ray.
pub fn probe_branching(scene: &Scene, spp: u32, options: &RenderOptions) -> [f64; 6] {
    let (w, h) = options.image_size(scene);
    let (w, h) = (w.min(64), h.min(64));
    let options = RenderOptions {
        size: Some((w, h)),
        ..options.clone()
    };
    let spp = spp.max(1);
    let plan = ScenePlan::full(scene);
    let probed = render(
        scene,
        &plan,
        None,
        &SampleBudget::Uniform(spp),
        0..spp,
        &options,
    )
    .expect("the full crex bound to the scene renders it");
    let camera = f64::from(w) * f64::from(h) * f64::from(spp);
    let per = probed.plan_stats.per_component;
    let executed = camera + per.iter().map(|&n| n as f64).sum::<f64>();
    per.map(|n| n as f64 / executed)
}
