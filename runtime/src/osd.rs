//! The on-screen-distractor (OSD) renderer of the seed paper (§3.1, Figure 1): rays per pixel
//! driven by the objects that draw the eye.
//!
//! Objects tagged as distractors in the scene file (`tags = ["distractor"]`) are detected
//! while the image renders, and the pixels that show them get more rays:
//!
//! 1. **Base pass.** Every pixel renders `base` samples (default 1). Every closest hit of a
//!    *detectable* ray — a camera ray, or a ray whose path so far holds only the detecting
//!    components (default the purely specular M, S, T and R, so a distractor seen in a mirror
//!    or through glass counts, one seen in a diffuse or glossy reflection does not) — on a
//!    distractor's triangle adds an (object, pixel) record to the on-screen distractor list
//!    (OSDL). A pixel with a record is an *OSD pixel*.
//! 2. **The q-buffer** holds the samples each pixel has so far. Its target is the distractor
//!    quality on OSD pixels, falling linearly in visual angle θ to the nearest OSD pixel down
//!    to `base` at the radius θf (default the 2° fovea, with the viewing distance and screen
//!    width of task maps):
//!    `q = base + round((distractor − base) · max(0, 1 − θ/θf))`. The nearest OSD pixel of any
//!    object decides, so a pixel within the radius of several objects gets the highest
//!    quality any of them asks for. Entries only grow.
//! 3. **Refinement passes.** Each pixel whose target is above its entry renders only the
//!    missing samples (indices `q..target`, keyed as always, so a pixel ends with exactly the
//!    samples `0..q` of a uniform render), and its entry becomes the target. The new samples'
//!    detectable rays may find OSD pixels the base pass missed (a thin object, an edge, a
//!    reflection); their targets are raised in turn. The passes end when no entry changes.
//!
//! Every pass goes through [`render_pass`], so `{ }` masks, pruning and determinism hold as for
//! any render; the image is the mean of each pixel's samples over all passes.

use std::fmt;
use std::ops::Range;
use std::time::Instant;

use crex::Component;
use crex::plan::ComponentSet;

use crate::backend::PlanStats;
use crate::cost::{CostModel, RayTimes, dry_run_depth};
use crate::film::Image;
use crate::geometry::Hit;
use crate::importance::ImportanceMap;
use crate::importance::task::{Viewing, foveal_falloff};
use crate::render::{Accumulation, RenderError, RenderOptions, SampleBudget, render_pass};
use crate::scene::Scene;
use crate::scene::file::ObjectTags;
use crate::scene_plan::ScenePlan;
use crate::schedule::{self, OnPiece, ScheduleError, TimeBudget};
use crate::wavefront::{HitObserver, PathRay, TraceStats};

/// The settings of an OSD render.
#[derive(Clone, Debug, PartialEq)]
pub struct OsdOptions {
    /// The tag that marks distractors.
    pub tag: String,
    /// Only these tagged objects distract (e.g. the ones active in an animation frame);
    /// `None`: every object with the tag.
    pub active: Option<Vec<String>>,
    /// Samples of every pixel in the base pass.
    pub base: u32,
    /// Samples of an OSD pixel.
    pub distractor: u32,
    /// Components a detectable ray's path may hold (camera rays always detect).
    pub detect: ComponentSet,
    /// The fall-off of quality around OSD pixels: its foveal angle is the radius.
    pub viewing: Viewing,
    /// At most this many passes (the base pass included); reaching it is reported.
    pub max_passes: u32,
}

impl Default for OsdOptions {
    /// Distractors tagged `distractor`, 1 ray per pixel, 16 on OSD pixels, detection by the
    /// specular components M S T R, the 2° fovea of a desktop monitor, at most 64 passes.
    fn default() -> OsdOptions {
        OsdOptions {
            tag: "distractor".into(),
            active: None,
            base: 1,
            distractor: 16,
            detect: [Component::S, Component::T, Component::R, Component::M]
                .into_iter()
                .collect(),
            viewing: Viewing::default(),
            max_passes: 64,
        }
    }
}

/// One entry of the on-screen distractor list: an object seen at a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct OsdRecord {
    /// Index of the object in [`Scene::groups`].
    pub object: u32,
    /// Row-major pixel index.
    pub pixel: u32,
}

/// What one pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OsdPass {
    /// Pixels that rendered samples in this pass.
    pub pixels: u64,
    /// Camera rays (samples) of the pass.
    pub samples: u64,
    /// OSD pixels first found in this pass.
    pub found: u64,
}

/// An OSD render: the image, its q-buffer and OSD map, and what it cost.
#[derive(Clone, Debug)]
pub struct OsdRender {
    /// Per pixel, the mean of its samples.
    pub image: Image,
    /// Samples rendered per pixel, row-major.
    pub qbuffer: Vec<u32>,
    /// Per pixel, whether it shows a distractor (directly or through detectable paths).
    pub osd: Vec<bool>,
    /// The on-screen distractor list, sorted by object then pixel, each record once.
    pub osdl: Vec<OsdRecord>,
    /// The passes, base pass first.
    pub passes: Vec<OsdPass>,
    /// Closest-hit and shadow rays over all passes.
    pub stats: TraceStats,
    /// Rays per component and rays dropped, over all passes.
    pub plan_stats: PlanStats,
    /// Problems that did not stop the render (a distractor never seen, the pass limit, the
    /// time budget).
    pub warnings: Vec<String>,
    /// Whether every pixel reached its q-buffer target (within the pass limit and, for
    /// [`render_osd_timed`], the time budget).
    pub complete: bool,
    /// Wall-clock seconds of the whole render.
    pub seconds: f64,
}

/// Why an OSD render cannot run.
#[derive(Debug)]
pub enum OsdError {
    /// A setting out of range.
    Options(String),
    /// No object carries the tag, or an active object is not a tagged one.
    Objects(String),
    /// A pass cannot render.
    Render(RenderError),
    /// A time budget without meaning, or too small for the base pass.
    Schedule(ScheduleError),
}

impl fmt::Display for OsdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OsdError::Options(m) | OsdError::Objects(m) => f.write_str(m),
            OsdError::Render(e) => e.fmt(f),
            OsdError::Schedule(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for OsdError {}

impl OsdOptions {
    /// Refuses qualities of 0, a distractor quality below the base, a sample count above
    /// `limit`, no passes, and viewing conditions without meaning (a radius ≤ 0 or NaN).
    pub fn validate(&self, limit: u32) -> Result<(), OsdError> {
        let fail = |m: String| Err(OsdError::Options(m));
        if self.base == 0 {
            return fail("base quality 0: every pixel needs at least one ray".into());
        }
        if self.distractor < self.base {
            return fail(format!(
                "distractor quality {} is below the base quality {}",
                self.distractor, self.base
            ));
        }
        if self.distractor > limit {
            return fail(format!(
                "distractor quality {} is above the sample limit of {limit}",
                self.distractor
            ));
        }
        if self.max_passes == 0 {
            return fail("at least one pass is needed".into());
        }
        let r = self.viewing.foveal_angle;
        if !(r.is_finite() && r > 0.0) {
            return fail(format!(
                "the OSD radius {r}: must be a positive number of degrees"
            ));
        }
        self.viewing
            .validate()
            .map_err(|e| OsdError::Options(format!("the OSD radius: {e}")))
    }

    /// Per triangle of `scene`, the index in [`Scene::groups`] of its object when that object
    /// distracts, else `u32::MAX`.
    pub fn distractor_triangles(
        &self,
        scene: &Scene,
        tags: &ObjectTags,
    ) -> Result<Vec<u32>, OsdError> {
        let tagged = tags.groups_with(&self.tag);
        if let Some(active) = &self.active {
            for name in active {
                if !tagged.contains(&name.as_str()) {
                    return Err(OsdError::Objects(format!(
                        "`{name}` is not an object tagged `{}` in scene `{}` (tagged: {})",
                        self.tag,
                        scene.name,
                        if tagged.is_empty() {
                            "none".to_string()
                        } else {
                            tagged.join(", ")
                        }
                    )));
                }
            }
        }
        let distracts = |name: &str| {
            tagged.contains(&name)
                && self
                    .active
                    .as_ref()
                    .is_none_or(|a| a.iter().any(|n| n == name))
        };
        let mut out = vec![u32::MAX; scene.triangle_count()];
        let mut any = false;
        for (i, g) in scene.groups.iter().enumerate() {
            if distracts(&g.name) {
                out[g.first..g.first + g.count].fill(i as u32);
                any |= g.count > 0;
            }
        }
        if !any && self.active.as_ref().is_none_or(|a| !a.is_empty()) {
            return Err(OsdError::Objects(format!(
                "scene `{}` has no object tagged `{}` (tags are set per object in a .toml scene file: `[objects.NAME] tags = [\"{}\"]`)",
                scene.name, self.tag, self.tag
            )));
        }
        Ok(out)
    }
}

/// The detecting components as written (`MSTR`-style letters, or `none` for camera rays only).
pub fn parse_detect(text: &str) -> Result<crex::plan::ComponentSet, String> {
    let mut set = crex::plan::ComponentSet::default();
    if text.trim() == "none" {
        return Ok(set);
    }
    for ch in text.trim().chars() {
        let c = crex::Component::from_char(ch)
            .ok_or_else(|| format!("`{ch}` is not a component (D G S T R M, or `none`)"))?;
        set.insert(c);
    }
    Ok(set)
}

/// The q-buffer's target for a mask of OSD pixels: the distractor quality on them, falling
/// linearly in visual angle to `base` at the foveal angle of `viewing`.
pub fn qbuffer_target(
    osd: &[bool],
    width: u32,
    height: u32,
    base: u32,
    distractor: u32,
    viewing: &Viewing,
) -> Vec<u32> {
    let falloff = foveal_falloff(osd, width as usize, height as usize, viewing);
    let span = f64::from(distractor - base);
    falloff
        .data
        .iter()
        .map(|&v| base + (span * f64::from(v)).round() as u32)
        .collect()
}

/// Records every hit of a detectable ray on a distractor.
struct Detector<'s> {
    object_of: &'s [u32],
    detect: ComponentSet,
    found: Vec<OsdRecord>,
}

impl HitObserver for Detector<'_> {
    #[inline]
    fn hit(&mut self, ray: &PathRay, hit: &Hit) {
        let object = self.object_of[hit.triangle as usize];
        if object != u32::MAX && ray.path.components().all(|c| self.detect.contains(c)) {
            self.found.push(OsdRecord {
                object,
                pixel: ray.pixel,
            });
        }
    }
}

/// Renders `plan` on `scene` with rays per pixel from on-screen distractors. `importance`, if
/// given, drives the plan's `{ }` masks as in [`crate::render()`]; it does not change the
/// q-buffer.
pub fn render_osd(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    tags: &ObjectTags,
    osd: &OsdOptions,
    options: &RenderOptions,
) -> Result<OsdRender, OsdError> {
    render_osd_within(scene, plan, importance, tags, osd, options, None)
}

/// [`render_osd`] within a time budget (the seed paper's §3.2.1 with the q-buffer as the
/// order of the work): the base pass, predicted by a probe of the cost model, must fit
/// twice over; then each round moves every pixel below its q-buffer target one step up
/// (one sample at a time up to 8, then a quarter of its samples), the pixels of the highest
/// target first, cut into pieces predicted to fit a share of the time left. Each piece is
/// one render call whose detectable rays may find more OSD pixels, raising their targets
/// for the next round. A pixel of a lower target never has more samples than one of a
/// higher target had when the round began, and the image is a complete estimate after
/// every piece. A render that reaches every target in time has the q-buffer and OSD
/// pixels of [`render_osd`] (both end at the least q-buffer that every detection of its
/// own samples leaves unchanged); when the time ends first, [`OsdRender::complete`] is
/// false and a warning says so. `on_piece` is called after every piece with the round, its
/// pieces so far and the seconds left (for a progress line); its time counts.
#[allow(clippy::too_many_arguments)]
pub fn render_osd_timed(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    tags: &ObjectTags,
    osd: &OsdOptions,
    options: &RenderOptions,
    budget: &TimeBudget,
    on_piece: OnPiece<'_>,
) -> Result<OsdRender, OsdError> {
    render_osd_within(
        scene,
        plan,
        importance,
        tags,
        osd,
        options,
        Some((budget, on_piece)),
    )
}

/// The time of a budgeted OSD render's pieces: the cost model's seconds per sample at each
/// pixel's `{ }` band, corrected by the ratio of measured to predicted time so far.
struct Timer<'b> {
    budget: &'b TimeBudget,
    /// The probe's model, refined by the base pass.
    model: CostModel,
    /// Per pixel, its band among the plan's `{ }` bands.
    level_of: Vec<usize>,
    /// Per band, the model's seconds per sample.
    costs: Vec<f64>,
    /// Uncorrected predictions and measured seconds of the calls so far.
    predicted: f64,
    measured: f64,
}

impl<'b> Timer<'b> {
    /// Probes the model and refuses a budget whose base pass (`base` samples of every
    /// pixel) is not predicted to fit twice over.
    fn new(
        scene: &Scene,
        plan: &ScenePlan,
        importance: Option<&ImportanceMap>,
        base: u32,
        options: &RenderOptions,
        budget: &'b TimeBudget,
    ) -> Result<Timer<'b>, OsdError> {
        budget.validate().map_err(OsdError::Schedule)?;
        let (probe, _) = CostModel::probe(scene, schedule::PROBE_SECONDS, 1, options)
            .map_err(OsdError::Render)?;
        let bands = plan.bands();
        let (w, h) = options.image_size(scene);
        let level_of = match importance {
            Some(map) => map
                .values()
                .iter()
                .map(|&v| crate::aov::band_of(&bands, v))
                .collect(),
            None => vec![crate::aov::band_of(&bands, 1.0); w as usize * h as usize],
        };
        let mut timer = Timer {
            budget,
            model: probe,
            level_of,
            costs: Vec::new(),
            predicted: 0.0,
            measured: 0.0,
        };
        timer.set_costs(scene, plan, options);
        let base_seconds = timer.every_pixel(base) + schedule::CALL_SECONDS;
        if base_seconds * schedule::BASE_SAFETY > budget.left() {
            return Err(OsdError::Schedule(ScheduleError::TooSmall {
                budget: budget.seconds,
                smallest: budget.start.elapsed().as_secs_f64()
                    + base_seconds * schedule::BASE_SAFETY
                    + budget.reserve,
            }));
        }
        Ok(timer)
    }

    /// The model refined by the base pass (`base` samples of every pixel, its batches'
    /// `times` in `wall` seconds), which also starts the correction.
    fn refine(
        &mut self,
        scene: &Scene,
        plan: &ScenePlan,
        options: &RenderOptions,
        times: &RayTimes,
        wall: f64,
        base: u32,
    ) {
        self.model = self.model.refined(times, wall);
        self.set_costs(scene, plan, options);
        self.record(self.every_pixel(base), wall);
    }

    /// The model's seconds of `samples` samples of every pixel, uncorrected.
    fn every_pixel(&self, samples: u32) -> f64 {
        f64::from(samples) * self.level_of.iter().map(|&l| self.costs[l]).sum::<f64>()
    }

    fn set_costs(&mut self, scene: &Scene, plan: &ScenePlan, options: &RenderOptions) {
        let depth = dry_run_depth(scene, options);
        self.costs = plan
            .bands()
            .iter()
            .map(|b| {
                self.model
                    .per_sample(plan.plan(), plan.graph(), depth, b.upper)
                    .unwrap_or(0.0)
            })
            .collect();
    }

    /// The model's seconds of `(pixel, samples)` steps, uncorrected.
    fn raw(&self, steps: &[(u32, u32)]) -> f64 {
        steps
            .iter()
            .map(|&(p, k)| f64::from(k) * self.costs[self.level_of[p as usize]])
            .sum()
    }

    fn correction(&self) -> f64 {
        if self.predicted > 0.0 && self.measured > 0.0 {
            self.measured / self.predicted
        } else {
            1.0
        }
    }

    fn record(&mut self, raw: f64, measured: f64) {
        self.predicted += raw;
        self.measured += measured;
    }
}

fn limit_warning(max_passes: u32) -> String {
    format!("the q-buffer still changed after {max_passes} passes; stopped there")
}

fn render_osd_within(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    tags: &ObjectTags,
    osd: &OsdOptions,
    options: &RenderOptions,
    budget: Option<(&TimeBudget, OnPiece<'_>)>,
) -> Result<OsdRender, OsdError> {
    let start = Instant::now();
    osd.validate(crate::bench::levels::MAX_SPP)?;
    let object_of = osd.distractor_triangles(scene, tags)?;
    let (w, h) = options.image_size(scene);
    let n = w as usize * h as usize;
    if let Some(map) = importance {
        if (map.width(), map.height()) != (w, h) {
            return Err(OsdError::Render(RenderError::ImportanceSize {
                map: (map.width(), map.height()),
                image: (w, h),
            }));
        }
    }
    let options = &RenderOptions {
        progress: None,
        ..options.clone()
    };
    let (mut timer, mut on_piece) = match budget {
        Some((b, on_piece)) => (
            Some(Timer::new(scene, plan, importance, osd.base, options, b)?),
            Some(on_piece),
        ),
        None => (None, None),
    };
    let samples = 0..osd.distractor;
    let mut acc = Accumulation::new(w, h);
    let mut q = vec![0u32; n];
    let mut target = vec![osd.base; n];
    let mut mask = vec![false; n];
    let mut osdl: Vec<OsdRecord> = Vec::new();
    let mut passes: Vec<OsdPass> = Vec::new();
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    let mut warnings = Vec::new();
    let mut complete = true;
    // One render call of `ranges` with detection: the image, the q-buffer and the OSD
    // pixels take its samples; returns the OSD pixels it found first and its pass.
    let mut call = |ranges: Vec<Range<u32>>,
                    q: &mut [u32],
                    acc: &mut Accumulation,
                    mask: &mut [bool],
                    osdl: &mut Vec<OsdRecord>|
     -> Result<(u64, RayTimes, f64), OsdError> {
        let budget = SampleBudget::Ranges(ranges);
        let pass = render_pass(
            scene,
            plan,
            importance,
            &budget,
            samples.clone(),
            options,
            &|| Detector {
                object_of: &object_of,
                detect: osd.detect,
                found: Vec::new(),
            },
        )
        .map_err(OsdError::Render)?;
        acc.add(&pass, &budget, &samples);
        stats.add(pass.stats);
        plan_stats.add(&pass.plan_stats);
        let SampleBudget::Ranges(ranges) = budget else {
            unreachable!("built as ranges")
        };
        for (have, r) in q.iter_mut().zip(&ranges) {
            if !r.is_empty() {
                *have = r.end;
            }
        }
        let mut found = 0;
        for d in &pass.observers {
            for r in &d.found {
                if !mask[r.pixel as usize] {
                    mask[r.pixel as usize] = true;
                    found += 1;
                }
            }
            osdl.extend_from_slice(&d.found);
        }
        osdl.sort_unstable();
        osdl.dedup();
        Ok((found, pass.times, pass.seconds))
    };
    let mut raises = 0u32;
    'passes: loop {
        let wanting: Vec<u32> = (0..n as u32)
            .filter(|&p| q[p as usize] < target[p as usize])
            .collect();
        if wanting.is_empty() {
            break;
        }
        if timer.is_none() && passes.len() as u32 == osd.max_passes {
            warnings.push(limit_warning(osd.max_passes));
            complete = false;
            break;
        }
        let base = passes.is_empty();
        let pass = match timer.as_mut().filter(|_| !base) {
            None => {
                // Every pixel's missing samples in one call: each pass unbudgeted, the base pass
                // under a budget (which refines the model on the render's own rays).
                let ranges: Vec<Range<u32>> = q
                    .iter()
                    .zip(&target)
                    .map(|(&have, &want)| have..want.max(have))
                    .collect();
                let pass_samples: u64 = ranges.iter().map(|r| u64::from(r.end - r.start)).sum();
                let (found, times, seconds) = call(ranges, &mut q, &mut acc, &mut mask, &mut osdl)?;
                if let Some(timer) = timer.as_mut() {
                    timer.refine(scene, plan, options, &times, seconds, osd.base);
                }
                OsdPass {
                    pixels: wanting.len() as u64,
                    samples: pass_samples,
                    found,
                }
            }
            Some(timer) => {
                // A round: every pixel below its target one step up, the highest targets first.
                let mut order = wanting;
                order.sort_by(|&a, &b| target[b as usize].cmp(&target[a as usize]).then(a.cmp(&b)));
                let steps: Vec<(u32, u32)> = order
                    .iter()
                    .map(|&p| (p, schedule::more_samples(q[p as usize], target[p as usize])))
                    .collect();
                let mut round = OsdPass::default();
                let mut round_pieces = 0;
                let mut at = 0;
                while at < steps.len() {
                    let left = timer.budget.left() - schedule::CALL_SECONDS;
                    let share = (left * schedule::PIECE_SHARE).max(0.0);
                    let correction = timer.correction();
                    let mut end = at;
                    let mut predicted = 0.0;
                    while end < steps.len() {
                        let c = timer.raw(&steps[end..end + 1]) * correction;
                        if predicted + c > share && end > at {
                            break;
                        }
                        predicted += c;
                        end += 1;
                    }
                    if (predicted + schedule::CALL_SECONDS) * schedule::SAFETY > left.max(0.0) {
                        complete = false;
                        warnings.push(
                            "the time budget ended before every pixel reached its q-buffer target"
                                .into(),
                        );
                        if round.pixels > 0 {
                            passes.push(round);
                        }
                        break 'passes;
                    }
                    let piece = &steps[at..end];
                    let mut ranges = vec![0..0; n];
                    for &(p, k) in piece {
                        let have = q[p as usize];
                        ranges[p as usize] = have..have + k;
                    }
                    let (found, _, seconds) = call(ranges, &mut q, &mut acc, &mut mask, &mut osdl)?;
                    timer.record(timer.raw(piece), seconds);
                    round.pixels += piece.len() as u64;
                    round.samples += piece.iter().map(|&(_, k)| u64::from(k)).sum::<u64>();
                    round.found += found;
                    round_pieces += 1;
                    at = end;
                    if let Some(f) = on_piece.as_mut() {
                        f(passes.len(), round_pieces, timer.budget.left());
                    }
                }
                round
            }
        };
        let found = pass.found;
        passes.push(pass);
        if found == 0 {
            continue;
        }
        // The targets rise to the rule's for the OSD pixels found so far. Unbudgeted, pass
        // `k` renders the targets of raise `k − 1`, so at most `max_passes − 1` raises are
        // rendered; a budgeted render, whose rounds are smaller than passes, makes at most
        // those raises and then finishes what they asked for.
        if timer.is_some() && raises + 1 >= osd.max_passes {
            if complete {
                warnings.push(limit_warning(osd.max_passes));
            }
            complete = false;
            continue;
        }
        raises += 1;
        let raised = qbuffer_target(&mask, w, h, osd.base, osd.distractor, &osd.viewing);
        for (t, r) in target.iter_mut().zip(raised) {
            *t = (*t).max(r);
        }
    }
    let seen: std::collections::BTreeSet<u32> = osdl.iter().map(|r| r.object).collect();
    let mut unseen: Vec<&str> = Vec::new();
    for (i, g) in scene.groups.iter().enumerate() {
        let distracts = object_of[g.first..g.first + g.count]
            .first()
            .is_some_and(|&o| o == i as u32);
        if distracts && !seen.contains(&(i as u32)) && !unseen.contains(&g.name.as_str()) {
            unseen.push(&g.name);
        }
    }
    for name in unseen {
        warnings.push(format!(
            "distractor `{name}` is not on screen: its pixels stay at the base quality"
        ));
    }
    Ok(OsdRender {
        image: acc.image(),
        qbuffer: acc.counts().to_vec(),
        osd: mask,
        osdl,
        passes,
        stats,
        plan_stats,
        warnings,
        complete,
        seconds: start.elapsed().as_secs_f64(),
    })
}

impl OsdRender {
    /// Per pixel, the distractor it shows (the first object of its records, as an index into
    /// the returned names), and the names of the objects on screen, in object order.
    pub fn distractor_map(&self, scene: &Scene) -> (Vec<Option<u32>>, Vec<String>) {
        let mut names: Vec<String> = Vec::new();
        let mut dense: std::collections::BTreeMap<u32, u32> = Default::default();
        for r in &self.osdl {
            if let std::collections::btree_map::Entry::Vacant(slot) = dense.entry(r.object) {
                let name = &scene.groups[r.object as usize].name;
                let index = match names.iter().position(|n| n == name) {
                    Some(i) => i,
                    None => {
                        names.push(name.clone());
                        names.len() - 1
                    }
                };
                slot.insert(index as u32);
            }
        }
        let mut map = vec![None; self.osd.len()];
        for r in &self.osdl {
            let slot = &mut map[r.pixel as usize];
            let d = dense[&r.object];
            if slot.is_none_or(|s| d < s) {
                *slot = Some(d);
            }
        }
        (map, names)
    }
}
