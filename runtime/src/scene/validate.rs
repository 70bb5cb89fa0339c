//! The one validator of scene contents, whatever the format: every loader (TOML scene files,
//! the reference renderer's JSON, OBJ/MTL, and any later one) builds its materials, camera
//! and file references and passes them here, with the place they came from, so that the same
//! value is refused with the same message in every format. [`Scene::new`] checks the
//! materials again, so a loader that forgot cannot build a scene the tracer would render
//! wrongly.
//!
//! The ranges, stated once:
//!
//! | value | accepted |
//! |---|---|
//! | reflectance, albedo (diffuse, mirror, GGX, coat base): each channel | finite, in [0, 1] |
//! | absolute index of refraction (scene file `ior`/`ext_ior`, JSON `int_ior`/`ext_ior`, MTL `Ni`) | finite, in [1, 4] |
//! | relative index of refraction of a dielectric (inside / outside) | finite, in [1/4, 4] |
//! | GGX α (not squared) | finite, in [0.001, 1] |
//! | emitted radiance: each channel | finite, in [0, 10¹²] |
//! | camera origin and target: each coordinate | finite, magnitude at most 10¹² (differences stay finite) |
//!
//! A file a scene names (an OBJ, an MTL library) must lie inside the scene's folder, after
//! symlinks are resolved (an absolute name is judged by where it points), unless the user allows more (`--allow-outside-references`).
//!
//! [`Scene::new`]: super::Scene::new

use glam::Vec3;
use std::fmt;
use std::path::{Path, PathBuf};

use super::{Material, SceneError};
use crate::shading::Bsdf;

/// The largest emitted radiance per channel: beyond it a path's contribution can overflow
/// f32 in the tracer's products.
pub const MAX_EMISSION: f32 = 1e12;
/// The smallest GGX α: below it the lobe's density overflows f32 (a mirror is the smooth case).
pub const MIN_ALPHA: f32 = 1e-3;
/// Absolute indices of refraction accepted: every transparent material in nature and a margin.
pub const IOR_RANGE: (f32, f32) = (1.0, 4.0);
/// The largest camera coordinate magnitude: as [`super::MAX_COORDINATE`] for triangles.
pub const MAX_CAMERA_COORDINATE: f32 = super::MAX_COORDINATE;

/// Where a value came from: a file and, when the format keeps it, a 1-based line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub path: PathBuf,
    /// Its line, when known.
    pub line: Option<usize>,
}

impl Location {
    /// A place in `path`, at `line` if known.
    pub fn new(path: &Path, line: Option<usize>) -> Location {
        Location {
            path: path.to_path_buf(),
            line,
        }
    }

    /// The scene error `message` at this place.
    pub fn error(&self, message: String) -> SceneError {
        match self.line {
            Some(line) => SceneError::Parse {
                path: self.path.clone(),
                line,
                message,
            },
            None => SceneError::Format {
                path: self.path.clone(),
                message,
            },
        }
    }
}

/// A value out of its range: which field of which material, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The field, in the words of the scene-file format (`reflectance`, `ior`, `alpha`,
    /// `emission`).
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

fn unit_rgb(name: &str, field: &'static str, v: Vec3) -> Result<(), Problem> {
    if v.to_array()
        .iter()
        .all(|c| c.is_finite() && (0.0..=1.0).contains(c))
    {
        Ok(())
    } else {
        Err(Problem {
            field,
            message: format!(
                "material `{name}`: {field} must be three numbers in [0, 1], got [{}, {}, {}] \
                 (a reflectance above 1 creates energy)",
                v.x, v.y, v.z
            ),
        })
    }
}

/// An absolute index of refraction `v` of material `name`, in [`IOR_RANGE`].
pub fn ior(name: &str, field: &'static str, v: f32) -> Result<f32, Problem> {
    let (lo, hi) = IOR_RANGE;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(Problem {
            field,
            message: format!("material `{name}`: {field} is {v}; it must lie in [{lo}, {hi}]"),
        })
    }
}

/// Checks a material's values against the ranges of the module documentation.
pub fn material(m: &Material) -> Result<(), Problem> {
    let name = m.name.as_str();
    match m.bsdf {
        Bsdf::Diffuse { albedo } => unit_rgb(name, "reflectance", albedo)?,
        Bsdf::Mirror { reflectance } => unit_rgb(name, "reflectance", reflectance)?,
        Bsdf::Dielectric { eta } | Bsdf::ThinDielectric { eta } => {
            let (lo, hi) = IOR_RANGE;
            let range = lo / hi..=hi / lo;
            if !(eta.is_finite() && range.contains(&eta)) {
                return Err(Problem {
                    field: "ior",
                    message: format!(
                        "material `{name}`: the relative index of refraction is {eta}; it must \
                         lie in [{}, {}] (each index in [{lo}, {hi}])",
                        range.start(),
                        range.end()
                    ),
                });
            }
        }
        Bsdf::RoughConductor { alpha, reflectance } => {
            if !(alpha.is_finite() && (MIN_ALPHA..=1.0).contains(&alpha)) {
                return Err(Problem {
                    field: "alpha",
                    message: format!(
                        "material `{name}`: alpha is {alpha}; it must lie in [{MIN_ALPHA}, 1] \
                         (use a mirror for a perfectly smooth conductor)"
                    ),
                });
            }
            unit_rgb(name, "reflectance", reflectance)?;
        }
        Bsdf::Coat { albedo, eta } => {
            unit_rgb(name, "reflectance", albedo)?;
            ior(name, "ior", eta)?;
        }
    }
    let e = m.emission;
    if !e
        .to_array()
        .iter()
        .all(|c| c.is_finite() && (0.0..=MAX_EMISSION).contains(c))
    {
        return Err(Problem {
            field: "emission",
            message: format!(
                "material `{name}`: emission must be three finite numbers in [0, {MAX_EMISSION}], \
                 got [{}, {}, {}]",
                e.x, e.y, e.z
            ),
        });
    }
    Ok(())
}

/// [`material`] with the problem reported at `at`.
pub fn material_at(m: &Material, at: &Location) -> Result<(), SceneError> {
    material(m).map_err(|p| at.error(p.message))
}

/// Checks a camera's points: finite and at most [`MAX_CAMERA_COORDINATE`] in magnitude, so
/// that `target − origin` and everything derived from it stay finite.
pub fn camera_point(what: &str, p: Vec3) -> Result<(), String> {
    if p.is_finite() && p.abs().max_element() <= MAX_CAMERA_COORDINATE {
        Ok(())
    } else {
        Err(format!(
            "{what} is [{}, {}, {}]; each coordinate must be finite and at most \
             {MAX_CAMERA_COORDINATE:e} in magnitude",
            p.x, p.y, p.z
        ))
    }
}

/// What a scene file may reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum References {
    /// Only files inside the scene's folder (after resolving symlinks and `..`).
    #[default]
    InsideTheFolder,
    /// Any file (`--allow-outside-references`).
    Anywhere,
}

/// The file `name` that the scene file `from` references, joined to `from`'s folder and
/// refused when it lies outside that folder (unless `policy` allows it). A file that does
/// not exist is passed on, for the reader to report as missing.
pub fn reference(from: &Path, name: &str, policy: References) -> Result<PathBuf, String> {
    let dir = from.parent().unwrap_or(Path::new("."));
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let joined = dir.join(name);
    if policy == References::Anywhere {
        return Ok(joined);
    }
    let outside = || {
        format!(
            "`{name}` is outside the scene's folder `{}`; scene files may only reference files \
             inside it (allow others with --allow-outside-references)",
            dir.display()
        )
    };
    let (Ok(root), Ok(target)) = (dir.canonicalize(), joined.canonicalize()) else {
        // A missing file: refuse a name that is not under the folder or climbs out of it
        // lexically, else let the reader report it missing.
        let relative = if Path::new(name).is_absolute() {
            match Path::new(name).strip_prefix(dir) {
                Ok(r) if dir.is_absolute() => r,
                _ => return Err(outside()),
            }
        } else {
            Path::new(name)
        };
        let mut depth = 0i64;
        for c in relative.components() {
            match c {
                std::path::Component::ParentDir => depth -= 1,
                std::path::Component::Normal(_) => depth += 1,
                _ => {}
            }
            if depth < 0 {
                return Err(outside());
            }
        }
        return Ok(joined);
    };
    if target.starts_with(&root) {
        Ok(joined)
    } else {
        Err(outside())
    }
}

/// The warning of a scene without triangles (an environment light still shows).
pub const NO_TRIANGLES: &str = "the scene has no triangles: the image will be black";

/// The warning of a scene whose triangles emit nothing (an environment light may still
/// light it).
pub const NO_EMITTER: &str =
    "no triangle of the scene emits light (no material has emission > 0): the image will be black";

/// The warnings a scene that renders black deserves: no triangles, or no emitter. A scene
/// with an environment light drops them ([`super::Scene::with_appearance`]).
pub fn black_scene_warnings(triangles: usize, materials: &[Material], used: &[u32]) -> Vec<String> {
    let mut warnings = Vec::new();
    if triangles == 0 {
        warnings.push(NO_TRIANGLES.to_string());
        return warnings;
    }
    let emits = used.iter().any(|&m| {
        materials
            .get(m as usize)
            .is_some_and(|m| m.emission.max_element() > 0.0)
    });
    if !emits {
        warnings.push(NO_EMITTER.to_string());
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diffuse(albedo: f32, emission: f32) -> Material {
        Material {
            name: "m".into(),
            bsdf: Bsdf::Diffuse {
                albedo: Vec3::splat(albedo),
            },
            emission: Vec3::splat(emission),
        }
    }

    #[test]
    fn values_that_gain_or_lose_energy_are_refused() {
        assert!(material(&diffuse(0.5, 0.0)).is_ok());
        assert!(material(&diffuse(1.0, 1e9)).is_ok());
        for (m, field) in [
            (diffuse(10.0, 0.0), "reflectance"),
            (diffuse(-5.0, 0.0), "reflectance"),
            (diffuse(f32::NAN, 0.0), "reflectance"),
            (diffuse(0.5, -1.0), "emission"),
            (diffuse(0.5, 3e38), "emission"),
        ] {
            assert_eq!(material(&m).unwrap_err().field, field, "{m:?}");
        }
        let with = |bsdf| Material {
            bsdf,
            ..diffuse(0.5, 0.0)
        };
        for eta in [0.0, -1.5, 1e30, f32::INFINITY] {
            assert!(material(&with(Bsdf::Dielectric { eta })).is_err(), "{eta}");
        }
        assert!(material(&with(Bsdf::Dielectric { eta: 1.5 })).is_ok());
        assert!(material(&with(Bsdf::Dielectric { eta: 1.0 / 1.5 })).is_ok());
        for alpha in [1e-30, 0.0, 1.5] {
            let b = Bsdf::RoughConductor {
                alpha,
                reflectance: Vec3::ONE,
            };
            assert_eq!(material(&with(b)).unwrap_err().field, "alpha");
        }
        let coat = Bsdf::Coat {
            albedo: Vec3::splat(0.5),
            eta: -2.0,
        };
        assert_eq!(material(&with(coat)).unwrap_err().field, "ior");
    }

    #[test]
    fn camera_points_whose_difference_overflows_are_refused() {
        assert!(camera_point("origin", Vec3::new(0.0, 1.0, 5.0)).is_ok());
        assert!(camera_point("origin", Vec3::splat(3e38)).is_err());
        assert!(camera_point("origin", Vec3::new(0.0, f32::NAN, 0.0)).is_err());
    }

    #[test]
    fn references_stay_inside_the_scene_folder() {
        let dir = std::env::temp_dir().join(format!("crex-validate-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub").join("a.obj"), "").unwrap();
        let scene = dir.join("s.toml");
        let p = References::InsideTheFolder;
        assert!(reference(&scene, "sub/a.obj", p).is_ok());
        assert!(reference(&scene, "missing.obj", p).is_ok());
        // An absolute name is judged by where it points, like a relative one.
        let inside = dir.join("sub").join("a.obj");
        assert!(reference(&scene, inside.to_str().unwrap(), p).is_ok());
        let missing_inside = dir.join("missing.obj");
        assert!(reference(&scene, missing_inside.to_str().unwrap(), p).is_ok());
        for bad in [
            "../../../../etc/passwd",
            "/etc/passwd",
            "../x.obj",
            "sub/../../x.obj",
        ] {
            let e = reference(&scene, bad, p).unwrap_err();
            assert!(e.contains("--allow-outside-references"), "{bad}: {e}");
        }
        assert!(reference(&scene, "/etc/passwd", References::Anywhere).is_ok());
        #[cfg(unix)]
        {
            let link = dir.join("link.obj");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink("/etc/passwd", &link).unwrap();
            assert!(reference(&scene, "link.obj", p).is_err());
        }
    }
}
