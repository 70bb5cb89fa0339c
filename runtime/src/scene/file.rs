//! Scene files: a small TOML description that names an OBJ/MTL pair and sets
//! what an OBJ cannot say — the camera, the film size, the integrator's
//! depths, materials beyond MTL's vocabulary (GGX glossy, specular coat),
//! per-object material overrides, and object tags (task objects and
//! distractors for importance maps).
//!
//! ```toml
//! obj = "corridor.obj"                  # relative to this file
//! [camera]
//! origin = [0, 1.6, 8]
//! target = [0, 1.4, 0]
//! up = [0, 1, 0]                        # default
//! fov = 45                              # degrees, full angle
//! fov_axis = "x"                        # x | y | smaller | larger | diagonal (default x)
//! [film]
//! width = 512                           # default 256
//! height = 384                          # default 256
//! [render]
//! max_depth = 8                         # path segments, as the reference counts them
//! rr_depth = 5
//! [materials.brushed]                   # define or replace a material by name
//! type = "ggx"                          # diffuse | mirror | glass | ggx | coat
//! alpha = 0.2
//! reflectance = [0.9, 0.9, 0.9]
//! [objects.exit-sign]                   # an OBJ `o`/`g` group
//! material = "brushed"                  # optional override
//! tags = ["task"]                       # task | distractor | any [a-z0-9_-] word
//! ```
//!
//! Every mistake is an error that names the file and the line: an unknown
//! key, a value of the wrong type or out of range, a material or object
//! that does not exist.

use glam::Vec3;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

use super::camera::CameraField;
use super::validate;
use super::{Camera, Files, FovAxis, MAX_DEPTH, Material, Scene, SceneError, Settings, obj};
use crate::shading::Bsdf;

pub use super::camera::{MAX_PIXELS, MAX_SIDE};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    obj: Spanned<String>,
    name: Option<String>,
    camera: RawCamera,
    #[serde(default)]
    film: RawFilm,
    #[serde(default)]
    render: RawRender,
    #[serde(default)]
    materials: BTreeMap<String, Spanned<RawMaterial>>,
    #[serde(default)]
    objects: BTreeMap<String, Spanned<RawObject>>,
}

/// Three numbers, exactly: an array of two or four is an error at its span, not truncated.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Triple([f32; 3]);

impl<'de> Deserialize<'de> for Triple {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Triple, D::Error> {
        let v = Vec::<f32>::deserialize(d)?;
        <[f32; 3]>::try_from(v.as_slice())
            .map(Triple)
            .map_err(|_| serde::de::Error::invalid_length(v.len(), &"exactly three numbers"))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    origin: Spanned<Triple>,
    target: Spanned<Triple>,
    #[serde(default = "default_up")]
    up: Spanned<Triple>,
    fov: Spanned<f32>,
    #[serde(default = "default_axis")]
    fov_axis: Spanned<RawFovAxis>,
}

fn default_axis() -> Spanned<RawFovAxis> {
    Spanned::new(0..0, RawFovAxis::X)
}

fn default_up() -> Spanned<Triple> {
    Spanned::new(0..0, Triple([0.0, 1.0, 0.0]))
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawFovAxis {
    X,
    Y,
    Smaller,
    Larger,
    Diagonal,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFilm {
    #[serde(default = "default_side")]
    width: Spanned<u64>,
    #[serde(default = "default_side")]
    height: Spanned<u64>,
}

impl Default for RawFilm {
    fn default() -> RawFilm {
        RawFilm {
            width: default_side(),
            height: default_side(),
        }
    }
}

fn default_side() -> Spanned<u64> {
    Spanned::new(0..0, 256)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRender {
    #[serde(default = "default_max_depth")]
    max_depth: Spanned<u64>,
    #[serde(default = "default_rr_depth")]
    rr_depth: Spanned<u64>,
}

impl Default for RawRender {
    fn default() -> RawRender {
        RawRender {
            max_depth: default_max_depth(),
            rr_depth: default_rr_depth(),
        }
    }
}

fn default_max_depth() -> Spanned<u64> {
    Spanned::new(0..0, 8)
}

fn default_rr_depth() -> Spanned<u64> {
    Spanned::new(0..0, 5)
}

/// A material table. Flat rather than a tagged enum so that every field
/// keeps its span (serde's tagged enums buffer their content and lose it):
/// fields that do not apply to the `type` are rejected where they stand.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    reflectance: Option<Spanned<Triple>>,
    alpha: Option<Spanned<f32>>,
    ior: Option<Spanned<f32>>,
    ext_ior: Option<Spanned<f32>>,
    emission: Option<Spanned<Triple>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    material: Option<String>,
    #[serde(default)]
    tags: Vec<String>,
}

/// The tags of the scene's objects, by OBJ group name.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ObjectTags {
    pub by_group: BTreeMap<String, Vec<String>>,
}

impl ObjectTags {
    /// The groups that carry `tag`.
    pub fn groups_with(&self, tag: &str) -> Vec<&str> {
        self.by_group
            .iter()
            .filter(|(_, tags)| tags.iter().any(|t| t == tag))
            .map(|(g, _)| g.as_str())
            .collect()
    }
}

/// A parsed and validated scene file, before its OBJ is read.
#[derive(Clone, Debug)]
pub struct SceneFile {
    pub path: PathBuf,
    /// Where the file came from, and so where its OBJ is read from.
    pub files: Files,
    pub name: String,
    pub obj: PathBuf,
    pub camera: Camera,
    pub settings: Settings,
    pub materials: Vec<Material>,
    /// Per OBJ group: the material to use instead of the MTL's, and tags.
    pub objects: BTreeMap<String, (Option<String>, Vec<String>)>,
    /// Lines of the objects' entries, to report unknown groups.
    object_lines: BTreeMap<String, usize>,
}

/// Turns a byte offset of the file into a 1-based line number.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

/// The text of a scene file and where it came from, to report mistakes at their line.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Source<'_> {
    /// The error `message` at byte `offset`.
    fn error(&self, offset: usize, message: String) -> SceneError {
        SceneError::Parse {
            path: self.path.to_path_buf(),
            line: line_of(self.text, offset),
            message,
        }
    }
}

/// The `[camera]` and `[film]` tables.
fn camera(raw: &RawCamera, film: &RawFilm, at: &Source) -> Result<Camera, SceneError> {
    let vec3 = |v: &Spanned<Triple>, what: &str| -> Result<Vec3, SceneError> {
        let p = Vec3::from_array(v.get_ref().0);
        validate::camera_point(what, p).map_err(|message| at.error(v.span().start, message))?;
        Ok(p)
    };
    let origin = vec3(&raw.origin, "camera.origin")?;
    let target = vec3(&raw.target, "camera.target")?;
    let up = vec3(&raw.up, "camera.up")?;
    let fov = *raw.fov.get_ref();
    let axis = match *raw.fov_axis.get_ref() {
        RawFovAxis::X => FovAxis::X,
        RawFovAxis::Y => FovAxis::Y,
        RawFovAxis::Smaller => FovAxis::Smaller,
        RawFovAxis::Larger => FovAxis::Larger,
        RawFovAxis::Diagonal => FovAxis::Diagonal,
    };
    let size = (*film.width.get_ref(), *film.height.get_ref());
    Camera::checked(origin, target, up, fov, axis, size).map_err(|e| {
        let (name, span) = match e.field() {
            CameraField::Target => ("camera.target", raw.target.span()),
            CameraField::Up => ("camera.up", raw.up.span()),
            CameraField::Fov => ("camera.fov", raw.fov.span()),
            CameraField::Width => ("film.width", film.width.span()),
            CameraField::Height => ("film.height", film.height.span()),
        };
        at.error(span.start, format!("{name}: {e}"))
    })
}

/// The `[render]` table.
fn settings(raw: &RawRender, at: &Source) -> Result<Settings, SceneError> {
    let max_depth = *raw.max_depth.get_ref();
    if !(1..=u64::from(MAX_DEPTH)).contains(&max_depth) {
        return Err(at.error(
            raw.max_depth.span().start,
            format!(
                "render.max_depth is {max_depth}; it must be 1 to {MAX_DEPTH}, the path segments the tracer follows"
            ),
        ));
    }
    Ok(Settings {
        max_depth: max_depth as u32,
        rr_depth: (*raw.rr_depth.get_ref()).min(u64::from(u32::MAX)) as u32,
    })
}

/// Per-group overrides and tags, as [`SceneFile::objects`] holds them, and each entry's line.
type Objects = (
    BTreeMap<String, (Option<String>, Vec<String>)>,
    BTreeMap<String, usize>,
);

/// The `[objects.*]` tables, with their tags checked.
fn objects(raw: &BTreeMap<String, Spanned<RawObject>>, at: &Source) -> Result<Objects, SceneError> {
    let mut objects = BTreeMap::new();
    let mut lines = BTreeMap::new();
    for (group, o) in raw {
        let offset = o.span().start;
        lines.insert(group.clone(), line_of(at.text, offset));
        for t in &o.get_ref().tags {
            let ok = !t.is_empty()
                && t.bytes().all(|b| {
                    b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_'
                });
            if !ok {
                return Err(at.error(
                    offset,
                    format!("object `{group}`: tag `{t}` must be a word of a-z, 0-9, `-` and `_`"),
                ));
            }
        }
        objects.insert(
            group.clone(),
            (o.get_ref().material.clone(), o.get_ref().tags.clone()),
        );
    }
    Ok((objects, lines))
}

impl SceneFile {
    /// Reads and validates a scene file on disk.
    pub fn read(path: &Path) -> Result<SceneFile, SceneError> {
        SceneFile::read_from(Files::Disk, path)
    }

    /// Reads and validates a scene file of `files`.
    pub fn read_from(files: Files, path: &Path) -> Result<SceneFile, SceneError> {
        let text = files.read_scene_text(path)?;
        SceneFile::parse(files, path, &text)
    }

    /// Validates the text of the scene file at `path` of `files` (its OBJ is named relative
    /// to `path`, in `files`).
    pub fn parse(files: Files, path: &Path, text: &str) -> Result<SceneFile, SceneError> {
        let at = Source { path, text };
        let raw: Raw = toml::from_str(text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            at.error(offset, e.message().to_string())
        })?;
        let camera = camera(&raw.camera, &raw.film, &at)?;
        let settings = settings(&raw.render, &at)?;
        let mut materials = Vec::new();
        for (name, m) in &raw.materials {
            materials.push(material(name, m.get_ref()).map_err(|(o, msg)| at.error(o, msg))?);
        }
        let (objects, object_lines) = objects(&raw.objects, &at)?;
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(SceneFile {
            path: path.to_path_buf(),
            files,
            name,
            obj: files
                .reference(path, raw.obj.get_ref())
                .map_err(|message| at.error(raw.obj.span().start, format!("obj: {message}")))?,
            camera,
            settings,
            materials,
            objects,
            object_lines,
        })
    }

    /// Reads the OBJ/MTL, applies the file's materials and overrides, and
    /// builds the scene. Returns the object tags beside it.
    pub fn load(&self) -> Result<(Scene, ObjectTags), SceneError> {
        let mut data = obj::load_obj_from(self.files, &self.obj)?;
        let at_line = |line: usize, message: String| SceneError::Parse {
            path: self.path.clone(),
            line,
            message,
        };
        // A file material replaces an MTL material of the same name, so
        // every face that used it changes; otherwise it is added.
        for m in &self.materials {
            match data.materials.iter_mut().find(|x| x.name == m.name) {
                Some(existing) => *existing = m.clone(),
                None => data.materials.push(m.clone()),
            }
        }
        let mut tags = ObjectTags::default();
        for (group, (material, group_tags)) in &self.objects {
            let line = self.object_lines[group];
            let Some(g) = data.groups.iter().find(|g| &g.name == group) else {
                // At most a few names: the list is a hint, not a dump of the file.
                const SHOWN: usize = 12;
                let mut known: Vec<&str> = data
                    .groups
                    .iter()
                    .take(SHOWN)
                    .map(|g| g.name.as_str())
                    .collect();
                let more = data.groups.len().saturating_sub(SHOWN);
                let more = (more > 0).then(|| format!("and {more} more"));
                known.extend(more.as_deref());
                return Err(at_line(
                    line,
                    format!(
                        "object `{group}` is not a group of {} (groups: {})",
                        self.obj.display(),
                        known.join(", ")
                    ),
                ));
            };
            if let Some(mat) = material {
                let Some(index) = data.materials.iter().position(|m| &m.name == mat) else {
                    return Err(at_line(
                        line,
                        format!(
                            "object `{group}`: no material `{mat}` in the scene file or the MTL"
                        ),
                    ));
                };
                for t in &mut data.triangles[g.first..g.first + g.count] {
                    t.material = index as u32;
                }
            }
            if !group_tags.is_empty() {
                tags.by_group.insert(group.clone(), group_tags.clone());
            }
        }
        // A file material replaces the MTL's, its `map_Kd` included.
        data.diffuse_maps
            .retain(|(name, _)| !self.materials.iter().any(|m| &m.name == name));
        let appearance = data.appearance(self.files, &data.materials)?;
        let mut scene = Scene::new(
            &self.name,
            data.triangles,
            data.materials,
            self.camera,
            self.settings,
        )?;
        if let Some(appearance) = appearance {
            scene = scene.with_appearance(appearance)?;
        }
        scene.groups = data.groups;
        scene.warnings.extend(data.warnings);
        Ok((scene, tags))
    }
}

/// A material's validation error: where, and what.
type FieldError = (usize, String);

fn material(name: &str, m: &RawMaterial) -> Result<Material, FieldError> {
    let m = MaterialTable {
        name,
        kind: m.kind.get_ref().as_str(),
        raw: m,
    };
    m.check_fields()?;
    let material = Material {
        name: name.to_string(),
        bsdf: m.bsdf()?,
        emission: m
            .raw
            .emission
            .as_ref()
            .map_or(Vec3::ZERO, |e| Vec3::from_array(e.get_ref().0)),
    };
    // The ranges are the validator's, as for every format; the error is at the field's line.
    validate::material(&material).map_err(|p| (m.span_of(p.field), p.message))?;
    Ok(material)
}

/// One `[materials.*]` table being validated: its name and type, for the messages.
struct MaterialTable<'a> {
    name: &'a str,
    kind: &'a str,
    raw: &'a RawMaterial,
}

impl MaterialTable<'_> {
    /// A known type, and only fields that apply to it.
    fn check_fields(&self) -> Result<(), FieldError> {
        let (name, kind, m) = (self.name, self.kind, self.raw);
        let allowed: &[&str] = match kind {
            "diffuse" => &["reflectance", "emission"],
            "mirror" => &["reflectance", "emission"],
            "glass" => &["ior", "ext_ior", "emission"],
            "ggx" => &["alpha", "reflectance", "emission"],
            "coat" => &["reflectance", "ior", "emission"],
            other => {
                return Err((
                    m.kind.span().start,
                    format!(
                        "material `{name}`: unknown type `{other}` (diffuse, mirror, glass, ggx, coat)"
                    ),
                ));
            }
        };
        let present = [
            (
                "reflectance",
                m.reflectance.as_ref().map(|v| v.span().start),
            ),
            ("alpha", m.alpha.as_ref().map(|v| v.span().start)),
            ("ior", m.ior.as_ref().map(|v| v.span().start)),
            ("ext_ior", m.ext_ior.as_ref().map(|v| v.span().start)),
            ("emission", m.emission.as_ref().map(|v| v.span().start)),
        ];
        for (field, at) in present {
            if let Some(at) = at {
                if !allowed.contains(&field) {
                    return Err((
                        at,
                        format!("material `{name}`: `{field}` does not apply to a {kind} material"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A number the type needs, with where it stands.
    fn required(&self, v: Option<&Spanned<f32>>, field: &str) -> Result<(usize, f32), FieldError> {
        let (name, kind) = (self.name, self.kind);
        v.map(|s| (s.span().start, *s.get_ref())).ok_or((
            self.raw.kind.span().start,
            format!("material `{name}`: a {kind} material needs `{field}`"),
        ))
    }

    /// Where `field` stands in the table (the table's `type` when the field is absent).
    fn span_of(&self, field: &str) -> usize {
        let m = self.raw;
        let at = match field {
            "reflectance" => m.reflectance.as_ref().map(|v| v.span().start),
            "alpha" => m.alpha.as_ref().map(|v| v.span().start),
            "ior" => m.ior.as_ref().map(|v| v.span().start),
            "emission" => m.emission.as_ref().map(|v| v.span().start),
            _ => None,
        };
        at.unwrap_or(m.kind.span().start)
    }

    /// The reflectance; `default` where the type has one (its range is the validator's).
    fn reflectance(&self, default: Option<[f32; 3]>) -> Result<Vec3, FieldError> {
        let (name, kind) = (self.name, self.kind);
        match (&self.raw.reflectance, default) {
            (Some(s), _) => Ok(Vec3::from_array(s.get_ref().0)),
            (None, Some(d)) => Ok(Vec3::from_array(d)),
            (None, None) => Err((
                self.raw.kind.span().start,
                format!("material `{name}`: a {kind} material needs `reflectance`"),
            )),
        }
    }

    /// An absolute index of refraction, in the validator's range.
    fn ior(&self, (at, v): (usize, f32), field: &'static str) -> Result<f32, FieldError> {
        validate::ior(self.name, field, v).map_err(|p| (at, p.message))
    }

    /// The scattering model of the (checked) type.
    fn bsdf(&self) -> Result<Bsdf, FieldError> {
        let m = self.raw;
        Ok(match self.kind {
            "diffuse" => Bsdf::Diffuse {
                albedo: self.reflectance(None)?,
            },
            "mirror" => Bsdf::Mirror {
                reflectance: self.reflectance(Some([1.0; 3]))?,
            },
            "glass" => {
                let inside = self.ior(self.required(m.ior.as_ref(), "ior")?, "ior")?;
                let outside = match &m.ext_ior {
                    Some(e) => self.ior((e.span().start, *e.get_ref()), "ext_ior")?,
                    None => 1.0,
                };
                Bsdf::Dielectric {
                    eta: inside / outside,
                }
            }
            "ggx" => {
                let (_, alpha) = self.required(m.alpha.as_ref(), "alpha")?;
                Bsdf::RoughConductor {
                    alpha,
                    reflectance: self.reflectance(Some([1.0; 3]))?,
                }
            }
            _ => {
                let eta = match &m.ior {
                    Some(i) => self.ior((i.span().start, *i.get_ref()), "ior")?,
                    None => 1.5,
                };
                Bsdf::Coat {
                    albedo: self.reflectance(None)?,
                    eta,
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CBOX: &str = r#"
obj = "cbox.obj"
[camera]
origin = [0, 0, 3.9]
target = [0, 0, 2.9]
fov = 39.3077
fov_axis = "smaller"
[materials.brushed]
type = "ggx"
alpha = 0.3
[objects.large-box]
material = "brushed"
tags = ["task"]
[objects.light]
tags = ["distractor"]
"#;

    /// A scene file beside the built-in cbox's OBJ, so that `obj = "cbox.obj"` finds it.
    fn cbox_path() -> PathBuf {
        super::super::builtin::path("cbox", "cbox.toml")
    }

    fn parse(text: &str) -> Result<SceneFile, SceneError> {
        SceneFile::parse(Files::Builtin, &cbox_path(), text)
    }

    fn error_line(text: &str) -> (usize, String) {
        match parse(text)
            .err()
            .or_else(|| parse(text).ok().and_then(|f| f.load().err()))
        {
            Some(SceneError::Parse { line, message, .. }) => (line, message),
            other => panic!("expected a line error, got {other:?}"),
        }
    }

    #[test]
    fn a_scene_file_overrides_materials_and_tags_objects() {
        let file = parse(CBOX).expect("valid");
        assert_eq!(
            file.settings,
            Settings {
                max_depth: 8,
                rr_depth: 5
            }
        );
        let (scene, tags) = file.load().expect("loads");
        assert_eq!(tags.groups_with("task"), vec!["large-box"]);
        assert_eq!(tags.groups_with("distractor"), vec!["light"]);
        let triangles = scene.triangle_inputs();
        let material_of = |t: usize| &scene.materials[triangles[t].material as usize];
        let g = scene.groups.iter().find(|g| g.name == "large-box").unwrap();
        for t in g.first..g.first + g.count {
            assert_eq!(material_of(t).name, "brushed");
            assert!(
                matches!(material_of(t).bsdf, Bsdf::RoughConductor { alpha, .. } if alpha == 0.3)
            );
        }
        let small = scene.groups.iter().find(|g| g.name == "small-box").unwrap();
        assert!(matches!(
            material_of(small.first).bsdf,
            Bsdf::Diffuse { .. }
        ));
    }

    #[test]
    fn the_built_in_camera_is_what_the_file_says() {
        let file = parse(CBOX).unwrap();
        let builtin = super::super::builtin::cbox_camera();
        for (px, py) in [(0.5, 0.5), (128.0, 128.0), (255.5, 3.25)] {
            assert!((file.camera.direction(px, py) - builtin.direction(px, py)).length() < 1e-6);
        }
    }

    #[test]
    fn mistakes_name_their_line() {
        let with = |needle: &str, replacement: &str| CBOX.replacen(needle, replacement, 1);
        let cases = [
            (with("fov = 39.3077", "fov = 180"), 6, "strictly between"),
            (with("fov = 39.3077", "fov = \"wide\""), 6, ""),
            (with("fov_axis = \"smaller\"", "fov_axis = \"tall\""), 7, ""),
            (with("alpha = 0.3", "alpha = 0"), 10, "alpha"),
            (
                with("alpha = 0.3", "alpha = 0.3\nior = 1.5"),
                11,
                "does not apply",
            ),
            (
                with("type = \"ggx\"", "type = \"velvet\""),
                9,
                "unknown type",
            ),
            (
                with("alpha = 0.3", "alpha = 0.3\nroughness = 1"),
                11,
                "roughness",
            ),
            (with("[objects.light]", "[objects.lamp]"), 14, "not a group"),
            (
                with("material = \"brushed\"", "material = \"velvet\""),
                11,
                "no material `velvet`",
            ),
            (with("tags = [\"task\"]", "tags = [\"Task!\"]"), 11, "tag"),
            (
                with("origin = [0, 0, 3.9]", "origin = [0, 0, nan]"),
                4,
                "finite",
            ),
            (
                with("target = [0, 0, 2.9]", "target = [0, 0, 3.9]"),
                5,
                "origin",
            ),
            (format!("{CBOX}[film]\nwidth = 100000\n"), 17, "1 to 16384"),
            (
                format!("{CBOX}[film]\nwidth = 16384\nheight = 16384\n"),
                17,
                "pixels",
            ),
            (format!("{CBOX}[render]\nmax_depth = 0\n"), 17, "max_depth"),
            (
                format!("{CBOX}[render]\nrr_depth = 5\nmax_depth = 64\n"),
                18,
                "max_depth is 64; it must be 1 to 22",
            ),
            (format!("{CBOX}colour = 1\n"), 16, "colour"),
        ];
        for (text, line, needle) in cases {
            let (got, message) = error_line(&text);
            assert_eq!(got, line, "{message}\n{text}");
            assert!(message.contains(needle), "`{message}` lacks `{needle}`");
        }
    }

    #[test]
    fn the_deepest_path_the_tracer_follows_is_accepted() {
        let file = parse(&format!("{CBOX}[render]\nmax_depth = {MAX_DEPTH}\n")).expect("valid");
        assert_eq!(file.settings.max_depth, MAX_DEPTH);
        assert!(parse(&format!("{CBOX}[render]\nmax_depth = {}\n", MAX_DEPTH + 1)).is_err());
    }

    #[test]
    fn a_missing_obj_names_the_obj() {
        let file = parse(&CBOX.replace("cbox.obj", "nowhere.obj")).unwrap();
        let e = file.load().err().expect("an error");
        assert!(e.to_string().contains("nowhere.obj"), "{e}");
    }
}
