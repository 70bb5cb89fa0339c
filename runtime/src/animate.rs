//! Animations for the on-screen-distractor renderer (the seed paper's §3.1 walk-throughs)
//! or for rendering by importance with the object-space features of §3.3 (an `[importance]`
//! table instead of `[osd]`; see [`crate::importance::object`]): a TOML file lists the
//! frames, the camera's keyframes, and per frame how it is rendered and which distractors
//! are active. `crex animate FILE --out DIR` renders them; the format is documented in
//! `docs/animate.md`.
//!
//! ```toml
//! scene = "corridor"              # a built-in scene, or a scene file relative to this file
//! crex = "(DGSTRM)*"              # default
//! frames = 24                     # how many frames, numbered from 0
//!
//! [osd]                           # the OSD renderer of every frame (crex render --osd's defaults)
//! tag = "distractor"
//! base = 1                        # rays per pixel of the base pass
//! rpp = 16                        # rays per pixel on distractors, and of high-quality frames
//! detect = "none"                 # components that detect distractors besides camera rays
//! radius = 2.0                    # degrees of visual angle
//! time_budget = 0.5               # optional: seconds per frame (osd::render_osd_timed)
//!
//! [[keyframe]]                    # at least one, frames strictly increasing
//! frame = 0
//! origin = [0, 1.6, 1.2]
//! target = [0, 1.45, -10]
//! fov = 55                        # optional: the scene's
//!
//! [[frame]]                      # optional: settings of a range of frames
//! first = 0
//! last = 11                       # inclusive; default `first`
//! mode = "auto"                   # auto | selective | high-quality
//! base = 1                        # the base quality of these frames
//! distractors = ["exit-sign-far"] # the active distractors (default: every tagged object)
//! ```
//!
//! The camera moves linearly between keyframes (origin, target and field of view; `up` is the
//! scene's) and holds still before the first and after the last. A frame's mode:
//!
//! * `high-quality`: `rpp` rays in every pixel, exactly the uniform render;
//! * `selective`: the OSD renderer with the frame's active distractors. With none on screen
//!   (an active distractor off-screen, e.g. a sound source) the frame stays at its base
//!   quality: the viewer's attention is off the screen;
//! * `auto` (the default): selective when an active distractor is on screen, else high
//!   quality, as the paper renders frames without distractors.
//!
//! A later `[[frame]]` entry overrides an earlier one where they overlap.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use serde::Deserialize;
use toml::Spanned;

use crate::ScenePlan;
use crate::film::Image;
use crate::importance::object::{self, History, View};
use crate::importance::{Context, Source, Viewing};
use crate::osd::{OsdOptions, render_osd};
use crate::rays::RaysPerPixel;
use crate::render::{RenderOptions, SampleBudget, in_pool, render};
use crate::scene::file::ObjectTags;
use crate::scene::{Camera, Scene};
use crate::schedule::{Policy, ScheduleError, TimeBudget, render_scheduled};
use crate::wavefront::TraceStats;

/// The most frames an animation may have (a typo, not a request).
pub const MAX_FRAMES: u32 = 100_000;

/// Frames per second when the file gives none.
pub const DEFAULT_FPS: f64 = 24.0;

/// The longest time budget of one frame, seconds (a typo, not a request).
pub const MAX_FRAME_SECONDS: f64 = 86_400.0;

/// A frame's time budget as written: above 0 and at most [`MAX_FRAME_SECONDS`].
fn frame_seconds(t: f64) -> Result<f64, String> {
    if t.is_finite() && t > 0.0 && t <= MAX_FRAME_SECONDS {
        Ok(t)
    } else {
        Err(format!(
            "time_budget = {t}: must be above 0 and at most {MAX_FRAME_SECONDS} seconds"
        ))
    }
}

/// A mistake in an animation file, at its line when it has one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnimationError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for AnimationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{l}: {}", self.path.display(), self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for AnimationError {}

/// How a frame is rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Selective when an active distractor is on screen, else high quality.
    Auto,
    /// The OSD renderer, at base quality when no distractor is on screen.
    Selective,
    /// `rpp` rays everywhere.
    HighQuality,
}

/// What a frame turned out to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rendered {
    /// Distractors on screen, rendered by the OSD renderer.
    Selective,
    /// A selective frame with no distractor on screen: base quality everywhere.
    Base,
    /// `rpp` rays everywhere.
    HighQuality,
}

impl Rendered {
    /// The word in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            Rendered::Selective => "selective",
            Rendered::Base => "base",
            Rendered::HighQuality => "high-quality",
        }
    }
}

/// A camera keyframe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    /// The frame it holds at.
    pub frame: u32,
    /// Eye position.
    pub origin: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// Full-angle field of view in degrees (`None`: the scene's).
    pub fov: Option<f32>,
}

/// The settings of frames `first..=last`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRange {
    /// First frame.
    pub first: u32,
    /// Last frame, inclusive.
    pub last: u32,
    /// The mode, if set.
    pub mode: Option<Mode>,
    /// The base quality, if set.
    pub base: Option<u32>,
    /// The active distractors, if set.
    pub distractors: Option<Vec<String>>,
}

/// One frame's settings, every range applied.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSettings {
    /// How it is rendered.
    pub mode: Mode,
    /// The base quality a range set, if any (the OSD's base pass, or the importance
    /// renderer's fewest rays per pixel).
    pub base: Option<u32>,
    /// The OSD renderer's options for it (base quality and active distractors set).
    pub osd: OsdOptions,
}

/// The importance renderer of an animation (its `[importance]` table): rays per pixel, and
/// the `{ }` items of the crex, from one importance source per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportanceSettings {
    /// The source, evaluated for every frame with the animation's [`History`].
    pub source: Source,
    /// Rays per pixel from importance; `max` is also the high-quality frames' count.
    pub rpp: RaysPerPixel,
    /// A time budget per frame (seconds, the frame's map and history included) and the
    /// policy that spends it ([`crate::schedule`]), instead of `rpp`'s fixed counts.
    pub time_budget: Option<(f64, Policy)>,
}

/// An animation file, read and checked.
#[derive(Clone, Debug)]
pub struct Animation {
    /// The file.
    pub path: PathBuf,
    /// The scene argument: a built-in name, or a path (resolved against the file's folder).
    pub scene: String,
    /// The crex of every frame.
    pub crex: String,
    /// Number of frames.
    pub frames: u32,
    /// Frames per second (the clock of `habituation`).
    pub fps: f64,
    /// The OSD renderer's defaults.
    pub osd: OsdOptions,
    /// The OSD renderer's time budget per frame (seconds, detection included), if any.
    pub osd_time_budget: Option<f64>,
    /// The importance renderer, when the file has an `[importance]` table (instead of the
    /// OSD renderer).
    pub importance: Option<ImportanceSettings>,
    /// Keyframes, by frame.
    pub keyframes: Vec<Keyframe>,
    /// Per-range settings, in file order.
    pub ranges: Vec<FrameRange>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    scene: Spanned<String>,
    crex: Option<String>,
    frames: Spanned<i64>,
    fps: Option<Spanned<f64>>,
    #[serde(default)]
    osd: Option<Spanned<RawOsd>>,
    #[serde(default)]
    importance: Option<Spanned<RawImportance>>,
    #[serde(default)]
    keyframe: Vec<Spanned<RawKeyframe>>,
    #[serde(default)]
    frame: Vec<Spanned<RawRange>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOsd {
    tag: Option<String>,
    base: Option<i64>,
    rpp: Option<i64>,
    detect: Option<String>,
    radius: Option<f64>,
    time_budget: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImportance {
    source: String,
    rpp: Option<String>,
    map: Option<String>,
    time_budget: Option<f64>,
    policy: Option<String>,
    policy_rpp: Option<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframe {
    frame: i64,
    origin: [f32; 3],
    target: [f32; 3],
    fov: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRange {
    first: i64,
    last: Option<i64>,
    mode: Option<Mode>,
    base: Option<i64>,
    distractors: Option<Vec<String>>,
}

impl Animation {
    /// Reads and checks the animation file at `path` (through the bounded reader).
    pub fn read(path: &Path) -> Result<Animation, AnimationError> {
        let bytes = crate::limits::read_file(path).map_err(|e| AnimationError {
            path: path.to_path_buf(),
            line: None,
            message: e.to_string(),
        })?;
        let text = String::from_utf8(bytes).map_err(|_| AnimationError {
            path: path.to_path_buf(),
            line: None,
            message: "not UTF-8 text".into(),
        })?;
        Animation::parse(path, &text)
    }

    /// Parses and checks `text`, the contents of the animation file `path`.
    pub fn parse(path: &Path, text: &str) -> Result<Animation, AnimationError> {
        let at = |offset: usize, message: String| AnimationError {
            path: path.to_path_buf(),
            line: Some(crate::scene::file::line_of(text, offset)),
            message,
        };
        let toml_error = |e: toml::de::Error| {
            let line = e.span().map(|s| crate::scene::file::line_of(text, s.start));
            AnimationError {
                path: path.to_path_buf(),
                line,
                message: e.message().to_string(),
            }
        };
        let raw: Raw = toml::from_str(text).map_err(toml_error)?;

        let frames = *raw.frames.get_ref();
        if !(1..=i64::from(MAX_FRAMES)).contains(&frames) {
            return Err(at(
                raw.frames.span().start,
                format!("frames = {frames}: must be 1 to {MAX_FRAMES}"),
            ));
        }
        let frames = frames as u32;

        let mut osd = OsdOptions::default();
        let mut osd_time_budget = None;
        if let Some(o) = &raw.osd {
            let span = o.span().start;
            let o = o.get_ref();
            if let Some(t) = &o.tag {
                osd.tag = t.clone();
            }
            let count = |v: i64, what: &str| -> Result<u32, AnimationError> {
                u32::try_from(v).map_err(|_| at(span, format!("[osd] {what} = {v}: not a count")))
            };
            if let Some(b) = o.base {
                osd.base = count(b, "base")?;
            }
            if let Some(r) = o.rpp {
                osd.distractor = count(r, "rpp")?;
            }
            if let Some(d) = &o.detect {
                osd.detect = crate::osd::parse_detect(d)
                    .map_err(|m| at(span, format!("[osd] detect: {m}")))?;
            }
            if let Some(r) = o.radius {
                osd.viewing.foveal_angle = r;
            }
            osd.validate(crate::bench::levels::MAX_SPP)
                .map_err(|e| at(span, format!("[osd]: {e}")))?;
            if let Some(t) = o.time_budget {
                osd_time_budget =
                    Some(frame_seconds(t).map_err(|m| at(span, format!("[osd] {m}")))?);
            }
        }

        let fps = match &raw.fps {
            None => DEFAULT_FPS,
            Some(f) => {
                let v = *f.get_ref();
                if !(v.is_finite() && v > 0.0 && v <= 1000.0) {
                    return Err(at(
                        f.span().start,
                        format!("fps = {v}: must be above 0 and at most 1000"),
                    ));
                }
                v
            }
        };
        let importance = match &raw.importance {
            None => None,
            Some(i) => {
                let span = i.span().start;
                if raw.osd.is_some() {
                    return Err(at(
                        span,
                        "[importance] and [osd] are two renderers: give one".into(),
                    ));
                }
                let i = i.get_ref();
                let source: Source =
                    i.source
                        .parse()
                        .map_err(|e: crate::importance::source::SourceError| {
                            at(span, format!("[importance] source: {e}"))
                        })?;
                let rpp = RaysPerPixel::parse(
                    i.rpp.as_deref().unwrap_or("1..16"),
                    i.map.as_deref().unwrap_or("linear"),
                    crate::bench::levels::MAX_SPP,
                )
                .map_err(|e| at(span, format!("[importance] rpp: {e}")))?;
                let time_budget = match i.time_budget {
                    None => {
                        if i.policy.is_some() || i.policy_rpp.is_some() {
                            return Err(at(
                                span,
                                "[importance] policy and policy_rpp need a time_budget".into(),
                            ));
                        }
                        None
                    }
                    Some(t) => {
                        frame_seconds(t).map_err(|m| at(span, format!("[importance] {m}")))?;
                        let rays = i
                            .policy_rpp
                            .map(|r| {
                                u32::try_from(r).map_err(|_| {
                                    at(span, format!("[importance] policy_rpp = {r}: not a count"))
                                })
                            })
                            .transpose()?;
                        let policy = Policy::parse(
                            i.policy.as_deref().unwrap_or("rays"),
                            rays,
                            crate::bench::levels::MAX_SPP,
                        )
                        .map_err(|e| at(span, format!("[importance] policy: {e}")))?;
                        Some((t, policy))
                    }
                };
                Some(ImportanceSettings {
                    source,
                    rpp,
                    time_budget,
                })
            }
        };
        // The high-quality count, and the bound of every frame's base quality.
        let top = importance.as_ref().map_or(osd.distractor, |i| i.rpp.max);

        if raw.keyframe.is_empty() {
            return Err(AnimationError {
                path: path.to_path_buf(),
                line: None,
                message: "no [[keyframe]]: give at least one camera keyframe".into(),
            });
        }
        let mut keyframes: Vec<Keyframe> = Vec::new();
        for k in &raw.keyframe {
            let start = k.span().start;
            let r = k.get_ref();
            if !(0..i64::from(frames)).contains(&r.frame) {
                return Err(at(
                    start,
                    format!(
                        "keyframe at frame {}: the frames are 0 to {}",
                        r.frame,
                        frames - 1
                    ),
                ));
            }
            let frame = r.frame as u32;
            if let Some(prev) = keyframes.last() {
                if frame <= prev.frame {
                    return Err(at(
                        start,
                        format!(
                            "keyframe at frame {frame} after one at frame {}: keyframes must be in increasing frame order",
                            prev.frame
                        ),
                    ));
                }
            }
            let origin = Vec3::from_array(r.origin);
            let target = Vec3::from_array(r.target);
            for (what, p) in [("origin", origin), ("target", target)] {
                crate::scene::validate::camera_point(what, p).map_err(|m| at(start, m))?;
            }
            if origin == target {
                return Err(at(start, "the target is the origin".into()));
            }
            if let Some(f) = r.fov {
                if !(f > 0.0 && f < 180.0) {
                    return Err(at(
                        start,
                        format!("fov = {f}: must lie strictly between 0 and 180 degrees"),
                    ));
                }
            }
            keyframes.push(Keyframe {
                frame,
                origin,
                target,
                fov: r.fov,
            });
        }

        let mut ranges = Vec::new();
        for r in &raw.frame {
            let start = r.span().start;
            let v = r.get_ref();
            let last = v.last.unwrap_or(v.first);
            if v.first < 0 || last < v.first || last >= i64::from(frames) {
                return Err(at(
                    start,
                    format!(
                        "frames {}..={last}: an empty range or outside the frames 0 to {}",
                        v.first,
                        frames - 1
                    ),
                ));
            }
            let base = match v.base {
                Some(b) => {
                    let b = u32::try_from(b)
                        .ok()
                        .filter(|&b| b >= 1 && b <= top)
                        .ok_or_else(|| {
                            at(
                                start,
                                format!(
                                    "base = {b}: must be 1 to the {} ({top})",
                                    if importance.is_some() {
                                        "[importance] rpp's MAX"
                                    } else {
                                        "[osd] rpp"
                                    }
                                ),
                            )
                        })?;
                    Some(b)
                }
                None => None,
            };
            if importance.is_some() && v.distractors.is_some() {
                return Err(at(
                    start,
                    "distractors: active distractors are the [osd] renderer's; this file renders by [importance]".into(),
                ));
            }
            ranges.push(FrameRange {
                first: v.first as u32,
                last: last as u32,
                mode: v.mode,
                base,
                distractors: v.distractors.clone(),
            });
        }

        let scene = raw.scene.get_ref().clone();
        let scene = if crate::scene::builtin::NAMES.contains(&scene.as_str()) {
            scene
        } else {
            let dir = path.parent().unwrap_or(Path::new("."));
            dir.join(&scene).to_string_lossy().into_owned()
        };
        Ok(Animation {
            path: path.to_path_buf(),
            scene,
            crex: raw.crex.unwrap_or_else(|| "(DGSTRM)*".into()),
            frames,
            fps,
            osd,
            osd_time_budget,
            importance,
            keyframes,
            ranges,
        })
    }

    /// The camera of `frame`: the keyframes interpolated linearly, on the scene's camera
    /// `base` (its `up`, axis and image size; its field of view where a keyframe has none).
    pub fn camera(&self, frame: u32, base: &Camera) -> Camera {
        let (origin, target, fov) = self.pose(frame, base);
        Camera::look_at(
            origin,
            target,
            base.up_hint(),
            fov,
            base.fov().1,
            base.width,
            base.height,
        )
    }

    /// Origin, target and field of view of `frame`.
    fn pose(&self, frame: u32, base: &Camera) -> (Vec3, Vec3, f32) {
        let fov = base.fov().0;
        let k = &self.keyframes;
        let (a, b, t) = match k.iter().position(|k| k.frame >= frame) {
            None => (k[k.len() - 1], k[k.len() - 1], 0.0),
            Some(0) => (k[0], k[0], 0.0),
            Some(i) => {
                let (a, b) = (k[i - 1], k[i]);
                let t = (frame - a.frame) as f32 / (b.frame - a.frame) as f32;
                (a, b, t)
            }
        };
        let lerp = |x: Vec3, y: Vec3| x + (y - x) * t;
        let fa = a.fov.unwrap_or(fov);
        let fb = b.fov.unwrap_or(fov);
        (
            lerp(a.origin, b.origin),
            lerp(a.target, b.target),
            fa + (fb - fa) * t,
        )
    }

    /// The settings of `frame`, every `[[frame]]` range that holds it applied in order.
    pub fn settings(&self, frame: u32) -> FrameSettings {
        let mut mode = Mode::Auto;
        let mut base = None;
        let mut osd = self.osd.clone();
        for r in self
            .ranges
            .iter()
            .filter(|r| (r.first..=r.last).contains(&frame))
        {
            if let Some(m) = r.mode {
                mode = m;
            }
            if let Some(b) = r.base {
                osd.base = b;
                base = Some(b);
            }
            if let Some(d) = &r.distractors {
                osd.active = Some(d.clone());
            }
        }
        FrameSettings { mode, base, osd }
    }

    /// Refuses, before any frame renders, the distractors that `scene` does not have and a
    /// frame whose interpolated camera has no view (its target at its eye, or looking along
    /// the scene's `up`).
    pub fn check_against(&self, scene: &Scene, tags: &ObjectTags) -> Result<(), AnimationError> {
        let base = &scene.camera;
        for f in 0..self.frames {
            let (origin, target, fov) = self.pose(f, base);
            let size = (u64::from(base.width), u64::from(base.height));
            Camera::checked(origin, target, base.up_hint(), fov, base.fov().1, size).map_err(
                |e| AnimationError {
                    path: self.path.clone(),
                    line: None,
                    message: format!("frame {f}: the interpolated camera: {e}"),
                },
            )?;
        }
        if let Some(imp) = &self.importance {
            for part in imp.source.plain_parts() {
                if let Source::Task(tag) = part {
                    if tags.groups_with(tag).is_empty() {
                        return Err(AnimationError {
                            path: self.path.clone(),
                            line: None,
                            message: format!(
                                "[importance] source: no object of the scene is tagged `{tag}`"
                            ),
                        });
                    }
                }
            }
            return Ok(());
        }
        let mut checked: Vec<Option<Vec<String>>> = Vec::new();
        for f in 0..self.frames {
            let s = self.settings(f);
            if checked.contains(&s.osd.active) {
                continue;
            }
            s.osd
                .distractor_triangles(scene, tags)
                .map_err(|e| AnimationError {
                    path: self.path.clone(),
                    line: None,
                    message: format!("frame {f}: {e}"),
                })?;
            checked.push(s.osd.active);
        }
        Ok(())
    }
}

/// Why a frame could not be rendered.
#[derive(Debug)]
pub enum FrameError {
    /// The on-screen-distractor renderer's.
    Osd(crate::osd::OsdError),
    /// The `[importance]` source's map.
    Importance(crate::importance::ImportanceError),
    /// A render call's.
    Render(crate::render::RenderError),
    /// The time-budgeted scheduler's (a budget too small for the frame's base pass).
    Schedule(crate::schedule::ScheduleError),
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Osd(crate::osd::OsdError::Schedule(e)) => {
                write!(f, "[osd] time_budget: {e}")
            }
            FrameError::Osd(e) => e.fmt(f),
            FrameError::Importance(e) => write!(f, "[importance]: {e}"),
            FrameError::Render(e) => e.fmt(f),
            FrameError::Schedule(e) => write!(f, "time_budget: {e}"),
        }
    }
}

impl std::error::Error for FrameError {}

/// One rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Its number.
    pub index: u32,
    /// What it was rendered as.
    pub rendered: Rendered,
    /// The image.
    pub image: Image,
    /// Rays per pixel.
    pub qbuffer: Vec<u32>,
    /// Per pixel, the distractor it shows, and the distractors' names.
    pub osd: (Vec<Option<u32>>, Vec<String>),
    /// Rays traced.
    pub stats: TraceStats,
    /// Rays by component.
    pub per_component: [u64; 6],
    /// Render passes.
    pub passes: usize,
    /// Wall-clock seconds, detection and every pass included.
    pub seconds: f64,
    /// What did not stop the frame (a distractor not on screen).
    pub warnings: Vec<String>,
}

/// Renders frame `index` of `animation` with `plan` on `scene`, whose camera is set to the
/// frame's; `history` holds the frames before (in order) and is advanced past this one.
pub fn render_frame(
    animation: &Animation,
    index: u32,
    scene: &Scene,
    plan: &ScenePlan,
    tags: &ObjectTags,
    options: &RenderOptions,
    history: &mut History,
) -> Result<Frame, FrameError> {
    let start = Instant::now();
    let settings = animation.settings(index);
    if let Some(imp) = &animation.importance {
        return importance_frame(
            imp, &settings, index, scene, plan, tags, options, history, start,
        );
    }
    let rpp = settings.osd.distractor;
    let budget = animation.osd_time_budget.map(|seconds| TimeBudget {
        start,
        seconds,
        reserve: 0.0,
    });
    // Under a budget a high-quality frame is a uniform progressive render.
    let high_quality = |start| match budget {
        None => high_quality_frame(index, rpp, scene, plan, options, start),
        Some(b) => {
            let (mut frame, complete) =
                budgeted_high_quality(index, rpp, b.seconds, scene, plan, options, start)?;
            if !complete {
                frame.warnings.push(format!(
                    "the time budget of {} s ended before every pixel reached {rpp} rays",
                    b.seconds
                ));
            }
            Ok(frame)
        }
    };
    if settings.mode == Mode::HighQuality {
        return high_quality(start);
    }
    let out = match &budget {
        None => render_osd(scene, plan, None, tags, &settings.osd, options),
        Some(b) => crate::osd::render_osd_timed(
            scene,
            plan,
            None,
            tags,
            &settings.osd,
            options,
            b,
            &mut |_, _, _| {},
        ),
    }
    .map_err(FrameError::Osd)?;
    let on_screen = out.osd.iter().any(|&b| b);
    let mut kept = None;
    if !on_screen && settings.mode == Mode::Auto {
        // No distractor on screen: the paper renders such frames at high quality. The
        // detection pass counts in the frame's time; under a budget, a frame whose
        // detection left too little time for another base pass keeps the detection's.
        match high_quality(start) {
            Err(FrameError::Schedule(ScheduleError::TooSmall { .. })) => {
                kept = Some(
                    "no distractor on screen and too little of the time budget left for a high-quality frame: the frame keeps its base quality".to_string(),
                );
            }
            other => return other,
        }
    }
    let osd = out.distractor_map(scene);
    let mut warnings = out.warnings;
    warnings.extend(kept);
    Ok(Frame {
        index,
        rendered: if on_screen {
            Rendered::Selective
        } else {
            Rendered::Base
        },
        image: out.image,
        qbuffer: out.qbuffer,
        osd,
        stats: out.stats,
        per_component: out.plan_stats.per_component,
        passes: out.passes.len(),
        seconds: start.elapsed().as_secs_f64(),
        warnings,
    })
}

/// The history of `animation` before frame `first`: its earlier frames' cameras (scene
/// camera `base`, at the size of `options`) and what they showed, traced one ray per pixel,
/// so that a frame's `motion` and `habituation` do not depend on where a run starts.
pub fn history_before(
    animation: &Animation,
    first: u32,
    scene: &Scene,
    base: &Camera,
    options: &RenderOptions,
) -> History {
    let mut history = History::start(animation.fps);
    let needed = animation
        .importance
        .as_ref()
        .is_some_and(|i| i.source.needs_history());
    if needed {
        for f in 0..first.min(animation.frames) {
            let camera = animation.camera(f, base);
            let camera = match options.size {
                Some((w, h)) => camera.with_size(w, h),
                None => camera,
            };
            let view = in_pool(options.threads, || object::view(scene, &camera));
            history.advance(&camera, &view);
        }
    }
    history
}

/// Frame `index` at `rpp` rays in every pixel: exactly the uniform render; `start` is when
/// the frame's work began (a detection pass before it counts in its time).
fn high_quality_frame(
    index: u32,
    rpp: u32,
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
    start: Instant,
) -> Result<Frame, FrameError> {
    let (w, h) = options.image_size(scene);
    let pixels = w as usize * h as usize;
    let out = render(
        scene,
        plan,
        None,
        &SampleBudget::Uniform(rpp),
        0..rpp,
        options,
    )
    .map_err(FrameError::Render)?;
    Ok(Frame {
        index,
        rendered: Rendered::HighQuality,
        image: out.image,
        qbuffer: vec![rpp; pixels],
        osd: (vec![None; pixels], Vec::new()),
        stats: out.stats,
        per_component: out.plan_stats.per_component,
        passes: 1,
        seconds: start.elapsed().as_secs_f64(),
        warnings: Vec::new(),
    })
}

/// Records a frame seen through `camera` in `history` when the source needs one: from the
/// view its evaluation traced, or from a view traced for it.
fn advance(
    history: &mut History,
    imp: &ImportanceSettings,
    view: Option<&View>,
    scene: &Scene,
    camera: &Camera,
    options: &RenderOptions,
) {
    match view {
        Some(view) => history.advance(camera, view),
        None if imp.source.needs_history() => {
            let view = in_pool(options.threads, || object::view(scene, camera));
            history.advance(camera, &view);
        }
        None => {}
    }
}

/// A frame's time budget: its seconds from `start`, and the policy that spends them.
#[derive(Clone, Copy)]
struct Timed {
    seconds: f64,
    policy: Policy,
    start: Instant,
}

/// Frame `index` rendered by the scheduler within `timed`, and whether every pixel reached
/// the top of its ladder.
fn scheduled_frame(
    index: u32,
    rendered: Rendered,
    scene: &Scene,
    plan: &ScenePlan,
    map: Option<&crate::importance::ImportanceMap>,
    timed: Timed,
    options: &RenderOptions,
) -> Result<(Frame, bool), FrameError> {
    let budget = TimeBudget {
        start: timed.start,
        seconds: timed.seconds,
        reserve: 0.0,
    };
    let out = render_scheduled(
        scene,
        plan,
        map,
        timed.policy,
        &budget,
        options,
        &mut |_, _, _| {},
        &mut |_, _| Ok(()),
    )
    .map_err(FrameError::Schedule)?;
    let pixels = out.counts.len();
    let frame = Frame {
        index,
        rendered,
        image: out.image,
        qbuffer: out.counts,
        osd: (vec![None; pixels], Vec::new()),
        stats: out.stats,
        per_component: out.plan_stats.per_component,
        passes: out.rounds.len(),
        seconds: timed.start.elapsed().as_secs_f64(),
        warnings: Vec::new(),
    };
    Ok((frame, out.complete))
}

/// Frame `index` as a high-quality frame under a budget: a uniform progressive render of up
/// to `rpp` rays in every pixel within `seconds` from `start`, and whether every pixel
/// reached `rpp`.
fn budgeted_high_quality(
    index: u32,
    rpp: u32,
    seconds: f64,
    scene: &Scene,
    plan: &ScenePlan,
    options: &RenderOptions,
    start: Instant,
) -> Result<(Frame, bool), FrameError> {
    let timed = Timed {
        seconds,
        policy: Policy::Rays {
            max: rpp,
            by_importance: false,
        },
        start,
    };
    scheduled_frame(
        index,
        Rendered::HighQuality,
        scene,
        plan,
        None,
        timed,
        options,
    )
}

/// A frame of an animation rendered by importance: rays per pixel (and the `{ }` items)
/// from the frame's map; high-quality frames get the most rays everywhere. Every frame, a
/// high-quality one too, is seen by the viewer, so each advances the history.
#[allow(clippy::too_many_arguments)]
fn importance_frame(
    imp: &ImportanceSettings,
    settings: &FrameSettings,
    index: u32,
    scene: &Scene,
    plan: &ScenePlan,
    tags: &ObjectTags,
    options: &RenderOptions,
    history: &mut History,
    start: Instant,
) -> Result<Frame, FrameError> {
    let camera = options.camera(scene);
    let (w, h) = (camera.width as usize, camera.height as usize);
    if settings.mode == Mode::HighQuality {
        let frame = match imp.time_budget {
            None => high_quality_frame(index, imp.rpp.max, scene, plan, options, start)?,
            // Under a budget a high-quality frame is a uniform progressive render.
            Some((seconds, _)) => {
                budgeted_high_quality(index, imp.rpp.max, seconds, scene, plan, options, start)?.0
            }
        };
        advance(history, imp, None, scene, &camera, options);
        return Ok(frame);
    }
    let cx = Context {
        scene,
        plan,
        tags,
        viewing: Viewing::default(),
        options,
        history: Some(history),
    };
    let evaluated = imp.source.evaluate(&cx).map_err(FrameError::Importance)?;
    if let Some((seconds, policy)) = imp.time_budget {
        // The frame's budget counts from the start of its work: the map is in it.
        let timed = Timed {
            seconds,
            policy,
            start,
        };
        let map = Some(&evaluated.map);
        let (mut frame, complete) =
            scheduled_frame(index, Rendered::Selective, scene, plan, map, timed, options)?;
        advance(
            history,
            imp,
            evaluated.view.as_ref(),
            scene,
            &camera,
            options,
        );
        frame.seconds = start.elapsed().as_secs_f64();
        frame.warnings = evaluated.warnings;
        if !complete {
            frame.warnings.push(format!(
                "the time budget of {seconds} s ended before every pixel reached its quality"
            ));
        }
        return Ok(frame);
    }
    let mut rpp = imp.rpp;
    if let Some(b) = settings.base {
        rpp.min = b;
    }
    let budget = rpp.budget(&evaluated.map);
    let out = render(
        scene,
        plan,
        Some(&evaluated.map),
        &budget,
        0..rpp.max,
        options,
    )
    .map_err(FrameError::Render)?;
    advance(
        history,
        imp,
        evaluated.view.as_ref(),
        scene,
        &camera,
        options,
    );
    let SampleBudget::PerPixel(qbuffer) = budget else {
        unreachable!("a budget from importance is per pixel")
    };
    Ok(Frame {
        index,
        rendered: Rendered::Selective,
        image: out.image,
        qbuffer,
        osd: (vec![None; w * h], Vec::new()),
        stats: out.stats,
        per_component: out.plan_stats.per_component,
        passes: 1,
        seconds: start.elapsed().as_secs_f64(),
        warnings: evaluated.warnings,
    })
}

/// The CSV header of [`Frame::csv_line`].
pub const CSV_HEADER: &str = "frame,rendered,seconds,passes,camera_rays,D,G,S,T,R,M,shadow_rays,total_rays,mean_rpp,osd_pixels,quality_shares";

impl Frame {
    /// The frame's line of `frames.csv`: time, rays by component, and the share of pixels at
    /// each quality (`q:share` pairs separated by `;`).
    pub fn csv_line(&self) -> String {
        let camera: u64 = self.qbuffer.iter().map(|&q| u64::from(q)).sum();
        let n = self.qbuffer.len().max(1);
        let mut levels: Vec<u32> = self.qbuffer.clone();
        levels.sort_unstable();
        let mut shares = Vec::new();
        let mut i = 0;
        while i < levels.len() {
            let q = levels[i];
            let j = levels.partition_point(|&x| x <= q);
            shares.push(format!("{q}:{:.4}", (j - i) as f64 / n as f64));
            i = j;
        }
        let osd_pixels = self.osd.0.iter().filter(|d| d.is_some()).count();
        let c = &self.per_component;
        format!(
            "{},{},{:.6},{},{camera},{},{},{},{},{},{},{},{},{:.4},{osd_pixels},{}",
            self.index,
            self.rendered.name(),
            self.seconds,
            self.passes,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            self.stats.shadow_rays,
            self.stats.total(),
            camera as f64 / n as f64,
            shares.join(";")
        )
    }
}
