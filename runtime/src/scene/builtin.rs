//! The built-in scenes, from `runtime/scenes/<name>/` with their Mitsuba 3.9.1 references.
//! Their files are compiled into the binary and always loaded from memory ([`Files::Builtin`]),
//! so they load from any working directory, with or without the source tree.
//!
//! The two Cornell boxes are `mi.cornell_box()` variants whose JSON descriptions are
//! authoritative; the OBJ/MTL mapping of [`super::obj`] reproduces them exactly (the
//! `builtin_scenes_match_their_json` test checks every shape, material, emitter and camera
//! parameter):
//! * `cbox`: the Cornell box, all-diffuse, one area light;
//! * `cbox-spheres`: the box without its blocks, plus a smooth-shaded mirror sphere
//!   (`conductor`, `material: none`) and a smooth-shaded glass sphere (`dielectric`,
//!   int_ior 1.5, ext_ior 1.0).
//!
//! `cbox-glossy` is a scene file over `cbox-spheres`' OBJ: its mirror sphere made a glossy
//! GGX metal and tagged `distractor` (the seed paper's Cornell box of on-screen distractors);
//! its JSON description is the one its reference was rendered from.
//!
//! `corridor` is our own scene file (no external reference): a closed corridor with ceiling
//! lights, three emissive exit signs tagged `task`, a mirror, a glossy cabinet, a glass sphere
//! and a specular-coated floor, so that task maps and every component have something to do.

use glam::Vec3;
use std::path::{Path, PathBuf};

use super::file::{ObjectTags, SceneFile};
use super::{Camera, Files, FovAxis, Scene, SceneError, Settings, obj};

/// Names of the built-in scenes.
pub const NAMES: [&str; 4] = ["cbox", "cbox-spheres", "cbox-glossy", "corridor"];

/// The built-in scenes that ship the reference renderer's JSON description and images.
pub const WITH_REFERENCE: [&str; 3] = ["cbox", "cbox-spheres", "cbox-glossy"];

/// The built-in scenes described by a scene file (with tags) rather than by OBJ/MTL alone.
const SCENE_FILES: [&str; 2] = ["cbox-glossy", "corridor"];

/// The built-in scenes' files: scene, file name, contents. Everything a scene's loading reads
/// (OBJ, MTL, scene file) and its reference (images, `ref.json`) and JSON description; not the
/// READMEs or the corridor's generator.
macro_rules! embed {
    ($($scene:literal: [$($file:literal),* $(,)?];)*) => {
        &[$($(($scene, $file, include_bytes!(concat!("../../scenes/", $scene, "/", $file)))),*),*]
    };
}

static FILES: &[(&str, &str, &[u8])] = embed! {
    "cbox": ["cbox.obj", "cbox.mtl", "cbox.json", "ref.exr", "ref_var.exr", "ref.json"];
    "cbox-spheres": [
        "cbox-spheres.obj",
        "cbox-spheres.mtl",
        "cbox-spheres.json",
        "ref.exr",
        "ref_var.exr",
        "ref.json",
    ];
    "cbox-glossy": ["cbox-glossy.toml", "cbox-glossy.json", "ref.exr", "ref_var.exr", "ref.json"];
    "corridor": ["corridor.toml", "corridor.obj", "corridor.mtl"];
};

/// The folder of a built-in scene's files in [`Files::Builtin`]: `built-in:NAME`, so that a
/// message naming one of them is not mistaken for a path on disk.
pub fn dir(name: &str) -> PathBuf {
    PathBuf::from(format!("built-in:{name}"))
}

/// The path of one of a built-in scene's files in [`Files::Builtin`].
pub fn path(name: &str, file: &str) -> PathBuf {
    dir(name).join(file)
}

/// The contents of a built-in scene's file, by its [`path`]. A scene may name another's files
/// (`cbox-glossy` reads `../cbox-spheres/cbox-spheres.obj`): `..` is resolved lexically.
pub fn embedded(path: &Path) -> Option<&'static [u8]> {
    // `built-in:NAME/FILE`: the part after the prefix is a relative path under every scene.
    let rest = path.to_str()?.strip_prefix("built-in:")?;
    let mut parts: Vec<&str> = Vec::new();
    for c in Path::new(rest).components() {
        match c {
            std::path::Component::ParentDir => {
                parts.pop()?;
            }
            std::path::Component::Normal(p) => parts.push(p.to_str()?),
            _ => {}
        }
    }
    let [scene, file] = parts.as_slice() else {
        return None;
    };
    FILES
        .iter()
        .find(|(s, f, _)| s == scene && f == file)
        .map(|&(_, _, bytes)| bytes)
}

/// The references' camera: eye (0, 0, 3.9) looking down −z, 39.3077° full angle on the
/// smaller image axis, 256 × 256.
pub fn cbox_camera() -> Camera {
    Camera::look_at(
        Vec3::new(0.0, 0.0, 3.9),
        Vec3::new(0.0, 0.0, 2.9),
        Vec3::Y,
        39.3077,
        FovAxis::Smaller,
        256,
        256,
    )
}

/// Loads a built-in scene by name.
pub fn load(name: &str) -> Result<Scene, SceneError> {
    load_with_tags(name).map(|(scene, _)| scene)
}

/// Loads a built-in scene by name, with its objects' tags.
pub fn load_with_tags(name: &str) -> Result<(Scene, ObjectTags), SceneError> {
    if !NAMES.contains(&name) {
        return Err(SceneError::Invalid(format!(
            "unknown built-in scene `{name}` (have {})",
            NAMES.join(", ")
        )));
    }
    if SCENE_FILES.contains(&name) {
        return SceneFile::read_from(Files::Builtin, &path(name, &format!("{name}.toml")))?.load();
    }
    let data = obj::load_obj_from(Files::Builtin, &path(name, &format!("{name}.obj")))?;
    let mut scene = Scene::new(
        name,
        data.triangles,
        data.materials,
        cbox_camera(),
        Settings {
            max_depth: 8,
            rr_depth: 5,
        },
    )?;
    scene.groups = data.groups;
    scene.warnings.extend(data.warnings);
    Ok((scene, ObjectTags::default()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_scene_loads_from_memory() {
        for name in NAMES {
            let (scene, _) = load_with_tags(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(scene.triangle_count() > 0, "{name}");
        }
    }

    #[test]
    fn a_file_that_is_not_built_in_is_named_with_its_scene() {
        let e = obj::load_obj_from(Files::Builtin, &path("cbox", "nowhere.obj")).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains("built-in:cbox") && message.contains("nowhere.obj"),
            "{message}"
        );
        assert!(
            matches!(e, SceneError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
        );
        assert!(!Files::Builtin.is_file(&path("cbox", "README.txt")));
        assert!(Files::Builtin.is_file(&path("cbox", "ref.exr")));
    }
}
