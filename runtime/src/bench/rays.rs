//! The rays-per-pixel bench: the seed paper's Table 1 (on-screen distractors against a gold
//! render at the distractor quality everywhere) and the combined renderer of its future
//! work (rays per pixel and `{ }` components from one importance map), side by side in one
//! run.
//!
//! Per scene, in this order, each rendered `repeat` times, the repeats going round the rows
//! (the median wall time is reported, counting everything the user waits for: the importance
//! map, OSD detection and every refinement pass):
//!
//! | row | crex | rays per pixel |
//! |---|---|---|
//! | gold | the gold crex | the distractor quality everywhere |
//! | OSD | the gold crex | on-screen distractors ([`crate::osd`]) |
//! | rays | the gold crex | `--rpp` from the importance map ([`crate::rays`]) |
//! | components | the combined crex | the distractor quality everywhere, `{ }` from the map |
//! | combined | the combined crex | `--rpp` and `{ }` from the same map |
//!
//! The last three need an importance source, the last two a combined crex. Every row is
//! compared with one converged reference per scene, over the whole image, on the OSD pixels
//! (the OSD row's mask, the same pixels for every row) and elsewhere.

use super::levels::{MAX_SPP, median};
use super::reference::{self, Loaded};
use super::results::ReferenceInfo;
use super::{BenchError, BenchSpec, Config, Event, Role};
use crate::ScenePlan;
use crate::film::Image;
use crate::metrics::Errors;
use crate::osd::{OsdOptions, render_osd};
use crate::rays::RaysPerPixel;
use crate::render::{RenderOptions, SampleBudget, render};
use crate::scene::Scene;
use crate::scene::file::ObjectTags;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What the rays-per-pixel bench measures besides the gold crex of its [`BenchSpec`].
#[derive(Clone, Debug)]
pub struct RaysSpec {
    /// The OSD renderer's settings; its distractor quality is gold's samples per pixel.
    pub osd: OsdOptions,
    /// Rays per pixel from the spec's importance map (the rays and combined rows).
    pub rpp: Option<RaysPerPixel>,
    /// A selective crex for the components and combined rows.
    pub combined: Option<crex::Checked>,
}

impl RaysSpec {
    /// Refusals that need no scene, given the spec's importance.
    pub fn validate(&self, has_importance: bool) -> Result<(), BenchError> {
        self.osd
            .validate(MAX_SPP)
            .map_err(|e| BenchError(format!("--osd: {e}")))?;
        if let Some(r) = &self.rpp {
            r.validate(MAX_SPP)
                .map_err(|e| BenchError(format!("--rpp {e}")))?;
            if !has_importance {
                return Err(BenchError(
                    "--rpp needs an --importance source to turn into rays per pixel".into(),
                ));
            }
        }
        if let Some(c) = &self.combined {
            if self.rpp.is_none() {
                return Err(BenchError(
                    "--combined needs --rpp: it modulates rays and components together".into(),
                ));
            }
            if !c.canonical().contains('{') {
                return Err(BenchError(format!(
                    "--combined `{}` has no {{ }}: nothing would be modulated by components",
                    c.canonical()
                )));
            }
        }
        Ok(())
    }
}

/// Which renderer a row measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Renderer {
    /// The gold crex at the distractor quality everywhere.
    Gold,
    /// On-screen distractors.
    Osd,
    /// Rays per pixel from importance, the gold crex.
    Rays,
    /// The combined crex at the distractor quality everywhere.
    Components,
    /// Rays per pixel and components from one map.
    Combined,
}

impl Renderer {
    /// The row's name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Renderer::Gold => "gold",
            Renderer::Osd => "OSD",
            Renderer::Rays => "rays",
            Renderer::Components => "components",
            Renderer::Combined => "combined",
        }
    }
}

/// One measured renderer on one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RaysRow {
    /// The scene argument.
    pub scene: String,
    /// The renderer.
    pub renderer: Renderer,
    /// The canonical crex.
    pub crex: String,
    /// How many rays each pixel got, in words (e.g. `OSD 1/16`, `1..16 linear`).
    pub rays: String,
    /// Median wall-clock seconds over the repeats, everything included.
    pub seconds: f64,
    /// Of which evaluating the importance map (median).
    pub map_seconds: f64,
    /// Gold's seconds over this row's.
    pub speedup: f64,
    /// Camera rays (samples) shot.
    pub camera_rays: u64,
    /// Every ray traced: camera, continuation and shadow rays.
    pub total_rays: u64,
    /// Mean samples per pixel.
    pub mean_rpp: f64,
    /// Share of the pixels that received the most samples any pixel did.
    pub top_share: f64,
    /// Render passes (1 but for the OSD renderer's refinement).
    pub passes: usize,
    /// Against the reference: overall, on the OSD pixels (`attended`) and elsewhere.
    pub errors: Errors,
}

/// Everything a rays-per-pixel bench measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RaysResults {
    /// The command that ran.
    pub command: String,
    /// The machine it ran on.
    pub machine: String,
    /// Renders per row.
    pub repeat: usize,
    /// Seed of the measured renders.
    pub seed: u64,
    /// The importance source, as given.
    pub importance: Option<String>,
    /// The OSD settings, in words.
    pub osd: String,
    /// One per scene.
    pub references: Vec<ReferenceInfo>,
    /// Per scene, the rows in the module's order.
    pub rows: Vec<RaysRow>,
}

/// One render of a row: its image and what it cost.
struct Timed {
    image: Image,
    seconds: f64,
    map_seconds: f64,
    counts: Vec<u32>,
    total_rays: u64,
    passes: usize,
    osd: Option<Vec<bool>>,
}

/// Runs the rays-per-pixel bench of `spec` (whose `rays` is set).
pub fn run(spec: &BenchSpec, progress: &mut dyn FnMut(Event)) -> Result<RaysResults, BenchError> {
    let rays = spec
        .rays
        .as_ref()
        .ok_or_else(|| BenchError("not a rays-per-pixel bench".into()))?;
    rays.validate(spec.importance.is_some())?;
    let configs = super::configs(spec);
    let gold = configs
        .first()
        .ok_or_else(|| BenchError("give a --gold (or a --crex) to measure".into()))?
        .clone();
    let options = super::render_options(spec);
    let mut scenes = Vec::new();
    for name in &spec.scenes {
        let (scene, tags) = super::load_scene(name)?;
        for w in &scene.warnings {
            progress(Event::Warning(format!("{name}: {w}")));
        }
        // Distractors that do not exist are refused before anything is created.
        rays.osd
            .distractor_triangles(&scene, &tags)
            .map_err(|e| BenchError(format!("--osd: {e}")))?;
        let plan = reference::Plan::new(spec, name, &scene, &options, &configs)?;
        scenes.push((name.clone(), scene, tags, plan));
    }
    let kinds = renderers(rays);
    super::create_out(spec)?;
    progress(Event::Start {
        renders: (scenes.len() * kinds.len() * spec.repeat) as u64,
    });
    let mut results = RaysResults {
        command: spec.command.clone(),
        machine: super::machine(),
        repeat: spec.repeat,
        seed: spec.seed,
        importance: spec.importance.as_ref().map(|i| i.text.clone()),
        osd: describe_osd(&rays.osd),
        references: Vec::new(),
        rows: Vec::new(),
    };
    let combined = rays.combined.as_ref().map(|c| Config {
        label: c.canonical(),
        role: Role::Crex,
        checked: c.clone(),
    });
    for (name, scene, tags, plan) in scenes {
        let reference = plan.resolve(spec, &scene, &tags, &options, progress)?;
        let mut measured: Vec<(RaysRow, Image)> = Vec::new();
        let mut mask: Option<Vec<f32>> = None;
        // Repeats go round the rows (gold, OSD, …, gold, OSD, …), so that a burst of load on
        // the machine falls on every row alike rather than on one row's repeats.
        let crex_of = |kind: Renderer| match kind {
            Renderer::Gold | Renderer::Osd | Renderer::Rays => &gold,
            Renderer::Components | Renderer::Combined => {
                combined.as_ref().expect("a combined crex has these rows")
            }
        };
        let plans: Vec<ScenePlan> = kinds
            .iter()
            .map(|&k| ScenePlan::bind(&scene, &crex_of(k).checked))
            .collect();
        let mut all_runs: Vec<Vec<Timed>> = kinds.iter().map(|_| Vec::new()).collect();
        for _ in 0..spec.repeat.max(1) {
            for (i, &kind) in kinds.iter().enumerate() {
                progress(Event::Working(format!(
                    "{name} {} {}",
                    kind.name(),
                    crex_of(kind).label
                )));
                let run = render_row(spec, rays, kind, &scene, &plans[i], &tags, &options)?;
                if mask.is_none() {
                    if let Some(m) = &run.osd {
                        mask = Some(m.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect());
                    }
                }
                all_runs[i].push(run);
                progress(Event::Rendered);
            }
        }
        for (&kind, mut runs) in kinds.iter().zip(all_runs) {
            let crex = crex_of(kind);
            let seconds = median(&mut runs.iter().map(|r| r.seconds).collect::<Vec<_>>());
            let map_seconds = median(&mut runs.iter().map(|r| r.map_seconds).collect::<Vec<_>>());
            let run = runs.pop().expect("at least one repeat");
            let pixels = run.counts.len().max(1);
            let camera_rays: u64 = run.counts.iter().map(|&c| u64::from(c)).sum();
            let top = run.counts.iter().copied().max().unwrap_or(0);
            let top_pixels = run.counts.iter().filter(|&&c| c == top).count();
            let row = RaysRow {
                scene: name.clone(),
                renderer: kind,
                crex: crex.label.clone(),
                rays: describe_rays(kind, rays),
                seconds,
                map_seconds,
                speedup: f64::NAN,
                camera_rays,
                total_rays: run.total_rays,
                mean_rpp: camera_rays as f64 / pixels as f64,
                top_share: top_pixels as f64 / pixels as f64,
                passes: run.passes,
                errors: super::metrics::unmeasured(),
            };
            if !run.image.all_finite() {
                progress(Event::Warning(format!(
                    "{name} {}: non-finite pixels (errors will be NaN)",
                    kind.name()
                )));
            }
            measured.push((row, run.image));
        }
        let gold_seconds = measured[0].0.seconds;
        for (row, image) in &mut measured {
            row.speedup = gold_seconds / row.seconds;
            let what = format!("{} {}", row.scene, row.renderer.name());
            row.errors = score(&what, image, &reference, mask.as_deref())?;
        }
        results.rows.extend(measured.into_iter().map(|(r, _)| r));
        results.references.push(reference.info);
    }
    Ok(results)
}

/// The rows a spec asks for, gold first.
fn renderers(rays: &RaysSpec) -> Vec<Renderer> {
    let mut kinds = vec![Renderer::Gold, Renderer::Osd];
    if rays.rpp.is_some() {
        kinds.push(Renderer::Rays);
    }
    if rays.combined.is_some() {
        kinds.extend([Renderer::Components, Renderer::Combined]);
    }
    kinds
}

fn score(
    what: &str,
    image: &Image,
    reference: &Loaded,
    mask: Option<&[f32]>,
) -> Result<Errors, BenchError> {
    super::metrics::score(what, image, reference, mask, reference.info.flip_ppd)
}

/// One timed render of row `kind`, its map evaluated inside the timed region.
fn render_row(
    spec: &BenchSpec,
    rays: &RaysSpec,
    kind: Renderer,
    scene: &Scene,
    plan: &ScenePlan,
    tags: &ObjectTags,
    options: &RenderOptions,
) -> Result<Timed, BenchError> {
    let start = Instant::now();
    let spp = rays.osd.distractor;
    let fail = |e: &dyn std::fmt::Display| BenchError(format!("{}: {e}", kind.name()));
    let needs_map = matches!(
        kind,
        Renderer::Rays | Renderer::Components | Renderer::Combined
    );
    let evaluated = if needs_map {
        super::evaluate_map(spec, scene, plan, tags, options)?
    } else {
        None
    };
    let map_seconds = if needs_map {
        start.elapsed().as_secs_f64()
    } else {
        0.0
    };
    let map = evaluated.as_ref().map(|e| &e.map);
    let uniform = |map| {
        render(
            scene,
            plan,
            map,
            &SampleBudget::Uniform(spp),
            0..spp,
            options,
        )
        .map_err(|e| fail(&e))
    };
    let (image, counts, total_rays, passes, osd) = match kind {
        Renderer::Gold => {
            let out = uniform(None)?;
            let n = out.image.pixels.len();
            (out.image, vec![spp; n], out.stats.total(), 1, None)
        }
        Renderer::Components => {
            let out = uniform(map)?;
            let n = out.image.pixels.len();
            (out.image, vec![spp; n], out.stats.total(), 1, None)
        }
        Renderer::Osd => {
            let out =
                render_osd(scene, plan, None, tags, &rays.osd, options).map_err(|e| fail(&e))?;
            (
                out.image,
                out.qbuffer,
                out.stats.total(),
                out.passes.len(),
                Some(out.osd),
            )
        }
        Renderer::Rays | Renderer::Combined => {
            let r = rays.rpp.as_ref().expect("validated");
            let map = map.ok_or_else(|| BenchError("--rpp needs an --importance source".into()))?;
            let budget = r.budget(map);
            // The rays row's crex has no `{ }`: the map only sets the rays.
            let out =
                render(scene, plan, Some(map), &budget, 0..r.max, options).map_err(|e| fail(&e))?;
            let SampleBudget::PerPixel(counts) = budget else {
                unreachable!("a budget from importance is per pixel")
            };
            (out.image, counts, out.stats.total(), 1, None)
        }
    };
    Ok(Timed {
        image,
        seconds: start.elapsed().as_secs_f64(),
        map_seconds,
        counts,
        total_rays,
        passes,
        osd,
    })
}

fn describe_osd(o: &OsdOptions) -> String {
    let detect: String = o.detect.iter().map(|c| c.to_string()).collect();
    format!(
        "tag `{}`, base {} / distractor {} rays per pixel, detected by camera rays{}, radius {}° at {} m from a {} m wide screen",
        o.tag,
        o.base,
        o.distractor,
        if detect.is_empty() {
            String::new()
        } else {
            format!(" and {detect} paths")
        },
        o.viewing.foveal_angle,
        o.viewing.viewing_distance,
        o.viewing.screen_width
    )
}

fn describe_rays(kind: Renderer, rays: &RaysSpec) -> String {
    match kind {
        Renderer::Gold | Renderer::Components => format!("{} spp", rays.osd.distractor),
        Renderer::Osd => format!("OSD {}/{}", rays.osd.base, rays.osd.distractor),
        Renderer::Rays | Renderer::Combined => {
            let r = rays.rpp.as_ref().expect("validated");
            format!("{}..{} {}", r.min, r.max, r.mapping)
        }
    }
}

/// The files a rays-per-pixel bench wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// `rays.csv`.
    pub csv: PathBuf,
    /// `rays.json`.
    pub json: PathBuf,
    /// The Markdown table, if asked.
    pub table: Option<PathBuf>,
}

impl RaysResults {
    /// One line per row.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "scene,renderer,crex,rays,seconds,map_seconds,speedup,camera_rays,total_rays,mean_rpp,top_share,passes,\
             rmse,relmse,flip,osd_pixels,osd_rmse,osd_relmse,osd_flip,elsewhere_rmse,elsewhere_relmse,elsewhere_flip\n",
        );
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:.6e}")
            } else {
                String::new()
            }
        };
        for r in &self.rows {
            let e = &r.errors;
            let (ap, ar, arel, af) = e.attended.map_or((0, f64::NAN, f64::NAN, f64::NAN), |a| {
                (a.pixels, a.rmse, a.relmse, a.flip)
            });
            let (er, erel, ef) = e.elsewhere.map_or((f64::NAN, f64::NAN, f64::NAN), |a| {
                (a.rmse, a.relmse, a.flip)
            });
            s.push_str(&format!(
                "{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                r.scene,
                r.renderer.name(),
                r.crex.replace('"', "\"\""),
                r.rays,
                f(r.seconds),
                f(r.map_seconds),
                f(r.speedup),
                r.camera_rays,
                r.total_rays,
                f(r.mean_rpp),
                f(r.top_share),
                r.passes,
                f(e.overall.rmse),
                f(e.overall.relmse),
                f(e.overall.flip),
                ap,
                f(ar),
                f(arel),
                f(af),
                f(er),
                f(erel),
                f(ef)
            ));
        }
        s
    }

    /// The results as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("results serialise")
    }

    /// The paper-style table: per scene, each renderer's time, speed-up, rays and errors
    /// overall, on OSD pixels and elsewhere, with the OSD RMSE as a multiple of gold's.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "Measured with `{}` on {} ({} repeats, median wall time with every map, detection and pass included).\n\
             OSD settings: {}.{}\n\n",
            self.command,
            self.machine,
            self.repeat,
            self.osd,
            self.importance
                .as_ref()
                .map(|i| format!(" Importance of the rays and combined rows: `{i}`."))
                .unwrap_or_default()
        ));
        s.push_str(
            "| scene | renderer | crex | rays per pixel | time (s) | map (s) | speed-up | camera rays | all rays | mean rpp | RMSE | relMSE | ꟻLIP | OSD RMSE | × gold | OSD ꟻLIP | elsewhere RMSE | elsewhere ꟻLIP |\n\
             |---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        let f = |v: f64, d: usize| {
            if v.is_finite() {
                format!("{v:.d$}")
            } else {
                "–".into()
            }
        };
        let e = |v: f64| {
            if v.is_finite() {
                format!("{v:.3e}")
            } else {
                "–".into()
            }
        };
        for r in &self.rows {
            let gold_osd = self
                .rows
                .iter()
                .find(|g| g.scene == r.scene && g.renderer == Renderer::Gold)
                .and_then(|g| g.errors.attended.map(|a| a.rmse));
            let osd = r.errors.attended;
            let ratio = match (osd, gold_osd) {
                (Some(a), Some(g)) if g > 0.0 => a.rmse / g,
                _ => f64::NAN,
            };
            s.push_str(&format!(
                "| {} | {} | `{}` | {} | {} | {} | {}× | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.scene,
                r.renderer.name(),
                r.crex,
                r.rays,
                f(r.seconds, 2),
                f(r.map_seconds, 2),
                f(r.speedup, 2),
                r.camera_rays,
                r.total_rays,
                f(r.mean_rpp, 2),
                e(r.errors.overall.rmse),
                e(r.errors.overall.relmse),
                f(r.errors.overall.flip, 4),
                osd.map_or("–".into(), |a| e(a.rmse)),
                f(ratio, 2),
                osd.map_or("–".into(), |a| f(a.flip, 4)),
                r.errors.elsewhere.map_or("–".into(), |a| e(a.rmse)),
                r.errors.elsewhere.map_or("–".into(), |a| f(a.flip, 4)),
            ));
        }
        for info in &self.references {
            s.push_str(&format!("\nReference of {}.", info.describe()));
        }
        s.push('\n');
        s
    }

    /// Writes `rays.csv` and `rays.json` into `out` and the Markdown table to `table`: all of
    /// them or none.
    pub fn write(&self, out: &Path, table: Option<&Path>) -> Result<Written, BenchError> {
        let mut files = crate::output::Outputs::new();
        let csv = out.join("rays.csv");
        let json = out.join("rays.json");
        super::stage_text(&mut files, &csv, &self.csv())?;
        super::stage_text(&mut files, &json, &self.to_json())?;
        if let Some(t) = table {
            super::stage_text(&mut files, t, &self.markdown())?;
        }
        super::commit(files)?;
        Ok(Written {
            csv,
            json,
            table: table.map(Path::to_path_buf),
        })
    }
}
