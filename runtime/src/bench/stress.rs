//! Stress mode: the scene in forms that are legal but hostile to floating point,
//! each rendered with every crex, reporting non-finite values, fireflies
//! ([`crate::reference::fireflies`]) and energy (mean radiance) against the unscaled
//! scene rendered the same way.
//!
//! * `scale-1e-4`, `scale-1e4`: every vertex and the camera scaled about the origin. The image
//!   is scale-free, so the energy ratio should be 1 within noise.
//! * `tiny-emitter`: each emitter shrunk about its centre to a hundredth of its size (a
//!   ten-thousandth of its area) with 1e4 times the radiance: the same power from a much
//!   brighter, smaller source (high dynamic range). The light it casts is unchanged, but a
//!   camera ray rarely hits the emitter itself, so at low spp the mean falls short by the
//!   share of the image that is the directly seen light.
//! * `grazing-light`: each emitter tilted by 89° about its centre, so its light reaches the
//!   surfaces beside it at grazing angles. The energy changes by design; the check is for
//!   NaN, Inf and fireflies.

use super::metrics::finite_mean;
use super::{BenchError, BenchSpec, Event, configs, load_scene, render_options, stage_text};
use crate::ScenePlan;
use crate::metrics::non_finite;
use crate::reference::{FIREFLY_RATIO, fireflies};
use crate::render::{SampleBudget, render};
use crate::scene::{Material, Scene, TriangleInput};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A variant and what its energy should be against the unscaled scene's.
pub struct Variant {
    /// `unscaled`, `scale-1e-4`, `scale-1e4`, `tiny-emitter` or `grazing-light`.
    pub name: &'static str,
    /// The scene.
    pub scene: Scene,
    /// `1`; `1 off the light` (the directly seen emitter is a rare hit, so at low spp the
    /// image mean falls short by the emitter's own share); or `differs`.
    pub expected: &'static str,
}

fn rebuild(scene: &Scene, name: &str, triangles: Vec<TriangleInput>) -> Result<Scene, BenchError> {
    Scene::new(
        name,
        triangles,
        scene.materials.clone(),
        scene.camera,
        scene.settings,
    )
    .map_err(|e| BenchError(format!("stress variant {name}: {e}")))
}

/// `scene` with every vertex and the camera scaled by `s` about the origin, named `name`.
/// The image is scale-free: the expected energy ratio is 1.
pub fn scaled(scene: &Scene, s: f32, name: &'static str) -> Result<Variant, BenchError> {
    let tris = scene
        .triangle_inputs()
        .into_iter()
        .map(|t| TriangleInput {
            v: t.v.map(|v| v * s),
            ..t
        })
        .collect();
    let mut v = rebuild(scene, name, tris)?;
    v.camera = scene.camera.scaled(s);
    Ok(Variant {
        name,
        scene: v,
        expected: "1",
    })
}

/// Each emitting material's triangles, transformed about their common centre by `f`.
fn emitters_moved(scene: &Scene, f: impl Fn(Vec3, Vec3, Vec3) -> Vec3) -> Vec<TriangleInput> {
    let mut tris = scene.triangle_inputs();
    for (m, material) in scene.materials.iter().enumerate() {
        if material.emission.max_element() <= 0.0 {
            continue;
        }
        let own: Vec<usize> = (0..tris.len())
            .filter(|&i| tris[i].material as usize == m)
            .collect();
        if own.is_empty() {
            continue;
        }
        let centre = own
            .iter()
            .map(|&i| (tris[i].v[0] + tris[i].v[1] + tris[i].v[2]) / 3.0)
            .sum::<Vec3>()
            / own.len() as f32;
        let normal = own
            .iter()
            .map(|&i| (tris[i].v[1] - tris[i].v[0]).cross(tris[i].v[2] - tris[i].v[0]))
            .sum::<Vec3>()
            .normalize_or(Vec3::Y);
        for &i in &own {
            tris[i].v = tris[i].v.map(|p| f(p, centre, normal));
            tris[i].n = tris[i]
                .n
                .map(|n| n.map(|d| f(centre + d, centre, normal) - centre));
        }
    }
    tris
}

/// The variants of `scene`, the unscaled one first.
pub fn variants(scene: &Scene) -> Result<Vec<Variant>, BenchError> {
    let mut out = vec![
        Variant {
            name: "unscaled",
            scene: rebuild(scene, "unscaled", scene.triangle_inputs())?,
            expected: "1",
        },
        scaled(scene, 1e-4, "scale-1e-4")?,
        scaled(scene, 1e4, "scale-1e4")?,
    ];
    let tiny = emitters_moved(scene, |p, c, _| c + (p - c) * 0.01);
    let brighter = scene
        .materials
        .iter()
        .map(|m| Material {
            emission: m.emission * 1e4,
            ..m.clone()
        })
        .collect();
    let s = Scene::new("tiny-emitter", tiny, brighter, scene.camera, scene.settings)
        .map_err(|e| BenchError(format!("stress variant tiny-emitter: {e}")))?;
    out.push(Variant {
        name: "tiny-emitter",
        scene: s,
        expected: "1 off the light",
    });
    let grazing = emitters_moved(scene, |p, c, n| {
        let axis = n.any_orthonormal_vector();
        c + Quat::from_axis_angle(axis, 89f32.to_radians()) * (p - c)
    });
    out.push(Variant {
        name: "grazing-light",
        scene: rebuild(scene, "grazing-light", grazing)?,
        expected: "differs",
    });
    Ok(out)
}

/// One variant rendered with one crex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressRow {
    /// The scene argument.
    pub scene: String,
    /// The canonical crex.
    pub crex: String,
    /// The variant's name.
    pub variant: String,
    /// NaN values (pixels × channels).
    pub nan: usize,
    /// Infinite values.
    pub inf: usize,
    /// Pixels [`FIREFLY_RATIO`] times above their neighbourhood's median.
    pub fireflies: usize,
    /// Mean of the finite values.
    pub mean: f64,
    /// `mean` over the unscaled variant's.
    pub energy_ratio: f64,
    /// What the ratio should be (see [`Variant::expected`]).
    pub energy_expected: String,
    /// Wall-clock seconds of the render.
    pub seconds: f64,
}

/// What stress mode measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressResults {
    /// The command that ran.
    pub command: String,
    /// The machine it ran on.
    pub machine: String,
    /// Samples per pixel of every render.
    pub spp: u32,
    /// The firefly threshold.
    pub firefly_ratio: f64,
    /// Per scene and crex, every variant.
    pub rows: Vec<StressRow>,
}

/// Stress mode's samples per pixel: the largest sample-count level (a budget counts as 1).
pub fn stress_spp(spec: &BenchSpec) -> u32 {
    spec.levels
        .iter()
        .map(|l| match l {
            super::Level::Spp(n) => *n,
            super::Level::Seconds(_) => 1,
        })
        .max()
        .unwrap_or(16)
}

/// Renders every variant of every scene with every crex of `spec`, without importance.
pub fn run(spec: &BenchSpec, progress: &mut dyn FnMut(Event)) -> Result<StressResults, BenchError> {
    let configs = configs(spec);
    let spp = stress_spp(spec);
    let mut all = Vec::new();
    for name in &spec.scenes {
        let (scene, _) = load_scene(name)?;
        all.push((name.clone(), variants(&scene)?));
    }
    if spec.importance.is_some() {
        progress(Event::Warning(
            "--stress renders without importance: every pixel has importance 1".into(),
        ));
    }
    super::create_out(spec)?;
    let options = render_options(spec);
    let total: usize = all.iter().map(|(_, v)| v.len() * configs.len()).sum();
    progress(Event::Start {
        renders: total as u64,
    });
    let mut rows = Vec::new();
    for (scene_name, variants) in &all {
        for config in &configs {
            let mut base_mean = None;
            for v in variants {
                progress(Event::Working(format!(
                    "{scene_name} {} {}",
                    v.name, config.label
                )));
                let plan = ScenePlan::bind(&v.scene, &config.checked);
                let budget = SampleBudget::Uniform(spp);
                let out = render(&v.scene, &plan, None, &budget, 0..spp, &options)
                    .map_err(|e| BenchError(format!("render: {e}")))?;
                progress(Event::Rendered);
                let (nan, inf) = non_finite(&out.image);
                let mean = finite_mean(&out.image);
                let base = *base_mean.get_or_insert(mean);
                rows.push(StressRow {
                    scene: scene_name.clone(),
                    crex: config.label.clone(),
                    variant: v.name.into(),
                    nan,
                    inf,
                    fireflies: fireflies(&out.image),
                    mean,
                    energy_ratio: mean / base,
                    energy_expected: v.expected.into(),
                    seconds: out.seconds,
                });
            }
        }
    }
    Ok(StressResults {
        command: spec.command.clone(),
        machine: super::machine(),
        spp,
        firefly_ratio: FIREFLY_RATIO,
        rows,
    })
}

impl StressResults {
    /// `stress.csv`.
    pub fn csv(&self) -> String {
        let mut csv = String::from(
            "scene,crex,variant,spp,nan,inf,fireflies,mean,energy_ratio,energy_expected,seconds\n",
        );
        for r in &self.rows {
            let crex = if r.crex.contains([',', '"']) {
                format!("\"{}\"", r.crex.replace('"', "\"\""))
            } else {
                r.crex.clone()
            };
            csv.push_str(&format!(
                "{},{crex},{},{},{},{},{},{:.6e},{:.6},{},{:.4}\n",
                r.scene,
                r.variant,
                self.spp,
                r.nan,
                r.inf,
                r.fireflies,
                r.mean,
                r.energy_ratio,
                r.energy_expected,
                r.seconds
            ));
        }
        csv
    }

    /// `stress.json`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the stress results serialise") + "\n"
    }

    /// Writes `out/stress.csv` and `out/stress.json`, both or neither; returns the CSV's
    /// path.
    pub fn write(&self, out: &Path) -> Result<PathBuf, BenchError> {
        let mut files = crate::output::Outputs::new();
        let csv = out.join("stress.csv");
        stage_text(&mut files, &csv, &self.csv())?;
        stage_text(&mut files, &out.join("stress.json"), &self.to_json())?;
        super::commit(files)?;
        Ok(csv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    #[test]
    fn a_scaled_scene_scales_its_geometry_and_camera_and_keeps_its_view() {
        let scene = builtin::load("cbox").unwrap();
        let v = scaled(&scene, 1e3, "big").unwrap();
        assert_eq!((v.name, v.expected), ("big", "1"));
        let (a, b) = (scene.triangle_inputs(), v.scene.triangle_inputs());
        assert_eq!(a.len(), b.len());
        for (t, u) in a.iter().zip(&b) {
            for k in 0..3 {
                assert!((t.v[k] * 1e3 - u.v[k]).length() <= 1e-3 * (1.0 + u.v[k].length()));
            }
        }
        assert!((v.scene.camera.origin - scene.camera.origin * 1e3).length() < 1e-2);
        let d = |c: &crate::scene::Camera| c.direction(3.5, 200.0);
        assert!((d(&v.scene.camera) - d(&scene.camera)).length() < 1e-5);
        let names: Vec<&str> = variants(&scene).unwrap().iter().map(|v| v.name).collect();
        assert_eq!(
            names,
            [
                "unscaled",
                "scale-1e-4",
                "scale-1e4",
                "tiny-emitter",
                "grazing-light"
            ]
        );
    }
}
