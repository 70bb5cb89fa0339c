//! Run time against error, as a library (the engine of `crex bench`): every configuration
//! (crex × samples per pixel, or × wall-clock budget) is rendered `repeat` times; the median
//! wall and CPU time and the error against a reference (RMSE, relMSE, ꟻLIP, noise-corrected
//! MSE, each also inside and outside the importance mask) become one row of [`Results`],
//! which is written as `results.csv`, `results.json`, a log–log plot and, if asked, a
//! Markdown table. Peer renderers' images join the same rows; stress mode renders hostile
//! variants of the scenes instead.
//!
//! ```text
//! BenchSpec ──run(&spec, &mut progress)──▶ Outcome::Levels(Results) | Outcome::Stress(StressResults)
//! Results ──write(&spec)──▶ results.csv, results.json, error_vs_time.svg/.png, the table
//! ```
//!
//! One module per stage: [`spec`] (what to measure, checked), [`levels`] (a configuration at
//! a level, its repeats and progressive passes), [`reference`](mod@reference) (what the rows are compared
//! with, and its cache), [`metrics`] (the comparison), [`target`] (time to a target error),
//! [`speedup`], [`peer`] (other renderers' images), [`results`] (the rows, as CSV and JSON),
//! [`markdown`] (the paper-style table), [`plot`], [`stress`] and [`workload`] (the ray sets
//! of the ray-throughput benchmarks).
//!
//! Nothing here prints: what a front end shows while a run goes comes through the progress
//! callback as [`Event`]s. Everything that can be refused is refused before the first ray,
//! and nothing is written then: the output folder is only created once every input has been
//! checked.

pub mod levels;
pub mod markdown;
pub mod metrics;
pub mod peer;
pub mod plot;
pub mod rays;
pub mod reference;
pub mod results;
pub mod spec;
pub mod speedup;
pub mod stress;
pub mod target;
pub mod workload;

pub use levels::Level;
pub use results::{Results, Role, Row};
pub use spec::{BenchSpec, Importance, ReferenceChoice};
pub use stress::StressResults;

use crate::ScenePlan;
use crate::importance::{Context, Evaluated};
use crate::render::RenderOptions;
use crate::scene::Scene;
use crate::scene::file::ObjectTags;
use std::path::PathBuf;

/// Why a bench cannot run, or its results cannot be written. Messages name each setting by
/// the `crex bench` flag that sets it, which is how users meet them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BenchError(pub String);

impl std::fmt::Display for BenchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BenchError {}

/// What a run tells its front end as it goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// Everything is checked and the output folder exists: `renders` renders follow.
    Start {
        /// Renders of the whole run (each repeat counts).
        renders: u64,
    },
    /// What is rendered next, e.g. `cbox (DGSTRM)* 16 spp`.
    Working(String),
    /// One render finished.
    Rendered,
    /// Something that does not stop the run (e.g. a scene's warning, a task object out of
    /// view, non-finite pixels).
    Warning(String),
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Rows of crexes (and peers) at levels, against references.
    Levels(Results),
    /// Stress mode's variants.
    Stress(StressResults),
    /// The rays-per-pixel renderers against gold.
    Rays(rays::RaysResults),
}

/// One measured crex.
#[derive(Clone, Debug)]
pub struct Config {
    /// The canonical crex.
    pub label: String,
    /// Gold (the baseline) or a measured crex.
    pub role: Role,
    /// The checked crex.
    pub checked: crex::Checked,
}

/// The crexes of `spec`, gold first.
pub fn configs(spec: &BenchSpec) -> Vec<Config> {
    let gold = spec.gold.iter().map(|c| (c, Role::Gold));
    let crexes = spec.crexes.iter().map(|c| (c, Role::Crex));
    gold.chain(crexes)
        .map(|(checked, role)| Config {
            label: checked.canonical(),
            role,
            checked: checked.clone(),
        })
        .collect()
}

/// A scene argument loaded: a built-in name, a `.toml` or `.json` scene file, or a folder.
pub fn load_scene(name: &str) -> Result<(Scene, ObjectTags), BenchError> {
    crate::scene::json::resolve(name).map_err(|e| BenchError(e.to_string()))
}

/// The render options of every render of a run (references use their own seed).
pub fn render_options(spec: &BenchSpec) -> RenderOptions {
    RenderOptions {
        seed: spec.seed,
        threads: spec.threads,
        size: spec.size,
        max_depth: spec.max_depth,
        ..RenderOptions::default()
    }
}

/// Runs the bench `spec` describes: checks it, loads every scene, reference and peer, then
/// creates the output folder and renders. `progress` hears of each step.
pub fn run(spec: &BenchSpec, progress: &mut dyn FnMut(Event)) -> Result<Outcome, BenchError> {
    spec.validate()?;
    if spec.stress {
        return stress::run(spec, progress).map(Outcome::Stress);
    }
    if spec.rays.is_some() {
        return rays::run(spec, progress).map(Outcome::Rays);
    }
    run_levels(spec, progress).map(Outcome::Levels)
}

/// The map `spec`'s importance source gives for `plan` on `scene`, or `None` without a
/// source.
pub(crate) fn evaluate_map(
    spec: &BenchSpec,
    scene: &Scene,
    plan: &ScenePlan,
    tags: &ObjectTags,
    options: &RenderOptions,
) -> Result<Option<Evaluated>, BenchError> {
    let Some(importance) = &spec.importance else {
        return Ok(None);
    };
    let cx = Context {
        scene,
        plan,
        tags,
        viewing: spec.viewing,
        options,
        history: None,
    };
    importance
        .source
        .evaluate(&cx)
        .map(Some)
        .map_err(|e| BenchError(format!("--importance: {e}")))
}

/// The warnings of an evaluated map, as events.
pub(crate) fn warn(evaluated: Option<&Evaluated>, progress: &mut dyn FnMut(Event)) {
    for w in evaluated.iter().flat_map(|e| &e.warnings) {
        progress(Event::Warning(format!("--importance: {w}")));
    }
}

/// A scene ready to measure: loaded, and its reference decided.
struct Prepared {
    name: String,
    scene: Scene,
    tags: ObjectTags,
    reference: reference::Plan,
}

fn run_levels(spec: &BenchSpec, progress: &mut dyn FnMut(Event)) -> Result<Results, BenchError> {
    let configs = configs(spec);
    let options = render_options(spec);
    // Scenes, references and peers, all checked before the first render.
    let mut scenes = Vec::new();
    for name in &spec.scenes {
        let (scene, tags) = load_scene(name)?;
        for w in &scene.warnings {
            progress(Event::Warning(format!("{name}: {w}")));
        }
        let reference = reference::Plan::new(spec, name, &scene, &options, &configs)?;
        scenes.push(Prepared {
            name: name.clone(),
            scene,
            tags,
            reference,
        });
    }
    let peers = match scenes.first() {
        Some(first) => spec
            .peers
            .iter()
            .map(|p| peer::Peer::load(p, options.image_size(&first.scene)))
            .collect::<Result<Vec<_>, _>>()?,
        None => Vec::new(),
    };
    create_out(spec)?;
    let renders = scenes.len() * configs.len() * spec.levels.len() * spec.repeat;
    progress(Event::Start {
        renders: renders as u64,
    });
    let mut results = results::conditions(spec);
    for (s, prepared) in scenes.into_iter().enumerate() {
        let Prepared {
            name,
            scene,
            tags,
            reference,
        } = prepared;
        let reference = reference.resolve(spec, &scene, &tags, &options, progress)?;
        let (w, h) = options.image_size(&scene);
        let (w, h) = (w as usize, h as usize);
        if (reference.image.width, reference.image.height) != (w, h) {
            return Err(BenchError(format!(
                "the reference is {}x{} but the render is {w}x{h}",
                reference.image.width, reference.image.height
            )));
        }
        // The mask of the masked metrics is one map for every row, so that rows compare the
        // same pixels: the map of the first crex (the selective one), or of the gold.
        let mask_from = configs
            .iter()
            .position(|c| c.role == Role::Crex)
            .unwrap_or(0);
        let mut mask: Option<Vec<f32>> = None;
        let mut rows = Vec::new();
        for (i, config) in configs.iter().enumerate() {
            let plan = ScenePlan::bind(&scene, &config.checked);
            // A selective crex evaluates its map in every repeat, inside the timed region: the
            // map is part of what selective rendering costs. Other crexes read no map.
            let selective = plan.is_selective() && spec.importance.is_some();
            let evaluate = || evaluate_map(spec, &scene, &plan, &tags, &options);
            let none = || Ok(None);
            let map: levels::MapSource<'_> = if selective { &evaluate } else { &none };
            if i == mask_from && !selective {
                let e = evaluate()?;
                warn(e.as_ref(), progress);
                mask = e.map(|e| e.map.values().to_vec());
            }
            for (k, &level) in spec.levels.iter().enumerate() {
                progress(Event::Working(format!(
                    "{name} {} {}",
                    config.label,
                    level.name()
                )));
                let m = levels::measure(
                    &scene,
                    &plan,
                    &options,
                    map,
                    level,
                    spec.repeat,
                    &mut || progress(Event::Rendered),
                )?;
                if k == 0 {
                    warn(m.map.as_ref(), progress);
                    if i == mask_from && selective {
                        mask = m.map.as_ref().map(|e| e.map.values().to_vec());
                    }
                }
                if !m.image.all_finite() {
                    progress(Event::Warning(format!(
                        "{name} {} {}: non-finite pixels (errors will be NaN)",
                        config.label,
                        level.name()
                    )));
                }
                let row = Row {
                    scene: name.clone(),
                    label: config.label.clone(),
                    role: config.role,
                    spp: m.spp,
                    budget: level.budget(),
                    seconds: m.seconds,
                    cpu_seconds: m.cpu_seconds,
                    map_seconds: m.map_seconds,
                    repeats: spec.repeat,
                    speedup: None,
                    errors: metrics::unmeasured(),
                };
                rows.push((row, m.image));
            }
        }
        if s == 0 {
            for p in &peers {
                for (spp, seconds, cpu_seconds, image) in &p.levels {
                    let row = Row {
                        scene: name.clone(),
                        label: p.name.clone(),
                        role: Role::Peer,
                        spp: *spp,
                        budget: None,
                        seconds: *seconds,
                        cpu_seconds: *cpu_seconds,
                        map_seconds: 0.0,
                        repeats: p.repeats,
                        speedup: None,
                        errors: metrics::unmeasured(),
                    };
                    rows.push((row, image.clone()));
                }
            }
        }
        for (row, image) in &mut rows {
            let what = format!("{} {}", row.scene, row.label);
            let ppd = reference.info.flip_ppd;
            row.errors = metrics::score(&what, image, &reference, mask.as_deref(), ppd)?;
        }
        results.rows.extend(rows.into_iter().map(|(r, _)| r));
        results.references.push(reference.info);
    }
    if let Some(base) = configs.first() {
        speedup::speedups(&mut results.rows, &base.label);
    }
    let ppds: Vec<f32> = results.references.iter().map(|r| r.flip_ppd).collect();
    results.flip.pixels_per_degree = ppds
        .first()
        .copied()
        .filter(|p| ppds.iter().all(|q| q == p));
    results.target_rmse = spec.target_rmse.map(|x| results::TargetRmse {
        rmse: x,
        times: target::targets(&results.rows, x),
    });
    Ok(results)
}

/// Creates the output folder, once everything else has been checked.
pub(crate) fn create_out(spec: &BenchSpec) -> Result<(), BenchError> {
    std::fs::create_dir_all(&spec.out).map_err(|e| {
        BenchError(format!(
            "--out `{}` cannot be created: {e}",
            spec.out.display()
        ))
    })
}

/// Stages `text` for `path` in `out` (written when `out` is committed).
pub(crate) fn stage_text(
    out: &mut crate::output::Outputs,
    path: &std::path::Path,
    text: &str,
) -> Result<(), BenchError> {
    use std::io::Write;
    out.stage(path, |file| {
        file.write_all(text.as_bytes()).map_err(|e| e.to_string())
    })
    .map_err(|e| BenchError(format!("writing {e}")))
}

/// Commits every staged file of a bench, or none.
pub(crate) fn commit(out: crate::output::Outputs) -> Result<Vec<PathBuf>, BenchError> {
    out.commit().map_err(|e| BenchError(format!("writing {e}")))
}

/// The folders `create_dir_all(dir)` would create: `dir` and its missing ancestors, deepest
/// first. Taken before a bench, so that a failed one removes the folders it created, if
/// they are still empty, instead of leaving an empty `--out` behind.
#[derive(Debug, Default)]
pub struct CreatedFolders(Vec<PathBuf>);

impl CreatedFolders {
    /// The folders missing now on the way to `dir`.
    pub fn missing(dir: &std::path::Path) -> CreatedFolders {
        let mut missing = Vec::new();
        let mut at = Some(dir);
        while let Some(d) = at.filter(|d| !d.as_os_str().is_empty()) {
            if d.exists() {
                break;
            }
            missing.push(d.to_path_buf());
            at = d.parent();
        }
        CreatedFolders(missing)
    }

    /// Removes those of the folders that are empty, deepest first (a folder with a file in
    /// it, such as a reference cache, stays).
    pub fn remove_empty(self) {
        for d in self.0 {
            if std::fs::remove_dir(&d).is_err() {
                break;
            }
        }
    }
}

/// The machine, for the records: CPU model and cores the process may use.
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "{model}, {cores} cores available, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

/// A bench of the [`BenchSpec`] defaults on a small cbox, for the tests of each stage.
#[cfg(test)]
pub(crate) fn test_spec(out: &std::path::Path) -> BenchSpec {
    BenchSpec {
        crexes: vec![crex::check_str("(DGSTRM)*").unwrap()],
        levels: vec![Level::Spp(1), Level::Spp(4)],
        size: Some((16, 16)),
        repeat: 1,
        ..BenchSpec::new(out)
    }
}

/// A fresh, empty folder under the system's temporary folder.
#[cfg(test)]
pub(crate) fn test_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("crex-runtime-bench-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::importance::{Source, Viewing};

    #[test]
    fn selective_rows_count_their_map_and_speed_ups_use_the_full_times() {
        let dir = test_dir("map-time");
        let spec = BenchSpec {
            gold: Some(crex::check_str("TT(TTMRSGD)2").unwrap()),
            crexes: vec![crex::check_str("TT{TTMRSGD}2").unwrap()],
            levels: vec![Level::Spp(1), Level::Spp(2)],
            repeat: 2,
            importance: Some(Importance {
                text: "saliency".into(),
                source: Source::Saliency,
            }),
            ..test_spec(&dir.join("out"))
        };
        let mut rendered = 0;
        let Outcome::Levels(results) = run(&spec, &mut |e| {
            if e == Event::Rendered {
                rendered += 1
            }
        })
        .unwrap() else {
            panic!("not a levels run")
        };
        assert_eq!(rendered, 2 * 2 * 2);
        let gold: Vec<&Row> = results
            .rows
            .iter()
            .filter(|r| r.role == Role::Gold)
            .collect();
        let selective: Vec<&Row> = results
            .rows
            .iter()
            .filter(|r| r.role == Role::Crex)
            .collect();
        assert_eq!((gold.len(), selective.len()), (2, 2));
        for (g, r) in gold.iter().zip(&selective) {
            assert_eq!(g.map_seconds, 0.0, "gold reads no map");
            assert!(r.map_seconds > 0.0, "the saliency map takes time");
            assert!(
                r.seconds > r.map_seconds,
                "{} s with its map {} s",
                r.seconds,
                r.map_seconds
            );
            assert_eq!(r.speedup, Some(g.seconds / r.seconds));
            assert!(r.errors.attended.is_some() || r.errors.elsewhere.is_some());
        }
    }

    #[test]
    fn flip_sees_the_image_under_the_viewing_conditions_unless_told_otherwise() {
        let dir = test_dir("ppd");
        let run_with = |f: &dyn Fn(&mut BenchSpec)| {
            let mut spec = BenchSpec {
                levels: vec![Level::Spp(1)],
                ..test_spec(&dir.join("out"))
            };
            f(&mut spec);
            match run(&spec, &mut |_| {}).unwrap() {
                Outcome::Levels(r) => r,
                Outcome::Stress(_) | Outcome::Rays(_) => panic!("not a levels run"),
            }
        };
        let near = run_with(&|_| {});
        let expected = Viewing::default().pixels_per_degree(16) as f32;
        assert_eq!(near.flip.pixels_per_degree, Some(expected));
        assert_eq!(near.references[0].flip_ppd, expected);
        assert_eq!(near.flip.ppd_from, results::PpdFrom::Viewing);
        assert_eq!(near.flip.viewing_distance, Some(0.6));
        let far = run_with(&|s| s.viewing.viewing_distance = 6.0);
        let far_ppd = far.flip.pixels_per_degree.unwrap();
        assert!(far_ppd > 9.0 * expected, "{far_ppd} against {expected}");
        // The same images seen at other pixels per degree: another ꟻLIP, the same RMSE.
        let (a, b) = (&near.rows[0].errors.overall, &far.rows[0].errors.overall);
        assert_eq!(a.rmse, b.rmse);
        assert_ne!(a.flip, b.flip);
        let given = run_with(&|s| s.flip_ppd = Some(67.0));
        assert_eq!(given.flip.pixels_per_degree, Some(67.0));
        assert_eq!(given.flip.ppd_from, results::PpdFrom::Given);
        assert_eq!(given.flip.screen_width, None);
    }
}
