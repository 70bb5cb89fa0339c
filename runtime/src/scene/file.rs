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
use super::{Camera, FovAxis, MAX_DEPTH, Material, Scene, SceneError, Settings, obj};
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    origin: Spanned<[f32; 3]>,
    target: Spanned<[f32; 3]>,
    #[serde(default = "default_up")]
    up: Spanned<[f32; 3]>,
    fov: Spanned<f32>,
    #[serde(default = "default_axis")]
    fov_axis: Spanned<RawFovAxis>,
}

fn default_axis() -> Spanned<RawFovAxis> {
    Spanned::new(0..0, RawFovAxis::X)
}

fn default_up() -> Spanned<[f32; 3]> {
    Spanned::new(0..0, [0.0, 1.0, 0.0])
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
    reflectance: Option<Spanned<[f32; 3]>>,
    alpha: Option<Spanned<f32>>,
    ior: Option<Spanned<f32>>,
    ext_ior: Option<Spanned<f32>>,
    emission: Option<Spanned<[f32; 3]>>,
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
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

impl SceneFile {
    /// Reads and validates a scene file.
    pub fn read(path: &Path) -> Result<SceneFile, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        SceneFile::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<SceneFile, SceneError> {
        let err = |offset: usize, message: String| SceneError::Parse {
            path: path.to_path_buf(),
            line: line_of(text, offset),
            message,
        };
        let raw: Raw = toml::from_str(text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            err(offset, e.message().to_string())
        })?;

        let vec3 = |v: &Spanned<[f32; 3]>, what: &str| -> Result<Vec3, SceneError> {
            let [x, y, z] = *v.get_ref();
            if [x, y, z].iter().all(|c| c.is_finite()) {
                Ok(Vec3::new(x, y, z))
            } else {
                Err(err(
                    v.span().start,
                    format!("{what} must be three finite numbers"),
                ))
            }
        };
        let origin = vec3(&raw.camera.origin, "camera.origin")?;
        let target = vec3(&raw.camera.target, "camera.target")?;
        let up = vec3(&raw.camera.up, "camera.up")?;
        let fov = *raw.camera.fov.get_ref();
        let axis = match *raw.camera.fov_axis.get_ref() {
            RawFovAxis::X => FovAxis::X,
            RawFovAxis::Y => FovAxis::Y,
            RawFovAxis::Smaller => FovAxis::Smaller,
            RawFovAxis::Larger => FovAxis::Larger,
            RawFovAxis::Diagonal => FovAxis::Diagonal,
        };
        let size = (*raw.film.width.get_ref(), *raw.film.height.get_ref());
        let camera = Camera::checked(origin, target, up, fov, axis, size).map_err(|e| {
            let (name, at) = match e.field() {
                CameraField::Target => ("camera.target", raw.camera.target.span()),
                CameraField::Up => ("camera.up", raw.camera.up.span()),
                CameraField::Fov => ("camera.fov", raw.camera.fov.span()),
                CameraField::Width => ("film.width", raw.film.width.span()),
                CameraField::Height => ("film.height", raw.film.height.span()),
            };
            err(at.start, format!("{name}: {e}"))
        })?;
        let max_depth = *raw.render.max_depth.get_ref();
        if !(1..=u64::from(MAX_DEPTH)).contains(&max_depth) {
            return Err(err(
                raw.render.max_depth.span().start,
                format!(
                    "render.max_depth is {max_depth}; it must be 1 to {MAX_DEPTH}, the path segments the tracer follows"
                ),
            ));
        }
        let rr_depth = (*raw.render.rr_depth.get_ref()).min(u64::from(u32::MAX)) as u32;

        let mut materials = Vec::new();
        for (name, m) in &raw.materials {
            materials.push(material(name, m.get_ref()).map_err(|(at, msg)| err(at, msg))?);
        }
        let mut objects = BTreeMap::new();
        let mut object_lines = BTreeMap::new();
        for (group, o) in &raw.objects {
            let at = o.span().start;
            object_lines.insert(group.clone(), line_of(text, at));
            for t in &o.get_ref().tags {
                let ok = !t.is_empty()
                    && t.bytes().all(|b| {
                        b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_'
                    });
                if !ok {
                    return Err(err(
                        at,
                        format!(
                            "object `{group}`: tag `{t}` must be a word of a-z, 0-9, `-` and `_`"
                        ),
                    ));
                }
            }
            objects.insert(
                group.clone(),
                (o.get_ref().material.clone(), o.get_ref().tags.clone()),
            );
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(SceneFile {
            path: path.to_path_buf(),
            name,
            obj: dir.join(raw.obj.get_ref()),
            camera,
            settings: Settings {
                max_depth: max_depth as u32,
                rr_depth,
            },
            materials,
            objects,
            object_lines,
        })
    }

    /// Reads the OBJ/MTL, applies the file's materials and overrides, and
    /// builds the scene. Returns the object tags beside it.
    pub fn load(&self) -> Result<(Scene, ObjectTags), SceneError> {
        let mut data = obj::load_obj(&self.obj)?;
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
                let known: Vec<&str> = data.groups.iter().map(|g| g.name.as_str()).collect();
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
        let mut scene = Scene::new(
            &self.name,
            data.triangles,
            data.materials,
            self.camera,
            self.settings,
        )?;
        scene.groups = data.groups;
        scene.warnings.extend(data.warnings);
        Ok((scene, tags))
    }
}

/// A material's validation error: where, and what.
type FieldError = (usize, String);

fn material(name: &str, m: &RawMaterial) -> Result<Material, FieldError> {
    let kind = m.kind.get_ref().as_str();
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
    let required = |v: Option<&Spanned<f32>>, field: &str| {
        v.map(|s| (s.span().start, *s.get_ref())).ok_or((
            m.kind.span().start,
            format!("material `{name}`: a {kind} material needs `{field}`"),
        ))
    };
    let unit =
        |v: Option<&Spanned<[f32; 3]>>, default: Option<[f32; 3]>| -> Result<Vec3, FieldError> {
            let (at, v) = match (v, default) {
                (Some(s), _) => (s.span().start, *s.get_ref()),
                (None, Some(d)) => (0, d),
                (None, None) => {
                    return Err((
                        m.kind.span().start,
                        format!("material `{name}`: a {kind} material needs `reflectance`"),
                    ));
                }
            };
            if v.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
                Ok(Vec3::from_array(v))
            } else {
                Err((
                    at,
                    format!(
                        "material `{name}`: reflectance must be three numbers in [0, 1], got {v:?}"
                    ),
                ))
            }
        };
    let ior = |(at, v): (usize, f32), field: &str| -> Result<f32, FieldError> {
        if v.is_finite() && (1.0..=4.0).contains(&v) {
            Ok(v)
        } else {
            Err((
                at,
                format!("material `{name}`: {field} is {v}; it must lie in [1, 4]"),
            ))
        }
    };
    let emission = match &m.emission {
        None => Vec3::ZERO,
        Some(e) if e.get_ref().iter().all(|c| c.is_finite() && *c >= 0.0) => {
            Vec3::from_array(*e.get_ref())
        }
        Some(e) => {
            return Err((
                e.span().start,
                format!(
                    "material `{name}`: emission must be three finite numbers >= 0, got {:?}",
                    e.get_ref()
                ),
            ));
        }
    };
    let bsdf = match kind {
        "diffuse" => Bsdf::Diffuse {
            albedo: unit(m.reflectance.as_ref(), None)?,
        },
        "mirror" => Bsdf::Mirror {
            reflectance: unit(m.reflectance.as_ref(), Some([1.0; 3]))?,
        },
        "glass" => {
            let inside = ior(required(m.ior.as_ref(), "ior")?, "ior")?;
            let outside = match &m.ext_ior {
                Some(e) => ior((e.span().start, *e.get_ref()), "ext_ior")?,
                None => 1.0,
            };
            Bsdf::Dielectric {
                eta: inside / outside,
            }
        }
        "ggx" => {
            let (at, alpha) = required(m.alpha.as_ref(), "alpha")?;
            if !(alpha.is_finite() && (1e-3..=1.0).contains(&alpha)) {
                return Err((
                    at,
                    format!(
                        "material `{name}`: alpha is {alpha}; it must lie in [0.001, 1] (use a mirror for a perfectly smooth conductor)"
                    ),
                ));
            }
            Bsdf::RoughConductor {
                alpha,
                reflectance: unit(m.reflectance.as_ref(), Some([1.0; 3]))?,
            }
        }
        _ => {
            let eta = match &m.ior {
                Some(i) => ior((i.span().start, *i.get_ref()), "ior")?,
                None => 1.5,
            };
            Bsdf::Coat {
                albedo: unit(m.reflectance.as_ref(), None)?,
                eta,
            }
        }
    };
    Ok(Material {
        name: name.to_string(),
        bsdf,
        emission,
    })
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

    fn cbox_path() -> PathBuf {
        super::super::builtin::scene_dir("cbox").join("cbox.toml")
    }

    fn parse(text: &str) -> Result<SceneFile, SceneError> {
        SceneFile::parse(&cbox_path(), text)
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
        let g = scene.groups.iter().find(|g| g.name == "large-box").unwrap();
        for t in g.first..g.first + g.count {
            assert_eq!(scene.material_of(t).name, "brushed");
            assert!(
                matches!(scene.material_of(t).bsdf, Bsdf::RoughConductor { alpha, .. } if alpha == 0.3)
            );
        }
        let small = scene.groups.iter().find(|g| g.name == "small-box").unwrap();
        assert!(matches!(
            scene.material_of(small.first).bsdf,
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
