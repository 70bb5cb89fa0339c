//! The built-in scenes, shipped in `runtime/scenes/<name>/` with their Mitsuba 3.9.1
//! references, and located through the crate's manifest directory so they load from any
//! working directory.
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
//! `corridor` is our own scene file (no external reference): a closed corridor with ceiling
//! lights, three emissive exit signs tagged `task`, a mirror, a glossy cabinet, a glass sphere
//! and a specular-coated floor, so that task maps and every component have something to do.

use glam::Vec3;
use std::path::PathBuf;

use super::file::{ObjectTags, SceneFile};
use super::{Camera, FovAxis, Scene, SceneError, Settings, obj};

/// Names of the built-in scenes.
pub const NAMES: [&str; 3] = ["cbox", "cbox-spheres", "corridor"];

/// The built-in scenes that ship the reference renderer's JSON description and images.
pub const WITH_REFERENCE: [&str; 2] = ["cbox", "cbox-spheres"];

/// The built-in scenes described by a scene file (with tags) rather than by OBJ/MTL alone.
const SCENE_FILES: [&str; 1] = ["corridor"];

/// Folder of a built-in scene's files (OBJ, MTL, JSON, README, reference images).
pub fn scene_dir(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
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
        return SceneFile::read(&scene_dir(name).join(format!("{name}.toml")))?.load();
    }
    let path = scene_dir(name).join(format!("{name}.obj"));
    let data = obj::load_obj(&path)?;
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
