//! Time-constrained selective rendering (the seed paper's §3.2.1, after Debattista et al.):
//! a render given a wall-clock budget, whose work is ordered by importance and handed out
//! in pieces small enough to stop on time.
//!
//! Every pixel climbs a ladder of states, each a complete estimate: a sample count and a
//! *level*, the band of the plan's `{ }` thresholds its masks see (so a pixel at level `ℓ`
//! receives exactly the `{ }` items of band `ℓ`, and never more than its own band admits).
//!
//! ```text
//! rays        (own band, 1) → (own band, 2) → … → (own band, q)     q = 1 + round(I·(max−1))
//! components  (0, 1) → (0, r) → (1, r) → … → (band, r)             r fixed (default 4)
//! combined    promoted: (top, 1) → … → (top, q); others as `components` at f = min(4, q),
//!             then → … → (band, q)
//! ```
//!
//! The combined policy promotes pixels, most important first: a promoted pixel climbs the
//! rays ladder at the top band (every `{ }` item of the plan), the others the component
//! ladder. Before the base pass it promotes every pixel if the probe predicts that the rays
//! policy's whole work fits, else none; after it, on the refined model, more of the most
//! important pixels while their work and everyone else's climb are predicted to fit a
//! share of the time left (they jump from band 0 to the top band). Promoted pixels' samples
//! beyond `f` wait until every other pixel has climbed. Its work is thus a superset of each
//! pure policy's, chosen by the time it has.
//!
//! A step that adds samples renders only the new sample indices and adds them; a step that
//! raises the level renders the pixel's samples again at the new level and replaces them
//! (a level's paths contain the level below's, so the estimate is always of one level).
//! The first step of every ladder is the *base pass*, over the whole image: it calibrates
//! the cost model ([`crate::cost`]) on the render itself and weighs each pixel by the rays
//! it traced. Round `k` then moves every pixel whose ladder is longer than `k` one step up,
//! the most important pixels first, so at any stop a pixel of lower importance has never
//! received more than one of higher importance. A round is cut into pieces (prefixes of its
//! importance order) whose predicted time fits a share of the time left; each piece is one
//! render call, so the image between pieces is always a complete estimate (no half-finished
//! tile). The rounds stop when the next piece, shrunk to the time left, would be empty.
//!
//! The cost of a piece is predicted per pixel: its samples × the model's seconds per sample
//! at its level × the pixel's weight from the base pass, times a correction per level
//! measured on the pieces already rendered at that level.

use std::fmt;
use std::time::Instant;

use crex::plan::Band;

use crate::backend::PlanStats;
use crate::cost::{CostModel, dry_run_depth};
use crate::film::Image;
use crate::importance::ImportanceMap;
use crate::rays::{Mapping, RaysPerPixel};
use crate::render::{
    Pass, PixelHits, RenderError, RenderOptions, SampleBudget, render_pass, sample_costs,
};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;
use crate::wavefront::TraceStats;

/// The default largest rays per pixel of the rays and combined policies (the paper's 16).
pub const DEFAULT_MAX_RPP: u32 = 16;
/// The default fixed rays per pixel of the components policy (the paper's 4).
pub const DEFAULT_COMPONENT_RPP: u32 = 4;
/// The shortest probe render (it measures the branching before the base pass; the base
/// pass then recalibrates every kind of ray it traces).
pub(crate) const PROBE_SECONDS: f64 = 0.01;
/// A piece's predicted time is at most this share of the time left: the last pieces get
/// smaller as the deadline nears, so a misprediction costs a share of a short piece.
pub(crate) const PIECE_SHARE: f64 = 0.25;
/// A piece is rendered only if its prediction times this factor fits the time left.
pub(crate) const SAFETY: f64 = 1.25;
/// The base pass is one render call over the whole image that cannot be cut short, and its
/// prediction rests on the probe alone: it is started only if twice its prediction fits.
pub(crate) const BASE_SAFETY: f64 = 2.0;
/// The combined policy promotes every pixel before the base pass if the rays policy's
/// whole work is predicted (by the probe alone) to fit this share of the time left.
const PROMOTE_EARLY: f64 = 1.0;
/// After the base pass it promotes more while the work left is predicted (by the refined
/// model) to fit this share of the time left (the rest covers the pieces' margins and
/// the model's error).
const PROMOTE_SHARE: f64 = 0.5;
/// Seconds a render call costs beyond its rays (its thread pool, its films).
pub(crate) const CALL_SECONDS: f64 = 0.002;

/// How the work is ordered: what the steps of a pixel's ladder add.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Policy {
    /// More rays for the more important pixels, up to `max` (`by_importance: false`: up
    /// to `max` everywhere, a uniform progressive render).
    Rays {
        /// Rays of a pixel of importance 1.
        max: u32,
        /// Whether the pixel's importance caps its rays (else every pixel may reach `max`).
        by_importance: bool,
    },
    /// The next `{ }` band for the pixels whose band admits it, at a fixed rays per pixel.
    Components {
        /// Rays of every pixel.
        rpp: u32,
    },
    /// The rays ladder at the top band for the most important pixels the predicted time
    /// holds, the component ladder at up to 4 rays per pixel (then more rays, up to `max`)
    /// for the others.
    Combined {
        /// Rays of a pixel of importance 1.
        max: u32,
    },
}

impl Policy {
    /// `rays`, `components` or `combined`, with the rays of the policy (`max`, or `rpp`
    /// for the component policy; the defaults when `None`), checked against `limit`.
    pub fn parse(name: &str, rays: Option<u32>, limit: u32) -> Result<Policy, ScheduleError> {
        let n = |default: u32| {
            let n = rays.unwrap_or(default);
            if n == 0 || n > limit {
                Err(ScheduleError::Usage(format!(
                    "rays per pixel {n}: must be 1 to {limit}"
                )))
            } else {
                Ok(n)
            }
        };
        match name.trim() {
            "rays" => Ok(Policy::Rays {
                max: n(DEFAULT_MAX_RPP)?,
                by_importance: true,
            }),
            "components" => Ok(Policy::Components {
                rpp: n(DEFAULT_COMPONENT_RPP)?,
            }),
            "combined" => Ok(Policy::Combined {
                max: n(DEFAULT_MAX_RPP)?,
            }),
            other => Err(ScheduleError::Usage(format!(
                "policy `{other}`: the policies are `rays`, `components` and `combined`"
            ))),
        }
    }

    /// The policy's name.
    pub fn name(self) -> &'static str {
        match self {
            Policy::Rays { .. } => "rays",
            Policy::Components { .. } => "components",
            Policy::Combined { .. } => "combined",
        }
    }

    /// Whether the policy raises levels, i.e. needs a plan with a `{ }` group.
    fn has_levels(self) -> bool {
        !matches!(self, Policy::Rays { .. })
    }
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Policy::Rays {
                max,
                by_importance: true,
            } => write!(f, "rays (1 to {max} rays per pixel by importance)"),
            Policy::Rays { max, .. } => write!(f, "uniform (up to {max} rays per pixel)"),
            Policy::Components { rpp } => write!(f, "components ({rpp} rays per pixel)"),
            Policy::Combined { max } => write!(
                f,
                "combined (the most important pixels the time holds at every band's items and 1 to {max} rays per pixel, the others the bands at up to {DEFAULT_COMPONENT_RPP} rays, then more rays)"
            ),
        }
    }
}

/// Why a time-constrained render cannot run.
#[derive(Debug)]
pub enum ScheduleError {
    /// A budget or policy that has no meaning, before anything is rendered.
    Usage(String),
    /// The budget cannot hold even the base pass: nothing was rendered beyond the probe.
    TooSmall {
        /// The budget asked for.
        budget: f64,
        /// The smallest budget that holds the probe, the base pass and the reserve.
        smallest: f64,
    },
    /// The render refused its inputs.
    Render(RenderError),
    /// The callback after a round failed (writing a progressive image).
    Round(String),
}

impl fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScheduleError::Usage(m) | ScheduleError::Round(m) => f.write_str(m),
            ScheduleError::TooSmall { budget, smallest } => write!(
                f,
                "a budget of {budget} s cannot hold one base pass: the smallest for this scene, crex and size is {smallest:.3} s (what has been spent, the predicted base pass and the output)"
            ),
            ScheduleError::Render(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ScheduleError {}

impl From<RenderError> for ScheduleError {
    fn from(e: RenderError) -> ScheduleError {
        ScheduleError::Render(e)
    }
}

/// A time budget: the instant it started and its seconds.
#[derive(Clone, Copy, Debug)]
pub struct TimeBudget {
    /// When the user started waiting (everything since counts).
    pub start: Instant,
    /// Wall-clock seconds from `start`.
    pub seconds: f64,
    /// Seconds kept for what follows the render (writing the outputs).
    pub reserve: f64,
}

impl TimeBudget {
    /// Refuses a budget that is not a positive finite number of seconds, or whose reserve
    /// is not smaller than it.
    pub fn validate(&self) -> Result<(), ScheduleError> {
        if !(self.seconds.is_finite() && self.seconds > 0.0) {
            return Err(ScheduleError::Usage(format!(
                "time budget {}: must be a number of seconds above 0",
                self.seconds
            )));
        }
        Ok(())
    }

    /// Seconds left for rendering (the reserve kept back).
    pub fn left(&self) -> f64 {
        self.seconds - self.reserve - self.start.elapsed().as_secs_f64()
    }
}

/// What happened in one round.
#[derive(Clone, Debug, PartialEq)]
pub struct Round {
    /// 0 for the base pass.
    pub index: usize,
    /// Pixels moved one step up.
    pub advanced: u64,
    /// Pixels that had a step to take this round.
    pub wanted: u64,
    /// Render calls of the round.
    pub pieces: usize,
    /// Predicted seconds of its pieces.
    pub predicted: f64,
    /// Measured seconds of its pieces.
    pub measured: f64,
    /// Seconds of the budget left after the round (the reserve kept back).
    pub left: f64,
}

/// Called after each piece with the round, its pieces so far and the seconds left (for a
/// progress line).
pub type OnPiece<'a> = &'a mut dyn FnMut(usize, usize, f64);
/// Called after each round with the round and the image so far.
pub type OnRound<'a> = &'a mut dyn FnMut(&Round, &Image) -> Result<(), String>;

/// A time-constrained render and what it did.
#[derive(Clone, Debug)]
pub struct Scheduled {
    /// The estimate of what was rendered: every pixel's mean over its samples at its level.
    pub image: Image,
    /// Samples per pixel reached, row-major.
    pub counts: Vec<u32>,
    /// Level (band index of the plan's `{ }` thresholds) each pixel's masks saw.
    pub levels: Vec<usize>,
    /// The importance the masks saw per pixel (for the components AOV): a representative
    /// of its level's band for the level policies, its own importance for rays.
    pub seen: ImportanceMap,
    /// The bands of the plan.
    pub bands: Vec<Band>,
    /// The rounds, base pass first.
    pub rounds: Vec<Round>,
    /// Whether every pixel reached the top of its ladder.
    pub complete: bool,
    /// The model after calibration on the base pass.
    pub model: CostModel,
    /// Seconds of the branching probe.
    pub probe_seconds: f64,
    /// Rays traced, over every call.
    pub stats: TraceStats,
    /// Rays per component, over every call (the samples a raised level replaced included).
    pub plan_stats: PlanStats,
    /// Wall-clock seconds from the probe to the last piece.
    pub seconds: f64,
}

/// One pixel's state and its ladder: samples up to `fill` at its level, then its level up
/// to `top_level` (at `fill` samples), then samples up to `top_count`.
#[derive(Clone, Copy, Debug)]
struct Ladder {
    level: usize,
    count: u32,
    fill: u32,
    top_level: usize,
    top_count: u32,
    /// Whether a raise goes straight to `top_level` (a pixel promoted after the base pass).
    jump: bool,
    /// Samples from which the pixel's steps wait while another pixel is still climbing
    /// (the combined policy's promoted pixels; `u32::MAX` for every other).
    hold: u32,
}

/// A step of one pixel: render `samples` at `level`, replacing (a new level) or adding.
#[derive(Clone, Debug)]
struct Step {
    pixel: u32,
    level: usize,
    samples: std::ops::Range<u32>,
    replace: bool,
}

impl Ladder {
    /// The next step, if the pixel has one.
    fn next(&self, pixel: u32) -> Option<Step> {
        let add = |samples: std::ops::Range<u32>| Step {
            pixel,
            level: self.level,
            samples,
            replace: false,
        };
        if self.count < self.fill {
            return Some(add(self.count..self.fill));
        }
        if self.level < self.top_level {
            return Some(Step {
                pixel,
                level: if self.jump {
                    self.top_level
                } else {
                    self.level + 1
                },
                samples: 0..self.count,
                replace: true,
            });
        }
        (self.count < self.top_count)
            .then(|| add(self.count..self.count + more_samples(self.count, self.top_count)))
    }

    /// Whether the pixel still climbs to its level (fills its samples or raises its level).
    fn climbing(&self) -> bool {
        self.hold == u32::MAX && (self.count < self.fill || self.level < self.top_level)
    }

    /// The combined policy's promotion after the base pass: from its state (its level and
    /// samples as they are), straight to the top band, then samples up to `top_count`.
    fn promote(&mut self, top: usize, hold: u32) {
        self.fill = self.count;
        self.top_level = top;
        self.jump = true;
        self.hold = hold;
    }

    fn take(&mut self, step: &Step) {
        self.level = step.level;
        self.count = if step.replace {
            step.samples.end
        } else {
            self.count + step.samples.len() as u32
        };
    }
}

/// The samples a pixel with `count` of them gets in its next step towards `top` (0 at the
/// top): one at a time up to 8, then a quarter of those so far (at most 64), so the rounds
/// stay few at high counts and every round stays a complete estimate.
pub(crate) fn more_samples(count: u32, top: u32) -> u32 {
    (count / 4).clamp(1, 64).min(top.saturating_sub(count))
}

/// An importance value the masks compare into `band` (its upper end, or the nearest `f32`
/// inside the band).
fn representative(band: Band) -> f32 {
    let mut v = band.upper.to_f64() as f32;
    for _ in 0..4 {
        if band.contains_f32(v) {
            return v;
        }
        v = if band.upper.below_f32(v) {
            v.next_down()
        } else {
            v.next_up()
        };
    }
    v
}

/// Renders `plan` on `scene` within `budget` under `policy`. `importance` orders the work
/// and sets each pixel's band and rays (without it every pixel has importance 1).
/// `on_piece` and `on_round` are called as the render goes; their time counts.
#[allow(clippy::too_many_arguments)]
pub fn render_scheduled(
    scene: &Scene,
    plan: &ScenePlan,
    importance: Option<&ImportanceMap>,
    policy: Policy,
    budget: &TimeBudget,
    options: &RenderOptions,
    on_piece: OnPiece<'_>,
    on_round: OnRound<'_>,
) -> Result<Scheduled, ScheduleError> {
    budget.validate()?;
    if policy.has_levels() && !plan.is_selective() {
        return Err(ScheduleError::Usage(format!(
            "the {} policy raises the `{{ }}` bands of the crex, and `{}` has no `{{ }}` group",
            policy.name(),
            plan.checked().canonical()
        )));
    }
    let start = Instant::now();
    let options = RenderOptions {
        progress: None,
        ..options.clone()
    };
    let (w, h) = options.image_size(scene);
    let n = w as usize * h as usize;
    let values: Vec<f32> = match importance {
        Some(map) => map.values().to_vec(),
        None => vec![1.0; n],
    };
    if values.len() != n {
        return Err(RenderError::ImportanceSize {
            map: importance.map_or((w, h), |m| (m.width(), m.height())),
            image: (w, h),
        }
        .into());
    }
    let bands = plan.bands();
    let reps: Vec<f32> = bands.iter().map(|&b| representative(b)).collect();
    let own: Vec<usize> = values
        .iter()
        .map(|&v| crate::aov::band_of(&bands, v))
        .collect();
    let cap = |i: f32, max: u32| {
        RaysPerPixel {
            min: 1,
            max,
            mapping: Mapping::Linear,
        }
        .count(i)
    };
    // One sample of every pixel: the cheapest complete estimate, as the base pass cannot
    // be cut short.
    let base = 1;
    // The order of the work: importance descending, then row-major.
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by(|&a, &b| {
        values[b as usize]
            .total_cmp(&values[a as usize])
            .then(a.cmp(&b))
    });

    // The probe: the branching of every component and a first model of ray times.
    let depth = dry_run_depth(scene, &options);
    let (probe, probe_seconds) = CostModel::probe(scene, PROBE_SECONDS, 1, &options)?;
    let level_cost = |model: &CostModel, level: usize| -> f64 {
        model
            .per_sample(plan.plan(), plan.graph(), depth, bands[level].upper)
            .unwrap_or(0.0)
    };
    let q_of = |p: usize| match policy {
        Policy::Combined { max } => cap(values[p], max),
        _ => 1,
    };
    // The combined policy's first promotion, on the probe's model, is of every pixel or
    // none: the probe alone does not know the time well enough to choose some, and a base
    // pass at the top band for some pixels is a cost the render cannot cut short. The
    // pixels promoted here render their base pass at the top band.
    let promoted = match policy {
        Policy::Combined { .. } => {
            let c: Vec<f64> = (0..bands.len()).map(|l| level_cost(&probe, l)).collect();
            let top = c.len() - 1;
            let all = promote(
                &order,
                0,
                |p| {
                    f64::from(q_of(p).min(DEFAULT_COMPONENT_RPP)) * c[..=own[p]].iter().sum::<f64>()
                },
                |p| f64::from(q_of(p)) * c[top],
                budget.left() * PROMOTE_EARLY,
            );
            if all == n { n } else { 0 }
        }
        _ => 0,
    };
    let top = bands.len() - 1;
    let mut is_promoted = vec![false; n];
    for &p in &order[..promoted] {
        is_promoted[p as usize] = true;
    }
    let mut ladders: Vec<Ladder> = values
        .iter()
        .zip(&own)
        .zip(&is_promoted)
        .map(|((&i, &b), &promoted)| {
            let (fill, top_count) = match policy {
                Policy::Rays { max, by_importance } => {
                    (1, if by_importance { cap(i, max) } else { max })
                }
                Policy::Components { rpp } => (rpp, rpp),
                Policy::Combined { max } if promoted => (1, cap(i, max)),
                Policy::Combined { max } => {
                    let q = cap(i, max);
                    (q.min(DEFAULT_COMPONENT_RPP), q)
                }
            };
            let level = if promoted {
                top
            } else if policy.has_levels() {
                0
            } else {
                b
            };
            Ladder {
                level,
                count: 0,
                fill,
                top_level: if promoted { top } else { b },
                top_count,
                jump: false,
                hold: if promoted {
                    top_count.min(DEFAULT_COMPONENT_RPP)
                } else {
                    u32::MAX
                },
            }
        })
        .collect();
    let predicted_base: f64 = {
        let mut per_level = vec![0u64; bands.len()];
        for l in &ladders {
            per_level[l.level] += u64::from(base);
        }
        per_level
            .iter()
            .enumerate()
            .map(|(l, &s)| s as f64 * level_cost(&probe, l))
            .sum::<f64>()
            + CALL_SECONDS
    };
    if predicted_base * BASE_SAFETY > budget.left() {
        return Err(ScheduleError::TooSmall {
            budget: budget.seconds,
            smallest: budget.start.elapsed().as_secs_f64()
                + predicted_base * BASE_SAFETY
                + budget.reserve,
        });
    }

    let mut state = Estimate::new(w, h);
    let mut stats = TraceStats::default();
    let mut plan_stats = PlanStats::default();
    let mut rounds = Vec::new();

    // The base pass: the first step of every ladder, over the whole image, one call.
    let seen_base: Vec<f32> = (0..n)
        .map(|p| {
            if policy.has_levels() {
                reps[ladders[p].level]
            } else {
                values[p]
            }
        })
        .collect();
    let seen_map = ImportanceMap::new(w, h, seen_base)
        .map_err(|e| ScheduleError::Usage(format!("importance: {e}")))?;
    let base_budget = SampleBudget::Uniform(base);
    let pass = render_pass(
        scene,
        plan,
        Some(&seen_map),
        &base_budget,
        0..base,
        &options,
        &PixelHits::default,
    )?;
    let weights = sample_costs(&pass, w, h);
    state.apply(&pass, &|_| Some((0..base, true)), w);
    for l in ladders.iter_mut() {
        l.count = base;
    }
    stats.add(pass.stats);
    plan_stats.add(&pass.plan_stats);
    let model = probe.refined(&pass.times, pass.seconds);
    let costs: Vec<f64> = (0..bands.len()).map(|l| level_cost(&model, l)).collect();
    // The base pass as the refined model predicts it, per level: the corrections start
    // from what the model misses on the render's own rays.
    let mut timing = Corrections::new(bands.len());
    let mut by_level = vec![0.0; bands.len()];
    for (l, wt) in ladders.iter().zip(&weights) {
        by_level[l.level] += f64::from(base) * costs[l.level] * wt;
    }
    let raw: f64 = by_level.iter().sum();
    for (l, &p) in by_level.iter().enumerate() {
        if p > 0.0 && raw > 0.0 {
            timing.record(l, p, pass.seconds * p / raw);
        }
    }
    // The combined policy's second promotion, on the model refined by the base pass, each
    // pixel's weight and the time actually left: more of the most important pixels jump
    // from band 0 to the top band (their base sample at band 0 replaced).
    if let Policy::Combined { .. } = policy {
        let c: Vec<f64> = (0..bands.len())
            .map(|l| costs[l] * timing.factor(l))
            .collect();
        let top = c.len() - 1;
        let more = promote(
            &order,
            promoted,
            |p| {
                let f = f64::from(q_of(p).min(DEFAULT_COMPONENT_RPP));
                weights[p] * ((f - 1.0) * c[0] + f * c[1..=own[p]].iter().sum::<f64>())
            },
            |p| {
                let rest = if is_promoted[p] { q_of(p) - 1 } else { q_of(p) };
                weights[p] * f64::from(rest) * c[top]
            },
            (budget.left() - CALL_SECONDS) * PROMOTE_SHARE,
        );
        for &p in &order[promoted..more] {
            let p = p as usize;
            ladders[p].promote(top, q_of(p).min(DEFAULT_COMPONENT_RPP));
        }
    }
    let predicted_base_own = (predicted_base - CALL_SECONDS).max(0.0);
    let first = Round {
        index: 0,
        advanced: n as u64,
        wanted: n as u64,
        pieces: 1,
        predicted: predicted_base_own,
        measured: pass.seconds,
        left: budget.left(),
    };
    on_round(&first, &state.image()).map_err(ScheduleError::Round)?;
    rounds.push(first);

    let mut complete = false;
    let mut out_of_time = false;
    let mut index = 1;
    while !out_of_time {
        // Promoted pixels beyond their first samples wait until every other pixel has
        // climbed to its band: the component ladder's work comes before the extra rays.
        let climbing = ladders.iter().any(Ladder::climbing);
        let steps: Vec<Step> = order
            .iter()
            .filter(|&&p| !(climbing && ladders[p as usize].count >= ladders[p as usize].hold))
            .filter_map(|&p| ladders[p as usize].next(p))
            .collect();
        if steps.is_empty() {
            complete = true;
            break;
        }
        let raw_cost = |s: &Step| {
            f64::from(s.samples.len() as u32) * costs[s.level] * weights[s.pixel as usize]
        };
        let mut round = Round {
            index,
            advanced: 0,
            wanted: steps.len() as u64,
            pieces: 0,
            predicted: 0.0,
            measured: 0.0,
            left: 0.0,
        };
        let mut at = 0;
        while at < steps.len() {
            let left = budget.left() - CALL_SECONDS;
            let target = (left * PIECE_SHARE).max(0.0);
            let mut end = at;
            let mut predicted = 0.0;
            while end < steps.len() {
                let c = raw_cost(&steps[end]) * timing.factor(steps[end].level);
                if predicted + c > target && end > at {
                    break;
                }
                predicted += c;
                end += 1;
            }
            // The first step alone may exceed the share; it still has to fit the time left.
            if (predicted + CALL_SECONDS) * SAFETY > left.max(0.0) {
                out_of_time = true;
                break;
            }
            let piece = &steps[at..end];
            let mut ranges = vec![0..0; n];
            let mut seen = vec![0.0f32; n];
            for s in piece {
                ranges[s.pixel as usize] = s.samples.clone();
                seen[s.pixel as usize] = if policy.has_levels() {
                    reps[s.level]
                } else {
                    values[s.pixel as usize]
                };
            }
            let hi = piece.iter().map(|s| s.samples.end).max().unwrap_or(0);
            let lo = piece.iter().map(|s| s.samples.start).min().unwrap_or(0);
            let seen_map = ImportanceMap::new(w, h, seen)
                .map_err(|e| ScheduleError::Usage(format!("importance: {e}")))?;
            let piece_budget = SampleBudget::Ranges(ranges);
            let pass = render_pass(
                scene,
                plan,
                Some(&seen_map),
                &piece_budget,
                lo..hi,
                &options,
                &|| crate::wavefront::Unobserved,
            )?;
            let mut replace = vec![None; n];
            for s in piece {
                replace[s.pixel as usize] = Some((s.samples.clone(), s.replace));
            }
            state.apply(&pass, &|p| replace[p as usize].clone(), w);
            for s in piece {
                ladders[s.pixel as usize].take(s);
            }
            stats.add(pass.stats);
            plan_stats.add(&pass.plan_stats);
            // One correction per level of the piece, split by the piece's predicted shares.
            let mut by_level = vec![0.0; bands.len()];
            for s in piece {
                by_level[s.level] += raw_cost(s);
            }
            let raw: f64 = by_level.iter().sum();
            for (l, &p) in by_level.iter().enumerate() {
                if p > 0.0 && raw > 0.0 {
                    timing.record(l, p, pass.seconds * p / raw);
                }
            }
            round.advanced += piece.len() as u64;
            round.pieces += 1;
            round.predicted += predicted;
            round.measured += pass.seconds;
            at = end;
            on_piece(index, round.pieces, budget.left());
        }
        if round.pieces == 0 {
            break;
        }
        round.left = budget.left();
        on_round(&round, &state.image()).map_err(ScheduleError::Round)?;
        rounds.push(round);
        index += 1;
    }
    let levels: Vec<usize> = ladders.iter().map(|l| l.level).collect();
    let seen: Vec<f32> = (0..n)
        .map(|p| {
            if policy.has_levels() {
                reps[levels[p]]
            } else {
                values[p]
            }
        })
        .collect();
    Ok(Scheduled {
        image: state.image(),
        counts: ladders.iter().map(|l| l.count).collect(),
        levels,
        seen: ImportanceMap::new(w, h, seen)
            .map_err(|e| ScheduleError::Usage(format!("importance: {e}")))?,
        bands,
        rounds,
        complete,
        model,
        probe_seconds,
        stats,
        plan_stats,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The combined policy's promotion: how many of the most important pixels (a prefix of
/// `order`, at least `from`, the pixels promoted already) climb the rays ladder at the top
/// band, with every `{ }` item of the plan, instead of the component ladder of their own
/// band. Pixels are promoted in importance order while the work left is predicted to fit
/// `seconds`: `rays(p)` for a promoted pixel (its samples at the top band), `climb(p)`
/// for every other (its climb to its own band at `min(4, q)` samples; the samples beyond,
/// added last, are what a stopped render cuts). A budget that holds the rays policy's
/// whole ladder promotes every pixel (its work is then the rays policy's on the plan at
/// importance 1); one that holds no more than the component ladder promotes none.
fn promote(
    order: &[u32],
    from: usize,
    climb: impl Fn(usize) -> f64,
    rays: impl Fn(usize) -> f64,
    seconds: f64,
) -> usize {
    let mut total: f64 = order
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if i < from {
                rays(p as usize)
            } else {
                climb(p as usize)
            }
        })
        .sum();
    let mut promoted = from;
    for &p in &order[from..] {
        let p = p as usize;
        let with = total - climb(p) + rays(p);
        // A NaN prediction promotes nothing more.
        use std::cmp::Ordering;
        if !matches!(
            with.partial_cmp(&seconds),
            Some(Ordering::Less | Ordering::Equal)
        ) {
            break;
        }
        total = with;
        promoted += 1;
    }
    promoted
}

/// Measured over predicted seconds per level, over the pieces rendered at it; a level
/// not rendered yet takes the last level's.
struct Corrections {
    per_level: Vec<(f64, f64)>,
    last: f64,
}

impl Corrections {
    fn new(levels: usize) -> Corrections {
        Corrections {
            per_level: vec![(0.0, 0.0); levels],
            last: 1.0,
        }
    }

    fn record(&mut self, level: usize, predicted: f64, measured: f64) {
        if predicted > 0.0 && measured.is_finite() {
            let slot = &mut self.per_level[level];
            slot.0 += predicted;
            slot.1 += measured;
            self.last = slot.1 / slot.0;
        }
    }

    fn factor(&self, level: usize) -> f64 {
        let (p, m) = self.per_level[level];
        if p > 0.0 { m / p } else { self.last }
    }
}

/// Per-pixel sums and sample counts: the estimate of what has been rendered.
struct Estimate {
    width: u32,
    height: u32,
    sums: Vec<[f64; 3]>,
    counts: Vec<u32>,
}

impl Estimate {
    fn new(width: u32, height: u32) -> Estimate {
        let n = width as usize * height as usize;
        Estimate {
            width,
            height,
            sums: vec![[0.0; 3]; n],
            counts: vec![0; n],
        }
    }

    /// Adds a call's films: a pixel for which `step` gives `(samples, replace)` takes them,
    /// replacing its sums when `replace`.
    fn apply<O>(
        &mut self,
        pass: &Pass<O>,
        step: &dyn Fn(u32) -> Option<(std::ops::Range<u32>, bool)>,
        image_width: u32,
    ) {
        for film in &pass.films {
            for y in 0..film.height {
                for x in 0..film.width {
                    let pixel = (film.y0 + y) * image_width + film.x0 + x;
                    let Some((samples, replace)) = step(pixel) else {
                        continue;
                    };
                    let s = film.sums[(y * film.width + x) as usize];
                    let (sum, count) = (
                        &mut self.sums[pixel as usize],
                        &mut self.counts[pixel as usize],
                    );
                    if replace {
                        *sum = s;
                        *count = samples.len() as u32;
                    } else {
                        for c in 0..3 {
                            sum[c] += s[c];
                        }
                        *count += samples.len() as u32;
                    }
                }
            }
        }
    }

    fn image(&self) -> Image {
        let mut image = Image::new(self.width as usize, self.height as usize);
        for ((p, s), &n) in image.pixels.iter_mut().zip(&self.sums).zip(&self.counts) {
            let n = f64::from(n.max(1));
            *p = s.map(|v| (v / n) as f32);
        }
        image
    }
}

/// A model's time of each kind of ray, in nanoseconds, for reports.
pub fn describe(model: &CostModel) -> String {
    let per: Vec<String> = crex::Component::ALL
        .iter()
        .zip(model.components)
        .map(|(c, t)| format!("{c} {:.0}", t * 1e9))
        .collect();
    format!(
        "ns per ray: camera {:.0}, {}; {:.2} shadow rays per ray",
        model.camera * 1e9,
        per.join(", "),
        model.shadow_per_ray
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::render;

    const SIZE: (u32, u32) = (24, 16);

    fn setup(crex: &str) -> (Scene, ScenePlan, ImportanceMap, RenderOptions) {
        let scene = crate::builtin::load("cbox-spheres").expect("built-in");
        let plan = ScenePlan::bind(&scene, &crex::check_str(crex).expect("valid"));
        let (w, h) = SIZE;
        // A gradient with ties: importance falls along the rows, two columns share a value.
        let values = (0..w * h)
            .map(|p| ((p % w) / 2) as f32 / ((w / 2 - 1) as f32))
            .collect();
        let map = ImportanceMap::new(w, h, values).expect("in range");
        let options = RenderOptions {
            size: Some(SIZE),
            threads: Some(2),
            ..RenderOptions::default()
        };
        (scene, plan, map, options)
    }

    fn run(
        crex: &str,
        policy: Policy,
        seconds: f64,
        rounds: &mut Vec<Image>,
    ) -> (
        Scheduled,
        f64,
        Scene,
        ScenePlan,
        ImportanceMap,
        RenderOptions,
    ) {
        let (scene, plan, map, options) = setup(crex);
        let budget = TimeBudget {
            start: Instant::now(),
            seconds,
            reserve: 0.0,
        };
        let out = render_scheduled(
            &scene,
            &plan,
            Some(&map),
            policy,
            &budget,
            &options,
            &mut |_, _, _| {},
            &mut |_, image| {
                rounds.push(image.clone());
                Ok(())
            },
        )
        .expect("renders");
        let elapsed = budget.start.elapsed().as_secs_f64();
        (out, elapsed, scene, plan, map, options)
    }

    fn close(a: &Image, b: &Image) -> bool {
        a.pixels
            .iter()
            .zip(&b.pixels)
            .all(|(a, b)| (0..3).all(|c| (a[c] - b[c]).abs() <= 1e-4 * (1.0 + b[c].abs())))
    }

    #[test]
    fn a_tight_budget_stops_in_time_with_the_estimate_of_what_each_pixel_reached() {
        // Far more work than the budget holds: 2^20 rays per pixel at importance 1.
        for (crex, policy) in [
            (
                "MT(TRSGD)3",
                Policy::Rays {
                    max: 1 << 20,
                    by_importance: true,
                },
            ),
            ("MT{TRSGD}3", Policy::Combined { max: 1 << 20 }),
        ] {
            let mut rounds = Vec::new();
            let (out, elapsed, scene, plan, _, options) = run(crex, policy, 0.6, &mut rounds);
            assert!(!out.complete, "{policy}: the budget cuts the render short");
            assert!(
                elapsed <= 0.6 * 1.05,
                "{policy}: {elapsed:.3} s for a budget of 0.6 s"
            );
            // The image is exactly a one-call render of each pixel's samples at its level.
            let counts = SampleBudget::PerPixel(out.counts.clone());
            let direct = render(
                &scene,
                &plan,
                Some(&out.seen),
                &counts,
                0..counts.max(),
                &options,
            )
            .expect("renders");
            assert!(close(&out.image, &direct.image), "{policy}");
            assert_eq!(
                rounds.len(),
                out.rounds.len(),
                "{policy}: one image per round"
            );
            assert!(rounds.last().is_some_and(|r| close(r, &out.image)));
        }
    }

    #[test]
    fn every_round_is_a_complete_estimate_and_levels_replace_what_they_raise() {
        let mut rounds = Vec::new();
        let (out, _, scene, plan, map, options) = run(
            "MT{TRSGD}3",
            Policy::Components { rpp: 2 },
            60.0,
            &mut rounds,
        );
        assert!(out.complete, "a generous budget finishes every ladder");
        assert_eq!(
            out.rounds.len(),
            out.bands.len() + 1,
            "the base pass, the fill to 2 rays at band 0 and one round per band above it"
        );
        // At the end every pixel is at its own band with 2 samples: the selective render.
        assert!(out.counts.iter().all(|&c| c == 2));
        let direct = render(
            &scene,
            &plan,
            Some(&map),
            &SampleBudget::Uniform(2),
            0..2,
            &options,
        )
        .expect("renders");
        assert!(close(&out.image, &direct.image));
        // Round 0 is band 0 at one ray; round k ≥ 1 the render at 2 rays with every pixel's
        // band capped at k − 1.
        for (k, image) in rounds.iter().enumerate() {
            let cap = k.saturating_sub(1);
            let spp = if k == 0 { 1 } else { 2 };
            let capped: Vec<f32> = map
                .values()
                .iter()
                .map(|&v| representative(out.bands[crate::aov::band_of(&out.bands, v).min(cap)]))
                .collect();
            let capped = ImportanceMap::new(SIZE.0, SIZE.1, capped).expect("in range");
            let direct = render(
                &scene,
                &plan,
                Some(&capped),
                &SampleBudget::Uniform(spp),
                0..spp,
                &options,
            )
            .expect("renders");
            assert!(close(image, &direct.image), "round {k}");
        }
    }

    #[test]
    fn work_goes_to_pixels_in_importance_order() {
        for (policy, seconds) in [
            (
                Policy::Rays {
                    max: 4096,
                    by_importance: true,
                },
                0.4,
            ),
            (
                Policy::Rays {
                    max: 16,
                    by_importance: true,
                },
                60.0,
            ),
        ] {
            let mut rounds = Vec::new();
            let (out, _, _, _, map, _) = run("MT(TRSGD)3", policy, seconds, &mut rounds);
            let v = map.values();
            for a in 0..v.len() {
                for b in 0..v.len() {
                    if v[a] > v[b] {
                        assert!(
                            out.counts[b] <= out.counts[a],
                            "{policy}: pixel {b} (I = {}) has {} rays, pixel {a} (I = {}) {}",
                            v[b],
                            out.counts[b],
                            v[a],
                            out.counts[a]
                        );
                    }
                }
            }
        }
        let mut rounds = Vec::new();
        let (out, _, _, _, map, _) = run(
            "MT{TRSGD}3",
            Policy::Components { rpp: 4 },
            0.3,
            &mut rounds,
        );
        let v = map.values();
        for a in 0..v.len() {
            for b in 0..v.len() {
                if v[a] > v[b] {
                    assert!(out.levels[b] <= out.levels[a], "levels of {b} and {a}");
                }
            }
        }
    }

    #[test]
    fn the_combined_policy_promotes_the_most_important_pixels_its_budget_holds() {
        // Three bands, costlier up the bands; importance descending in `order`.
        let values = [1.0f32, 0.9, 0.6, 0.3, 0.1, 0.0];
        let own = [2, 2, 1, 1, 0, 0];
        let order: Vec<u32> = (0..6).collect();
        let costs = [1.0, 2.0, 4.0];
        let q = |p: usize| {
            RaysPerPixel {
                min: 1,
                max: 16,
                mapping: Mapping::Linear,
            }
            .count(values[p])
        };
        let climb = |p: usize| f64::from(q(p).min(4)) * costs[..=own[p]].iter().sum::<f64>();
        let rays = |p: usize| f64::from(q(p)) * costs[2];
        let go = |from: usize, seconds: f64| promote(&order, from, climb, rays, seconds);
        assert_eq!(
            go(0, f64::INFINITY),
            6,
            "a budget that holds everything promotes every pixel"
        );
        assert_eq!(go(0, 0.0), 0);
        // Those promoted already stay promoted.
        assert_eq!(go(2, 0.0), 2);
        // More time never promotes fewer pixels, and what is promoted fits.
        let mut last = 0;
        for seconds in (0..400).map(f64::from) {
            let k = go(0, seconds);
            assert!(k >= last, "{seconds} s: {k} after {last}");
            let work: f64 = (0..6).map(|p| if p < k { rays(p) } else { climb(p) }).sum();
            assert!(
                k == 0 || work <= seconds,
                "{seconds} s: {k} promoted, {work} s of work"
            );
            last = k;
        }
        assert_eq!(last, 6);

        // A generous budget: every pixel at the top band with the rays policy's rays, the
        // rays policy's image on the plan at importance 1.
        let mut rounds = Vec::new();
        let (out, _, scene, plan, map, options) = run(
            "MT{TRSGD}3",
            Policy::Combined { max: 16 },
            60.0,
            &mut rounds,
        );
        assert!(out.complete);
        let top = out.bands.len() - 1;
        assert!(out.levels.iter().all(|&l| l == top), "{:?}", out.levels);
        let q: Vec<u32> = map
            .values()
            .iter()
            .map(|&i| {
                RaysPerPixel {
                    min: 1,
                    max: 16,
                    mapping: Mapping::Linear,
                }
                .count(i)
            })
            .collect();
        assert_eq!(out.counts, q);
        let direct = render(
            &scene,
            &plan,
            None,
            &SampleBudget::PerPixel(q),
            0..16,
            &options,
        )
        .expect("renders");
        assert!(close(&out.image, &direct.image));

        // Budgets between: whatever was promoted, when, the image is the one-call render of
        // every pixel's samples at its level.
        for seconds in [0.2, 0.4, 0.8] {
            let mut rounds = Vec::new();
            let (out, _, scene, plan, _, options) = run(
                "MT{TRSGD}3",
                Policy::Combined { max: 16 },
                seconds,
                &mut rounds,
            );
            let counts = SampleBudget::PerPixel(out.counts.clone());
            let direct = render(
                &scene,
                &plan,
                Some(&out.seen),
                &counts,
                0..counts.max(),
                &options,
            )
            .expect("renders");
            assert!(close(&out.image, &direct.image), "{seconds} s");
        }

        // A tight one: a pixel of lower importance never at a higher level.
        let mut rounds = Vec::new();
        let (out, _, _, _, map, _) = run(
            "MT{TRSGD}3",
            Policy::Combined { max: 1 << 20 },
            0.3,
            &mut rounds,
        );
        let v = map.values();
        for a in 0..v.len() {
            for b in 0..v.len() {
                if v[a] > v[b] {
                    assert!(out.levels[b] <= out.levels[a], "levels of {b} and {a}");
                }
            }
        }
    }

    #[test]
    fn budgets_and_policies_without_meaning_are_refused_before_rendering() {
        let (scene, plan, map, options) = setup("MT(TRSGD)3");
        let go = |seconds: f64, policy: Policy, plan: &ScenePlan| {
            render_scheduled(
                &scene,
                plan,
                Some(&map),
                policy,
                &TimeBudget {
                    start: Instant::now(),
                    seconds,
                    reserve: 0.0,
                },
                &options,
                &mut |_, _, _| {},
                &mut |_, _| panic!("nothing is rendered"),
            )
        };
        let rays = Policy::Rays {
            max: 16,
            by_importance: true,
        };
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = go(bad, rays, &plan).expect_err("refused");
            assert!(e.to_string().contains("above 0"), "{bad}: {e}");
        }
        let e = go(10.0, Policy::Components { rpp: 4 }, &plan).expect_err("refused");
        assert!(e.to_string().contains("no `{ }` group"), "{e}");
        let e = go(1e-6, rays, &plan).expect_err("refused");
        let ScheduleError::TooSmall { smallest, .. } = e else {
            panic!("{e}")
        };
        assert!(smallest > 1e-6);
        for (name, says) in [
            ("rays", None),
            ("pixels", Some("policies are")),
            ("components", None),
        ] {
            let got = Policy::parse(name, None, 64);
            assert_eq!(
                got.as_ref()
                    .err()
                    .map(|e| e.to_string().contains(says.unwrap_or(""))),
                says.map(|_| true),
                "{name}"
            );
        }
        assert!(Policy::parse("rays", Some(0), 64).is_err());
        assert!(Policy::parse("rays", Some(65), 64).is_err());
        assert_eq!(
            Policy::parse("components", None, 64).ok(),
            Some(Policy::Components {
                rpp: DEFAULT_COMPONENT_RPP
            })
        );
    }
}
