//! Mitsuba 3 XML scenes (the reference renderer's own format), read with `roxmltree`.
//!
//! The subset that real scenes use, each element mapped onto our models exactly where they
//! agree:
//!
//! * `<scene version>`, `<default name value>` and `$name` in any attribute, `<include
//!   filename>` (relative to the including file; a cycle is an error), `<ref id>` to a
//!   `<bsdf>` or `<texture>` declared earlier with an `id`;
//! * `<integrator type="path">`: `max_depth` (−1, the reference's "unbounded", becomes our
//!   deepest, [`MAX_DEPTH`], with a warning), `rr_depth`; `hide_emitters` must be false;
//! * `<sensor type="perspective">`: `to_world` (`lookat`, `matrix`, `translate`, `rotate`,
//!   `scale`, composed in order: each later operation applies after the earlier ones),
//!   `fov`, `fov_axis`; `near_clip`/`far_clip` are accepted and ignored (warning);
//!   `<film type="hdrfilm">` `width`/`height` and `<rfilter>`: we render with a box filter
//!   (each pixel the mean of the samples inside it); a `gaussian` filter — the reference's
//!   default — gives a warning saying so, other filters too; `<sampler>` `sample_count` is
//!   the default number of samples per pixel ([`Scene::default_spp`]);
//! * shapes `obj`, `ply` (`filename`, `face_normals`, `flip_tex_coords` with the reference's
//!   defaults, true for an OBJ and false for a PLY; a mesh without normals gets the
//!   reference's angle-weighted vertex normals unless `face_normals`, see
//!   [`Mesh::with_vertex_normals`]), `rectangle`, `cube`, `disk` (64
//!   segments around the rim), `sphere` (`center`, `radius`; an icosphere subdivided 5 times:
//!   20 480 triangles with radial vertex normals), all with `to_world` and `flip_normals`;
//!   a shape without a BSDF gets the reference's default, diffuse 0.5;
//! * BSDFs `diffuse` (`reflectance`), `conductor` with `material` `none` (a perfect mirror;
//!   `specular_reflectance` scales it), `roughconductor` with `distribution` `ggx` and
//!   `material` `none` (`alpha`, or equal `alpha_u`/`alpha_v`), `dielectric` and
//!   `thindielectric` (`int_ior`/`ext_ior` as numbers or the reference's names), `plastic`
//!   (onto our coat, see [`plastic_albedo`]: the models agree exactly), `twosided` around
//!   one of these; `reflectance`/`diffuse_reflectance` as `rgb`, `float`, a uniform
//!   `spectrum` or a `<texture type="bitmap">` (`filename`, `raw`, `wrap_mode`,
//!   `filter_type` bilinear);
//! * emitters `area` in a shape (`radiance`), `constant` (`radiance`) and `envmap`
//!   (`filename`, `scale`, a rotation as `to_world`).
//!
//! Not read, each an error naming the element, its `type` and the line: other plugin
//! types (`roughplastic`: our coat is smooth; `conductor` with a named material or `eta`/`k`:
//! our mirror has no complex Fresnel term; a `beckmann` roughconductor, the reference's
//! default distribution: we only have GGX), unknown properties, a parameter of the wrong
//! kind, a missing file, NaN or a singular matrix in a transform.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Vec2, Vec3};

use super::appearance::{Appearance, Textured};
use super::mesh::{Mesh, Placed};
use super::texture::{MAX_TEXTURE_TEXELS, Texture, Wrap};
use super::{Camera, Files, FovAxis, MAX_DEPTH, Material, Scene, SceneError, Settings};
use crate::shading::Bsdf;
use crate::shading::environment::{Environment, EnvironmentMap};

/// How deep `<include>` may nest.
const MAX_INCLUDE_DEPTH: usize = 32;

/// How many `<include>`s a scene may read in all: a file included many times by a file
/// included many times would otherwise multiply without bound.
pub const MAX_INCLUDES: usize = 1024;

/// The most XML nodes (elements, text, comments) of one file: far more than scenes have
/// (meshes and images live in files of their own), and a bound on the parsed tree.
pub const MAX_XML_NODES: u32 = 1 << 22;

/// Subdivisions of the icosahedron a `sphere` is tessellated with.
pub const SPHERE_SUBDIVISIONS: u32 = 5;

/// Segments around the rim of a `disk`.
pub const DISK_SEGMENTS: u32 = 64;

/// Named indices of refraction, as the reference's table lists them.
const IOR: &[(&str, f32)] = &[
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// The reference's fit of the diffuse Fresnel reflectance (Egan–Hilgeman below η = 1,
/// d'Eon–Irving above).
fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        let c = [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0, |acc, k| acc * inv + k)
    }
}

/// The reference's `plastic` is a smooth dielectric coat over a Lambertian base whose diffuse
/// lobe is Kd′ · (1 − F(θi)) · (1 − F(θo)) · cos θo / π with Kd′ = Kd / (1 − F_dr) / η²
/// (F_dr the diffuse Fresnel reflectance of the coat's inside, for its default linear
/// model; Kd / (1 − Kd·F_dr) / η² with `nonlinear`), and a specular lobe of weight F(θi):
/// our coat with albedo Kd′ is the same function. This is the factor Kd′ / Kd of the linear
/// model.
pub fn plastic_albedo(eta: f32) -> f32 {
    1.0 / ((1.0 - fresnel_diffuse_reflectance(1.0 / eta)) * eta * eta)
}

/// A parsed `<bsdf>`: the scattering model, a texture on its reflectance, two-sidedness.
#[derive(Clone, Debug)]
struct MaterialDef {
    name: String,
    bsdf: Bsdf,
    textured: Option<Textured>,
    two_sided: bool,
}

/// A reflectance: a constant or a texture (index) with a factor.
#[derive(Clone, Copy, Debug)]
enum Reflectance {
    Constant(Vec3),
    Texture(u32),
}

/// One property of a plugin element.
#[derive(Clone, Debug)]
enum Value {
    Float(f64),
    Integer(i64),
    Boolean(bool),
    Text(String),
    Rgb(Vec3),
    Vector(Vec3),
    Transform(Mat4),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Float(_) => "float",
            Value::Integer(_) => "integer",
            Value::Boolean(_) => "boolean",
            Value::Text(_) => "string",
            Value::Rgb(_) => "rgb",
            Value::Vector(_) => "point",
            Value::Transform(_) => "transform",
        }
    }
}

/// The text of one file being read, to report lines.
struct Source<'a> {
    path: &'a Path,
    doc: &'a roxmltree::Document<'a>,
}

impl Source<'_> {
    fn line(&self, node: roxmltree::Node) -> usize {
        self.doc.text_pos_at(node.range().start).row as usize
    }

    fn error(&self, node: roxmltree::Node, message: impl Into<String>) -> SceneError {
        SceneError::Parse {
            path: self.path.to_path_buf(),
            line: self.line(node),
            message: message.into(),
        }
    }
}

/// How an element names itself in messages: `<bsdf type="diffuse">`.
fn describe(node: roxmltree::Node) -> String {
    match node.attribute("type") {
        Some(t) => format!("<{} type=\"{t}\">", node.tag_name().name()),
        None => format!("<{}>", node.tag_name().name()),
    }
}

/// The properties of one plugin element, each taken at most once; what is left over is an
/// error.
struct Props<'a, 'input> {
    node: roxmltree::Node<'a, 'input>,
    items: Vec<(String, Value, roxmltree::Node<'a, 'input>, bool)>,
}

/// The tags that are properties rather than nested objects.
const PROPERTY_TAGS: &[&str] = &[
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
];

/// The tags that are nested objects.
const OBJECT_TAGS: &[&str] = &[
    "bsdf",
    "texture",
    "emitter",
    "film",
    "sampler",
    "rfilter",
    "ref",
    "shape",
    "medium",
    "integrator",
    "sensor",
];

struct Loader {
    files: Files,
    warnings: Vec<String>,
    /// The files being read, innermost last: an `<include>` of one of them is a cycle.
    stack: Vec<PathBuf>,
    defaults: HashMap<String, String>,
    bsdfs: HashMap<String, MaterialDef>,
    texture_ids: HashMap<String, u32>,
    textures: Vec<Texture>,
    materials: Vec<MaterialDef>,
    emissions: Vec<Vec3>,
    triangles: Vec<super::TriangleInput>,
    uvs: Vec<Option<[Vec2; 3]>>,
    any_uv: bool,
    environment: Option<Environment>,
    camera: Option<Camera>,
    settings: Settings,
    spp: Option<u32>,
    has_integrator: bool,
    /// `<include>`s read so far.
    includes: usize,
    /// The textures read, by file and how they are read: a file named again is not read
    /// again.
    texture_files: HashMap<(PathBuf, bool, Wrap), u32>,
    /// Texels of every image read, held to [`MAX_TEXTURE_TEXELS`] in all.
    texels: u64,
}

/// Reads the Mitsuba 3 XML scene at `path` of `files`.
pub fn load(files: Files, path: &Path) -> Result<Scene, SceneError> {
    let text = files.read_scene_text(path)?;
    load_text(files, path, &text)
}

/// Reads the Mitsuba 3 XML scene `text`, named `path`: the files it includes and names
/// (meshes, textures) are read from `files` relative to `path`'s folder.
pub fn load_text(files: Files, path: &Path, text: &str) -> Result<Scene, SceneError> {
    let mut loader = Loader {
        files,
        warnings: Vec::new(),
        stack: Vec::new(),
        defaults: HashMap::new(),
        bsdfs: HashMap::new(),
        texture_ids: HashMap::new(),
        textures: Vec::new(),
        materials: Vec::new(),
        emissions: Vec::new(),
        triangles: Vec::new(),
        uvs: Vec::new(),
        any_uv: false,
        environment: None,
        camera: None,
        settings: Settings {
            max_depth: MAX_DEPTH,
            rr_depth: 5,
        },
        spp: None,
        has_integrator: false,
        includes: 0,
        texture_files: HashMap::new(),
        texels: 0,
    };
    loader.document(path, text, true)?;
    loader.finish(path)
}

fn parse_floats(text: &str) -> Option<Vec<f64>> {
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<f64>().ok())
        .collect()
}

fn vec3(v: [f64; 3]) -> Vec3 {
    Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

impl Loader {
    /// An attribute with `$name` parameters substituted.
    fn attr(
        &self,
        at: &Source,
        node: roxmltree::Node,
        name: &str,
    ) -> Result<Option<String>, SceneError> {
        let Some(raw) = node.attribute(name) else {
            return Ok(None);
        };
        let mut out = String::with_capacity(raw.len());
        let mut rest = raw;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let tail = &rest[i + 1..];
            let len = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(tail.len());
            let key = &tail[..len];
            match self.defaults.get(key) {
                Some(v) if !key.is_empty() => out.push_str(v),
                _ => {
                    return Err(at.error(
                        node,
                        format!(
                            "{}: `${key}` in {name}=\"{raw}\" is not a parameter (declare it with <default name=\"{key}\" value=\"...\"/>)",
                            describe(node)
                        ),
                    ));
                }
            }
            rest = &tail[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    fn required(
        &self,
        at: &Source,
        node: roxmltree::Node,
        name: &str,
    ) -> Result<String, SceneError> {
        self.attr(at, node, name)?.ok_or_else(|| {
            at.error(
                node,
                format!("{} needs a `{name}` attribute", describe(node)),
            )
        })
    }

    /// Reads one file: the root must be `<scene>`.
    fn file(&mut self, path: &Path, top: bool) -> Result<(), SceneError> {
        let text = self.files.read_scene_text(path)?;
        self.document(path, &text, top)
    }

    /// Reads the `text` of the file `path`.
    fn document(&mut self, path: &Path, text: &str, top: bool) -> Result<(), SceneError> {
        let options = roxmltree::ParsingOptions {
            nodes_limit: MAX_XML_NODES,
            ..roxmltree::ParsingOptions::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, options).map_err(|e| {
            let pos = e.pos();
            SceneError::Parse {
                path: path.to_path_buf(),
                line: pos.row as usize,
                message: format!("malformed XML: {e}"),
            }
        })?;
        let at = Source { path, doc: &doc };
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(at.error(
                root,
                format!(
                    "the root element is <{}>; a Mitsuba scene starts with <scene version=\"3.0.0\">",
                    root.tag_name().name()
                ),
            ));
        }
        if top && root.attribute("version").is_none() {
            return Err(at.error(root, "<scene> needs a `version` attribute"));
        }
        self.stack.push(path.to_path_buf());
        for child in root.children().filter(roxmltree::Node::is_element) {
            self.scene_child(&at, child)?;
        }
        self.stack.pop();
        Ok(())
    }

    fn scene_child(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        match node.tag_name().name() {
            "default" => {
                let name = self.required(at, node, "name")?;
                let value = self.required(at, node, "value")?;
                self.defaults.entry(name).or_insert(value);
            }
            "include" => {
                let file = self.required(at, node, "filename")?;
                let path = self.resolve_path(at, node, &file)?;
                if self.stack.contains(&path) {
                    return Err(at.error(
                        node,
                        format!(
                            "<include filename=\"{file}\">: cyclic include of {}",
                            path.display()
                        ),
                    ));
                }
                if self.stack.len() >= MAX_INCLUDE_DEPTH {
                    return Err(at.error(
                        node,
                        format!("<include>: nested more than {MAX_INCLUDE_DEPTH} deep"),
                    ));
                }
                self.includes += 1;
                if self.includes > MAX_INCLUDES {
                    return Err(at.error(
                        node,
                        format!("<include>: more than {MAX_INCLUDES} includes in one scene"),
                    ));
                }
                self.file(&path, false)?;
            }
            "integrator" => self.integrator(at, node)?,
            "sensor" => self.sensor(at, node)?,
            "shape" => self.shape(at, node)?,
            "bsdf" => {
                let id = self.required(at, node, "id")?;
                let def = self.bsdf(at, node)?;
                self.bsdfs.insert(id, def);
            }
            "texture" => {
                let id = self.required(at, node, "id")?;
                let index = self.texture(at, node)?;
                self.texture_ids.insert(id, index);
            }
            "emitter" => self.environment(at, node)?,
            other => {
                return Err(at.error(
                    node,
                    format!("{}: <{other}> is not supported in a scene", describe(node)),
                ));
            }
        }
        Ok(())
    }

    /// The properties of `node` (its property children), parsed.
    fn props<'a, 'input>(
        &self,
        at: &Source,
        node: roxmltree::Node<'a, 'input>,
    ) -> Result<Props<'a, 'input>, SceneError> {
        let mut items = Vec::new();
        for child in node.children().filter(roxmltree::Node::is_element) {
            let tag = child.tag_name().name();
            if OBJECT_TAGS.contains(&tag) {
                continue;
            }
            if !PROPERTY_TAGS.contains(&tag) {
                return Err(at.error(
                    child,
                    format!("{}: unknown element <{tag}>", describe(node)),
                ));
            }
            let name = self.required(at, child, "name")?;
            let value = self.value(at, child)?;
            items.push((name, value, child, false));
        }
        Ok(Props { node, items })
    }

    fn value(&self, at: &Source, node: roxmltree::Node) -> Result<Value, SceneError> {
        let tag = node.tag_name().name();
        let bad = |what: &str| at.error(node, format!("<{tag}>: {what}"));
        if tag == "transform" {
            return self.transform(at, node).map(Value::Transform);
        }
        if tag == "point" || tag == "vector" {
            let v = match self.attr(at, node, "value")? {
                Some(v) => parse_floats(&v).filter(|v| v.len() == 3),
                None => {
                    let c = |n| -> Result<Option<f64>, SceneError> {
                        Ok(match self.attr(at, node, n)? {
                            Some(s) => {
                                Some(s.trim().parse::<f64>().map_err(|_| bad("not a number"))?)
                            }
                            None => Some(0.0),
                        })
                    };
                    Some(vec![
                        c("x")?.unwrap_or(0.0),
                        c("y")?.unwrap_or(0.0),
                        c("z")?.unwrap_or(0.0),
                    ])
                }
            };
            let v = v.ok_or_else(|| bad("needs three numbers"))?;
            if v.iter().any(|x| !x.is_finite()) {
                return Err(bad("non-finite coordinate"));
            }
            return Ok(Value::Vector(vec3([v[0], v[1], v[2]])));
        }
        let raw = self.required(at, node, "value")?;
        Ok(match tag {
            "float" => {
                let v: f64 = raw
                    .trim()
                    .parse()
                    .map_err(|_| bad(&format!("`{raw}` is not a number")))?;
                if !v.is_finite() {
                    return Err(bad(&format!("`{raw}` is not finite")));
                }
                Value::Float(v)
            }
            "integer" => Value::Integer(
                raw.trim()
                    .parse()
                    .map_err(|_| bad(&format!("`{raw}` is not an integer")))?,
            ),
            "boolean" => Value::Boolean(match raw.trim() {
                "true" => true,
                "false" => false,
                _ => return Err(bad(&format!("`{raw}` is not true or false"))),
            }),
            "string" => Value::Text(raw),
            "rgb" | "spectrum" => {
                let v = parse_floats(&raw)
                    .ok_or_else(|| bad(&format!("`{raw}` is not a list of numbers")))?;
                let rgb = match (tag, v.as_slice()) {
                    ("rgb", [x]) | ("spectrum", [x]) => Vec3::splat(*x as f32),
                    ("rgb", [r, g, b]) => vec3([*r, *g, *b]),
                    ("spectrum", _) => {
                        return Err(bad(
                            "only a uniform spectrum (one value) is supported; give colours as <rgb>",
                        ));
                    }
                    _ => return Err(bad("an rgb value needs one or three numbers")),
                };
                if !rgb.is_finite() {
                    return Err(bad("non-finite value"));
                }
                Value::Rgb(rgb)
            }
            _ => unreachable!("only property tags reach here"),
        })
    }

    /// A `<transform>`: its operations composed in order.
    fn transform(&self, at: &Source, node: roxmltree::Node) -> Result<Mat4, SceneError> {
        let mut m = Mat4::IDENTITY;
        for op in node.children().filter(roxmltree::Node::is_element) {
            let tag = op.tag_name().name();
            let bad = |what: String| at.error(op, format!("<{tag}> in <transform>: {what}"));
            let num = |name: &str, default: f64| -> Result<f64, SceneError> {
                match self.attr(at, op, name)? {
                    Some(s) => {
                        let v: f64 = s
                            .trim()
                            .parse()
                            .map_err(|_| bad(format!("{name}=\"{s}\" is not a number")))?;
                        if v.is_finite() {
                            Ok(v)
                        } else {
                            Err(bad(format!("{name} is not finite")))
                        }
                    }
                    None => Ok(default),
                }
            };
            let triple = |default: f64| -> Result<Vec3, SceneError> {
                if let Some(v) = self.attr(at, op, "value")? {
                    let f = parse_floats(&v)
                        .ok_or_else(|| bad(format!("value=\"{v}\" is not numbers")))?;
                    let f = match f.as_slice() {
                        [s] => vec![*s; 3],
                        [x, y, z] => vec![*x, *y, *z],
                        _ => return Err(bad(format!("value=\"{v}\" needs one or three numbers"))),
                    };
                    if f.iter().any(|x| !x.is_finite()) {
                        return Err(bad("a value is not finite".into()));
                    }
                    return Ok(vec3([f[0], f[1], f[2]]));
                }
                Ok(vec3([
                    num("x", default)?,
                    num("y", default)?,
                    num("z", default)?,
                ]))
            };
            let point = |name: &str| -> Result<Vec3, SceneError> {
                let v = self
                    .attr(at, op, name)?
                    .ok_or_else(|| bad(format!("needs `{name}`")))?;
                let f = parse_floats(&v)
                    .filter(|f| f.len() == 3 && f.iter().all(|x| x.is_finite()))
                    .ok_or_else(|| bad(format!("{name}=\"{v}\" needs three finite numbers")))?;
                Ok(vec3([f[0], f[1], f[2]]))
            };
            let step = match tag {
                "translate" => Mat4::from_translation(triple(0.0)?),
                "scale" => Mat4::from_scale(triple(1.0)?),
                "rotate" => {
                    let axis = if op.attribute("value").is_some() {
                        triple(0.0)?
                    } else {
                        vec3([num("x", 0.0)?, num("y", 0.0)?, num("z", 0.0)?])
                    };
                    let angle = num("angle", 0.0)?;
                    if axis.length_squared() == 0.0 {
                        return Err(bad("the rotation axis is zero".into()));
                    }
                    Mat4::from_axis_angle(axis.normalize(), (angle as f32).to_radians())
                }
                "matrix" => {
                    let v = self
                        .attr(at, op, "value")?
                        .ok_or_else(|| bad("needs `value`".into()))?;
                    let f = parse_floats(&v)
                        .ok_or_else(|| bad(format!("value=\"{v}\" is not numbers")))?;
                    if f.iter().any(|x| !x.is_finite()) {
                        return Err(bad("a matrix entry is not finite".into()));
                    }
                    match f.len() {
                        16 => Mat4::from_cols_array(&std::array::from_fn(|i| {
                            f[(i % 4) * 4 + i / 4] as f32
                        })),
                        9 => Mat4::from_mat3(Mat3::from_cols_array(&std::array::from_fn(|i| {
                            f[(i % 3) * 3 + i / 3] as f32
                        }))),
                        n => return Err(bad(format!("{n} numbers; a matrix has 16 (or 9)"))),
                    }
                }
                "lookat" | "look_at" => {
                    let origin = point("origin")?;
                    let target = point("target")?;
                    let up = match self.attr(at, op, "up")? {
                        Some(_) => point("up")?,
                        None => Vec3::Y,
                    };
                    let dir = target - origin;
                    if dir.length_squared() == 0.0 {
                        return Err(bad("the target is the origin".into()));
                    }
                    let dir = dir.normalize();
                    let left = up.cross(dir);
                    if left.length() < 1e-6 {
                        return Err(bad("up is parallel to the view direction".into()));
                    }
                    let left = left.normalize();
                    let new_up = dir.cross(left);
                    Mat4::from_cols(
                        left.extend(0.0),
                        new_up.extend(0.0),
                        dir.extend(0.0),
                        origin.extend(1.0),
                    )
                }
                other => return Err(bad(format!("unknown transform operation <{other}>"))),
            };
            m = step * m;
        }
        if !m.is_finite() {
            return Err(at.error(node, "<transform>: the composed matrix is not finite"));
        }
        Ok(m)
    }

    fn integrator(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        let kind = self.required(at, node, "type")?;
        if kind != "path" {
            return Err(at.error(
                node,
                format!(
                    "{}: only the `path` integrator is supported",
                    describe(node)
                ),
            ));
        }
        if self.has_integrator {
            return Err(at.error(node, "a second <integrator>"));
        }
        self.has_integrator = true;
        let mut p = self.props(at, node)?;
        let max_depth = p.integer(at, "max_depth", -1)?;
        let rr_depth = p.integer(at, "rr_depth", 5)?;
        if p.boolean(at, "hide_emitters", false)? {
            return Err(p.error(at, "hide_emitters", "hide_emitters = true is not supported"));
        }
        p.finish(at)?;
        let max_depth = match max_depth {
            -1 => {
                self.warnings.push(format!(
                    "{}:{}: max_depth -1 (unbounded) renders at most {MAX_DEPTH} segments",
                    at.path.display(),
                    at.line(node)
                ));
                MAX_DEPTH
            }
            d if (1..=i64::from(MAX_DEPTH)).contains(&d) => d as u32,
            d if d > i64::from(MAX_DEPTH) => {
                self.warnings.push(format!(
                    "{}:{}: max_depth {d} renders at most {MAX_DEPTH} segments",
                    at.path.display(),
                    at.line(node)
                ));
                MAX_DEPTH
            }
            d => {
                return Err(at.error(
                    node,
                    format!("max_depth is {d}; it must be -1 or 1 to {MAX_DEPTH}"),
                ));
            }
        };
        if rr_depth < 1 {
            return Err(at.error(
                node,
                format!("rr_depth is {rr_depth}; it must be at least 1"),
            ));
        }
        self.settings = Settings {
            max_depth,
            rr_depth: rr_depth.min(i64::from(u32::MAX)) as u32,
        };
        Ok(())
    }

    fn sensor(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        let kind = self.required(at, node, "type")?;
        if kind != "perspective" {
            return Err(at.error(
                node,
                format!(
                    "{}: only the `perspective` sensor is supported",
                    describe(node)
                ),
            ));
        }
        if self.camera.is_some() {
            return Err(at.error(node, "a second <sensor>: only one camera is rendered"));
        }
        let mut p = self.props(at, node)?;
        let to_world = p.transform(at, "to_world")?.unwrap_or(Mat4::IDENTITY);
        let fov = p.float(at, "fov", None)?;
        let fov_axis = p.string(at, "fov_axis")?.unwrap_or_else(|| "x".to_string());
        for clip in ["near_clip", "far_clip"] {
            if p.was_given(clip) {
                p.float(at, clip, None)?;
                self.warnings.push(format!(
                    "{}:{}: {clip} is ignored (no clipping)",
                    at.path.display(),
                    at.line(node)
                ));
            }
        }
        p.finish(at)?;
        let axis = match fov_axis.as_str() {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "smaller" => FovAxis::Smaller,
            "larger" => FovAxis::Larger,
            "diagonal" => FovAxis::Diagonal,
            other => {
                return Err(at.error(
                    node,
                    format!("fov_axis `{other}` (x, y, smaller, larger, diagonal)"),
                ));
            }
        };
        let (mut width, mut height) = (768u64, 576u64);
        for child in node.children().filter(roxmltree::Node::is_element) {
            match child.tag_name().name() {
                "film" => (width, height) = self.film(at, child)?,
                "sampler" => self.sampler(at, child)?,
                tag if OBJECT_TAGS.contains(&tag) => {
                    return Err(at.error(
                        child,
                        format!("{}: <{tag}> is not supported in a sensor", describe(child)),
                    ));
                }
                _ => {}
            }
        }
        let origin = to_world.transform_point3(Vec3::ZERO);
        let dir = to_world.transform_vector3(Vec3::Z);
        let up = to_world.transform_vector3(Vec3::Y);
        let left = to_world.transform_vector3(Vec3::X);
        // The camera is a rigid frame: a scale or shear would distort the image, a mirror
        // flip it, and neither is what `Camera` models.
        let cols = [left, up, dir];
        // A uniform scale changes no direction through a pixel, so it is allowed.
        let scale = left.length();
        let uniform = cols
            .iter()
            .all(|c| c.length() > 0.0 && (c.length() - scale).abs() <= 1e-4 * scale);
        let rigid = uniform && {
            let [l, u, d] = cols.map(|c| c.normalize());
            l.dot(u).abs() < 1e-3
                && l.dot(d).abs() < 1e-3
                && u.dot(d).abs() < 1e-3
                && u.cross(d).dot(l) > 0.0
        };
        if !rigid || to_world.determinant().abs() < 1e-12 {
            return Err(at.error(
                node,
                "<sensor>: to_world must be a rotation, translation and uniform scale (a singular, non-uniformly scaling, shearing or mirroring matrix is not supported)",
            ));
        }
        let fov = fov.ok_or_else(|| at.error(node, "<sensor type=\"perspective\"> needs `fov`"))?;
        let camera = Camera::checked(
            origin,
            origin + dir.normalize(),
            up.normalize(),
            fov as f32,
            axis,
            (width, height),
        )
        .map_err(|e| at.error(node, format!("<sensor>: {e}")))?;
        self.camera = Some(camera);
        Ok(())
    }

    fn film(&mut self, at: &Source, node: roxmltree::Node) -> Result<(u64, u64), SceneError> {
        let kind = self.required(at, node, "type")?;
        if kind != "hdrfilm" {
            return Err(at.error(
                node,
                format!("{}: only `hdrfilm` is supported", describe(node)),
            ));
        }
        let mut p = self.props(at, node)?;
        let width = p.integer(at, "width", 768)?;
        let height = p.integer(at, "height", 576)?;
        for harmless in ["pixel_format", "component_format", "file_format"] {
            p.string(at, harmless)?;
        }
        p.boolean(at, "banner", false)?;
        p.finish(at)?;
        let mut filter = None;
        for child in node.children().filter(roxmltree::Node::is_element) {
            match child.tag_name().name() {
                "rfilter" => filter = Some((self.required(at, child, "type")?, at.line(child))),
                tag if OBJECT_TAGS.contains(&tag) => {
                    return Err(at.error(
                        child,
                        format!("{}: <{tag}> is not supported in a film", describe(child)),
                    ));
                }
                _ => {}
            }
        }
        match filter {
            Some((kind, _)) if kind == "box" => {}
            Some((kind, line)) => self.warnings.push(format!(
                "{}:{line}: <rfilter type=\"{kind}\">: rendered with a box filter (each pixel the mean of its own samples); a converged image differs by the filter's blur",
                at.path.display()
            )),
            None => self.warnings.push(format!(
                "{}:{}: the film has no <rfilter>: the reference would use a gaussian; rendered with a box filter (each pixel the mean of its own samples)",
                at.path.display(),
                at.line(node)
            )),
        }
        let side = |v: i64, what: &str| {
            u64::try_from(v).map_err(|_| at.error(node, format!("<film>: {what} is {v}")))
        };
        Ok((side(width, "width")?, side(height, "height")?))
    }

    fn sampler(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        let kind = self.required(at, node, "type")?;
        const KNOWN: &[&str] = &[
            "independent",
            "stratified",
            "multijitter",
            "orthogonal",
            "ldsampler",
            "ldsampler",
        ];
        if !KNOWN.contains(&kind.as_str()) {
            return Err(at.error(node, format!("{}: unknown sampler", describe(node))));
        }
        let mut p = self.props(at, node)?;
        let spp = p.integer(at, "sample_count", 4)?;
        p.integer(at, "seed", 0)?;
        p.boolean(at, "jitter", true)?;
        p.integer(at, "strength", 2)?;
        p.finish(at)?;
        if !(1..=1 << 20).contains(&spp) {
            return Err(at.error(
                node,
                format!("sample_count is {spp}; it must be 1 to {}", 1 << 20),
            ));
        }
        self.spp = Some(spp as u32);
        Ok(())
    }

    /// The file `file` named by `node`, relative to the XML file's folder, and refused
    /// outside the scene's folder like every format's references.
    fn resolve_path(
        &self,
        at: &Source,
        node: roxmltree::Node,
        file: &str,
    ) -> Result<PathBuf, SceneError> {
        self.files
            .reference(at.path, file)
            .map_err(|message| at.error(node, message))
    }

    /// A `<texture type="bitmap">`: its index.
    fn texture(&mut self, at: &Source, node: roxmltree::Node) -> Result<u32, SceneError> {
        let kind = self.required(at, node, "type")?;
        if kind != "bitmap" {
            return Err(at.error(
                node,
                format!("{}: only `bitmap` textures are supported", describe(node)),
            ));
        }
        let mut p = self.props(at, node)?;
        let file = p
            .string(at, "filename")?
            .ok_or_else(|| at.error(node, "<texture type=\"bitmap\"> needs `filename`"))?;
        let raw = p.boolean(at, "raw", false)?;
        let wrap = match p.string(at, "wrap_mode")?.as_deref() {
            None | Some("repeat") => Wrap::Repeat,
            Some("mirror") => Wrap::Mirror,
            Some("clamp") => Wrap::Clamp,
            Some(other) => {
                return Err(at.error(node, format!("wrap_mode `{other}` (repeat, mirror, clamp)")));
            }
        };
        match p.string(at, "filter_type")?.as_deref() {
            None | Some("bilinear") => {}
            Some(other) => {
                return Err(at.error(
                    node,
                    format!("filter_type `{other}`: only bilinear is supported"),
                ));
            }
        }
        if p.was_given("to_uv") {
            return Err(p.error(at, "to_uv", "to_uv is not supported"));
        }
        p.finish(at)?;
        let path = self.resolve_path(at, node, &file)?;
        let key = (path, raw, wrap);
        if let Some(&index) = self.texture_files.get(&key) {
            return Ok(index);
        }
        let texture = self.read_image(at, node, &key.0, wrap, raw)?;
        self.textures.push(texture);
        let index = self.textures.len() as u32 - 1;
        self.texture_files.insert(key, index);
        Ok(index)
    }

    /// The image file `path` as a texture, its texels counted towards the scene's total.
    fn read_image(
        &mut self,
        at: &Source,
        node: roxmltree::Node,
        path: &Path,
        wrap: Wrap,
        raw: bool,
    ) -> Result<Texture, SceneError> {
        let texture = Texture::read(self.files, path, wrap, raw)
            .map_err(|e| at.error(node, format!("{}: {e}", describe(node))))?;
        let (w, h) = texture.size();
        self.texels += (w * h) as u64;
        if self.texels > MAX_TEXTURE_TEXELS {
            return Err(at.error(
                node,
                format!(
                    "{}: the scene's images hold more than {MAX_TEXTURE_TEXELS} texels in all",
                    describe(node)
                ),
            ));
        }
        Ok(texture)
    }

    /// A reflectance property: a colour, or a nested or referenced texture of that name.
    fn reflectance(
        &mut self,
        at: &Source,
        node: roxmltree::Node,
        p: &mut Props,
        name: &str,
        default: f32,
    ) -> Result<Reflectance, SceneError> {
        for child in node.children().filter(roxmltree::Node::is_element) {
            let tag = child.tag_name().name();
            if (tag == "texture" || tag == "ref") && child.attribute("name") == Some(name) {
                if p.was_given(name) {
                    return Err(
                        at.error(child, format!("{}: `{name}` given twice", describe(node)))
                    );
                }
                return Ok(Reflectance::Texture(if tag == "texture" {
                    self.texture(at, child)?
                } else {
                    let id = self.required(at, child, "id")?;
                    *self.texture_ids.get(&id).ok_or_else(|| {
                        at.error(
                            child,
                            format!("<ref id=\"{id}\">: no texture `{id}` declared before"),
                        )
                    })?
                }));
            }
        }
        Ok(Reflectance::Constant(p.rgb(
            at,
            name,
            Vec3::splat(default),
        )?))
    }

    fn ior(&self, at: &Source, p: &mut Props, name: &str, default: f32) -> Result<f32, SceneError> {
        let v = match p.take(name) {
            None => default,
            Some((Value::Float(v), _)) => v as f32,
            Some((Value::Text(s), n)) => IOR
                .iter()
                .find(|(k, _)| *k == s.to_ascii_lowercase())
                .map(|(_, v)| *v)
                .ok_or_else(|| at.error(n, format!("`{s}` is not a known index of refraction")))?,
            Some((v, n)) => {
                return Err(at.error(
                    n,
                    format!("{name} must be a float or a name, not {}", v.kind()),
                ));
            }
        };
        if !(v.is_finite() && (1.0..=4.0).contains(&v)) {
            return Err(p.error(at, name, &format!("{name} is {v}; it must lie in [1, 4]")));
        }
        Ok(v)
    }

    /// A `<bsdf>` element.
    fn bsdf(&mut self, at: &Source, node: roxmltree::Node) -> Result<MaterialDef, SceneError> {
        let kind = self.required(at, node, "type")?;
        let name = node.attribute("id").unwrap_or(&kind).to_string();
        let unsupported = |why: &str| at.error(node, format!("{}: {why}", describe(node)));
        let mut p = self.props(at, node)?;
        let mut textured = None;
        let constant = |r: Reflectance, what: &str| match r {
            Reflectance::Constant(c) if c.min_element() >= 0.0 && c.max_element() <= 1.0 => Ok(c),
            Reflectance::Constant(c) => Err(at.error(
                node,
                format!("{}: {what} {c} must lie in [0, 1]", describe(node)),
            )),
            Reflectance::Texture(_) => Err(at.error(
                node,
                format!("{}: a texture on {what} is not supported", describe(node)),
            )),
        };
        let bsdf = match kind.as_str() {
            "twosided" => {
                p.finish(at)?;
                let inner: Vec<_> = node
                    .children()
                    .filter(|c| c.is_element() && matches!(c.tag_name().name(), "bsdf" | "ref"))
                    .collect();
                let [one] = inner.as_slice() else {
                    return Err(unsupported(
                        "needs exactly one nested BSDF (two different sides are not supported)",
                    ));
                };
                // Checked before the nested element is read, so that nesting stays shallow.
                if one.attribute("type") == Some("twosided") {
                    return Err(at.error(
                        *one,
                        "<bsdf type=\"twosided\">: a two-sided BSDF inside another",
                    ));
                }
                let mut def = self.nested_bsdf(at, *one)?;
                if def.two_sided {
                    return Err(at.error(
                        *one,
                        "<bsdf type=\"twosided\">: a two-sided BSDF inside another",
                    ));
                }
                def.two_sided = true;
                def.name = name;
                return Ok(def);
            }
            "diffuse" => match self.reflectance(at, node, &mut p, "reflectance", 0.5)? {
                Reflectance::Constant(c) => Bsdf::Diffuse {
                    albedo: constant(Reflectance::Constant(c), "reflectance")?,
                },
                Reflectance::Texture(t) => {
                    textured = Some(Textured {
                        texture: t,
                        factor: Vec3::ONE,
                    });
                    Bsdf::Diffuse {
                        albedo: Vec3::splat(0.5),
                    }
                }
            },
            "conductor" | "roughconductor" => {
                let material = p
                    .string(at, "material")?
                    .unwrap_or_else(|| "none".to_string());
                if material != "none" || p.was_given("eta") || p.was_given("k") {
                    return Err(unsupported(
                        "only `material` none (reflectance 1 at every angle, scaled by specular_reflectance) is supported: our conductors have no complex Fresnel term",
                    ));
                }
                let r = self.reflectance(at, node, &mut p, "specular_reflectance", 1.0)?;
                let reflectance = constant(r, "specular_reflectance")?;
                if kind == "conductor" {
                    Bsdf::Mirror { reflectance }
                } else {
                    match p.string(at, "distribution")?.as_deref() {
                        Some("ggx") => {}
                        Some(other) => {
                            return Err(unsupported(&format!(
                                "distribution `{other}`: only ggx is supported"
                            )));
                        }
                        None => {
                            return Err(unsupported(
                                "the reference's default distribution is beckmann, which is not supported: add <string name=\"distribution\" value=\"ggx\"/>",
                            ));
                        }
                    }
                    let alpha = match (
                        p.float(at, "alpha", None)?,
                        p.float(at, "alpha_u", None)?,
                        p.float(at, "alpha_v", None)?,
                    ) {
                        (Some(a), None, None) => a,
                        (None, Some(u), Some(v)) if u == v => u,
                        (None, None, None) => 0.1,
                        _ => {
                            return Err(unsupported(
                                "anisotropic roughness (alpha_u ≠ alpha_v) is not supported",
                            ));
                        }
                    } as f32;
                    if !(1e-3..=1.0).contains(&alpha) {
                        return Err(unsupported(&format!(
                            "alpha is {alpha}; it must lie in [0.001, 1]"
                        )));
                    }
                    p.boolean(at, "sample_visible", true)?;
                    Bsdf::RoughConductor { alpha, reflectance }
                }
            }
            "dielectric" | "thindielectric" => {
                let inside = self.ior(at, &mut p, "int_ior", 1.5046)?;
                let outside = self.ior(at, &mut p, "ext_ior", 1.000277)?;
                for unity in ["specular_reflectance", "specular_transmittance"] {
                    if p.was_given(unity) {
                        return Err(p.error(
                            at,
                            unity,
                            &format!("{unity} is not supported (it must be 1)"),
                        ));
                    }
                }
                let eta = inside / outside;
                if kind == "dielectric" {
                    Bsdf::Dielectric { eta }
                } else {
                    Bsdf::ThinDielectric { eta }
                }
            }
            "plastic" => {
                let inside = self.ior(at, &mut p, "int_ior", 1.49)?;
                let outside = self.ior(at, &mut p, "ext_ior", 1.000277)?;
                let eta = inside / outside;
                if p.was_given("specular_reflectance") {
                    return Err(p.error(
                        at,
                        "specular_reflectance",
                        "specular_reflectance is not supported (it must be 1)",
                    ));
                }
                let nonlinear = p.boolean(at, "nonlinear", false)?;
                let fdr = fresnel_diffuse_reflectance(1.0 / eta);
                match self.reflectance(at, node, &mut p, "diffuse_reflectance", 0.5)? {
                    Reflectance::Constant(c) => {
                        let kd = constant(Reflectance::Constant(c), "diffuse_reflectance")?;
                        let albedo = if nonlinear {
                            kd / ((Vec3::ONE - kd * fdr) * eta * eta)
                        } else {
                            kd * plastic_albedo(eta)
                        };
                        Bsdf::Coat { albedo, eta }
                    }
                    Reflectance::Texture(t) => {
                        if nonlinear {
                            return Err(unsupported("nonlinear with a texture is not supported"));
                        }
                        textured = Some(Textured {
                            texture: t,
                            factor: Vec3::splat(plastic_albedo(eta)),
                        });
                        Bsdf::Coat {
                            albedo: Vec3::splat(0.5),
                            eta,
                        }
                    }
                }
            }
            "roughplastic" => {
                return Err(unsupported(
                    "not supported: our coat is smooth; use `plastic` (the image will lack the rough highlight)",
                ));
            }
            _ => return Err(unsupported("unsupported BSDF type")),
        };
        p.finish(at)?;
        for child in node.children().filter(roxmltree::Node::is_element) {
            let tag = child.tag_name().name();
            let consumed = (tag == "texture" || tag == "ref") && child.attribute("name").is_some();
            if OBJECT_TAGS.contains(&tag) && !consumed {
                return Err(at.error(
                    child,
                    format!("{}: <{tag}> is not supported here", describe(node)),
                ));
            }
            if consumed
                && !["reflectance", "diffuse_reflectance", "specular_reflectance"]
                    .contains(&child.attribute("name").unwrap_or(""))
            {
                return Err(at.error(
                    child,
                    format!(
                        "{}: a texture for `{}` is not supported",
                        describe(node),
                        child.attribute("name").unwrap_or("")
                    ),
                ));
            }
        }
        Ok(MaterialDef {
            name,
            bsdf,
            textured,
            two_sided: false,
        })
    }

    /// A `<bsdf>` or `<ref id>` inside another element.
    fn nested_bsdf(
        &mut self,
        at: &Source,
        node: roxmltree::Node,
    ) -> Result<MaterialDef, SceneError> {
        if node.tag_name().name() == "ref" {
            let id = self.required(at, node, "id")?;
            return self.bsdfs.get(&id).cloned().ok_or_else(|| {
                at.error(
                    node,
                    format!("<ref id=\"{id}\">: no BSDF `{id}` declared before"),
                )
            });
        }
        self.bsdf(at, node)
    }

    /// A top-level `<emitter>`: `constant` or `envmap`.
    fn environment(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        let kind = self.required(at, node, "type")?;
        if self.environment.is_some() {
            return Err(at.error(node, "a second environment emitter is not supported"));
        }
        let mut p = self.props(at, node)?;
        let env = match kind.as_str() {
            "constant" => {
                let l = p.rgb(at, "radiance", Vec3::ONE)?;
                p.finish(at)?;
                if l.min_element() < 0.0 {
                    return Err(at.error(node, "<emitter type=\"constant\">: negative radiance"));
                }
                Environment::Constant(l)
            }
            "envmap" => {
                let file = p
                    .string(at, "filename")?
                    .ok_or_else(|| at.error(node, "<emitter type=\"envmap\"> needs `filename`"))?;
                let scale = p.float(at, "scale", Some(1.0))?.unwrap_or(1.0) as f32;
                let to_world = p.transform(at, "to_world")?.unwrap_or(Mat4::IDENTITY);
                p.finish(at)?;
                let path = self.resolve_path(at, node, &file)?;
                // The reference decodes an 8-bit map from sRGB as it does a bitmap's.
                let texture = self.read_image(at, node, &path, Wrap::Repeat, false)?;
                let (w, h) = texture.size();
                let texels: Vec<Vec3> = (0..h)
                    .flat_map(|y| (0..w).map(move |x| (x, y)))
                    .map(|(x, y)| {
                        texture.eval(Vec2::new(
                            (x as f32 + 0.5) / w as f32,
                            (y as f32 + 0.5) / h as f32,
                        ))
                    })
                    .collect();
                let rotation = Mat3::from_mat4(to_world);
                let map = EnvironmentMap::new(w, h, &texels, scale, rotation).map_err(|e| {
                    at.error(
                        node,
                        format!("<emitter type=\"envmap\">: {}: {e}", path.display()),
                    )
                })?;
                Environment::Map(map)
            }
            _ => {
                return Err(at.error(
                    node,
                    format!(
                        "{}: unsupported emitter (area lights on shapes, constant and envmap are)",
                        describe(node)
                    ),
                ));
            }
        };
        self.environment = Some(env);
        Ok(())
    }

    /// A `<shape>`.
    fn shape(&mut self, at: &Source, node: roxmltree::Node) -> Result<(), SceneError> {
        let kind = self.required(at, node, "type")?;
        let mut p = self.props(at, node)?;
        let to_world = p.transform(at, "to_world")?.unwrap_or(Mat4::IDENTITY);
        let flip = p.boolean(at, "flip_normals", false)?;
        let mut face_normals = false;
        let mesh = match kind.as_str() {
            "obj" | "ply" => {
                let file = p.string(at, "filename")?.ok_or_else(|| {
                    at.error(node, format!("{} needs `filename`", describe(node)))
                })?;
                face_normals = p.boolean(at, "face_normals", false)?;
                // The reference flips an OBJ's v by default and a PLY's only when asked; our
                // OBJ reader flips, our PLY reader keeps v as stored.
                let flip_v = p.boolean(at, "flip_tex_coords", kind == "obj")?;
                let path = self.resolve_path(at, node, &file)?;
                let mesh = if kind == "obj" {
                    super::obj::load_obj_mesh(self.files, &path)
                } else {
                    super::ply::load_ply(self.files, &path)
                };
                let mut mesh =
                    mesh.map_err(|e| at.error(node, format!("{}: {e}", describe(node))))?;
                if flip_v != (kind == "obj") {
                    for uv in mesh.uvs.iter_mut().flatten() {
                        uv.y = 1.0 - uv.y;
                    }
                }
                match (&mesh.normals, face_normals, kind.as_str()) {
                    // The reference smooths a mesh that has no normals of its own.
                    (None, false, "obj") => mesh.welded().with_vertex_normals(),
                    (None, false, _) => mesh.with_vertex_normals(),
                    _ => mesh,
                }
            }
            "rectangle" => rectangle(),
            "cube" => cube(),
            "disk" => disk(),
            "sphere" => {
                let center = p.vector(at, "center", Vec3::ZERO)?;
                let radius = p.float(at, "radius", Some(1.0))?.unwrap_or(1.0) as f32;
                if radius.is_nan() || radius <= 0.0 {
                    return Err(at.error(
                        node,
                        format!("<shape type=\"sphere\">: radius {radius} must be positive"),
                    ));
                }
                let mut m = sphere();
                for v in &mut m.positions {
                    *v = center + radius * *v;
                }
                m
            }
            _ => return Err(at.error(node, format!("{}: unsupported shape type", describe(node)))),
        };
        p.finish(at)?;
        if to_world.determinant().abs() < 1e-20 || !to_world.determinant().is_finite() {
            return Err(at.error(node, format!("{}: to_world is singular", describe(node))));
        }
        let mut material = None;
        let mut emission = Vec3::ZERO;
        for child in node.children().filter(roxmltree::Node::is_element) {
            match child.tag_name().name() {
                "bsdf" | "ref" => {
                    if material.is_some() {
                        return Err(at.error(child, "a shape has one BSDF"));
                    }
                    material = Some(self.nested_bsdf(at, child)?);
                }
                "emitter" => {
                    let kind = self.required(at, child, "type")?;
                    if kind != "area" {
                        return Err(at.error(
                            child,
                            format!("{}: only `area` emitters attach to shapes", describe(child)),
                        ));
                    }
                    let mut ep = self.props(at, child)?;
                    emission = ep.rgb(at, "radiance", Vec3::ONE)?;
                    ep.finish(at)?;
                    if emission.min_element() < 0.0 {
                        return Err(at.error(child, "<emitter type=\"area\">: negative radiance"));
                    }
                }
                tag if OBJECT_TAGS.contains(&tag) => {
                    return Err(at.error(
                        child,
                        format!("{}: <{tag}> is not supported in a shape", describe(child)),
                    ));
                }
                _ => {}
            }
        }
        let def = material.unwrap_or_else(|| MaterialDef {
            name: "(default)".to_string(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
            textured: None,
            two_sided: false,
        });
        let index = self.material_index(def, emission);
        let Placed {
            triangles,
            uvs,
            skipped,
        } = mesh
            .place(to_world, face_normals, flip, index)
            .map_err(|e| at.error(node, format!("{}: {e}", describe(node))))?;
        if skipped > 0 {
            self.warnings.push(format!(
                "{}:{}: {}: skipped {skipped} face(s) with zero area or a coordinate too large",
                at.path.display(),
                at.line(node),
                describe(node)
            ));
        }
        super::check_triangle_count(
            self.triangles.len() + triangles.len(),
            crate::limits::current(),
        )?;
        self.any_uv |= uvs.iter().any(Option::is_some);
        self.triangles.extend(triangles);
        self.uvs.extend(uvs);
        Ok(())
    }

    /// The index of the material of `def` emitting `emission`, shared between shapes.
    fn material_index(&mut self, def: MaterialDef, emission: Vec3) -> u32 {
        let same = |m: &MaterialDef, e: &Vec3| {
            m.bsdf == def.bsdf
                && m.textured == def.textured
                && m.two_sided == def.two_sided
                && m.name == def.name
                && *e == emission
        };
        if let Some(i) = self
            .materials
            .iter()
            .zip(&self.emissions)
            .position(|(m, e)| same(m, e))
        {
            return i as u32;
        }
        self.materials.push(def);
        self.emissions.push(emission);
        self.materials.len() as u32 - 1
    }

    fn finish(self, path: &Path) -> Result<Scene, SceneError> {
        let name = path
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
        let materials: Vec<Material> = self
            .materials
            .iter()
            .zip(&self.emissions)
            .map(|(m, e)| Material {
                name: if *e == Vec3::ZERO {
                    m.name.clone()
                } else {
                    format!("{}+emitter", m.name)
                },
                bsdf: m.bsdf,
                emission: *e,
            })
            .collect();
        let mut warnings = self.warnings;
        let camera = match self.camera {
            Some(c) => c,
            None => {
                let camera = super::framing::default_camera(path, &self.triangles, 256, 256)?;
                warnings.push(format!(
                    "{}: no <sensor>: framed with a default camera ({})",
                    path.display(),
                    super::framing::describe_camera(&camera)
                ));
                camera
            }
        };
        let appearance = Appearance {
            uvs: if self.any_uv { self.uvs } else { Vec::new() },
            textured: self.materials.iter().map(|m| m.textured).collect(),
            two_sided: self.materials.iter().map(|m| m.two_sided).collect(),
            textures: self.textures,
            environment: self.environment,
            ..Appearance::default()
        };
        // A scene without any light is warned of by `Scene::new`.
        let mut scene = Scene::new(&name, self.triangles, materials, camera, self.settings)?
            .with_appearance(appearance)?;
        scene.default_spp = self.spp;
        scene.warnings.extend(warnings);
        Ok(scene)
    }
}

impl<'a, 'input> Props<'a, 'input> {
    fn take(&mut self, name: &str) -> Option<(Value, roxmltree::Node<'a, 'input>)> {
        let item = self
            .items
            .iter_mut()
            .find(|(n, _, _, used)| n == name && !used)?;
        item.3 = true;
        Some((item.1.clone(), item.2))
    }

    fn was_given(&self, name: &str) -> bool {
        self.items.iter().any(|(n, ..)| n == name)
    }

    fn error(&self, at: &Source, name: &str, message: &str) -> SceneError {
        let node = self
            .items
            .iter()
            .find(|(n, ..)| n == name)
            .map_or(self.node, |(_, _, node, _)| *node);
        at.error(node, format!("{}: {message}", describe(self.node)))
    }

    fn wrong(
        &self,
        at: &Source,
        node: roxmltree::Node,
        name: &str,
        want: &str,
        got: &Value,
    ) -> SceneError {
        at.error(
            node,
            format!(
                "{}: `{name}` must be {want}, not {}",
                describe(self.node),
                got.kind()
            ),
        )
    }

    fn float(
        &mut self,
        at: &Source,
        name: &str,
        default: Option<f64>,
    ) -> Result<Option<f64>, SceneError> {
        match self.take(name) {
            None => Ok(default),
            Some((Value::Float(v), _)) => Ok(Some(v)),
            Some((Value::Integer(v), _)) => Ok(Some(v as f64)),
            Some((v, n)) => Err(self.wrong(at, n, name, "a float", &v)),
        }
    }

    fn integer(&mut self, at: &Source, name: &str, default: i64) -> Result<i64, SceneError> {
        match self.take(name) {
            None => Ok(default),
            Some((Value::Integer(v), _)) => Ok(v),
            Some((v, n)) => Err(self.wrong(at, n, name, "an integer", &v)),
        }
    }

    fn boolean(&mut self, at: &Source, name: &str, default: bool) -> Result<bool, SceneError> {
        match self.take(name) {
            None => Ok(default),
            Some((Value::Boolean(v), _)) => Ok(v),
            Some((v, n)) => Err(self.wrong(at, n, name, "a boolean", &v)),
        }
    }

    fn string(&mut self, at: &Source, name: &str) -> Result<Option<String>, SceneError> {
        match self.take(name) {
            None => Ok(None),
            Some((Value::Text(v), _)) => Ok(Some(v)),
            Some((v, n)) => Err(self.wrong(at, n, name, "a string", &v)),
        }
    }

    fn rgb(&mut self, at: &Source, name: &str, default: Vec3) -> Result<Vec3, SceneError> {
        match self.take(name) {
            None => Ok(default),
            Some((Value::Rgb(v), _)) => Ok(v),
            Some((Value::Float(v), _)) => Ok(Vec3::splat(v as f32)),
            Some((v, n)) => Err(self.wrong(at, n, name, "an rgb", &v)),
        }
    }

    fn vector(&mut self, at: &Source, name: &str, default: Vec3) -> Result<Vec3, SceneError> {
        match self.take(name) {
            None => Ok(default),
            Some((Value::Vector(v), _)) => Ok(v),
            Some((v, n)) => Err(self.wrong(at, n, name, "a point", &v)),
        }
    }

    fn transform(&mut self, at: &Source, name: &str) -> Result<Option<Mat4>, SceneError> {
        match self.take(name) {
            None => Ok(None),
            Some((Value::Transform(m), _)) => Ok(Some(m)),
            Some((v, n)) => Err(self.wrong(at, n, name, "a transform", &v)),
        }
    }

    /// Every property was used: a left-over one is not part of the subset.
    fn finish(self, at: &Source) -> Result<(), SceneError> {
        if let Some((name, value, node, _)) = self.items.iter().find(|(.., used)| !used) {
            return Err(at.error(
                *node,
                format!(
                    "{}: unsupported parameter `{name}` ({})",
                    describe(self.node),
                    value.kind()
                ),
            ));
        }
        Ok(())
    }
}

/// The reference's `rectangle`: [−1, 1]² in the z = 0 plane, facing +z, uv = (x + 1, y + 1)/2.
fn rectangle() -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        normals: None,
        uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

/// The reference's `cube`: [−1, 1]³, faces outward, flat.
fn cube() -> Mesh {
    let mut m = Mesh {
        uvs: Some(Vec::new()),
        ..Mesh::default()
    };
    let uvs = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    for t in super::shapes::cuboid(Vec3::splat(-1.0), Vec3::ONE, false, 0).chunks(2) {
        // The two triangles of a face share the diagonal: corners a, b, c and a, c, d.
        let [a, b, c] = t[0].v;
        let d = t[1].v[2];
        let base = m.positions.len() as u32;
        m.positions.extend([a, b, c, d]);
        m.uvs.as_mut().expect("set above").extend(uvs);
        m.triangles
            .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
    }
    m
}

/// The reference's `disk`: the unit disk in the z = 0 plane, facing +z, as a fan of
/// [`DISK_SEGMENTS`] triangles; uv = (r, φ/2π) as the reference's.
fn disk() -> Mesh {
    let n = DISK_SEGMENTS;
    let mut m = Mesh {
        positions: vec![Vec3::ZERO],
        uvs: Some(vec![Vec2::ZERO]),
        ..Mesh::default()
    };
    for i in 0..=n {
        let phi = i as f32 / n as f32 * std::f32::consts::TAU;
        m.positions.push(Vec3::new(phi.cos(), phi.sin(), 0.0));
        m.uvs
            .as_mut()
            .expect("set above")
            .push(Vec2::new(1.0, i as f32 / n as f32));
    }
    for i in 0..n {
        m.triangles.push([0, 1 + i, 2 + i]);
    }
    m
}

/// The unit sphere as an icosphere of [`SPHERE_SUBDIVISIONS`] levels with radial normals
/// and the reference's texture coordinates u = φ/2π (φ = atan2(y, x)), v = θ/π (θ from +z),
/// per vertex; a triangle across the seam φ = 0 takes its corners' u on the same side, so
/// the repeat wrap interpolates across it.
fn sphere() -> Mesh {
    let tris = super::shapes::icosphere(Vec3::ZERO, 1.0, SPHERE_SUBDIVISIONS, true, 0);
    let mut m = Mesh {
        normals: Some(Vec::new()),
        uvs: Some(Vec::new()),
        ..Mesh::default()
    };
    let uv = |p: Vec3| {
        let u = p.y.atan2(p.x) / std::f32::consts::TAU;
        Vec2::new(
            u - u.floor(),
            p.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
        )
    };
    for t in tris {
        let base = m.positions.len() as u32;
        let mut uvs = t.v.map(uv);
        let max_u = uvs.iter().map(|t| t.x).fold(0.0, f32::max);
        for t in &mut uvs {
            if max_u - t.x > 0.5 {
                t.x += 1.0;
            }
        }
        m.positions.extend(t.v);
        m.normals.as_mut().expect("set above").extend(t.v);
        m.uvs.as_mut().expect("set above").extend(uvs);
        m.triangles.push([base, base + 1, base + 2]);
    }
    m
}

#[cfg(test)]
mod tests;
