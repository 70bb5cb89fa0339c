//! Ray-tracing benchmark workloads, shared by `benches/rays.rs`, `examples/rays.rs` and any
//! front end that reports ray throughput: a generated displaced-sphere mesh of any size and
//! the three ray sets every figure is quoted for.
//!
//! * **camera**: one primary ray through each pixel centre (coherent).
//! * **bounce**: every continuation ray of a real path-traced frame (all generations, all
//!   lobes) at 1 spp: origins on the surfaces, directions from the BSDFs — the rays a path
//!   tracer actually traces after the camera ray.
//! * **random**: origins uniform in the scene's bounding box, directions uniform on the unit
//!   sphere (the incoherent-ray benchmark of Embree's `verify`).

use glam::Vec3;

use crate::component::{Component, PathString};
use crate::film::Film;
use crate::geometry::{Bvh, Hit};
use crate::sampling::{Dim, RayKey, Sampler};
use crate::scene::{Camera, FovAxis, Material, Scene, Settings, TriangleInput};
use crate::shading::Bsdf;
use crate::wavefront::{Queues, Tracer};

/// A ray of a benchmark set: origin and unit direction, traced over 0 < t < tmax.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchRay {
    /// Origin.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// End of the segment (infinity for closest-hit sets).
    pub tmax: f32,
}

/// Radial displacement of the unit sphere in direction `d`: a few octaves of products of
/// sines, deterministic and smooth, ±0.2 at most.
fn displacement(d: Vec3) -> f32 {
    let mut r = 0.0;
    let mut f = 3.0;
    let mut a = 0.1;
    for k in 0..4 {
        let o = k as f32 * 1.7;
        r += a
            * (f * d.x + o).sin()
            * (f * 1.13 * d.y + 2.0 * o).sin()
            * (f * 0.87 * d.z + 0.5).sin();
        f *= 2.3;
        a *= 0.5;
    }
    r
}

/// A closed, watertight displaced unit sphere of `20·n²` triangles: each icosahedron face is
/// cut into an n×n triangular grid whose points are projected on the sphere and displaced
/// radially. A point shared by two faces is computed from the same vertices in the same order
/// (sorted by vertex index), so shared edges are bit-identical. `n = 224` gives 1 003 520
/// triangles in a fraction of a second.
pub fn displaced_sphere(n: u32) -> Vec<[Vec3; 3]> {
    let n = n.max(1) as usize;
    let (ico, faces) = crate::scene::shapes::icosahedron();
    let mut out = Vec::with_capacity(20 * n * n);
    let mut grid = Vec::with_capacity((n + 1) * (n + 2) / 2);
    for face in faces {
        grid.clear();
        for i in 0..=n {
            for j in 0..=n - i {
                // Weights of the face's vertices a, b, c: (n − i − j, i, j), summed in vertex-index
                // order so the neighbouring face computes its shared points identically.
                let mut terms = [(face[0], n - i - j), (face[1], i), (face[2], j)];
                terms.sort_unstable_by_key(|t| t.0);
                let p = terms
                    .iter()
                    .fold(Vec3::ZERO, |acc, &(v, w)| acc + w as f32 * ico[v])
                    / n as f32;
                let d = p.normalize();
                grid.push(d * (1.0 + displacement(d)));
            }
        }
        // Grid point (i, j), i + j <= n: rows of decreasing length n + 1 − i.
        let at = |i: usize, j: usize| grid[row_start(n, i) + j];
        for i in 0..n {
            for j in 0..n - i {
                out.push([at(i, j), at(i + 1, j), at(i, j + 1)]);
                if i + j + 2 <= n {
                    out.push([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
                }
            }
        }
    }
    out
}

/// Offset of row `i` in a triangular grid whose rows have n + 1, n, …, 1 points.
fn row_start(n: usize, i: usize) -> usize {
    i * (n + 1) - i * i.saturating_sub(1) / 2
}

/// The displaced sphere as a diffuse scene seen by a 256×256 camera at distance 3.5 (the
/// sphere fills most of the frame), for path-traced ray sets.
pub fn displaced_sphere_scene(n: u32) -> Scene {
    let input = displaced_sphere(n)
        .into_iter()
        .map(|v| TriangleInput {
            v,
            n: None,
            material: 0,
        })
        .collect();
    let material = Material {
        name: "diffuse".into(),
        bsdf: Bsdf::Diffuse {
            albedo: Vec3::splat(0.8),
        },
        emission: Vec3::ZERO,
    };
    let camera = Camera::look_at(
        Vec3::new(0.0, 0.0, 3.5),
        Vec3::ZERO,
        Vec3::Y,
        40.0,
        FovAxis::Smaller,
        256,
        256,
    );
    Scene::new(
        "displaced-sphere",
        input,
        vec![material],
        camera,
        Settings::default(),
    )
    .expect("the displaced sphere is a valid scene")
}

/// One ray through the centre of every pixel of `camera`, row by row.
pub fn camera_rays(camera: &Camera) -> Vec<BenchRay> {
    let mut out = Vec::with_capacity((camera.width * camera.height) as usize);
    for y in 0..camera.height {
        for x in 0..camera.width {
            out.push(BenchRay {
                origin: camera.origin,
                dir: camera.direction(x as f32 + 0.5, y as f32 + 0.5),
                tmax: f32::INFINITY,
            });
        }
    }
    out
}

/// Every continuation ray (depth ≥ 2) of a path-traced frame of `scene` at `spp` samples.
pub fn bounce_rays(scene: &Scene, spp: u32, seed: u64) -> Vec<BenchRay> {
    // The independent sampler, so that the benchmark's ray set does not depend on the
    // sampler renders default to and figures stay comparable.
    let tracer = Tracer::new(scene, seed).with_sampler(Sampler::Independent);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut camera = Vec::new();
    tracer.camera_rays((0, 0, w, h), 0..spp, &mut camera);
    let mut film = Film::new(w, 0, 0, w, h);
    let mut pending = Queues::default();
    tracer.trace(&camera, &mut film, &mut pending);
    let mut out = Vec::new();
    while !pending.is_empty() {
        let mut next = Queues::default();
        for c in Component::ALL {
            let batch = pending.take(c);
            out.extend(batch.iter().map(|r| BenchRay {
                origin: r.origin,
                dir: r.dir,
                tmax: f32::INFINITY,
            }));
            tracer.trace(&batch, &mut film, &mut next);
        }
        pending = next;
    }
    out
}

/// `count` rays with origins uniform in the box [lo, hi] and directions uniform on the sphere.
pub fn random_rays(lo: Vec3, hi: Vec3, count: usize, seed: u64) -> Vec<BenchRay> {
    (0..count)
        .map(|i| {
            let k = RayKey::independent(seed, i as u32, 0, PathString::EMPTY);
            let u = |d| k.uniform(d);
            let origin = lo + (hi - lo) * Vec3::new(u(Dim::PixelX), u(Dim::PixelY), u(Dim::Lobe));
            let z = 1.0 - 2.0 * u(Dim::DirU);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = std::f32::consts::TAU * u(Dim::DirV);
            BenchRay {
                origin,
                dir: Vec3::new(r * phi.cos(), r * phi.sin(), z),
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

/// The bounding box of a triangle list.
pub fn bounds(triangles: &[[Vec3; 3]]) -> (Vec3, Vec3) {
    triangles.iter().flatten().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &v| (lo.min(v), hi.max(v)),
    )
}

/// Unoccluded segments for the any-hit path: each ray of `rays` that hits, cut at 0.9 of its
/// closest hit, so occlusion queries must traverse everything in front of the hit and find
/// nothing (the common, expensive case of shadow rays).
pub fn shadow_segments(bvh: &Bvh, rays: &[BenchRay]) -> Vec<BenchRay> {
    rays.iter()
        .filter_map(|r| {
            bvh.intersect(r.origin, r.dir, r.tmax).map(|h| BenchRay {
                tmax: 0.9 * h.t,
                ..*r
            })
        })
        .collect()
}

/// How many rays hit, and a checksum of their distances, so that the work cannot be optimised
/// away.
#[derive(Default)]
struct Tally {
    hits: u64,
    sum: f64,
}

impl Tally {
    #[inline(always)]
    fn add(&mut self, hit: Option<Hit>) {
        if let Some(h) = hit {
            self.hits += 1;
            self.sum += f64::from(h.t);
        }
    }
}

/// Closest hits of every ray; returns how many hit (and a checksum of their distances).
#[inline(never)]
pub fn trace_closest(bvh: &Bvh, rays: &[BenchRay]) -> (u64, f64) {
    let mut tally = Tally::default();
    let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
    bvh.intersect_stream(rays.len(), ray, |_, h| tally.add(h));
    (tally.hits, tally.sum)
}

/// [`trace_closest`] for coherent sets (camera rays), traced as beams
/// ([`Bvh::intersect_coherent`]).
#[inline(never)]
pub fn trace_coherent(bvh: &Bvh, rays: &[BenchRay]) -> (u64, f64) {
    let mut tally = Tally::default();
    let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
    bvh.intersect_coherent(rays.len(), ray, |_, h| tally.add(h));
    (tally.hits, tally.sum)
}

/// Occlusion of every ray's segment; returns how many are occluded.
#[inline(never)]
pub fn trace_occluded(bvh: &Bvh, rays: &[BenchRay]) -> u64 {
    let mut blocked = 0;
    bvh.occluded_stream(
        rays.len(),
        |i| (rays[i].origin, rays[i].dir, rays[i].tmax),
        |_, b| blocked += u64::from(b),
    );
    blocked
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displaced_sphere_is_closed_and_outward() {
        let tris = displaced_sphere(6);
        assert_eq!(tris.len(), 20 * 36);
        // Every directed edge appears once and its reverse once: closed and consistently wound.
        let key = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut edges = std::collections::HashMap::new();
        for t in &tris {
            for k in 0..3 {
                *edges.entry((key(t[k]), key(t[(k + 1) % 3]))).or_insert(0) += 1;
            }
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(n.dot(t[0] + t[1] + t[2]) > 0.0, "inward triangle");
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1), "open edge");
        }
    }
}
