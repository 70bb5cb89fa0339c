//! The built-in scenes, shipped in `runtime/scenes/<name>/` with their Mitsuba 3.9.1
//! references, and located through the crate's manifest directory so they load from any
//! working directory.
//!
//! Both are `mi.cornell_box()` variants whose JSON descriptions are authoritative; the OBJ/MTL
//! mapping of [`super::obj`] reproduces them exactly (the `builtin_scenes_match_their_json`
//! test checks every shape, material, emitter and camera parameter):
//! * `cbox`: the Cornell box, all-diffuse, one area light;
//! * `cbox-spheres`: the box without its blocks, plus a smooth-shaded mirror sphere
//!   (`conductor`, `material: none`) and a smooth-shaded glass sphere (`dielectric`,
//!   int_ior 1.5, ext_ior 1.0).

use glam::Vec3;
use std::path::PathBuf;

use super::{Camera, FovAxis, Scene, SceneError, Settings, obj};

/// Names of the built-in scenes.
pub const NAMES: [&str; 2] = ["cbox", "cbox-spheres"];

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
    if !NAMES.contains(&name) {
        return Err(SceneError::Invalid(format!(
            "unknown built-in scene `{name}` (have {})",
            NAMES.join(", ")
        )));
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
    Ok(scene)
}
