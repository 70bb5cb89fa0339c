//! The default view and light of a bare mesh (an OBJ or PLY named on its own, a Mitsuba
//! scene without a sensor): a camera that frames the whole model, and a light for a model
//! that has none.
//!
//! The camera looks at the centre of the bounding box from the front (+z) and a little above
//! (the direction (0, ¼, 1)), with a vertical field of view of 40° along the larger image
//! axis, far enough away that the bounding sphere fits the smaller field of view with 10 %
//! to spare, +y up. The default light is a uniform white environment of radiance 1 (a
//! "furnace" sky), which lights every side of the model without a shadow-casting source.

use glam::{Mat4, Vec3};
use std::path::Path;

use super::appearance::Appearance;
use super::{Camera, Files, FovAxis, Material, Scene, SceneError, Settings, TriangleInput};
use crate::shading::Bsdf;
use crate::shading::environment::Environment;

/// The image size of a bare model's default camera.
pub const DEFAULT_SIZE: (u32, u32) = (256, 256);

/// An OBJ (with its MTL materials and textures) or a PLY (grey diffuse) model on its own:
/// the default camera, stated in a warning so that it can be copied into a scene file, and
/// the default light where no material emits, with a warning.
pub fn load_bare(files: Files, path: &Path) -> Result<Scene, SceneError> {
    let is_ply = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    let (triangles, materials, appearance, groups, mut warnings) = if is_ply {
        let mesh = super::ply::load_ply(files, path)?;
        let placed = mesh
            .place(Mat4::IDENTITY, false, false, 0)
            .map_err(|message| SceneError::Format {
                path: path.to_path_buf(),
                message,
            })?;
        let grey = Material {
            name: "(default)".to_string(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(0.5),
            },
            emission: Vec3::ZERO,
        };
        let mut warnings = vec![format!(
            "{}: a PLY model has no materials: grey diffuse (0.5)",
            path.display()
        )];
        if placed.skipped > 0 {
            warnings.push(format!(
                "{}: skipped {} face(s) with zero area or a coordinate too large",
                path.display(),
                placed.skipped
            ));
        }
        let mut appearance = Appearance::for_materials(1);
        if placed.uvs.iter().any(Option::is_some) {
            appearance.uvs = placed.uvs;
        }
        (
            placed.triangles,
            vec![grey],
            appearance,
            Vec::new(),
            warnings,
        )
    } else {
        let data = super::obj::load_obj_from(files, path)?;
        let appearance = data
            .appearance(files, &data.materials)?
            .unwrap_or_else(|| Appearance::for_materials(data.materials.len()));
        (
            data.triangles,
            data.materials,
            appearance,
            data.groups,
            data.warnings,
        )
    };
    let (w, h) = DEFAULT_SIZE;
    let camera = default_camera(path, &triangles, w, h)?;
    warnings.push(format!(
        "{}: no camera: framed with a default camera, {w}x{h}: {}",
        path.display(),
        describe_camera(&camera)
    ));
    let mut appearance = appearance;
    let emits = materials.iter().any(|m| m.emission.max_element() > 0.0);
    if !emits {
        appearance.environment = Some(default_light());
        warnings.push(format!(
            "{}: no material emits light: lit by a default white environment of radiance 1",
            path.display()
        ));
    }
    let name = path
        .file_stem()
        .map_or("model".into(), |s| s.to_string_lossy().into_owned());
    let mut scene = Scene::new(&name, triangles, materials, camera, Settings::default())?
        .with_appearance(appearance)?;
    scene.groups = groups;
    scene.warnings.extend(warnings);
    Ok(scene)
}

/// Full-angle field of view of the default camera, degrees, on the larger axis.
pub const DEFAULT_FOV: f32 = 40.0;

/// The environment lighting a model that has no emitter.
pub fn default_light() -> Environment {
    Environment::Constant(Vec3::ONE)
}

/// A camera framing every vertex of `triangles` (the model of the file `path`, named in
/// errors) at `width` × `height`.
pub fn default_camera(
    path: &Path,
    triangles: &[TriangleInput],
    width: u32,
    height: u32,
) -> Result<Camera, SceneError> {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for t in triangles {
        for v in t.v {
            min = min.min(v);
            max = max.max(v);
        }
    }
    if !(min.is_finite() && max.is_finite()) {
        return Err(SceneError::Format {
            path: path.to_path_buf(),
            message: "the model has no triangles to frame".to_string(),
        });
    }
    let centre = 0.5 * (min + max);
    let radius = (0.5 * (max - min).length()).max(1e-6);
    // The smaller field of view, for the aspect ratio.
    let t = (DEFAULT_FOV.to_radians() * 0.5).tan();
    let aspect = width.min(height) as f32 / width.max(height) as f32;
    let half_small = (t * aspect).atan();
    let distance = 1.1 * radius / half_small.sin();
    let dir = Vec3::new(0.0, 0.25, 1.0).normalize();
    let origin = centre + distance * dir;
    Camera::checked(
        origin,
        centre,
        Vec3::Y,
        DEFAULT_FOV,
        FovAxis::Larger,
        (u64::from(width), u64::from(height)),
    )
    .map_err(|e| SceneError::Invalid(format!("default camera: {e}")))
}

/// The camera as the `[camera]` table of a scene file, for the user to copy.
pub fn describe_camera(c: &Camera) -> String {
    let v = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
    format!(
        "origin = {}, target = {}, up = [0, 1, 0], fov = {DEFAULT_FOV}, fov_axis = \"larger\"",
        v(c.origin),
        v(c.target())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_camera_sees_every_vertex() {
        let tris = super::super::shapes::cuboid(
            Vec3::new(-3.0, 0.0, -1.0),
            Vec3::new(5.0, 2.0, 4.0),
            false,
            0,
        );
        for (w, h) in [(256, 256), (320, 180), (100, 400)] {
            let c = default_camera(Path::new("m.obj"), &tris, w, h).unwrap();
            let (right, up, forward) = c.axes();
            let (tx, ty) = c.tangents();
            for t in &tris {
                for v in t.v {
                    let d = v - c.origin;
                    let z = d.dot(forward);
                    assert!(z > 0.0);
                    assert!(
                        (d.dot(right) / z).abs() < tx && (d.dot(up) / z).abs() < ty,
                        "{v} outside at {w}x{h}"
                    );
                }
            }
        }
        assert!(default_camera(Path::new("m.obj"), &[], 4, 4).is_err());
    }

    /// An OBJ quad with texture coordinates and an MTL whose material has `map_Kd`, in a
    /// folder of its own; `texture` is the file the MTL names.
    fn textured_quad(name: &str, texture: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("crex-framing-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let checker = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba/checker.png");
        std::fs::copy(checker, dir.join("checker.png")).unwrap();
        std::fs::write(
            dir.join("quad.mtl"),
            format!("newmtl paper\nKd 1 1 1\nmap_Kd {texture}\n"),
        )
        .unwrap();
        std::fs::write(
            dir.join("quad.obj"),
            "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl paper\nf 1/1 2/2 3/3 4/4\n",
        )
        .unwrap();
        dir.join("quad.obj")
    }

    #[test]
    fn a_map_kd_texture_colours_the_diffuse_material() {
        let scene = load_bare(Files::Disk, &textured_quad("ok", "checker.png")).unwrap();
        let a = scene.appearance().expect("a texture and the default light");
        let m = scene
            .materials
            .iter()
            .position(|m| m.name == "paper")
            .unwrap();
        let t = a.textured[m].expect("paper is textured");
        let texture = &a.textures[t.texture as usize];
        assert_eq!(texture.size(), (8, 8));
        // Corner 3 of the first triangle has vt (1, 1): the top-right corner of the image
        // (an OBJ's v points up). Half a texel right and down of it the repeat wrap reaches
        // the top-left texel, the white one of checker.png (250, 250, 250 in sRGB).
        let uv = a.uv(0, 0.0, 1.0);
        let top_left = texture.eval(uv + glam::Vec2::new(0.5 / 8.0, 0.5 / 8.0));
        assert!(
            (top_left - Vec3::splat(super::super::texture::srgb_to_linear(250.0 / 255.0))).length()
                < 1e-4,
            "{top_left}"
        );
        assert!(a.environment.is_some());
        assert!(
            scene
                .warnings
                .iter()
                .any(|w| w.contains("default white environment"))
        );
    }

    #[test]
    fn a_missing_map_kd_texture_is_an_error_naming_it() {
        let e = load_bare(Files::Disk, &textured_quad("missing", "nowhere.png"))
            .err()
            .expect("refused")
            .to_string();
        assert!(
            e.contains("nowhere.png") && e.contains("map_Kd") && e.contains("paper"),
            "{e}"
        );
    }
}
