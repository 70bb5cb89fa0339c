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
//! ([`crex::verify::dry_run`]) under the measured branching `b`. A ray's time covers its
//! closest hit, its shading and the shadow ray of its light sample: shadow rays are traced
//! in the same batch as the rays that sample the light, so they are timed with them and
//! their count per ray is reported ([`CostModel::shadow_per_ray`]) rather than timed apart.
//!
//! The times are calibrated by a render: every batch the tracer runs is timed on its thread
//! ([`RayTimes`]), and the thread-seconds are scaled to the render's wall clock, so that the
//! parallel efficiency and the work outside the batches (tiles, films, the pool) are spread
//! over the rays. A prediction is therefore for the thread count the calibration ran at.

use crex::machine::Graph;
use crex::plan::{Op, Plan};
use crex::verify::dry_run::{self, Branching, Importance};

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
}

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

    /// Adds another count.
    pub fn add(&mut self, other: &RayTimes) {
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
    /// Expected children of each component per executed ray.
    pub branching: [f64; 6],
}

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
pub const PROBE_EDGE: u32 = 64;
/// The most samples per pixel the probe renders.
pub const PROBE_MAX_SPP: u32 = 64;

impl CostModel {
    /// The model of a render whose batches took `times` (thread-seconds) and whose wall
    /// clock was `wall` seconds; `branching` as the dry run models it. A component the
    /// render traced no ray of takes the mean time of the component rays it did trace (of
    /// camera rays when it traced none).
    pub fn calibrate(times: &RayTimes, wall: f64, branching: [f64; 6]) -> CostModel {
        let busy = times.seconds();
        let scale = if busy > 0.0 { wall / busy } else { 0.0 };
        let per = |(n, s): (u64, f64)| (n > 0).then(|| s * scale / n as f64);
        let camera = per(times.camera).unwrap_or(0.0);
        let traced: (u64, f64) = times
            .components
            .iter()
            .fold((0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1));
        let fallback = per(traced).unwrap_or(camera);
        let components = times.components.map(|c| per(c).unwrap_or(fallback));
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
        }
    }

    /// Calibrates on a short full render of `scene` (`(DGSTRM)*` at no more than
    /// [`PROBE_EDGE`] pixels a side, with the options' seed, threads and depth): the
    /// branching is the rays of each component per executed ray, the times those of its
    /// batches. A render of a few milliseconds is timed mostly by its start-up, so the probe
    /// doubles its samples (from 1, up to [`PROBE_MAX_SPP`]) until one render takes at least
    /// `min_seconds`, and calibrates on that one. Returns the model and the wall-clock
    /// seconds of all the probe's renders.
    pub fn probe(
        scene: &Scene,
        min_seconds: f64,
        options: &RenderOptions,
    ) -> Result<(CostModel, f64), RenderError> {
        let (w, h) = options.image_size(scene);
        let options = RenderOptions {
            size: Some((w.min(PROBE_EDGE), h.min(PROBE_EDGE))),
            progress: None,
            ..options.clone()
        };
        let plan = ScenePlan::full(scene);
        let mut spent = 0.0;
        let mut spp = 1;
        loop {
            let pass = render_pass(
                scene,
                &plan,
                None,
                &SampleBudget::Uniform(spp),
                0..spp,
                &options,
                &|| Unobserved,
            )?;
            spent += pass.seconds;
            if pass.seconds >= min_seconds || spp >= PROBE_MAX_SPP {
                let per = pass.plan_stats.per_component;
                let executed =
                    pass.times.camera.0 as f64 + per.iter().map(|&n| n as f64).sum::<f64>();
                let branching = per.map(|n| {
                    if executed > 0.0 {
                        n as f64 / executed
                    } else {
                        0.0
                    }
                });
                return Ok((
                    CostModel::calibrate(&pass.times, pass.seconds, branching),
                    spent,
                ));
            }
            spp *= 2;
        }
    }

    /// This model with the times of the kinds `times` traced replaced by theirs (scaled to
    /// `wall`): a render's own pass refines a probe's model on the rays it traced.
    pub fn refined(&self, times: &RayTimes, wall: f64) -> CostModel {
        let own = CostModel::calibrate(times, wall, self.branching);
        let mut out = *self;
        if times.camera.0 > 0 {
            out.camera = own.camera;
        }
        for (c, t) in times.components.iter().enumerate() {
            if t.0 > 0 {
                out.components[c] = own.components[c];
            }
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
        let run = dry_run::dry_run(
            plan,
            graph,
            depth,
            Branching(self.branching),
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
}
