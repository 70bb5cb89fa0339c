//! Where a render's importance map comes from, as named on the command line:
//!
//! | source | map |
//! |---|---|
//! | `saliency` | saliency of the snapshot ([`super::snapshot`](mod@super::snapshot)) |
//! | `task` / `task:TAG` | the task map of objects tagged `task` / `TAG` ([`super::task`]) |
//! | `file:PATH` | a grey PNG (8/16 bit) or EXR, resampled to the image, clamped |
//! | `depth` | near surfaces important, far ones not ([`super::object`]) |
//! | `motion` / `motion:PX` | on-screen speed since the previous frame (animations) |
//! | `habituation` / `habituation:S` | objects new on screen important, fading with half-life S s (animations) |
//! | `max:A,B,…` | the per-pixel maximum of the sources |
//! | `mix:A=w,B=w,…` | their weighted mean, weights ≥ 0 normalised by their sum |
//!
//! `max:` and `mix:` take plain sources (not `max:`/`mix:` again); a path
//! with a comma cannot be named inside them. Every source is computed once
//! per evaluation even when named twice.

use super::object::{self, History, View};
use super::task::{Viewing, task_map};
use super::{
    ImportanceError, ImportanceMap, Map, Snapshot, for_image, measured_snapshot, read_map,
    saliency_of,
};
use crate::film::Image;
use crate::render::{RenderOptions, in_pool};
use crate::scene::Scene;
use crate::scene::file::ObjectTags;
use crate::scene_plan::ScenePlan;
use std::path::PathBuf;
use std::time::Instant;

/// One source of importance.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    Saliency,
    Task(String),
    File(PathBuf),
    Depth,
    /// Speed in pixels per frame that counts as importance 1; `None`: the frame's fastest.
    Motion(Option<f32>),
    /// Half-life in seconds.
    Habituation(f64),
    Max(Vec<Source>),
    Mix(Vec<(Source, f64)>),
}

/// A source that does not parse, with the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceError(pub String);

impl std::fmt::Display for SourceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SourceError {}

const SOURCES: &str = "saliency, task, task:TAG, file:PATH, depth, motion, motion:PX, \
                       habituation, habituation:S, max:A,B,... and mix:A=w,B=w,...";

/// A number after `name:` that must be finite and above 0.
fn positive(s: &str, name: &str, unit: &str) -> Result<f64, SourceError> {
    s.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0 && *v <= 1e9)
        .ok_or_else(|| {
            SourceError(format!(
                "`{name}:{s}`: {unit} must be a number above 0 and at most 1e9"
            ))
        })
}

fn plain(s: &str) -> Result<Source, SourceError> {
    let s = s.trim();
    if s == "saliency" {
        return Ok(Source::Saliency);
    }
    if s == "task" {
        return Ok(Source::Task("task".into()));
    }
    if let Some(tag) = s.strip_prefix("task:") {
        if tag.is_empty() {
            return Err(SourceError("`task:` needs a tag name".into()));
        }
        return Ok(Source::Task(tag.into()));
    }
    match s {
        "depth" => return Ok(Source::Depth),
        "motion" => return Ok(Source::Motion(None)),
        "habituation" => return Ok(Source::Habituation(object::HALF_LIFE)),
        _ => {}
    }
    if let Some(px) = s.strip_prefix("motion:") {
        let px = positive(
            px,
            "motion",
            "the speed in pixels per frame of importance 1",
        )?;
        return Ok(Source::Motion(Some(px as f32)));
    }
    if let Some(t) = s.strip_prefix("habituation:") {
        let t = positive(t, "habituation", "the half-life in seconds")?;
        return Ok(Source::Habituation(t));
    }
    if let Some(path) = s.strip_prefix("file:") {
        if path.is_empty() {
            return Err(SourceError("`file:` needs a path".into()));
        }
        return Ok(Source::File(path.into()));
    }
    if s.starts_with("max:") || s.starts_with("mix:") {
        return Err(SourceError(format!(
            "`{s}`: `max:` and `mix:` take plain sources, not `max:` or `mix:` again"
        )));
    }
    Err(SourceError(format!(
        "`{s}` is not an importance source (have {SOURCES})"
    )))
}

impl std::str::FromStr for Source {
    type Err = SourceError;

    fn from_str(s: &str) -> Result<Source, SourceError> {
        let list = |rest: &str, what: &str| -> Result<Vec<String>, SourceError> {
            let parts: Vec<String> = rest.split(',').map(|p| p.trim().to_string()).collect();
            if parts.iter().any(String::is_empty) || parts.is_empty() {
                return Err(SourceError(format!(
                    "`{s}`: `{what}:` takes a comma-separated list of sources"
                )));
            }
            Ok(parts)
        };
        if let Some(rest) = s.strip_prefix("max:") {
            return list(rest, "max")?
                .iter()
                .map(|p| plain(p))
                .collect::<Result<_, _>>()
                .map(Source::Max);
        }
        if let Some(rest) = s.strip_prefix("mix:") {
            let mut out = Vec::new();
            for part in list(rest, "mix")? {
                let (name, w) = part.rsplit_once('=').ok_or_else(|| {
                    SourceError(format!("`{part}` in `{s}`: a mix entry is SOURCE=WEIGHT"))
                })?;
                let w: f64 = w.trim().parse().map_err(|_| {
                    SourceError(format!("`{part}` in `{s}`: the weight must be a number"))
                })?;
                if !(w.is_finite() && w >= 0.0) {
                    return Err(SourceError(format!(
                        "`{part}` in `{s}`: a weight must be finite and not negative"
                    )));
                }
                out.push((plain(name)?, w));
            }
            let total = out.iter().map(|(_, w)| w).sum::<f64>();
            if total <= 0.0 {
                return Err(SourceError(format!(
                    "`{s}`: the weights sum to 0; give one a positive weight"
                )));
            }
            // Each weight is divided by the sum: a sum beyond f64 would make every one 0.
            if !total.is_finite() {
                return Err(SourceError(format!(
                    "`{s}`: the weights sum to more than {:e}; use smaller weights (only \
                     their ratios matter)",
                    f64::MAX
                )));
            }
            return Ok(Source::Mix(out));
        }
        plain(s)
    }
}

/// What a source is evaluated against: the render it is for.
pub struct Context<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The plan the map is for (its pre-selective part makes the snapshot).
    pub plan: &'a ScenePlan,
    /// The scene's object tags (task maps).
    pub tags: &'a ObjectTags,
    /// The viewing conditions of task maps.
    pub viewing: Viewing,
    /// The render's options: size, seed, depth and threads hold for the map too.
    pub options: &'a RenderOptions,
    /// The earlier frames of an animation, for `motion` and `habituation`; `None` for a
    /// single render, which refuses them.
    pub history: Option<&'a History>,
}

/// An evaluated map, what the user should know about it (e.g. a task object out of view),
/// and the wall-clock seconds it took (snapshot included).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    /// The map, at the render's size.
    pub map: ImportanceMap,
    /// Problems that did not stop the evaluation.
    pub warnings: Vec<String>,
    /// Wall-clock seconds of the evaluation.
    pub seconds: f64,
    /// The pre-selective snapshot, when a `saliency` part of the source rendered one (the
    /// `snapshot` AOV shows it without rendering it again).
    pub snapshot: Option<Image>,
    /// The snapshot's measured cost of a sample per pixel
    /// ([`super::Snapshot::sample_cost`]), when it rendered one: the render's cost predictor
    /// ([`crate::render::RenderOptions::sample_cost`]).
    pub sample_cost: Option<Vec<f32>>,
    /// What each pixel centre sees, when an object-space part of the source needed it (an
    /// animation records it in its [`History`]).
    pub view: Option<View>,
}

impl Source {
    /// The importance of every pixel of the render's view, on the render's threads.
    pub fn evaluate(&self, cx: &Context<'_>) -> Result<Evaluated, ImportanceError> {
        let start = Instant::now();
        let (w, h) = cx.options.image_size(cx.scene);
        let mut scratch = Scratch::default();
        let values = in_pool(cx.options.threads, || self.compute(cx, &mut scratch))?;
        let map = ImportanceMap::new(w, h, values)
            .map_err(|e| ImportanceError::Invalid(format!("{self:?}: {e}")))?;
        let (snapshot, sample_cost) = scratch.snapshot.map(|s| (s.image, s.sample_cost)).unzip();
        Ok(Evaluated {
            map,
            warnings: scratch.warnings,
            seconds: start.elapsed().as_secs_f64(),
            snapshot,
            sample_cost,
            view: scratch.view,
        })
    }

    /// The map of this source; plain sources are computed once per evaluation. The parser
    /// only nests plain sources in `max:`/`mix:`, but any nesting built in code works too
    /// (an empty `max` is 0 everywhere, an empty or zero-weight `mix` too).
    fn compute(
        &self,
        cx: &Context<'_>,
        scratch: &mut Scratch,
    ) -> Result<Vec<f32>, ImportanceError> {
        let camera = cx.options.camera(cx.scene);
        let (w, h) = (camera.width as usize, camera.height as usize);
        let n = w * h;
        match self {
            Source::Max(parts) => {
                let mut out = vec![0.0f32; n];
                for p in parts {
                    for (o, v) in out.iter_mut().zip(p.compute(cx, scratch)?) {
                        *o = o.max(v);
                    }
                }
                Ok(out)
            }
            Source::Mix(parts) => {
                let total: f64 = parts.iter().map(|(_, w)| w).sum();
                let mut acc = vec![0.0f64; n];
                if total > 0.0 {
                    for (p, w) in parts {
                        let m = p.compute(cx, scratch)?;
                        for (a, v) in acc.iter_mut().zip(m) {
                            *a += w / total * f64::from(v);
                        }
                    }
                }
                Ok(acc
                    .into_iter()
                    .map(|v| (v as f32).clamp(0.0, 1.0))
                    .collect())
            }
            Source::Saliency => {
                let shot = &mut scratch.snapshot;
                memo(&mut scratch.cache, self, || {
                    let measured = measured_snapshot(cx.scene, cx.plan, cx.options)
                        .map_err(ImportanceError::Render)?;
                    let map = saliency_of(&measured.image, cx.options);
                    *shot = Some(measured);
                    Ok(map)
                })
            }
            Source::Depth => {
                let view = scratch.view(cx);
                Ok(object::depth_map(view))
            }
            Source::Motion(reference) => {
                let history = animation_only(cx, "motion")?;
                let view = scratch.view(cx);
                Ok(match &history.previous {
                    Some(previous) => {
                        object::motion_map(&object::speeds(view, previous), *reference)
                    }
                    // The first frame: the camera has not moved yet.
                    None => vec![0.0; n],
                })
            }
            Source::Habituation(half_life) => {
                let history = animation_only(cx, "habituation")?;
                let view = scratch.view(cx);
                Ok(history.habituation_map(view, *half_life))
            }
            Source::File(path) => memo(&mut scratch.cache, self, || {
                Ok(for_image(&read_map(path)?, w, h))
            }),
            Source::Task(tag) => memo(&mut scratch.cache, self, || {
                cx.viewing.validate().map_err(ImportanceError::Invalid)?;
                let (map, visible): (Map, bool) =
                    task_map(cx.scene, &camera, cx.tags, tag, &cx.viewing)
                        .map_err(|e| ImportanceError::Invalid(e.to_string()))?;
                if !visible {
                    scratch.warnings.push(format!(
                        "no object tagged `{tag}` is in view: the task map is 0 everywhere"
                    ));
                }
                Ok(map.data)
            }),
        }
    }
}

impl Source {
    /// Every plain source this one names, itself included.
    pub fn plain_parts(&self) -> Vec<&Source> {
        match self {
            Source::Max(parts) => parts.iter().flat_map(Source::plain_parts).collect(),
            Source::Mix(parts) => parts.iter().flat_map(|(p, _)| p.plain_parts()).collect(),
            plain => vec![plain],
        }
    }

    /// Whether the source needs an animation's earlier frames (`motion`, `habituation`).
    pub fn needs_history(&self) -> bool {
        self.plain_parts()
            .iter()
            .any(|p| matches!(p, Source::Motion(_) | Source::Habituation(_)))
    }
}

/// What one evaluation gathers besides its map: plain sources computed so far (each once),
/// the warnings, and the snapshot if one was rendered.
#[derive(Default)]
struct Scratch {
    cache: Vec<(Source, Vec<f32>)>,
    warnings: Vec<String>,
    snapshot: Option<Snapshot>,
    view: Option<View>,
}

impl Scratch {
    /// What the render's camera sees, traced once per evaluation.
    fn view(&mut self, cx: &Context<'_>) -> &View {
        self.view
            .get_or_insert_with(|| object::view(cx.scene, &cx.options.camera(cx.scene)))
    }
}

/// The animation history of `cx`, or the error of a single render that names `feature`.
fn animation_only<'a>(cx: &Context<'a>, feature: &str) -> Result<&'a History, ImportanceError> {
    cx.history.ok_or_else(|| {
        ImportanceError::Invalid(format!(
            "`{feature}` is a feature of animations: it needs the earlier frames; name it in \
             an animation file's [importance] source (crex animate)"
        ))
    })
}

/// The map of `key` from the cache, or computed and cached.
fn memo(
    cache: &mut Vec<(Source, Vec<f32>)>,
    key: &Source,
    compute: impl FnOnce() -> Result<Vec<f32>, ImportanceError>,
) -> Result<Vec<f32>, ImportanceError> {
    if let Some((_, m)) = cache.iter().find(|(s, _)| s == key) {
        return Ok(m.clone());
    }
    let map = compute()?;
    cache.push((key.clone(), map.clone()));
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse_and_mistakes_are_explained() {
        let p = |s: &str| s.parse::<Source>();
        assert_eq!(p("saliency"), Ok(Source::Saliency));
        assert_eq!(p("task"), Ok(Source::Task("task".into())));
        assert_eq!(p("task:exit"), Ok(Source::Task("exit".into())));
        assert_eq!(p("file:a/b.png"), Ok(Source::File("a/b.png".into())));
        assert_eq!(
            p("max:saliency,task"),
            Ok(Source::Max(vec![
                Source::Saliency,
                Source::Task("task".into())
            ]))
        );
        assert_eq!(
            p("mix:saliency=1,file:m.exr=3"),
            Ok(Source::Mix(vec![
                (Source::Saliency, 1.0),
                (Source::File("m.exr".into()), 3.0)
            ]))
        );
        for (bad, says) in [
            ("sal", "not an importance source"),
            ("file:", "needs a path"),
            ("task:", "needs a tag"),
            ("max:", "comma-separated"),
            ("max:saliency,,task", "comma-separated"),
            ("max:mix:task=1", "plain sources"),
            ("mix:saliency", "SOURCE=WEIGHT"),
            ("mix:saliency=x", "must be a number"),
            ("mix:saliency=-1", "not negative"),
            ("mix:saliency=inf", "finite"),
            ("mix:saliency=0,task=0", "sum to 0"),
            ("mix:saliency=1e308,task=1e308", "smaller weights"),
        ] {
            let e = p(bad).expect_err(bad).0;
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn combinations_built_in_code_nest_and_empty_ones_are_zero() {
        let scene = crate::scene::builtin::load("cbox").unwrap();
        let plan = ScenePlan::bind(&scene, &crex::check_str("{D}").unwrap());
        let tags = ObjectTags::default();
        let options = RenderOptions {
            size: Some((8, 6)),
            ..RenderOptions::default()
        };
        let cx = Context {
            scene: &scene,
            plan: &plan,
            tags: &tags,
            viewing: Viewing::default(),
            options: &options,
            history: None,
        };
        let empty = Source::Max(vec![Source::Mix(vec![]), Source::Max(vec![])]);
        assert_eq!(empty.evaluate(&cx).unwrap().map.values(), &[0.0; 48]);
        let sal = Source::Saliency.evaluate(&cx).unwrap().map;
        let nested = Source::Mix(vec![(Source::Max(vec![Source::Saliency]), 1.0)]);
        assert_eq!(nested.evaluate(&cx).unwrap().map, sal);
    }
}
