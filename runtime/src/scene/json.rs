//! Scenes described by the reference renderer's JSON export (the format of
//! `runtime/scenes/*/NAME.json`): the OBJ beside it gives the triangles, and
//! the JSON — which is authoritative — gives every shape's BSDF and emitter,
//! the camera, the film size and the integrator's depths. This is how a
//! scene rendered by the reference, and not shipped with crex, is rendered
//! with exactly the reference's settings.
//!
//! Supported models are the ones our lobes compute exactly (see
//! `shared/design/materials.md`): `diffuse`, `conductor` with `material:
//! none` (mirror), `dielectric`, and `roughconductor` with a GGX
//! distribution and `material: none`. Anything else is an error that names
//! the BSDF, never a silent approximation.

use glam::Vec3;
use serde_json::Value;
use std::path::{Path, PathBuf};

use super::camera::CameraField;
use super::validate;
use super::{Camera, Files, FovAxis, MAX_DEPTH, Material, Scene, SceneError, Settings, obj};
use crate::shading::Bsdf;

fn invalid(path: &Path, message: String) -> SceneError {
    SceneError::Format {
        path: path.to_path_buf(),
        message,
    }
}

/// The 1-based line of the object key `"key"` in the JSON text, when it is the only such key:
/// `serde_json` values keep no positions, and a key that occurs once is unambiguous.
fn key_line(text: &str, key: &str) -> Option<usize> {
    let quoted = format!("\"{key}\"");
    let mut at = text
        .match_indices(&quoted)
        .filter(|&(i, _)| text[i + quoted.len()..].trim_start().starts_with(':'));
    let (first, _) = at.next()?;
    at.next()
        .is_none()
        .then(|| super::file::line_of(text, first))
}

/// The 1-based line of the JSON string `"value"`, when it occurs once in the text.
fn string_line(text: &str, value: &str) -> Option<usize> {
    let quoted = format!("\"{value}\"");
    let mut at = text.match_indices(&quoted);
    let (first, _) = at.next()?;
    at.next()
        .is_none()
        .then(|| super::file::line_of(text, first))
}

/// `error` at `line` when it has no line of its own and `line` is known.
fn at_line(error: SceneError, line: Option<usize>) -> SceneError {
    match (error, line) {
        (SceneError::Format { path, message }, Some(line)) => SceneError::Parse {
            path,
            line,
            message,
        },
        (error, _) => error,
    }
}

/// An error in the field `key` of the object `object`, on the field's line where
/// [`key_line`] finds it.
fn field_error(path: &Path, text: &str, object: &str, key: &str, message: String) -> SceneError {
    let message = format!("{object}.{key}: {message}");
    match key_line(text, key) {
        Some(line) => SceneError::Parse {
            path: path.to_path_buf(),
            line,
            message,
        },
        None => invalid(path, message),
    }
}

/// The field `key` of `object` (named `what` in errors) as a whole number of at least 0, or
/// `default` when absent: a string, a fraction or a negative number is an error, never the
/// default.
fn whole(
    object: &Value,
    key: &str,
    what: &str,
    default: i64,
    text: &str,
    path: &Path,
) -> Result<i64, SceneError> {
    match object.get(key) {
        None | Some(Value::Null) => Ok(default),
        Some(v) => v.as_i64().filter(|n| *n >= 0).ok_or_else(|| {
            field_error(
                path,
                text,
                what,
                key,
                format!("must be a whole number >= 0, not {v}"),
            )
        }),
    }
}

/// The field `key` of `object` as a string, or `None` when absent; another type is an error.
fn string<'a>(
    object: &'a Value,
    key: &str,
    what: &str,
    text: &str,
    path: &Path,
) -> Result<Option<&'a str>, SceneError> {
    match object.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(field_error(
            path,
            text,
            what,
            key,
            format!("must be a string, not {v}"),
        )),
    }
}

fn number(v: &Value, what: &str, path: &Path) -> Result<f32, SceneError> {
    v.as_f64()
        .map(|x| x as f32)
        .filter(|x| x.is_finite())
        .ok_or_else(|| invalid(path, format!("{what} must be a finite number, not {v}")))
}

/// Three numbers, or one number for all three channels.
fn rgb(v: &Value, what: &str, path: &Path) -> Result<Vec3, SceneError> {
    if v.is_number() {
        return Ok(Vec3::splat(number(v, what, path)?));
    }
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| invalid(path, format!("{what} must be three numbers, not {v}")))?;
    Ok(Vec3::new(
        number(&a[0], what, path)?,
        number(&a[1], what, path)?,
        number(&a[2], what, path)?,
    ))
}

fn vec3(v: &Value, what: &str, path: &Path) -> Result<Vec3, SceneError> {
    if v.is_number() {
        return Err(invalid(
            path,
            format!("{what} must be three numbers, not {v}"),
        ));
    }
    rgb(v, what, path)
}

fn bsdf(name: &str, b: &Value, path: &Path) -> Result<Bsdf, SceneError> {
    let kind = b["type"].as_str().unwrap_or("");
    let field = |k: &str| format!("bsdf `{name}`: {k}");
    let none_material = |b: &Value| match b.get("material").and_then(Value::as_str) {
        None | Some("none") => Ok(()),
        Some(m) => Err(invalid(
            path,
            format!(
                "bsdf `{name}`: conductor material `{m}` is not supported (only `none`, reflectance 1)"
            ),
        )),
    };
    Ok(match kind {
        "diffuse" => {
            let r = b.get("reflectance_rgb").or_else(|| b.get("reflectance"));
            let albedo = match r {
                Some(v) => rgb(v, &field("reflectance"), path)?,
                None => Vec3::splat(0.5),
            };
            Bsdf::Diffuse { albedo }
        }
        "conductor" => {
            none_material(b)?;
            let reflectance = match b.get("specular_reflectance") {
                Some(v) => rgb(v, &field("specular_reflectance"), path)?,
                None => Vec3::ONE,
            };
            Bsdf::Mirror { reflectance }
        }
        "dielectric" => {
            let int = b
                .get("int_ior")
                .map(|v| number(v, &field("int_ior"), path))
                .transpose()?
                .unwrap_or(1.5046);
            // Mitsuba's default exterior is air (1.000277); the exports set it.
            let ext = b
                .get("ext_ior")
                .map(|v| number(v, &field("ext_ior"), path))
                .transpose()?
                .unwrap_or(1.000277);
            for k in ["specular_reflectance", "specular_transmittance"] {
                if let Some(v) = b.get(k) {
                    if rgb(v, &field(k), path)? != Vec3::ONE {
                        return Err(invalid(
                            path,
                            format!("bsdf `{name}`: {k} other than 1 is not supported"),
                        ));
                    }
                }
            }
            for (k, v) in [("int_ior", int), ("ext_ior", ext)] {
                validate::ior(name, k, v).map_err(|p| invalid(path, p.message))?;
            }
            Bsdf::Dielectric { eta: int / ext }
        }
        "roughconductor" => {
            none_material(b)?;
            if let Some(d) = b.get("distribution").and_then(Value::as_str) {
                if d != "ggx" {
                    return Err(invalid(
                        path,
                        format!("bsdf `{name}`: distribution `{d}` is not supported (only ggx)"),
                    ));
                }
            }
            let alpha = match (b.get("alpha"), b.get("alpha_u"), b.get("alpha_v")) {
                (Some(a), _, _) => number(a, &field("alpha"), path)?,
                (None, Some(u), Some(v)) if u == v => number(u, &field("alpha_u"), path)?,
                (None, Some(_), Some(_)) => {
                    return Err(invalid(
                        path,
                        format!("bsdf `{name}`: anisotropic roughness is not supported"),
                    ));
                }
                _ => 0.1,
            };
            let reflectance = match b.get("specular_reflectance") {
                Some(v) => rgb(v, &field("specular_reflectance"), path)?,
                None => Vec3::ONE,
            };
            Bsdf::RoughConductor { alpha, reflectance }
        }
        other => {
            return Err(invalid(
                path,
                format!(
                    "bsdf `{name}`: type `{other}` is not supported (diffuse, conductor, dielectric, roughconductor)"
                ),
            ));
        }
    })
}

fn axis(s: &str, path: &Path) -> Result<FovAxis, SceneError> {
    Ok(match s {
        "x" => FovAxis::X,
        "y" => FovAxis::Y,
        "smaller" => FovAxis::Smaller,
        "larger" => FovAxis::Larger,
        "diagonal" => FovAxis::Diagonal,
        other => {
            return Err(invalid(
                path,
                format!("camera fov_axis `{other}` is not one of x, y, smaller, larger, diagonal"),
            ));
        }
    })
}

/// Loads a scene from its JSON description on disk and the OBJ beside it.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    load_from(Files::Disk, path)
}

/// Loads a scene from its JSON description in `files` and the OBJ beside it.
pub fn load_from(files: Files, path: &Path) -> Result<Scene, SceneError> {
    let text = files.read_scene_text(path)?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| SceneError::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        message: e.to_string(),
    })?;
    if !doc.is_object() {
        return Err(invalid(
            path,
            format!(
                "a scene description is a JSON object, not {}",
                match doc {
                    Value::Array(_) => "an array",
                    Value::String(_) => "a string",
                    Value::Number(_) => "a number",
                    Value::Bool(_) => "a boolean",
                    _ => "null",
                }
            ),
        ));
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let own = format!("{stem}.obj");
    let obj_name = string(&doc, "obj", "scene", &text, path)?.unwrap_or(&own);
    let obj_path: PathBuf = files
        .reference(path, obj_name)
        .map_err(|message| field_error(path, &text, "scene", "obj", message))?;
    let mut data = obj::load_obj_from(files, &obj_path)?;
    let camera = camera(&doc["camera"], &text, path)?;
    let settings = settings(&doc["integrator"], &text, path)?;
    assign_shapes(&doc, &mut data, &text, path, &obj_path)?;
    let mut scene = Scene::new(&stem, data.triangles, data.materials, camera, settings)?;
    scene.groups = data.groups;
    scene.warnings.extend(data.warnings);
    Ok(scene)
}

/// The description's `camera` object.
fn camera(cam: &Value, text: &str, path: &Path) -> Result<Camera, SceneError> {
    if !cam.is_object() {
        return Err(invalid(path, "no `camera` object".into()));
    }
    let size = (
        whole(cam, "width", "camera", 256, text, path)? as u64,
        whole(cam, "height", "camera", 256, text, path)? as u64,
    );
    let fov = number(&cam["fov_deg"], "camera fov_deg", path)?;
    let origin = vec3(&cam["origin"], "camera origin", path)?;
    let target = vec3(&cam["target"], "camera target", path)?;
    for (key, p) in [("origin", origin), ("target", target)] {
        validate::camera_point(&format!("camera {key}"), p)
            .map_err(|m| field_error(path, text, "camera", key, m))?;
    }
    let up = match cam.get("up") {
        Some(u) => vec3(u, "camera up", path)?,
        None => Vec3::Y,
    };
    let fov_axis = axis(
        string(cam, "fov_axis", "camera", text, path)?.unwrap_or("x"),
        path,
    )?;
    Camera::checked(origin, target, up, fov, fov_axis, size).map_err(|e| {
        let key = match e.field() {
            CameraField::Target => "target",
            CameraField::Up => "up",
            CameraField::Fov => "fov_deg",
            CameraField::Width => "width",
            CameraField::Height => "height",
        };
        field_error(path, text, "camera", key, e.to_string())
    })
}

/// The description's `integrator` object: the reference's `path` integrator, whose depths
/// are ours.
fn settings(integrator: &Value, text: &str, path: &Path) -> Result<Settings, SceneError> {
    match integrator.get("hide_emitters") {
        None | Some(Value::Null) | Some(Value::Bool(false)) => {}
        Some(Value::Bool(true)) => {
            return Err(invalid(
                path,
                "integrator hide_emitters = true is not supported".into(),
            ));
        }
        Some(v) => {
            return Err(field_error(
                path,
                text,
                "integrator",
                "hide_emitters",
                format!("must be true or false, not {v}"),
            ));
        }
    }
    let max_depth = match integrator.get("max_depth") {
        None | Some(Value::Null) => 8,
        Some(v) => v.as_i64().ok_or_else(|| {
            field_error(
                path,
                text,
                "integrator",
                "max_depth",
                format!("must be a whole number, not {v}"),
            )
        })?,
    };
    if !(1..=i64::from(MAX_DEPTH)).contains(&max_depth) {
        return Err(field_error(
            path,
            text,
            "integrator",
            "max_depth",
            format!(
                "it is {max_depth}; it must be 1 to {MAX_DEPTH}, the path segments the tracer follows (-1, unbounded, is not supported)"
            ),
        ));
    }
    let rr_depth = whole(integrator, "rr_depth", "integrator", 5, text, path)?
        .clamp(1, i64::from(u32::MAX)) as u32;
    Ok(Settings {
        max_depth: max_depth as u32,
        rr_depth,
    })
}

/// The radiance of shape `name`'s emitter, zero without one.
fn emission(shape: &Value, name: &str, path: &Path) -> Result<Vec3, SceneError> {
    let Some(e) = shape.get("emitter").filter(|e| !e.is_null()) else {
        return Ok(Vec3::ZERO);
    };
    if e["type"].as_str() != Some("area") {
        return Err(invalid(
            path,
            format!("shape `{name}`: only area emitters are supported"),
        ));
    }
    let r = e
        .get("radiance_rgb")
        .or_else(|| e.get("radiance"))
        .ok_or_else(|| invalid(path, format!("shape `{name}`: emitter without radiance")))?;
    let r = rgb(r, "emitter radiance", path)?;
    if r.min_element() < 0.0 {
        return Err(invalid(path, format!("shape `{name}`: negative radiance")));
    }
    Ok(r)
}

/// Gives the triangles of every shape's OBJ group the shape's BSDF and emitter (the JSON is
/// authoritative); groups no shape names keep their MTL material, with a warning.
fn assign_shapes(
    doc: &Value,
    data: &mut obj::ObjData,
    text: &str,
    path: &Path,
    obj_path: &Path,
) -> Result<(), SceneError> {
    let bsdfs = doc["bsdfs"]
        .as_object()
        .ok_or_else(|| invalid(path, "no `bsdfs` object".into()))?;
    let shapes = doc["shapes"]
        .as_array()
        .ok_or_else(|| invalid(path, "no `shapes` array".into()))?;
    let mut listed = Vec::new();
    for s in shapes {
        let name = s["name"]
            .as_str()
            .ok_or_else(|| invalid(path, "a shape has no name".into()))?;
        let group = s.get("obj_group").and_then(Value::as_str).unwrap_or(name);
        let bsdf_name = s["bsdf"]
            .as_str()
            .ok_or_else(|| invalid(path, format!("shape `{name}` names no bsdf")))?;
        let b = bsdfs
            .get(bsdf_name)
            .ok_or_else(|| invalid(path, format!("shape `{name}`: no bsdf `{bsdf_name}`")))?;
        // A problem inside a BSDF is placed at the BSDF's key, one of an emitter at its
        // radiance (when only one emitter has one) or its shape's name: the values
        // themselves carry no position.
        let emitter_line = || {
            key_line(text, "radiance_rgb")
                .or_else(|| key_line(text, "radiance"))
                .or_else(|| string_line(text, name))
        };
        let scattering =
            bsdf(bsdf_name, b, path).map_err(|e| at_line(e, key_line(text, bsdf_name)))?;
        let emission = emission(s, name, path).map_err(|e| at_line(e, emitter_line()))?;
        // An emitter shares its BSDF with other shapes (the light is white
        // like the walls), so each shape gets the material it needs.
        let material = Material {
            name: if emission == Vec3::ZERO {
                bsdf_name.to_string()
            } else {
                format!("{bsdf_name}+{name}")
            },
            bsdf: scattering,
            emission,
        };
        // The validator's ranges, as for every format; a BSDF problem at its definition.
        validate::material(&material).map_err(|p| {
            let line = if p.field == "emission" {
                emitter_line()
            } else {
                key_line(text, bsdf_name)
            };
            validate::Location::new(path, line).error(format!("shape `{name}`: {}", p.message))
        })?;
        let index = match data.materials.iter().position(|m| *m == material) {
            Some(i) => i,
            None => {
                data.materials.push(material);
                data.materials.len() - 1
            }
        };
        let g = data
            .groups
            .iter()
            .find(|g| g.name == group)
            .ok_or_else(|| {
                invalid(
                    path,
                    format!(
                        "shape `{name}`: no group `{group}` in {}",
                        obj_path.display()
                    ),
                )
            })?;
        for t in &mut data.triangles[g.first..g.first + g.count] {
            t.material = index as u32;
        }
        listed.push(group.to_string());
    }
    for g in &data.groups {
        if !listed.contains(&g.name) {
            data.warnings.push(format!(
                "group `{}` of {} is not a shape of {}: it keeps its MTL material",
                g.name,
                obj_path.display(),
                path.display()
            ));
        }
    }
    Ok(())
}

/// A scene named on the command line: a built-in name, a `.toml` scene
/// file, a `.json` description, or a folder holding one (`DIR/DIR.json`,
/// else its only `.json` or `.toml`).
pub fn resolve(name: &str) -> Result<(Scene, super::file::ObjectTags), SceneError> {
    if super::builtin::NAMES.contains(&name) {
        return super::builtin::load_with_tags(name);
    }
    let path = Path::new(name);
    if path.is_dir() {
        let own = path.join(format!(
            "{}.json",
            path.file_name()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default()
        ));
        if own.is_file() {
            return Ok((load(&own)?, Default::default()));
        }
        let entries: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|source| SceneError::Io {
                path: path.to_path_buf(),
                source,
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .is_some_and(|e| e == "json" || e == "toml" || e == "xml")
            })
            .filter(|p| p.file_name().is_none_or(|n| n != "ref.json"))
            .collect();
        return match entries.as_slice() {
            [one] => resolve(&one.to_string_lossy()),
            [] => Err(SceneError::Invalid(format!(
                "folder `{name}` holds no scene (.json, .toml or .xml)"
            ))),
            many => Err(SceneError::Invalid(format!(
                "folder `{name}` holds several scenes ({}); name one",
                many.iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        };
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("toml") => super::file::SceneFile::read(path)?.load(),
        Some("json") => Ok((load(path)?, Default::default())),
        Some("xml") => Ok((super::mitsuba::load(Files::Disk, path)?, Default::default())),
        Some("obj" | "ply") => Ok((
            super::framing::load_bare(Files::Disk, path)?,
            Default::default(),
        )),
        _ => Err(SceneError::Invalid(format!(
            "scene `{name}`: expected a built-in scene ({}), a .toml scene file, a .json scene description, a Mitsuba .xml scene, a bare .obj or .ply model, or a folder holding a scene",
            super::builtin::NAMES.join(", ")
        ))),
    }
}
