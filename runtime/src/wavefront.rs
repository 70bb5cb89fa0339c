//! The wavefront tracer: rays as explicit data, traced in batches of one component.
//!
//! A batch operation ([`Tracer::trace`]) takes rays, finds their hits, adds emission and
//! next-event-estimated direct light (both MIS-weighted) to the film, and pushes each ray's
//! continuation into the queue of the component of the lobe it was sampled from. A plan
//! interpreter decides which queue runs when; draining every queue until all are empty
//! ([`Tracer::trace_all`]) is the crex `(DGSTRM)*`, i.e. a full path tracer.
//!
//! Per vertex this is the reference's `path` integrator, step for step: emission at the hit
//! (MIS against the light sampling that could have produced the segment, weight 1 after a
//! delta lobe or from the camera), then, if one more segment is allowed, one light sample
//! (non-delta BSDFs only), one BSDF sample, and Russian roulette from `rr_depth` on with
//! survival q = min(max(throughput)·η², 0.95). The depth of a ray is the length of its path
//! string plus one: the camera ray is segment 1.

use std::cell::RefCell;

use glam::{Vec2, Vec3};

use crate::component::{Component, PathString};
use crate::film::Splat;
use crate::geometry::Hit;
use crate::irradiance::IrradianceCache;
use crate::sampling::{Dim, Pair, RayKey, Sampler, seed_hash};
use crate::scene::camera::Camera;
use crate::scene::{Material, Scene, Surface};
use crate::shading::environment::Environment;
use crate::shading::frame::Frame;
use crate::shading::mis::power_heuristic;
use crate::shading::{Bsdf, BsdfSample};

/// One ray of a path, with everything needed to continue it: a batch is just a slice of these.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathRay {
    /// Origin, already offset off the surface it leaves.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Product of sample weights so far (RGB).
    pub throughput: Vec3,
    /// Row-major pixel index.
    pub pixel: u32,
    /// Sample index within the pixel.
    pub sample: u32,
    /// Components from the camera to this ray (empty for camera rays).
    pub path: PathString,
    /// Product of the relative IORs crossed, for Russian roulette.
    pub eta: f32,
    /// Solid-angle density of the BSDF sampling that produced this ray (MIS of emitter hits).
    pub prev_pdf: f32,
    /// True after a delta lobe or for camera rays: an emitter hit gets MIS weight 1.
    pub prev_delta: bool,
}

impl PathRay {
    /// Segment index of this ray (1 for camera rays).
    pub fn depth(&self) -> u32 {
        self.path.len() + 1
    }

    /// The queue this ray waits in; `None` for camera rays (the base pass).
    pub fn component(&self) -> Option<Component> {
        self.path.last()
    }
}

/// Pending rays, one queue per component: the plan interpreter's own queues, so that a batch's
/// children go straight to the interpreter without being copied.
pub type Queues = crex::machine::Queues<PathRay>;

/// Sees the closest hits of a render's rays (e.g. to find which pixels show an object, directly
/// or through specular paths: the on-screen-distractor renderer's detection).
pub trait HitObserver {
    /// `ray` hit `hit`; called before the hit is shaded.
    fn hit(&mut self, ray: &PathRay, hit: &Hit);
}

/// The observer of a plain render: sees nothing, costs nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unobserved;

impl HitObserver for Unobserved {
    #[inline(always)]
    fn hit(&mut self, _: &PathRay, _: &Hit) {}
}

/// Ray counts, for throughput figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TraceStats {
    /// Closest-hit rays traced (camera and continuation rays).
    pub rays: u64,
    /// Shadow rays traced for next-event estimation.
    pub shadow_rays: u64,
}

impl TraceStats {
    /// Adds another count.
    pub fn add(&mut self, o: TraceStats) {
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
    }

    /// All rays.
    pub fn total(&self) -> u64 {
        self.rays + self.shadow_rays
    }
}

/// A light sample waiting for its shadow ray: the segment from the shaded point to the light
/// (`from + t·dir`, 0 < t < `len`) and what it adds to `pixel` when nothing blocks it.
struct Shadow {
    from: Vec3,
    dir: Vec3,
    len: f32,
    pixel: u32,
    light: Vec3,
}

/// The per-batch arrays of [`Tracer::trace`]: the closest hits, the light samples waiting
/// for their shadow rays, and which of those are blocked.
#[derive(Default)]
struct Scratch {
    hits: Vec<Option<Hit>>,
    shadows: Vec<Shadow>,
    blocked: Vec<bool>,
}

thread_local! {
    /// The thread's [`Scratch`], kept between batches: allocated afresh per batch, arrays of a
    /// few hundred kilobytes come from the kernel as new pages each time, and the page faults
    /// were 7 % of a `cbox` frame's time (perf, see `docs/perf.md`).
    static SCRATCH: RefCell<Scratch> = RefCell::default();
}

/// Runs `f` with the thread's scratch arrays, or with new ones when they are in use (a film or
/// an observer that traces rays of its own).
fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|scratch| match scratch.try_borrow_mut() {
        Ok(mut scratch) => f(&mut scratch),
        Err(_) => f(&mut Scratch::default()),
    })
}

/// Traces batches of rays through one scene with one seed.
#[derive(Clone, Copy)]
pub struct Tracer<'a> {
    scene: &'a Scene,
    /// The seed's part of every random-number key, hashed once.
    seed_hash: u64,
    sampler: Sampler,
    camera: Camera,
    max_depth: u32,
    rr_depth: u32,
    /// Where it answers, the `D` children of camera hits on purely diffuse surfaces are
    /// replaced by its interpolated irradiance (spec/semantics.md §6).
    cache: Option<&'a IrradianceCache>,
}

impl<'a> Tracer<'a> {
    /// A tracer with the scene's camera and integrator settings.
    pub fn new(scene: &'a Scene, seed: u64) -> Tracer<'a> {
        Tracer {
            scene,
            seed_hash: seed_hash(seed),
            sampler: Sampler::default(),
            camera: scene.camera,
            max_depth: scene.settings.max_depth,
            rr_depth: scene.settings.rr_depth,
            cache: None,
        }
    }

    /// The same tracer answering the `D` children of camera hits on purely diffuse surfaces
    /// from `cache` where it can.
    pub fn with_irradiance_cache(mut self, cache: &'a IrradianceCache) -> Tracer<'a> {
        self.cache = Some(cache);
        self
    }

    /// The scene this tracer renders.
    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// The camera this tracer sees the scene through.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The maximum path segments.
    pub fn max_depth(&self) -> u32 {
        self.max_depth
    }

    /// The random numbers of a ray identity under this tracer's seed and sampler.
    pub fn key(&self, pixel: u32, sample: u32, path: PathString) -> RayKey {
        self.sampler.key_hashed(self.seed_hash, pixel, sample, path)
    }

    /// The surface a ray travelling along `dir` hit at `hit`, and its albedo and shading
    /// frame (turned towards the viewer on a two-sided material) if its material is purely
    /// diffuse and the viewer is on the side it reflects: where a camera ray's `D` child can
    /// be answered by an irradiance cache.
    pub fn diffuse_site(&self, dir: Vec3, hit: &Hit) -> Option<(Surface, Frame, Vec3)> {
        let si = self.scene.surface(hit);
        let material = &self.scene.materials[si.material as usize];
        let wi_world = -dir;
        let (bsdf, frame) = if self.scene.appearance().is_some() {
            self.shading_bsdf::<true>(hit, &si, material, wi_world)
        } else {
            self.shading_bsdf::<false>(hit, &si, material, wi_world)
        };
        match bsdf {
            Bsdf::Diffuse { albedo } if frame.n.dot(wi_world) > 0.0 => Some((si, frame, albedo)),
            _ => None,
        }
    }

    /// The BSDF at a hit (its texture applied) and its shading frame, turned towards the
    /// viewer on a two-sided material.
    #[inline(always)]
    fn shading_bsdf<const APPEARANCE: bool>(
        &self,
        hit: &Hit,
        si: &Surface,
        material: &Material,
        wi_world: Vec3,
    ) -> (Bsdf, Frame) {
        let mut bsdf = material.bsdf;
        let mut frame = si.frame.unwrap_or_else(|| Frame::from_normal(si.ns));
        if APPEARANCE {
            if let Some(a) = self.scene.appearance() {
                let m = si.material as usize;
                if let Some(t) = a.textured[m] {
                    let uv = a.uv(hit.triangle as usize, hit.b1, hit.b2);
                    bsdf = bsdf.with_albedo(a.textures[t.texture as usize].eval(uv) * t.factor);
                }
                // Seen from its back, a two-sided material scatters as from its front: the
                // frame's normal turns towards the viewer (local z flips; the lobes are
                // isotropic, so the tangents may stay).
                if a.two_sided[m] && frame.n.dot(wi_world) < 0.0 {
                    frame.n = -frame.n;
                }
            }
        }
        (bsdf, frame)
    }

    /// The same tracer drawing its random numbers with `sampler`.
    pub fn with_sampler(mut self, sampler: Sampler) -> Tracer<'a> {
        self.sampler = sampler;
        self
    }

    /// The same tracer with another maximum depth (segments).
    pub fn with_max_depth(mut self, max_depth: u32) -> Tracer<'a> {
        self.max_depth = max_depth;
        self
    }

    /// The same tracer seeing the scene through another camera (e.g. the scene's at another
    /// image size).
    pub fn with_camera(mut self, camera: Camera) -> Tracer<'a> {
        self.camera = camera;
        self
    }

    /// Camera rays for every pixel of the rectangle (x0, y0, w, h) and every sample in
    /// `samples`; the position in the pixel is uniform (box filter).
    pub fn camera_rays(
        &self,
        rect: (u32, u32, u32, u32),
        samples: std::ops::Range<u32>,
        out: &mut Vec<PathRay>,
    ) {
        self.camera_rays_within(rect, samples, |_| 0..u32::MAX, out);
    }

    /// [`Tracer::camera_rays`] of the sample indices within `budget(pixel)` only, pixel by
    /// pixel along rows and a pixel's samples together, as for a uniform budget.
    pub fn camera_rays_within(
        &self,
        (x0, y0, w, h): (u32, u32, u32, u32),
        samples: std::ops::Range<u32>,
        budget: impl Fn(u32) -> std::ops::Range<u32>,
        out: &mut Vec<PathRay>,
    ) {
        let cam = &self.camera;
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                let pixel = y * cam.width + x;
                let within = budget(pixel);
                for sample in samples.start.max(within.start)..samples.end.min(within.end) {
                    let key =
                        self.sampler
                            .key_hashed(self.seed_hash, pixel, sample, PathString::EMPTY);
                    let (ux, uy) = key.uniform2(Pair::Pixel);
                    let (px, py) = (x as f32 + ux, y as f32 + uy);
                    out.push(PathRay {
                        origin: cam.origin,
                        dir: cam.direction(px, py),
                        throughput: Vec3::ONE,
                        pixel,
                        sample,
                        path: PathString::EMPTY,
                        eta: 1.0,
                        prev_pdf: 0.0,
                        prev_delta: true,
                    });
                }
            }
        }
    }

    /// Traces a batch: contributions go to `film`, continuations to `out`.
    ///
    /// In three passes: the closest hits of the whole batch, then shading (emission,
    /// continuations, and light samples whose shadow rays are kept for later), then the
    /// shadow rays of the whole batch. Tracing rays together lets the BVH overlap the cache
    /// misses of several rays on a large scene ([`crate::geometry::Bvh::intersect_stream`]).
    /// Light samples reach the film in batch order, so the image does not depend on how the
    /// hierarchy schedules its rays.
    #[inline]
    pub fn trace(&self, rays: &[PathRay], film: &mut impl Splat, out: &mut Queues) -> TraceStats {
        self.trace_observed(rays, film, out, &mut Unobserved)
    }

    /// [`Tracer::trace`], showing `observer` every closest hit, in batch order, before it is
    /// shaded.
    pub fn trace_observed(
        &self,
        rays: &[PathRay],
        film: &mut impl Splat,
        out: &mut Queues,
        observer: &mut impl HitObserver,
    ) -> TraceStats {
        let mut stats = TraceStats {
            rays: rays.len() as u64,
            shadow_rays: 0,
        };
        with_scratch(|scratch| self.trace_with(rays, film, out, observer, scratch, &mut stats));
        stats
    }

    /// [`Tracer::trace_observed`] with the thread's scratch buffers.
    #[inline(always)]
    fn trace_with(
        &self,
        rays: &[PathRay],
        film: &mut impl Splat,
        out: &mut Queues,
        observer: &mut impl HitObserver,
        Scratch {
            hits,
            shadows,
            blocked,
        }: &mut Scratch,
        stats: &mut TraceStats,
    ) {
        let bvh = self.scene.bvh();
        hits.clear();
        hits.resize(rays.len(), None);
        let ray = |i: usize| (rays[i].origin, rays[i].dir, f32::INFINITY);
        // Camera rays (no component taken yet) come pixel by pixel, a pixel's samples
        // together, pixels along rows: runs of eight are nearly parallel rays, traced as
        // beams, at any number of samples per pixel. Later generations are not coherent, so
        // they go through the stream. See docs/perf.md for the measurements.
        let camera = rays.first().is_some_and(|r| r.path == PathString::EMPTY);
        if camera {
            bvh.intersect_coherent(rays.len(), ray, |i, h| hits[i] = h);
        } else {
            bvh.intersect_stream(rays.len(), ray, |i, h| hits[i] = h);
        }
        // At most one light sample per ray; sized up front, as growing it copies it.
        shadows.clear();
        shadows.reserve(rays.len());
        // Textures, two-sided materials and the environment cost a scene without them
        // nothing: its hits are shaded by a loop compiled without their lookups, and the
        // loop of a scene with them is a function of its own.
        if self.scene.appearance().is_some() {
            self.shade_all_with_appearance(rays, hits, film, out, shadows, observer);
        } else {
            for (ray, hit) in rays.iter().zip(hits.iter()) {
                if let Some(hit) = hit {
                    observer.hit(ray, hit);
                    self.shade::<false>(ray, hit, film, out, shadows);
                }
            }
        }
        stats.shadow_rays = shadows.len() as u64;
        blocked.clear();
        blocked.resize(shadows.len(), false);
        bvh.occluded_stream(
            shadows.len(),
            |i| (shadows[i].from, shadows[i].dir, shadows[i].len),
            |i, b| blocked[i] = b,
        );
        for (shadow, &blocked) in shadows.iter().zip(blocked.iter()) {
            if !blocked {
                film.splat(shadow.pixel, shadow.light);
            }
        }
    }

    /// The shading loop of [`Tracer::trace`] for a scene with an appearance: escaped rays
    /// see the environment, hits read textures and two-sidedness.
    #[inline(never)]
    fn shade_all_with_appearance(
        &self,
        rays: &[PathRay],
        hits: &[Option<Hit>],
        film: &mut impl Splat,
        out: &mut Queues,
        shadows: &mut Vec<Shadow>,
        observer: &mut impl HitObserver,
    ) {
        for (ray, hit) in rays.iter().zip(hits) {
            match hit {
                Some(hit) => {
                    observer.hit(ray, hit);
                    self.shade::<true>(ray, hit, film, out, shadows)
                }
                None => self.add_escaped(ray, film),
            }
        }
    }

    /// Traces `camera` rays and then every continuation until all queues are empty — the
    /// crex `(DGSTRM)*`. Queues run in component order, each step taking the whole queue.
    pub fn trace_all(&self, camera: &[PathRay], film: &mut impl Splat) -> TraceStats {
        let mut pending = Queues::default();
        let mut stats = self.trace(camera, film, &mut pending);
        // One batch buffer for the whole render. Children go straight into `pending`: the
        // same order as collecting them apart and appending, since a batch's component queue
        // is empty while it runs and every other queue only grows at its end.
        let mut batch = Vec::new();
        while !pending.is_empty() {
            for c in Component::ALL {
                std::mem::swap(&mut batch, pending.get_mut(c));
                if !batch.is_empty() {
                    stats.add(self.trace(&batch, film, &mut pending));
                }
                batch.clear();
            }
        }
        stats
    }

    /// Shades the hit of `ray`: emission to `film`, the light sample to `shadows` (added to
    /// the film if its shadow ray is not blocked), the continuation to `out`.
    ///
    /// Kept out of line: inlined into the batch loop, its many live values and the loop's
    /// share one register allocation and spill more than the call costs (see docs/perf.md).
    #[inline(never)]
    fn shade<const APPEARANCE: bool>(
        &self,
        ray: &PathRay,
        hit: &Hit,
        film: &mut impl Splat,
        out: &mut Queues,
        shadows: &mut Vec<Shadow>,
    ) {
        let si = self.scene.surface(hit);
        let material = &self.scene.materials[si.material as usize];
        let wi_world = -ray.dir;
        self.add_emitted::<APPEARANCE>(ray, hit, material, si.ns.dot(wi_world), film);

        let depth = ray.depth();
        if depth >= self.max_depth {
            return;
        }
        let key = self
            .sampler
            .key_hashed(self.seed_hash, ray.pixel, ray.sample, ray.path);
        let (bsdf, frame) = self.shading_bsdf::<APPEARANCE>(hit, &si, material, wi_world);
        let wi = frame.to_local(wi_world);
        if bsdf.has_smooth() {
            if let Some(shadow) = self.sample_light::<APPEARANCE>(ray, &si, &frame, &bsdf, wi, key)
            {
                shadows.push(shadow);
            }
        }
        if let Some(cache) = self.cache {
            if ray.path == PathString::EMPTY {
                if let Bsdf::Diffuse { albedo } = bsdf {
                    // The cached value stands for the D child and all the plan does with it
                    // (spec/semantics.md §6); where no record answers, the child is spawned.
                    if wi.z > 0.0 {
                        if let Some(e) = cache.lookup(ray.pixel, si.p, frame.n) {
                            film.splat(
                                ray.pixel,
                                ray.throughput * albedo * (e * std::f32::consts::FRAC_1_PI),
                            );
                            return;
                        }
                    }
                }
            }
        }
        let Some(bs) = sample_bsdf(&bsdf, wi, key) else {
            return;
        };
        let Some(path) = ray.path.child(bs.component) else {
            return;
        };
        let Some((throughput, eta)) = self.russian_roulette(ray, &bs, depth, key) else {
            return;
        };
        // Zero throughput cannot contribute; NaN or infinity would poison the pixel.
        if !throughput.is_finite() || throughput.max_element() <= 0.0 {
            return;
        }
        out.push(
            bs.component,
            spawn(ray, &si, &frame, &bs, path, throughput, eta),
        );
    }

    /// Emission seen by `ray` at its hit (front side only, `cos_wi` > 0), MIS-weighted against
    /// the light sampling that could have produced the segment.
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    fn add_emitted<const APPEARANCE: bool>(
        &self,
        ray: &PathRay,
        hit: &Hit,
        material: &Material,
        cos_wi: f32,
        film: &mut impl Splat,
    ) {
        if material.emission.max_element() > 0.0 && cos_wi > 0.0 {
            let weight = if ray.prev_delta {
                1.0
            } else {
                let mut pdf_light = self.scene.lights().pdf_area() * hit.t * hit.t / cos_wi;
                if APPEARANCE {
                    if let Some((_, pick)) = self.scene.appearance().and_then(|a| a.environment()) {
                        pdf_light *= 1.0 - pick;
                    }
                }
                power_heuristic(ray.prev_pdf, pdf_light)
            };
            film.splat(ray.pixel, ray.throughput * material.emission * weight);
        }
    }

    /// The environment seen by `ray`, which left the scene: MIS-weighted against the
    /// environment sampling that could have produced it, weight 1 after a delta lobe or from
    /// the camera.
    fn add_escaped(&self, ray: &PathRay, film: &mut impl Splat) {
        let Some((env, pick)) = self.scene.appearance().and_then(|a| a.environment()) else {
            return;
        };
        let radiance = env.eval(ray.dir);
        if radiance.max_element() <= 0.0 {
            return;
        }
        let weight = if ray.prev_delta {
            1.0
        } else {
            power_heuristic(ray.prev_pdf, pick * env.pdf(ray.dir))
        };
        film.splat(ray.pixel, ray.throughput * radiance * weight);
    }

    /// Next-event estimation towards the environment, chosen with probability `pick`: one
    /// direction from its sampling, MIS against BSDF sampling, as an unbounded shadow ray.
    #[allow(clippy::too_many_arguments)]
    fn sample_environment(
        &self,
        ray: &PathRay,
        si: &Surface,
        frame: &Frame,
        bsdf: &Bsdf,
        wi: Vec3,
        env: &Environment,
        pick: f32,
        u: Vec2,
    ) -> Option<Shadow> {
        let s = env.sample(u)?;
        let wo = frame.to_local(s.dir);
        let f = bsdf.eval(wi, wo);
        let pdf_light = pick * s.pdf;
        if !(f.max_element() > 0.0 && s.radiance.max_element() > 0.0 && pdf_light > 0.0) {
            return None;
        }
        let w = power_heuristic(pdf_light, bsdf.pdf(wi, wo));
        Some(Shadow {
            from: si.offset.apply(si.p, si.ng.dot(s.dir) >= 0.0),
            dir: s.dir,
            len: f32::INFINITY,
            pixel: ray.pixel,
            light: ray.throughput * f * s.radiance * (w / pdf_light),
        })
    }

    /// Next-event estimation: one point on the lights, MIS against BSDF sampling, as the
    /// shadow ray that adds it unless blocked. `None` when the point cannot contribute.
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    fn sample_light<const APPEARANCE: bool>(
        &self,
        ray: &PathRay,
        si: &Surface,
        frame: &Frame,
        bsdf: &Bsdf,
        wi: Vec3,
        key: RayKey,
    ) -> Option<Shadow> {
        let u = Vec2::from(key.uniform2(Pair::Light));
        let lights = self.scene.lights();
        let environment = if APPEARANCE {
            self.scene.appearance().and_then(|a| a.environment())
        } else {
            None
        };
        // A light of one emitter has nothing to pick (unless the environment competes), and
        // drawing the number costs a hash and two scrambles.
        let mut pick = if lights.needs_pick() || environment.is_some() {
            key.uniform(Dim::LightPick)
        } else {
            0.0
        };
        // With an environment, the choice between it and the triangles comes first and the
        // rest of the same number picks the triangle.
        let mut area_share = 1.0;
        if let Some((env, p_env)) = environment {
            if pick < p_env {
                return self.sample_environment(ray, si, frame, bsdf, wi, env, p_env, u);
            }
            pick = ((pick - p_env) / (1.0 - p_env)).min(1.0 - f32::EPSILON / 2.0);
            area_share = 1.0 - p_env;
        }
        let lp = lights.sample(pick, u)?;
        let to_light = lp.p - si.p;
        let dist2 = to_light.length_squared();
        let dist = dist2.sqrt();
        let dir = to_light / dist;
        let cos_light = -lp.n.dot(dir);
        // The BSDF only where the light faces the point: it is pure, so evaluating it after
        // the test rather than before changes nothing but the work.
        let (wo, f) = if cos_light > 0.0 && dist > 0.0 {
            let wo = frame.to_local(dir);
            (wo, bsdf.eval(wi, wo))
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        // Written as "not positive" so that NaN, which compares false, is refused too.
        let positive = |x: f32| x > 0.0;
        if !positive(f.max_element()) {
            return None;
        }
        // Each end moves to the side of its surface the segment leaves into.
        let from = si.offset.apply(si.p, si.ng.dot(dir) >= 0.0);
        let to = lp.offset.apply(lp.p, lp.ng.dot(-dir) >= 0.0);
        let seg = to - from;
        let len = seg.length();
        if !positive(len) {
            return None;
        }
        let mut pdf_light = lp.pdf_area * dist2 / cos_light;
        if APPEARANCE {
            pdf_light *= area_share;
        }
        let w = power_heuristic(pdf_light, bsdf.pdf(wi, wo));
        Some(Shadow {
            from,
            dir: seg / len,
            len,
            pixel: ray.pixel,
            light: ray.throughput * f * lp.emission * (w / pdf_light),
        })
    }

    /// Russian roulette from `rr_depth` on, with survival q = min(max(throughput)·η², 0.95):
    /// the continuation's throughput and η, or `None` when the path ends.
    // Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
    // would call it out of line, at 5 % more instructions on cbox (callgrind).
    #[inline(always)]
    fn russian_roulette(
        &self,
        ray: &PathRay,
        bs: &BsdfSample,
        depth: u32,
        key: RayKey,
    ) -> Option<(Vec3, f32)> {
        let mut throughput = ray.throughput * bs.weight;
        let eta = ray.eta * bs.eta;
        if depth >= self.rr_depth {
            let q = (throughput.max_element() * eta * eta).min(0.95);
            if key.uniform(Dim::Roulette) >= q {
                return None;
            }
            throughput /= q;
        }
        Some((throughput, eta))
    }
}

/// BSDF sampling: the continuation's direction, weight and lobe.
// Inlined into both shading loops of `Tracer::trace`: with two callers the compiler
// would call it out of line, at 5 % more instructions on cbox (callgrind).
#[inline(always)]
fn sample_bsdf(bsdf: &Bsdf, wi: Vec3, key: RayKey) -> Option<BsdfSample> {
    let u = Vec2::from(key.uniform2(Pair::Dir));
    // Drawing a number costs a hash and two scrambles; most lobes have no choice to make.
    // The number is a pure function of the key, so skipping it changes nothing else.
    let u_lobe = if bsdf.chooses_lobe() {
        key.uniform(Dim::Lobe)
    } else {
        0.0
    };
    bsdf.sample(wi, u_lobe, u)
}

/// The continuation ray of a surviving path, tagged with its lobe's component. Its direction
/// is only computed here, for a ray that survives: roulette and the checks before do not
/// depend on it.
fn spawn(
    ray: &PathRay,
    si: &Surface,
    frame: &Frame,
    bs: &BsdfSample,
    path: PathString,
    throughput: Vec3,
    eta: f32,
) -> PathRay {
    let dir = frame.to_world(bs.wo).normalize();
    PathRay {
        origin: si.offset.apply(si.p, si.ng.dot(dir) >= 0.0),
        dir,
        throughput,
        pixel: ray.pixel,
        sample: ray.sample,
        path,
        eta,
        prev_pdf: bs.pdf,
        prev_delta: bs.delta,
    }
}
