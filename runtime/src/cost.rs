//! The cost model of a scene and a crex: what a camera ray and a ray of each component
//! cost on the machine at hand, and how many children each component spawns, so that the
//! time of a render (or of one piece of it) can be predicted before it runs.
//!
//! ```text
//! time = camera rays · t_camera + Σ_steps executed(step) · t(step)
//! t(step) = Σ_{c ∈ step} b_c · t_c / Σ_{c ∈ step} b_c      (branching-weighted mean)
//! ```
//!
//! `executed(step)` is the dry run's expected ray count of each plan step
//! ([`crex::verify::dry_run::dry_run_with`]) under the measured children of each kind of
//! ray (a camera ray's, and a component ray's by its component: what a ray hits depends on
//! how it left its parent) and the measured survival per path length (paths ended by
//! Russian roulette branch less deep in a path). `b_c` is the marginal branching, children
//! of `c` per executed ray of any kind. A ray's time covers its
//! closest hit, its shading and the shadow ray of its light sample: shadow rays are traced
//! in the same batch as the rays that sample the light, so they are timed with them and
//! their count per ray is reported ([`CostModel::shadow_per_ray`]) rather than timed apart.
//!
//! The times are calibrated by a render: every batch the tracer runs is timed on its thread
//! ([`RayTimes`]), and the thread-seconds are scaled to the render's wall clock, so that the
//! parallel efficiency and the work outside the batches (tiles, films, the pool) are spread
//! over the rays. A prediction is therefore for the thread count the calibration ran at.

use crex::machine::Graph;
use crex::machine::PathString;
use crex::plan::{Op, Plan};
use crex::verify::dry_run::{self, Branching, Importance, Transitions};

use crate::render::{RenderError, RenderOptions, SampleBudget, render_pass};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;
use crate::wavefront::{TraceStats, Unobserved};

/// Rays traced and the seconds one thread spent on their batches, per kind of ray.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayTimes {
    /// Camera rays and their seconds.
    pub camera: (u64, f64),
    /// Per component (D G S T R M): rays and their seconds.
    pub components: [(u64, f64); 6],
    /// Shadow rays traced within those batches.
    pub shadow_rays: u64,
    /// Component rays by path length (a camera ray's children have length 1), per
    /// component.
    pub lengths: [[u64; 6]; LENGTHS],
    /// Component rays by the kind of their parent (`children[p][c]`: rays of component `c`
    /// spawned by a ray of component `p`, or by a camera ray for `p` = [`CAMERA`]).
    pub children: [[u64; 6]; 7],
}

/// The index of the camera ray among the parents of [`RayTimes::children`].
pub const CAMERA: usize = 6;

/// Path lengths a ray can have: 0 (the camera ray) to [`crex::machine::PathString::MAX_LEN`].
pub const LENGTHS: usize = crex::machine::PathString::MAX_LEN as usize + 1;

impl RayTimes {
    /// Counts a batch of camera rays.
    pub fn add_camera(&mut self, stats: TraceStats, seconds: f64) {
        self.camera.0 += stats.rays;
        self.camera.1 += seconds;
        self.shadow_rays += stats.shadow_rays;
    }

    /// Counts a batch of rays of component `c`.
    pub fn add_component(&mut self, c: crex::Component, stats: TraceStats, seconds: f64) {
        let slot = &mut self.components[c.index()];
        slot.0 += stats.rays;
        slot.1 += seconds;
        self.shadow_rays += stats.shadow_rays;
    }

    /// Counts the paths of a batch of component rays: their lengths and their parents.
    pub fn add_paths(&mut self, paths: impl Iterator<Item = PathString>) {
        for p in paths {
            let (len, Some(c)) = (p.len(), p.last()) else {
                continue;
            };
            let parent = match len.checked_sub(2).and_then(|i| p.get(i)) {
                Some(parent) => parent.index(),
                None => CAMERA,
            };
            self.lengths[(len as usize).min(LENGTHS - 1)][c.index()] += 1;
            self.children[parent][c.index()] += 1;
        }
    }

    /// Adds another count.
    pub fn add(&mut self, other: &RayTimes) {
        for (a, b) in self.lengths.iter_mut().zip(&other.lengths) {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b;
            }
        }
        for (a, b) in self.children.iter_mut().zip(&other.children) {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b;
            }
        }
        self.camera.0 += other.camera.0;
        self.camera.1 += other.camera.1;
        for (a, b) in self.components.iter_mut().zip(other.components) {
            a.0 += b.0;
            a.1 += b.1;
        }
        self.shadow_rays += other.shadow_rays;
    }

    /// Thread-seconds of every batch.
    pub fn seconds(&self) -> f64 {
        self.camera.1 + self.components.iter().map(|c| c.1).sum::<f64>()
    }

    /// Closest-hit rays of every kind.
    pub fn rays(&self) -> u64 {
        self.camera.0 + self.components.iter().map(|c| c.0).sum::<u64>()
    }
}

/// Wall-clock seconds per ray of each kind and the branching of each component, at one
/// thread count on one machine.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostModel {
    /// Seconds per camera ray.
    pub camera: f64,
    /// Seconds per ray of each component (D G S T R M).
    pub components: [f64; 6],
    /// Shadow rays per closest-hit ray (timed with the ray that samples the light).
    pub shadow_per_ray: f64,
    /// Expected children of each component per executed ray of any kind (the marginal of
    /// `transitions`, which weighs the components of a step).
    pub branching: [f64; 6],
    /// Expected children of each component per executed ray, by the kind of that ray.
    pub transitions: Transitions,
    /// Per path length (0: the camera ray), the factor on the children of a ray of that
    /// length: paths ended by Russian roulette from some depth on branch less there.
    pub survival: [f64; LENGTHS],
}

/// The survival of a model whose branching holds at every length.
pub const EVERY_LENGTH: [f64; LENGTHS] = [1.0; LENGTHS];

/// A prediction of one render: seconds per plan step.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Prediction {
    /// Per plan instruction, in plan order: its expected rays and seconds.
    pub steps: Vec<PredictedStep>,
    /// Seconds of the whole render.
    pub seconds: f64,
}

/// One plan step's expected rays and time.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PredictedStep {
    /// The instruction's index in the plan.
    pub pc: usize,
    /// The instruction as the plan listing prints it.
    pub instruction: String,
    /// Expected rays it traces.
    pub rays: f64,
    /// Expected seconds.
    pub seconds: f64,
}

/// The probe image's largest edge: small, so the probe is short.
pub const PROBE_EDGE: u32 = 128;
/// The most samples per pixel the probe renders.
pub const PROBE_MAX_SPP: u32 = 64;
/// The rays of a kind whose own mean weighs as much as the pooled (or earlier) estimate
/// it is shrunk towards ([`CostModel::calibrate`], [`CostModel::refined`]).
pub const SPARSE_RAYS: f64 = 2000.0;

impl CostModel {
    /// The model of a render whose batches took `times` (thread-seconds) and whose wall
    /// clock was `wall` seconds; `branching` as the dry run models it.
    ///
    /// A component's time is its own rays' mean shrunk towards the pooled mean of every
    /// component ray, with the weight of its own `n` rays `n / (n + SPARSE_RAYS)`: a
    /// component the render traced a few rays of is timed mostly by the pool (one
    /// preempted batch of three rays would otherwise give it tens of microseconds per
    /// ray), one it traced none of takes the pool's (the camera rays' when it traced no
    /// component ray at all).
    pub fn calibrate(times: &RayTimes, wall: f64, branching: [f64; 6]) -> CostModel {
        let busy = times.seconds();
        let scale = if busy > 0.0 { wall / busy } else { 0.0 };
        let per = |(n, s): (u64, f64)| (n > 0).then(|| s * scale / n as f64);
        let camera = per(times.camera).unwrap_or(0.0);
        let traced: (u64, f64) = times
            .components
            .iter()
            .fold((0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1));
        let pooled = per(traced).unwrap_or(camera);
        let components = times
            .components
            .map(|(n, s)| (s * scale + SPARSE_RAYS * pooled) / (n as f64 + SPARSE_RAYS));
        let rays = times.rays();
        CostModel {
            camera,
            components,
            shadow_per_ray: if rays > 0 {
                times.shadow_rays as f64 / rays as f64
            } else {
                0.0
            },
            branching,
            transitions: Transitions::from(Branching(branching)),
            survival: EVERY_LENGTH,
        }
    }

    /// Calibrates on a short full render of `scene` (`(DGSTRM)*` at the image's aspect
    /// ratio, at most [`PROBE_EDGE`] pixels a side, with the options' seed, threads and
    /// depth): the transitions and survival as [`measured_transitions`] has them, the times
    /// those of its batches. A render of a few milliseconds is timed mostly by its start-up, so the
    /// probe doubles its samples (from 1, up to [`PROBE_MAX_SPP`]) until one render takes
    /// at least `min_seconds`; that render is repeated until there are `repeats` of it
    /// (at least 1), and the model is calibrated on the one of median wall-clock time (on
    /// a shared machine one render may be slowed by other work). Returns the model and the
    /// wall-clock seconds of all the probe's renders.
    pub fn probe(
        scene: &Scene,
        min_seconds: f64,
        repeats: usize,
        options: &RenderOptions,
    ) -> Result<(CostModel, f64), RenderError> {
        let options = RenderOptions {
            size: Some(probe_size(options.image_size(scene), PROBE_EDGE)),
            progress: None,
            ..options.clone()
        };
        let plan = ScenePlan::full(scene);
        let mut spent = 0.0;
        let mut spp = 1;
        let render = |spp: u32| {
            render_pass(
                scene,
                &plan,
                None,
                &SampleBudget::Uniform(spp),
                0..spp,
                &options,
                &|| Unobserved,
            )
        };
        let mut passes = loop {
            let pass = render(spp)?;
            spent += pass.seconds;
            if pass.seconds >= min_seconds || spp >= PROBE_MAX_SPP {
                break vec![pass];
            }
            spp *= 2;
        };
        while passes.len() < repeats {
            let pass = render(spp)?;
            spent += pass.seconds;
            passes.push(pass);
        }
        passes.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
        let pass = &passes[(passes.len() - 1) / 2];
        let (transitions, survival, branching) =
            measured_transitions(&pass.times, dry_run_depth(scene, &options));
        let model = CostModel {
            transitions,
            survival,
            ..CostModel::calibrate(&pass.times, pass.seconds, branching)
        };
        Ok((model, spent))
    }

    /// This model refined by a render whose batches took `times` (scaled to `wall`): a
    /// render's own pass refines a probe's model on the rays it traced. Each kind of ray
    /// takes the render's mean over its `n` rays with the weight `n / (n + SPARSE_RAYS)`
    /// and keeps this model's time with the rest, so a kind the pass traced a few rays of
    /// keeps about the probe's time.
    pub fn refined(&self, times: &RayTimes, wall: f64) -> CostModel {
        let busy = times.seconds();
        let scale = if busy > 0.0 { wall / busy } else { 0.0 };
        let mix = |old: f64, (n, s): (u64, f64)| {
            (s * scale + SPARSE_RAYS * old) / (n as f64 + SPARSE_RAYS)
        };
        let mut out = *self;
        out.camera = mix(self.camera, times.camera);
        for (t, &own) in out.components.iter_mut().zip(&times.components) {
            *t = mix(*t, own);
        }
        out
    }

    /// The seconds per ray of a step executing `components`: their mean weighted by the
    /// branching into each (the share of the step's rays each is expected to have).
    fn step_time(&self, components: crex::plan::ComponentSet) -> f64 {
        let (mut weight, mut time, mut n, mut plain) = (0.0, 0.0, 0.0, 0.0);
        for c in crex::Component::ALL {
            if components.contains(c) {
                weight += self.branching[c.index()];
                time += self.branching[c.index()] * self.components[c.index()];
                n += 1.0;
                plain += self.components[c.index()];
            }
        }
        if weight > 0.0 {
            time / weight
        } else if n > 0.0 {
            plain / n
        } else {
            0.0
        }
    }

    /// Predicted seconds of `plan` (bound to a scene whose transition graph is `graph`) for
    /// `camera` camera rays at pixel importance `importance`, with paths of at most
    /// `depth` segments after the camera ray.
    pub fn predict(
        &self,
        plan: &Plan,
        graph: &Graph,
        depth: u32,
        importance: Importance,
        camera: u64,
    ) -> Result<Prediction, crex::verify::Error> {
        let run = dry_run::dry_run_with(
            plan,
            graph,
            depth,
            &self.transitions,
            &self.survival,
            camera,
            importance,
        )?;
        let instrs = plan.instrs();
        let steps: Vec<PredictedStep> = run
            .steps
            .iter()
            .map(|s| {
                let (rays, per) = match instrs[s.pc].op {
                    Op::Base => (camera as f64, self.camera),
                    Op::Exec { components, .. } => (s.stats.executed, self.step_time(components)),
                    _ => (0.0, 0.0),
                };
                PredictedStep {
                    pc: s.pc,
                    instruction: s.instruction.clone(),
                    rays,
                    seconds: rays * per,
                }
            })
            .collect();
        let seconds = steps.iter().map(|s| s.seconds).sum();
        Ok(Prediction { steps, seconds })
    }

    /// Predicted seconds per camera ray of `plan` on a pixel of importance `importance`
    /// (`depth` as for [`CostModel::predict`]).
    pub fn per_sample(
        &self,
        plan: &Plan,
        graph: &Graph,
        depth: u32,
        importance: crex::plan::Ratio,
    ) -> Result<f64, crex::verify::Error> {
        // Expected counts are linear in the camera rays: a large count keeps the dry run's
        // fractions exact.
        const RAYS: u64 = 1 << 20;
        let p = self.predict(plan, graph, depth, Importance::Fixed(importance), RAYS)?;
        Ok(p.seconds / RAYS as f64)
    }
}

/// The children of each kind of ray, the survival of each path length and the marginal
/// branching (children of each component per ray that could spawn, of any kind) that a
/// full render's `times` (paths of at most `depth` segments after the camera's) measured.
///
/// A kind's children per ray are its children over its rays that could spawn (of length
/// below `depth`), over every length. The survival of length `k` then scales the children
/// of length-`k` rays so that the dry run of the full crex has as many rays of length
/// `k + 1` as the render: it follows the dry run's own mix of kinds along a path, length by
/// length, so a kind that is rarer deep in a path than near the camera is weighed as the dry
/// run weighs it.
pub fn measured_transitions(
    times: &RayTimes,
    depth: u32,
) -> (Transitions, [f64; LENGTHS], [f64; 6]) {
    let depth = (depth as usize).min(LENGTHS - 1);
    // Rays of each kind that could spawn: the camera's, and the components' of length
    // 1..depth (length `depth` is the last segment).
    let mut parents = [0u64; 7];
    parents[CAMERA] = times.camera.0;
    for lengths in &times.lengths[1..depth] {
        for (p, n) in lengths.iter().enumerate() {
            parents[p] += n;
        }
    }
    let row = |p: usize| -> [f64; 6] {
        std::array::from_fn(|c| {
            if parents[p] > 0 {
                times.children[p][c] as f64 / parents[p] as f64
            } else {
                0.0
            }
        })
    };
    let transitions = Transitions {
        camera: row(CAMERA),
        after: std::array::from_fn(row),
    };
    // Forward, length by length: the expected rays of each kind at length k under the
    // transitions, rescaled to the render's count at length k + 1.
    let mut survival = EVERY_LENGTH;
    let mut kinds = [0.0f64; 7];
    kinds[CAMERA] = times.camera.0 as f64;
    for (factor, lengths) in survival.iter_mut().zip(&times.lengths[1..]).take(depth) {
        let mut next = [0.0f64; 7];
        for (p, &n) in kinds.iter().enumerate() {
            let row = if p == CAMERA {
                &transitions.camera
            } else {
                &transitions.after[p]
            };
            for (next, b) in next.iter_mut().zip(row) {
                *next += n * b;
            }
        }
        let expected: f64 = next.iter().sum();
        let measured = lengths.iter().sum::<u64>() as f64;
        *factor = if expected > 0.0 {
            measured / expected
        } else {
            0.0
        };
        kinds = next.map(|n| n * *factor);
    }
    let spawners: u64 = parents.iter().sum();
    let branching = std::array::from_fn(|c| {
        let spawned: u64 = times.children.iter().map(|row| row[c]).sum();
        if spawners > 0 {
            spawned as f64 / spawners as f64
        } else {
            0.0
        }
    });
    (transitions, survival, branching)
}

/// The probe's image size for an image of `(w, h)`: the same aspect ratio (the probe sees
/// what the image sees, so its branching is the image's), its larger side at most `edge`.
pub fn probe_size((w, h): (u32, u32), edge: u32) -> (u32, u32) {
    let long = w.max(h);
    if long <= edge {
        return (w, h);
    }
    let scale = |s: u32| {
        ((u64::from(s) * u64::from(edge) + u64::from(long) / 2) / u64::from(long)).max(1) as u32
    };
    (scale(w), scale(h))
}

/// The dry run's depth of a render of `scene`: its maximum path segments less the camera's.
pub fn dry_run_depth(scene: &Scene, options: &RenderOptions) -> u32 {
    options
        .max_depth(scene)
        .saturating_sub(1)
        .clamp(1, crex::machine::PathString::MAX_LEN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_spreads_the_wall_clock_over_the_rays_by_their_thread_time() {
        let mut components = [(0, 0.0); 6];
        components[0] = (50, 1.0);
        let t = RayTimes {
            camera: (100, 1.0),
            components,
            shadow_rays: 75,
            lengths: [[0; 6]; LENGTHS],
            children: [[0; 6]; 7],
        };
        // Two threads busy for 2 thread-seconds in a 1-second render.
        let m = CostModel::calibrate(&t, 1.0, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((m.camera - 0.005).abs() < 1e-12, "{}", m.camera);
        assert!((m.components[0] - 0.01).abs() < 1e-12);
        // Untraced components take the traced components' mean.
        assert!((m.components[3] - 0.01).abs() < 1e-12);
        assert!((m.shadow_per_ray - 0.5).abs() < 1e-12);
        // The model reproduces the calibrating render's time.
        let predicted = 100.0 * m.camera + 50.0 * m.components[0];
        assert!((predicted - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_prediction_is_camera_rays_plus_each_steps_expected_rays() {
        let scene = crate::builtin::load("cbox").expect("built-in");
        let plan = ScenePlan::bind(&scene, &crex::check_str("D").expect("valid"));
        let m = CostModel {
            camera: 1.0,
            components: [10.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            shadow_per_ray: 0.0,
            branching: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
            transitions: Branching([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]).into(),
            survival: EVERY_LENGTH,
        };
        let p = m
            .predict(
                plan.plan(),
                plan.graph(),
                4,
                Importance::Fixed(crex::plan::Ratio::ONE),
                8,
            )
            .expect("dry run");
        // 8 camera rays and their 4 expected diffuse children.
        assert!((p.seconds - (8.0 + 4.0 * 10.0)).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn a_sparsely_traced_component_is_timed_mostly_by_the_pool() {
        let mut components = [(0, 0.0); 6];
        // D: many rays at 0.5 µs; R: three rays whose batch was slowed to 333 µs a ray.
        components[0] = (100_000, 0.05);
        components[4] = (3, 0.001);
        let t = RayTimes {
            camera: (100_000, 0.05),
            components,
            shadow_rays: 0,
            lengths: [[0; 6]; LENGTHS],
            children: [[0; 6]; 7],
        };
        let busy = t.seconds();
        let m = CostModel::calibrate(&t, busy, [0.0; 6]);
        let pooled = 0.051 / 100_003.0;
        for (c, &(n, s)) in components.iter().enumerate() {
            let own = if n > 0 { s / n as f64 } else { pooled };
            let (lo, hi) = (own.min(pooled), own.max(pooled));
            let got = m.components[c];
            assert!(lo - 1e-15 <= got && got <= hi + 1e-15, "{c}: {got}");
            // Its distance from the pool is its own mean's, weighed by n / (n + SPARSE_RAYS).
            let weight = n as f64 / (n as f64 + SPARSE_RAYS);
            assert!(
                ((got - pooled) - weight * (own - pooled)).abs() < 1e-12,
                "{c}"
            );
        }
        assert!(m.components[4] < 2.0 * pooled, "R: {}", m.components[4]);
        assert!((m.components[0] / 5e-7 - 1.0).abs() < 0.01);
        // A render's own pass with two R rays at 50 µs barely moves the probe's R.
        let mut own = [(0, 0.0); 6];
        own[0] = (50_000, 0.025);
        own[4] = (2, 1e-4);
        let pass = RayTimes {
            camera: (50_000, 0.025),
            components: own,
            shadow_rays: 0,
            lengths: [[0; 6]; LENGTHS],
            children: [[0; 6]; 7],
        };
        let r = m.refined(&pass, pass.seconds());
        assert!(
            r.components[4] <= m.components[4] * 1.06,
            "{}",
            r.components[4]
        );
        assert!((r.components[0] / 5e-7 - 1.0).abs() < 0.01);
    }

    #[test]
    fn measured_transitions_reproduce_the_rays_of_every_length() {
        // 100 camera rays; 80 D and 20 M children; the D rays spawn 40 D, the M rays 20 D
        // (a mirror always shows a diffuse wall); the 60 rays of length 2 spawn 12 D (depth
        // 3: length 3 is the last segment).
        let mut t = RayTimes {
            camera: (100, 0.0),
            ..RayTimes::default()
        };
        let (d, m) = (crex::Component::D.index(), crex::Component::M.index());
        t.lengths[1][d] = 80;
        t.lengths[1][m] = 20;
        t.lengths[2][d] = 60;
        t.lengths[3][d] = 12;
        t.children[CAMERA][d] = 80;
        t.children[CAMERA][m] = 20;
        t.children[d][d] = 40 + 12;
        t.children[m][d] = 20;
        let (tr, survival, branching) = measured_transitions(&t, 3);
        assert!((tr.camera[d] - 0.8).abs() < 1e-12 && (tr.camera[m] - 0.2).abs() < 1e-12);
        // D rays that could spawn: 80 + 60 of lengths 1 and 2, with 52 children.
        assert!((tr.after[d][d] - 52.0 / 140.0).abs() < 1e-12);
        assert!((tr.after[m][d] - 1.0).abs() < 1e-12);
        // The forward fit: the expected rays of each length under the transitions times the
        // length's survival are the measured ones.
        let mut kinds = [0.0f64; 7];
        kinds[CAMERA] = 100.0;
        for (k, measured) in [(0, 100.0), (1, 60.0), (2, 12.0)] {
            let mut next = [0.0f64; 7];
            for (p, &n) in kinds.iter().enumerate() {
                let row = if p == CAMERA { tr.camera } else { tr.after[p] };
                for c in 0..6 {
                    next[c] += n * row[c] * survival[k];
                }
            }
            let total: f64 = next.iter().sum();
            assert!((total - measured).abs() < 1e-9, "length {}: {total}", k + 1);
            kinds = next;
        }
        assert!(survival[3..].iter().all(|&f| f == 1.0), "past the depth: 1");
        // The marginal: children of each component over every ray that could spawn.
        let spawners = 100.0 + 140.0 + 20.0;
        assert!((branching[d] - (80.0 + 52.0 + 20.0) / spawners).abs() < 1e-12);
        assert!((branching[m] - 20.0 / spawners).abs() < 1e-12);
    }

    /// A probe of `scene` at `size`, and for each crex the dry run of its model beside a
    /// render of `spp` samples: what the model predicts and what was traced.
    fn predicted_and_traced(
        scene: &str,
        size: (u32, u32),
        crexes: &[&str],
        spp: u32,
    ) -> Vec<(String, ScenePlan, dry_run::DryRun, [u64; 6])> {
        let scene = crate::builtin::load(scene).expect("built-in");
        let options = RenderOptions {
            size: Some(size),
            threads: Some(2),
            ..RenderOptions::default()
        };
        let (model, _) = CostModel::probe(&scene, 0.0, 1, &options).expect("probe");
        let depth = dry_run_depth(&scene, &options);
        crexes
            .iter()
            .map(|crex| {
                let plan = ScenePlan::bind(&scene, &crex::check_str(crex).expect("valid"));
                let run = dry_run::dry_run_with(
                    plan.plan(),
                    plan.graph(),
                    depth,
                    &model.transitions,
                    &model.survival,
                    u64::from(size.0 * size.1 * spp),
                    Importance::Fixed(crex::plan::Ratio::ONE),
                )
                .expect("dry run");
                let pass = render_pass(
                    &scene,
                    &plan,
                    None,
                    &SampleBudget::Uniform(spp),
                    0..spp,
                    &options,
                    &|| Unobserved,
                )
                .expect("renders");
                (crex.to_string(), plan, run, pass.plan_stats.per_component)
            })
            .collect()
    }

    #[test]
    fn the_probe_predicts_a_camera_rays_children_apart_from_a_bounces() {
        // Camera rays see the glass sphere of cbox-spheres half as often as the rays of a
        // path do: one branching for every kind of ray predicted twice the T rays of
        // `T{RSGM}` there.
        for (_, plan, run, traced) in
            predicted_and_traced("cbox-spheres", (64, 64), &["T{RSGM}"], 16)
        {
            for c in [crex::Component::T, crex::Component::M] {
                let predicted: f64 = run
                    .steps
                    .iter()
                    .filter(|s| match plan.plan().instrs()[s.pc].op {
                        Op::Exec { components, .. } => components.contains(c),
                        _ => false,
                    })
                    .map(|s| s.stats.executed)
                    .sum();
                let n = traced[c.index()] as f64;
                assert!(n > 1000.0, "{c}: {n} rays traced");
                assert!(
                    (predicted / n - 1.0).abs() < 0.05,
                    "{c}: {predicted} rays predicted, {n} traced"
                );
            }
        }
    }

    #[test]
    fn the_probe_predicts_the_rays_of_each_component_of_other_crexes() {
        // The corridor's paths end by Russian roulette deep in a path: one branching per
        // component at every length mispredicts a short crex's rays by about a quarter.
        let crexes = ["MT(TRSGD)3", "(DGSTRM)*", "D{G}D"];
        for (crex, _, run, traced) in predicted_and_traced("corridor", (64, 48), &crexes, 4) {
            let traced = traced.iter().sum::<u64>() as f64;
            assert!(
                (run.executed / traced - 1.0).abs() < 0.05,
                "{crex}: {} rays predicted, {traced} traced",
                run.executed
            );
        }
    }
}
