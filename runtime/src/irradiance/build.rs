//! The placement pass: records placed by a deterministic rule, computed in parallel.

use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

use crex::machine::{Queues as PlanQueues, RayBackend};
use crex::plan::Ratio;

use super::record::{Record, Strata, StratumSample};
use super::{BandCache, CacheSettings, CacheStats, IrradianceCache, Level, Octree};
use crate::aov::band_of;
use crate::component::{Component, PathString};
use crate::film::Splat;
use crate::geometry::Hit;
use crate::importance::ImportanceMap;
use crate::render::{RenderOptions, in_pool};
use crate::sampling::Pair;
use crate::scene::{Scene, Surface};
use crate::scene_plan::ScenePlan;
use crate::shading::frame::Frame;
use crate::wavefront::{HitObserver, PathRay, TraceStats, Tracer};

/// Records computed by one plan interpreter: enough rays to keep the batches long, few
/// enough that a level's records spread over the threads.
const RECORDS_PER_RUN: usize = 16;

/// The seed of the records' random numbers, apart from the render's: a record's rays and
/// a pixel's samples never share numbers, so a render whose lookups all fail is the
/// uncached render exactly.
fn record_seed(seed: u64) -> u64 {
    seed ^ 0x1ca5_11ed_0bad_cafe
}

/// A camera hit at a pixel centre on a purely diffuse surface.
#[derive(Clone, Copy)]
struct Site {
    si: Surface,
    frame: Frame,
    /// The width of the pixel at the hit, in scene units.
    footprint: f32,
}

/// Builds the cache of one render: see the module documentation of [`super`].
pub(super) fn build(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    options: &RenderOptions,
    settings: &CacheSettings,
) -> IrradianceCache {
    let start = Instant::now();
    let (w, h) = options.image_size(scene);
    let pixels = w as usize * h as usize;
    let bands = plan.bands();
    let value = |p: usize| importance.map_or(1.0, |m| m.get(p as u32));
    let pixel_band: Vec<u16> = (0..pixels)
        .map(|p| band_of(&bands, value(p)) as u16)
        .collect();
    let pixel_accuracy: Vec<f32> = (0..pixels)
        .map(|p| settings.accuracy_at(value(p)))
        .collect();
    // A band's masks admit a record's rays as they admit the rays of any pixel of the band:
    // the importance of its first pixel stands for it exactly.
    let mut representative = vec![None; bands.len()];
    for (p, &b) in pixel_band.iter().enumerate() {
        representative[b as usize].get_or_insert(value(p));
    }
    // The loosest accuracy of a band's pixels bounds the reach of its records.
    let mut band_loosest = vec![0.0f32; bands.len()];
    for (&b, &a) in pixel_band.iter().zip(&pixel_accuracy) {
        band_loosest[b as usize] = band_loosest[b as usize].max(a);
    }
    let tracer = options.tracer(scene);
    let record_tracer = RenderOptions {
        seed: record_seed(options.seed),
        progress: None,
        ..options.clone()
    }
    .tracer(scene);
    // Without a second segment no camera hit has a D child to answer.
    let sites: Vec<Option<Site>> = if tracer.max_depth() < 2 {
        vec![None; pixels]
    } else {
        in_pool(options.threads, || {
            (0..pixels as u32)
                .into_par_iter()
                .map(|p| site(&tracer, p % w, p / w))
                .collect()
        })
    };
    // The octree spans the records' positions; distances are bounded by the scene's size.
    let (lo, hi) = sites.iter().flatten().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), s| (lo.min(s.si.p), hi.max(s.si.p)),
    );
    let (centre, half) = if lo.x <= hi.x {
        (
            (lo + hi) * 0.5,
            0.5 * (hi - lo).max_element().max(1e-6) * 1.001,
        )
    } else {
        (Vec3::ZERO, 1.0)
    };
    let (slo, shi) = scene.bounds();
    let diagonal = if slo.x <= shi.x {
        (shi - slo).length().max(1e-6)
    } else {
        1.0
    };
    let r_limits = (diagonal * 1e-4, diagonal);
    let mut cache = IrradianceCache {
        settings: *settings,
        bands: (0..bands.len())
            .map(|_| BandCache {
                records: Vec::new(),
                tree: Octree::new(centre, half),
                active: true,
            })
            .collect(),
        pixel_band,
        pixel_accuracy,
        width: w,
        height: h,
        stats: CacheStats::default(),
    };
    // Whether a band's plan executes the D children of camera hits: learnt from its first
    // records, the same for all of them.
    let mut known = vec![false; bands.len()];
    let strata = settings.strata();
    let min_pixels = settings.min_radius_pixels;
    let first = settings.stride.min(w.max(h).next_power_of_two()).max(1);
    let mut stride = first;
    loop {
        let level: Vec<u32> = (0..pixels as u32)
            .filter(|&p| {
                let (x, y) = (p % w, p / w);
                let on = x % stride == 0 && y % stride == 0;
                let coarser = stride < first && x % (2 * stride) == 0 && y % (2 * stride) == 0;
                on && !coarser && sites[p as usize].is_some()
            })
            .collect();
        let frozen = &cache;
        let placed: Vec<u32> = in_pool(options.threads, || {
            level
                .par_iter()
                .copied()
                .filter(|&p| {
                    let s = sites[p as usize].expect("level pixels have sites");
                    let b = frozen.pixel_band[p as usize] as usize;
                    frozen.bands[b].active
                        && frozen
                            .lookup_in(b, frozen.pixel_accuracy[p as usize], s.si.p, s.frame.n)
                            .is_none()
                })
                .collect()
        });
        // Runs of records of one band, in pixel order within each band.
        let mut runs: Vec<(usize, Vec<u32>)> = Vec::new();
        for b in 0..bands.len() {
            let of_band: Vec<u32> = placed
                .iter()
                .copied()
                .filter(|&p| cache.pixel_band[p as usize] as usize == b)
                .collect();
            for chunk in of_band.chunks(RECORDS_PER_RUN) {
                runs.push((b, chunk.to_vec()));
            }
        }
        let frozen_accuracy = &cache.pixel_accuracy;
        let computed: Vec<(Vec<Record>, bool, TraceStats)> = in_pool(options.threads, || {
            runs.par_iter()
                .map(|(b, chunk)| {
                    let importance = representative[*b].unwrap_or(1.0);
                    compute(
                        &record_tracer,
                        plan,
                        strata,
                        importance,
                        chunk,
                        &sites,
                        |p: u32| {
                            let s = sites[p as usize].expect("records are placed at sites");
                            let a = frozen_accuracy[p as usize];
                            let floor = min_pixels * s.footprint / a;
                            (floor.max(r_limits.0).min(r_limits.1), r_limits.1)
                        },
                    )
                })
                .collect()
        });
        let mut placed_count = 0;
        for ((b, _), (records, executed, stats)) in runs.iter().zip(computed) {
            cache.stats.rays.add(stats);
            let band = &mut cache.bands[*b];
            if !known[*b] {
                known[*b] = true;
                band.active = executed;
            }
            if !band.active {
                continue;
            }
            for r in records {
                let index = band.records.len() as u32;
                // No pixel of the band looks further than its loosest accuracy allows.
                band.tree.insert(index, r.p, band_loosest[*b] * r.r);
                band.records.push(r);
                placed_count += 1;
            }
        }
        cache.stats.levels.push(Level {
            stride,
            candidates: level.len(),
            placed: placed_count,
        });
        if stride == 1 {
            break;
        }
        stride /= 2;
    }
    cache.stats.seconds = start.elapsed().as_secs_f64();
    cache
}

/// The camera hit at the centre of pixel (x, y), if it is on a purely diffuse surface seen
/// from the side it reflects.
fn site(tracer: &Tracer<'_>, x: u32, y: u32) -> Option<Site> {
    let camera = tracer.camera();
    let dir = camera.direction(x as f32 + 0.5, y as f32 + 0.5);
    let hit = tracer
        .scene()
        .bvh()
        .intersect(camera.origin, dir, f32::INFINITY)?;
    let (si, frame, _) = tracer.diffuse_site(dir, &hit)?;
    let next = camera.direction(x as f32 + 1.5, y as f32 + 0.5);
    let footprint = hit.t * (next - dir).length();
    Some(Site {
        si,
        frame,
        footprint,
    })
}

/// The records of `pixels` (all of one band, whose masks admit at `importance`): each
/// one's stratified hemisphere rays, as `D` rays of path string `D`, run through the plan.
/// Also whether the plan executed them.
fn compute(
    tracer: &Tracer<'_>,
    plan: &ScenePlan,
    strata: Strata,
    importance: f32,
    pixels: &[u32],
    sites: &[Option<Site>],
    r_range: impl Fn(u32) -> (f32, f32),
) -> (Vec<Record>, bool, TraceStats) {
    let d_path = PathString::EMPTY
        .child(Component::D)
        .expect("a path of one component fits");
    let per = strata.count();
    let mut rays = Vec::with_capacity(pixels.len() * per);
    let mut dirs = Vec::with_capacity(pixels.len() * per);
    for (r, &pixel) in pixels.iter().enumerate() {
        let s = sites[pixel as usize].expect("records are placed at sites");
        for j in 0..strata.m {
            for k in 0..strata.n {
                let slot = (r * per) as u32 + j * strata.n + k;
                // A record's rays are keyed by its slot and its pixel (as the sample index):
                // both fixed by the placement rule, so a record is the same whoever
                // computes it.
                let jitter = tracer
                    .key(slot, pixel, PathString::EMPTY)
                    .uniform2(Pair::Pixel);
                let (local, pdf) = strata.direction(j, k, jitter);
                let dir = s.frame.to_world(local).normalize();
                rays.push(PathRay {
                    origin: s.si.offset.apply(s.si.p, s.si.ng.dot(dir) >= 0.0),
                    dir,
                    throughput: Vec3::ONE,
                    pixel: slot,
                    sample: pixel,
                    path: d_path,
                    eta: 1.0,
                    prev_pdf: pdf,
                    prev_delta: false,
                });
                dirs.push(local);
            }
        }
    }
    let n = rays.len();
    let mut backend = RecordBackend {
        tracer: *tracer,
        rays,
        film: RecordFilm(vec![[0.0; 3]; n]),
        observer: Distances {
            d_path,
            distance: vec![f32::INFINITY; n],
        },
        importance,
        executed: false,
        stats: TraceStats::default(),
    };
    crex::machine::run_to_end(plan.plan(), &mut backend);
    let records = pixels
        .iter()
        .enumerate()
        .map(|(r, &pixel)| {
            let s = sites[pixel as usize].expect("records are placed at sites");
            let samples: Vec<StratumSample> = (r * per..(r + 1) * per)
                .map(|i| StratumSample {
                    dir: dirs[i],
                    radiance: Vec3::from(backend.film.0[i].map(|v| v as f32)),
                    distance: backend.observer.distance[i],
                })
                .collect();
            Record::from_samples(s.si.p, &s.frame, strata, &samples, r_range(pixel), pixel)
        })
        .collect();
    (records, backend.executed, backend.stats)
}

/// Radiance per record ray (indexed by its slot, the ray's `pixel`).
struct RecordFilm(Vec<[f64; 3]>);

impl Splat for RecordFilm {
    fn splat(&mut self, pixel: u32, value: Vec3) {
        let s = &mut self.0[pixel as usize];
        for c in 0..3 {
            s[c] += f64::from(value[c]);
        }
    }
}

/// The first-hit distance of every record ray.
struct Distances {
    d_path: PathString,
    distance: Vec<f32>,
}

impl HitObserver for Distances {
    fn hit(&mut self, ray: &PathRay, hit: &Hit) {
        if ray.path == self.d_path {
            self.distance[ray.pixel as usize] = hit.t;
        }
    }
}

/// The records' rays as a ray backend: the base pass hands the plan the hemisphere rays
/// (length-1 `D` rays, as a camera hit's base pass would), and the plan executes exactly
/// what it would execute from a camera hit's `D` child in the band.
struct RecordBackend<'a> {
    tracer: Tracer<'a>,
    rays: Vec<PathRay>,
    film: RecordFilm,
    observer: Distances,
    importance: f32,
    executed: bool,
    stats: TraceStats,
}

impl RayBackend for RecordBackend<'_> {
    type Ray = PathRay;

    fn base(&mut self, sink: &mut PlanQueues<PathRay>) -> f64 {
        let n = self.rays.len();
        for r in self.rays.drain(..) {
            sink.push(Component::D, r);
        }
        n as f64
    }

    fn trace(&mut self, batch: PlanQueues<PathRay>, children: &mut PlanQueues<PathRay>) {
        for c in Component::ALL {
            let rays = batch.get(c);
            if rays.is_empty() {
                continue;
            }
            if rays.iter().any(|r| r.path == self.observer.d_path) {
                self.executed = true;
            }
            self.stats.add(self.tracer.trace_observed(
                rays,
                &mut self.film,
                children,
                &mut self.observer,
            ));
        }
    }

    fn admits(&self, _ray: &PathRay, threshold: Ratio) -> bool {
        threshold.below_f32(self.importance)
    }
}
