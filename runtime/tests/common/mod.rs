//! Helpers shared by the integration tests.

#![allow(dead_code)]

use crex_runtime::sampling::Dim;
use crex_runtime::scene::Material;
use crex_runtime::shading::Bsdf;
use crex_runtime::{
    PathString, RenderOptions, Rendered, SampleBudget, Sampler, Scene, ScenePlan, render,
};
use glam::{Vec2, Vec3};
use std::path::PathBuf;

/// `spp` samples of the full path tracer `(DGSTRM)*`.
pub fn render_full(scene: &Scene, spp: u32, options: &RenderOptions) -> Rendered {
    render(
        scene,
        &ScenePlan::full(scene),
        None,
        &SampleBudget::Uniform(spp),
        0..spp,
        options,
    )
    .expect("the full crex renders the scene it is bound to")
}

/// The material of triangle `i`.
pub fn material_of(scene: &Scene, i: usize) -> &Material {
    &scene.materials[scene.triangle_inputs()[i].material as usize]
}

/// Deterministic uniform pair number `i` of stream `stream`.
pub fn u2(stream: u32, i: u32) -> Vec2 {
    let k = Sampler::Sobol.key(0xC0FFEE, stream, i, PathString::EMPTY);
    Vec2::new(k.uniform(Dim::DirU), k.uniform(Dim::DirV))
}

/// Deterministic uniform number `i` of stream `stream`.
pub fn u1(stream: u32, i: u32) -> f32 {
    Sampler::Sobol
        .key(0xC0FFEE, stream, i, PathString::EMPTY)
        .uniform(Dim::Lobe)
}

/// Upper critical value of the chi-square distribution with `dof` degrees of freedom at a
/// standard-normal quantile `z` (Wilson–Hilferty approximation, accurate to a few per cent
/// for dof ≥ 10).
pub fn chi2_critical(dof: usize, z: f64) -> f64 {
    let k = dof as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Renders `parts` independent sub-renders of `spp / parts` samples each: the same samples
/// with `parts` different seeds derived from `seed`. (Disjoint sample ranges of one seed would
/// not be independent: the default sampler stratifies a pixel's samples, so the ranges fill
/// each other's strata and their spread overstates the noise of their mean.)
pub fn sub_renders(scene: &Scene, spp: u32, parts: u32, seed: u64) -> Vec<crex_runtime::Image> {
    sub_renders_with(scene, spp, parts, seed, Sampler::default())
}

/// [`sub_renders`] with `sampler`.
pub fn sub_renders_with(
    scene: &Scene,
    spp: u32,
    parts: u32,
    seed: u64,
    sampler: Sampler,
) -> Vec<crex_runtime::Image> {
    let step = spp / parts;
    (0..parts)
        .map(|k| {
            let options = RenderOptions {
                seed: (seed << 16) | u64::from(k),
                sampler,
                ..RenderOptions::default()
            };
            render_full(scene, step, &options).image
        })
        .collect()
}

/// A grey (albedo 0.5), non-emitting diffuse material named `m`.
pub fn grey_diffuse() -> Material {
    Material {
        name: "m".into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(0.5),
        },
        emission: Vec3::ZERO,
    }
}

/// A scratch folder for one test, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("crex-runtime-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }

    /// Writes `text` to `name` in the folder and returns its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
