//! A configuration at a level: a sample count rendered in one call, or a wall-clock budget
//! filled with progressive passes; repeated, timed (wall clock and the process's CPU time),
//! and reduced to medians.
//!
//! A selective configuration's importance map (snapshot, saliency, task map) is part of what
//! it costs: each repeat evaluates it inside its own timed region, so the times count it, and
//! reports its share on its own as `map_seconds`.

use super::BenchError;
use crate::ScenePlan;
use crate::film::Image;
use crate::importance::{Evaluated, ImportanceMap};
use crate::render::{RenderOptions, SampleBudget, render};
use crate::scene::Scene;
use crate::schedule::{Policy, TimeBudget, render_scheduled};
use std::time::Instant;

/// Sample counts above this are refused: a render that would take days is a typo, not a
/// request.
pub const MAX_SPP: u32 = 1 << 20;
/// Time budgets above a day are refused.
pub const MAX_BUDGET_SECONDS: f64 = 86_400.0;
/// What a level is: a sample count, or a wall-clock budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Level {
    /// Samples per pixel.
    Spp(u32),
    /// Seconds of wall clock, filled by the time-constrained scheduler.
    Seconds(f64),
}

impl Level {
    /// `16 spp` or `0.5 s`.
    pub fn name(self) -> String {
        match self {
            Level::Spp(n) => format!("{n} spp"),
            Level::Seconds(s) => format!("{s} s"),
        }
    }

    /// The time budget, for a budgeted level.
    pub fn budget(self) -> Option<f64> {
        match self {
            Level::Seconds(s) => Some(s),
            Level::Spp(_) => None,
        }
    }
}

/// One render of a level and what it cost.
#[derive(Clone, Debug)]
pub struct Timed {
    /// The image.
    pub image: Image,
    /// Samples per pixel (for a budget: the fewest any pixel reached).
    pub spp: u32,
    /// For a budget, the samples each pixel reached, row-major (a round the budget cut
    /// short leaves its last pixels one step behind); empty for a sample count.
    pub counts: Vec<u32>,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// CPU seconds of the process, all threads (NaN where the platform has no such clock).
    pub cpu_seconds: f64,
    /// Wall-clock seconds of evaluating the importance map, part of `seconds` (0 without a
    /// map).
    pub map_seconds: f64,
    /// The map evaluated, with its warnings.
    pub map: Option<Evaluated>,
}

/// Where a render's importance map comes from: evaluated afresh by each call (`Ok(None)`
/// for a render without one).
pub type MapSource<'a> = &'a dyn Fn() -> Result<Option<Evaluated>, BenchError>;

/// Renders one configuration at one level: its importance map from `map`, then `spp`
/// samples in one call, or, for a budget, the scheduler of [`crate::schedule`] under a
/// uniform rays policy (the map's time counts against the budget). A pixel's samples are
/// keyed by their index, so the image of the counts reached is the same whatever the
/// machine's speed; only how many samples fit does.
pub fn render_level(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
    map: MapSource<'_>,
    level: Level,
) -> Result<Timed, BenchError> {
    let wall = Instant::now();
    let cpu = cpu_time::ProcessTime::try_now().ok();
    let evaluated = map()?;
    let map_seconds = evaluated.as_ref().map_or(0.0, |e| e.seconds);
    let importance: Option<&ImportanceMap> = evaluated.as_ref().map(|e| &e.map);
    let fail = |e: crate::RenderError| BenchError(format!("render: {e}"));
    let (image, spp, counts) = match level {
        Level::Spp(spp) => {
            let budget = SampleBudget::Uniform(spp);
            let out = render(scene, plan, importance, &budget, 0..spp, options).map_err(fail)?;
            (out.image, spp, Vec::new())
        }
        Level::Seconds(seconds) => {
            // The time-constrained scheduler with every pixel allowed every sample: a
            // uniform progressive render whose base pass is refused, not overrun, when it
            // cannot fit the budget.
            let budget = TimeBudget {
                start: wall,
                seconds,
                reserve: 0.0,
            };
            let policy = Policy::Rays {
                max: MAX_SPP,
                by_importance: false,
            };
            let out = render_scheduled(
                scene,
                plan,
                importance,
                policy,
                &budget,
                options,
                &mut |_, _, _| {},
                &mut |_, _| Ok(()),
            )
            .map_err(|e| BenchError(format!("--time-list {seconds} s: {e}")))?;
            let spp = out.counts.iter().copied().min().unwrap_or(0);
            (out.image, spp, out.counts)
        }
    };
    Ok(Timed {
        image,
        spp,
        counts,
        seconds: wall.elapsed().as_secs_f64(),
        cpu_seconds: cpu.map_or(f64::NAN, |c| c.elapsed().as_secs_f64()),
        map_seconds,
        map: evaluated,
    })
}

/// The median of `values` (NaN for none).
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// A level measured over its repeats.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The image of the repeat with the median samples reached (every repeat's, in spp
    /// mode).
    pub image: Image,
    /// Samples per pixel of that repeat.
    pub spp: u32,
    /// Median wall-clock seconds over the repeats in spp mode; that repeat's own for a
    /// budget, where time is the level, not the measurement.
    pub seconds: f64,
    /// CPU seconds, the same way.
    pub cpu_seconds: f64,
    /// Seconds of evaluating the importance map (included in `seconds`), the same way.
    pub map_seconds: f64,
    /// The first repeat's map, with its warnings (every repeat evaluates the same map).
    pub map: Option<Evaluated>,
}

/// Renders `level` `repeat` times (at least once), each with a map of its own from `map`,
/// calling `rendered` after each.
pub fn measure(
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
    map: MapSource<'_>,
    level: Level,
    repeat: usize,
    rendered: &mut dyn FnMut(),
) -> Result<Measured, BenchError> {
    let mut runs = Vec::new();
    let mut first_map = None;
    for k in 0..repeat.max(1) {
        let mut run = render_level(scene, plan, options, map, level)?;
        if k == 0 {
            first_map = run.map.take();
        }
        runs.push(run);
        rendered();
    }
    runs.sort_by_key(|r| r.spp);
    let mid = runs.len() / 2;
    let (seconds, cpu_seconds, map_seconds) = match level {
        Level::Spp(_) => {
            let of = |f: fn(&Timed) -> f64| median(&mut runs.iter().map(f).collect::<Vec<_>>());
            (
                of(|r| r.seconds),
                of(|r| r.cpu_seconds),
                of(|r| r.map_seconds),
            )
        }
        Level::Seconds(_) => (
            runs[mid].seconds,
            runs[mid].cpu_seconds,
            runs[mid].map_seconds,
        ),
    };
    let run = runs.swap_remove(mid);
    Ok(Measured {
        image: run.image,
        spp: run.spp,
        seconds,
        cpu_seconds,
        map_seconds,
        map: first_map,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    #[test]
    fn medians_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
        assert_eq!(Level::Spp(16).name(), "16 spp");
        assert_eq!(Level::Seconds(0.5).name(), "0.5 s");
        assert_eq!(Level::Seconds(0.5).budget(), Some(0.5));
        assert_eq!(Level::Spp(16).budget(), None);
    }

    #[test]
    fn a_budget_renders_the_image_of_the_samples_it_reached() {
        let scene = builtin::load("cbox").unwrap();
        let plan = ScenePlan::full(&scene);
        let options = RenderOptions {
            size: Some((8, 8)),
            ..RenderOptions::default()
        };
        let budgeted =
            render_level(&scene, &plan, &options, &|| Ok(None), Level::Seconds(0.5)).unwrap();
        assert!(budgeted.spp >= 1);
        let counts = SampleBudget::PerPixel(budgeted.counts.clone());
        let direct = render(&scene, &plan, None, &counts, 0..counts.max(), &options).unwrap();
        // The same samples, summed piece by piece instead of in one call.
        for (a, b) in budgeted.image.pixels.iter().zip(&direct.image.pixels) {
            for c in 0..3 {
                assert!(
                    (a[c] - b[c]).abs() <= 1e-5 * (1.0 + b[c].abs()),
                    "{a:?} {b:?}"
                );
            }
        }
        let mut calls = 0;
        let m = measure(
            &scene,
            &plan,
            &options,
            &|| Ok(None),
            Level::Spp(2),
            3,
            &mut || calls += 1,
        )
        .unwrap();
        assert_eq!((calls, m.spp), (3, 2));
        assert!(m.seconds > 0.0);
        assert_eq!(m.map_seconds, 0.0);
    }

    /// A map source that spends at least `cpu` seconds of wall clock and of process CPU time
    /// (so both clocks see it), and counts its calls.
    fn costly_map(
        width: u32,
        height: u32,
        cpu: f64,
        calls: &std::cell::Cell<usize>,
    ) -> impl Fn() -> Result<Option<Evaluated>, BenchError> + '_ {
        move || {
            calls.set(calls.get() + 1);
            let wall = Instant::now();
            let start = cpu_time::ProcessTime::now();
            while start.elapsed().as_secs_f64() < cpu || wall.elapsed().as_secs_f64() < cpu {
                std::hint::black_box(0u64);
            }
            let values = vec![1.0; (width * height) as usize];
            Ok(Some(Evaluated {
                map: ImportanceMap::new(width, height, values).unwrap(),
                warnings: vec!["a warning".into()],
                seconds: wall.elapsed().as_secs_f64(),
                snapshot: None,
                sample_cost: None,
                view: None,
            }))
        }
    }

    #[test]
    fn every_repeat_evaluates_its_map_inside_its_timed_region() {
        let scene = builtin::load("cbox").unwrap();
        let checked = crex::check_str("TT{TTMRSGD}2").unwrap();
        let plan = ScenePlan::bind(&scene, &checked);
        let options = RenderOptions {
            size: Some((8, 8)),
            ..RenderOptions::default()
        };
        let cost = 0.05;
        for level in [Level::Spp(1), Level::Seconds(1.0)] {
            let calls = std::cell::Cell::new(0);
            let map = costly_map(8, 8, cost, &calls);
            let mut rendered = 0;
            let m = measure(&scene, &plan, &options, &map, level, 3, &mut || {
                rendered += 1
            })
            .unwrap();
            assert_eq!(
                (calls.get(), rendered),
                (3, 3),
                "{level:?}: one map per repeat"
            );
            assert!(m.map_seconds >= cost, "{level:?}: map {} s", m.map_seconds);
            assert!(
                m.seconds > m.map_seconds,
                "{level:?}: {} s in all, of which the map {} s",
                m.seconds,
                m.map_seconds
            );
            assert!(m.cpu_seconds >= cost, "{level:?}: cpu {} s", m.cpu_seconds);
            assert_eq!(m.map.unwrap().warnings, ["a warning"]);
            assert!(m.spp >= 1);
        }
        // A budget the map alone overruns is refused rather than overrun by a first pass.
        let calls = std::cell::Cell::new(0);
        let map = costly_map(8, 8, cost, &calls);
        let e = render_level(&scene, &plan, &options, &map, Level::Seconds(0.01))
            .expect_err("the map takes the whole budget");
        assert!(e.0.contains("cannot hold one base pass"), "{e}");
    }
}
