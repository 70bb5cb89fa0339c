//! `crex bench --stress`: the scene in forms that are legal but hostile to floating point,
//! each rendered with every crex, reporting non-finite values, fireflies
//! ([`crex_runtime::reference::fireflies`]) and energy (mean radiance) against the unscaled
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

use super::{Args, Config, create_out, progress};
use crate::render::load_scene;
use crate::{EXIT_OK, Io, UsageError};
use crex_runtime::ScenePlan;
use crex_runtime::film::write_atomically;
use crex_runtime::metrics::non_finite;
use crex_runtime::reference::fireflies;
use crex_runtime::render::{SampleBudget, render};
use crex_runtime::scene::{Scene, TriangleInput};
use glam::{Quat, Vec3};
use serde_json::json;

/// A variant and what its energy should be against the unscaled scene's.
struct Variant {
    name: &'static str,
    scene: Scene,
    /// `1`; `1 off the light` (the directly seen emitter is a rare hit, so at low spp the
    /// image mean falls short by the emitter's own share); or `differs`.
    expected: &'static str,
}

fn rebuild(scene: &Scene, name: &str, triangles: Vec<TriangleInput>) -> Result<Scene, UsageError> {
    Scene::new(
        name,
        triangles,
        scene.materials.clone(),
        scene.camera,
        scene.settings,
    )
    .map_err(|e| UsageError(format!("stress variant {name}: {e}")))
}

fn scaled(scene: &Scene, s: f32, name: &'static str) -> Result<Variant, UsageError> {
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

fn variants(scene: &Scene) -> Result<Vec<Variant>, UsageError> {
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
        .map(|m| crex_runtime::scene::Material {
            emission: m.emission * 1e4,
            ..m.clone()
        })
        .collect();
    let s = Scene::new("tiny-emitter", tiny, brighter, scene.camera, scene.settings)
        .map_err(|e| UsageError(format!("stress variant tiny-emitter: {e}")))?;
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

pub fn run(
    args: &Args,
    configs: &[Config],
    size: Option<(u32, u32)>,
    spp: u32,
    io: &mut Io<'_>,
) -> Result<u8, UsageError> {
    let mut all = Vec::new();
    for name in &args.scene {
        let (scene, _) = load_scene(name)?;
        all.push((name.clone(), variants(&scene)?));
    }
    if args.importance.importance.is_some() {
        writeln!(
            io.stderr,
            "warning: --stress renders without importance: every pixel has importance 1"
        )?;
    }
    let options = create_out(args, size)?;
    let total: usize = all.iter().map(|(_, v)| v.len() * configs.len()).sum();
    let bar = progress(total as u64, args.quiet);
    let mut rows = Vec::new();
    for (scene_name, variants) in &all {
        for config in configs {
            let mut base_mean = None;
            for v in variants {
                bar.set_message(format!("{scene_name} {} {}", v.name, config.label));
                let plan = ScenePlan::bind(&v.scene, &config.checked);
                let budget = SampleBudget::Uniform(spp);
                let out = render(&v.scene, &plan, None, &budget, 0..spp, &options)
                    .map_err(|e| UsageError(format!("render: {e}")))?;
                bar.inc(1);
                let (nan, inf) = non_finite(&out.image);
                let finite_mean = {
                    let vals: Vec<f64> = out
                        .image
                        .pixels
                        .iter()
                        .flatten()
                        .map(|&x| f64::from(x))
                        .filter(|x| x.is_finite())
                        .collect();
                    vals.iter().sum::<f64>() / vals.len().max(1) as f64
                };
                let base = *base_mean.get_or_insert(finite_mean);
                rows.push((
                    scene_name.clone(),
                    config.label.clone(),
                    v.name,
                    nan,
                    inf,
                    fireflies(&out.image),
                    finite_mean,
                    finite_mean / base,
                    v.expected,
                    out.seconds,
                ));
            }
        }
    }
    bar.finish_and_clear();
    let mut csv = String::from(
        "scene,crex,variant,spp,nan,inf,fireflies,mean,energy_ratio,energy_expected,seconds\n",
    );
    let mut table = String::from(
        "variant         crex                 nan    inf  fireflies        mean  energy ratio  expected ratio\n",
    );
    for r in &rows {
        let crex_field = if r.1.contains([',', '"']) {
            format!("\"{}\"", r.1.replace('"', "\"\""))
        } else {
            r.1.clone()
        };
        csv.push_str(&format!(
            "{},{crex_field},{},{spp},{},{},{},{:.6e},{:.6},{},{:.4}\n",
            r.0, r.2, r.3, r.4, r.5, r.6, r.7, r.8, r.9
        ));
        table.push_str(&format!(
            "{:<15} {:<18} {:>5} {:>6} {:>10} {:>11.4e} {:>13.4}  {}\n",
            r.2, r.1, r.3, r.4, r.5, r.6, r.7, r.8
        ));
    }
    let json = json!({
        "command": super::report::command_line(args),
        "machine": super::report::machine(),
        "spp": spp,
        "firefly_ratio": crex_runtime::reference::FIREFLY_RATIO,
        "rows": rows.iter().map(|r| json!({
            "scene": r.0, "crex": r.1, "variant": r.2, "nan": r.3, "inf": r.4,
            "fireflies": r.5, "mean": r.6, "energy_ratio": r.7,
            "energy_expected": r.8, "seconds": r.9,
        })).collect::<Vec<_>>(),
    });
    let write = |name: &str, text: String| {
        write_atomically(&args.out.join(name), |tmp| {
            std::fs::write(tmp, text.as_bytes()).map_err(|e| e.to_string())
        })
        .map_err(|e| UsageError(format!("writing {e}")))
    };
    write("stress.csv", csv)?;
    write(
        "stress.json",
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
    )?;
    io.stdout.write_all(table.as_bytes())?;
    if !args.quiet {
        writeln!(io.stderr, "wrote {}", args.out.join("stress.csv").display())?;
    }
    Ok(EXIT_OK)
}
