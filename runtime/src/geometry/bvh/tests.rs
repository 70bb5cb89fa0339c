//! Tests of the whole hierarchy: every traversal against the scalar triangle test on every
//! triangle, and against each other.

use glam::Vec3;
use obvhs::BvhBuildParams;

use super::super::triangle::{RayPrecomp, intersect_triangle};
use super::beam::BEAM;
use super::stream::STREAM;
use super::{Bvh, Hit};
use crate::bench::workload::{BenchRay, displaced_sphere, random_rays};
use crate::scene::shapes::cuboid;

/// The triangles of axis-aligned cubes, each `(min, max, inward)` on all three axes.
fn cubes(list: &[(f32, f32, bool)]) -> Vec<[Vec3; 3]> {
    let cube = |(k, &(lo, hi, inward)): (usize, &(f32, f32, bool))| {
        cuboid(Vec3::splat(lo), Vec3::splat(hi), inward, k as u32)
    };
    list.iter()
        .enumerate()
        .flat_map(cube)
        .map(|t| t.v)
        .collect()
}

/// Closest hit by testing every triangle with the scalar watertight test: the least
/// (distance, triangle index) of the hits before the segment's end.
fn brute(tris: &[[Vec3; 3]], r: &BenchRay) -> Option<(f32, u32)> {
    let pre = RayPrecomp::new(r.origin, r.dir);
    tris.iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let (t, _, _) = intersect_triangle(&pre, t[0], t[1], t[2], r.tmax)?;
            (t < r.tmax).then_some((t, i as u32))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
}

#[test]
fn closest_and_any_hit_match_brute_force() {
    let tris = displaced_sphere(5);
    // Both presets: small scenes get pre-split triangles (one triangle in several
    // leaves), large ones not.
    for preset in [BvhBuildParams::slow_build(), BvhBuildParams::medium_build()] {
        check_against_brute_force(&tris, &Bvh::build_with(&tris, preset));
    }
    // A room of large and small triangles, where pre-splitting does split.
    let room: Vec<[Vec3; 3]> = cubes(&[(-4.0, 4.0, true), (-0.5, 0.1, false)])
        .into_iter()
        .chain(
            displaced_sphere(2)
                .into_iter()
                .map(|t| t.map(|v| v * 0.3 + 1.5)),
        )
        .collect();
    check_against_brute_force(&room, &Bvh::build(&room));
}

fn check_against_brute_force(tris: &[[Vec3; 3]], bvh: &Bvh) {
    let mut rays = random_rays(Vec3::splat(-1.3), Vec3::splat(1.3), 3000, 5);
    // Axis-parallel rays from points on box planes (0·∞ in the slab test).
    for &(o, d) in &[
        (Vec3::new(0.0, 0.0, 3.0), Vec3::NEG_Z),
        (Vec3::new(0.0, 3.0, 0.0), Vec3::NEG_Y),
        (Vec3::new(-3.0, 0.0, 0.0), Vec3::X),
        (tris[7][0] + Vec3::Z * 3.0, Vec3::NEG_Z),
        (tris[9][1] - Vec3::X * 3.0, Vec3::X),
    ] {
        rays.push(BenchRay {
            origin: o,
            dir: d,
            tmax: f32::INFINITY,
        });
    }
    for r in &rays {
        let want = brute(tris, r);
        let got = bvh.intersect(r.origin, r.dir, r.tmax);
        // The same distance and triangle: ties (rays through a vertex hit every triangle
        // around it at the same t) go to the least index whatever the traversal order.
        assert_eq!(got.map(|h| (h.t, h.triangle)), want, "ray {r:?}");
        if let Some(h) = got {
            let t = tris[h.triangle as usize];
            let pre = RayPrecomp::new(r.origin, r.dir);
            let again = intersect_triangle(&pre, t[0], t[1], t[2], r.tmax);
            assert_eq!(again, Some((h.t, h.b1, h.b2)), "ray {r:?}");
        }
        assert_eq!(bvh.occluded(r.origin, r.dir, r.tmax), want.is_some());
        if let Some((t, _)) = want {
            // Just short of the hit: nothing in the way (the hit is the closest).
            assert!(!bvh.occluded(r.origin, r.dir, t * 0.999_99));
        }
    }
    check_streams(bvh, &rays);
    check_coherent(bvh, &rays);
}

#[test]
fn a_stream_callback_may_trace_rays() {
    // The callback runs while the stream holds the thread's stacks: tracing from it (one
    // ray, or a nested stream) must work and give the same answers.
    let tris = displaced_sphere(8);
    let mut bvh = Bvh::build(&tris);
    let rays = random_rays(Vec3::splat(-1.3), Vec3::splat(1.3), 200, 3);
    let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
    for interleave in [false, true] {
        bvh.set_interleave(interleave);
        let mut same = 0;
        bvh.intersect_stream(rays.len(), ray, |i, h| {
            let (o, d, t) = ray(i);
            let mut nested = None;
            bvh.intersect_stream(1, |_| (o, d, t), |_, n| nested = Some(n));
            assert_eq!(nested, Some(h));
            assert_eq!(bvh.intersect(o, d, t), h);
            assert_eq!(bvh.occluded(o, d, t), h.is_some());
            same += 1;
        });
        assert_eq!(same, rays.len());
    }
}

/// The stream traversals, interleaved or not, give every ray exactly its single-ray
/// result, once.
fn check_streams(bvh: &Bvh, rays: &[BenchRay]) {
    let want: Vec<Option<Hit>> = rays
        .iter()
        .map(|r| bvh.intersect(r.origin, r.dir, r.tmax))
        .collect();
    let blocked: Vec<bool> = rays
        .iter()
        .map(|r| bvh.occluded(r.origin, r.dir, r.tmax))
        .collect();
    let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
    // Counts below, at and above the number of rays in flight, so that lanes start empty,
    // fill exactly and refill.
    for count in [0, 1, STREAM - 1, STREAM, STREAM + 1, rays.len()] {
        for interleave in [false, true] {
            let bvh = Bvh {
                nodes: bvh.nodes.clone(),
                packets: bvh.packets.clone(),
                interleave,
            };
            let mut got = vec![None; count];
            let mut seen = vec![0u32; count];
            bvh.intersect_stream(count, ray, |i, h| {
                got[i] = h;
                seen[i] += 1;
            });
            assert!(seen.iter().all(|&n| n == 1), "interleave {interleave}");
            assert_eq!(got, want[..count], "interleave {interleave}, {count} rays");
            let mut got = vec![None; count];
            bvh.occluded_stream(count, ray, |i, b| got[i] = Some(b));
            let got: Vec<bool> = got.into_iter().map(|b| b.expect("every ray")).collect();
            assert_eq!(
                got,
                blocked[..count],
                "interleave {interleave}, {count} rays"
            );
        }
    }
}

/// `intersect_coherent` gives every ray exactly its single-ray result, once, in order.
fn check_coherent(bvh: &Bvh, rays: &[BenchRay]) {
    let ray = |i: usize| (rays[i].origin, rays[i].dir, rays[i].tmax);
    // Counts around one beam and several: the last run is short, full or one ray.
    let counts = [0, 1, BEAM - 1, BEAM, BEAM + 1, 3 * BEAM + 3, rays.len()];
    for count in counts.map(|c| c.min(rays.len())) {
        let mut got = Vec::with_capacity(count);
        bvh.intersect_coherent(count, ray, |i, h| {
            assert_eq!(i, got.len(), "out of order");
            got.push(h);
        });
        assert_eq!(got.len(), count);
        for (i, (g, r)) in got.iter().zip(rays).enumerate() {
            assert_eq!(*g, bvh.intersect(r.origin, r.dir, r.tmax), "ray {i}: {r:?}");
        }
    }
}

/// Rays of a pinhole camera at `eye` looking at `at`: a `side`² grid of pixel centres
/// row by row, or `side`² jittered samples per pixel of a coarser grid.
fn camera(eye: Vec3, at: Vec3, side: u32, samples: u32) -> Vec<BenchRay> {
    let forward = (at - eye).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let up = right.cross(forward);
    let mut rays = Vec::new();
    let mut k = 0u32;
    for y in 0..side {
        for x in 0..side {
            for s in 0..samples {
                k = k.wrapping_mul(747_796_405).wrapping_add(2_891_336_453 + s);
                let jitter = (k >> 8) as f32 / 16_777_216.0 - 0.5;
                let px = (x as f32 + 0.5 + jitter * 0.9) / side as f32 * 2.0 - 1.0;
                let py = (y as f32 + 0.5 - jitter * 0.7) / side as f32 * 2.0 - 1.0;
                rays.push(BenchRay {
                    origin: eye,
                    dir: (forward + 0.6 * (px * right + py * up)).normalize(),
                    tmax: f32::INFINITY,
                });
            }
        }
    }
    rays
}

#[test]
fn coherent_beams_give_the_single_ray_results() {
    let sphere = displaced_sphere(8);
    let room: Vec<[Vec3; 3]> = cubes(&[(-4.0, 4.0, true), (-0.5, 0.1, false)])
        .into_iter()
        .chain(sphere.iter().map(|t| t.map(|v| v * 0.3 + 1.5)))
        .collect();
    for tris in [&sphere, &room] {
        let bvh = Bvh::build(tris);
        // Views whose image centre is on an axis (direction signs change inside beams),
        // off every axis, from inside the room and from outside the sphere; pixel
        // centres, and several jittered samples per pixel.
        for (eye, at) in [
            (Vec3::new(0.0, 0.0, 3.5), Vec3::ZERO),
            (Vec3::new(2.1, 1.3, 2.9), Vec3::new(0.1, -0.2, 0.0)),
            (Vec3::new(-3.0, 2.5, -3.5), Vec3::new(1.0, -1.0, 1.0)),
        ] {
            check_coherent(&bvh, &camera(eye, at, 24, 1));
            check_coherent(&bvh, &camera(eye, at, 6, 9));
        }
        // Finite segments, some ending before the hit.
        let mut rays = camera(Vec3::new(2.1, 1.3, 2.9), Vec3::ZERO, 16, 1);
        for (i, r) in rays.iter_mut().enumerate() {
            r.tmax = 2.0 + (i % 7) as f32 * 0.5;
        }
        check_coherent(&bvh, &rays);
    }
}

#[test]
fn beams_of_nearly_axis_parallel_rays_give_the_single_ray_results() {
    // Direction components of 0, a subnormal and the least normal, from origins off
    // and on the axes: the inverse is then infinite or near f32::MAX, and the origin
    // times it overflows; the beam must still find what each ray alone does.
    let room = cubes(&[(-4.0, 4.0, true), (-0.5, 0.7, false)]);
    let bvh = Bvh::build(&room);
    for tiny in [0.0, 5e-39, f32::MIN_POSITIVE, 1e-30] {
        for origin in [Vec3::new(3.0, 0.3, 0.2), Vec3::new(0.0, -3.5, 0.0)] {
            let rays: Vec<BenchRay> = (0..3 * BEAM)
                .map(|k| {
                    let s = k as f32 / BEAM as f32 - 1.5;
                    BenchRay {
                        origin,
                        dir: Vec3::new(tiny, 0.4 + 0.1 * s, 0.9 - 0.05 * s),
                        tmax: f32::INFINITY,
                    }
                })
                .collect();
            for r in &rays {
                assert!(bvh.intersect(r.origin, r.dir, r.tmax).is_some(), "{r:?}");
            }
            check_coherent(&bvh, &rays);
        }
    }
}

#[test]
fn ties_go_to_the_least_triangle_index_in_every_traversal() {
    // A flat grid of unit squares, two triangles each, listed in a shuffled order; rays
    // straight down through its vertices and edge midpoints hit two to six triangles at
    // exactly the same distance.
    let n = 12;
    let mut tris = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let p = |dx: i32, dy: i32| Vec3::new((x + dx) as f32, (y + dy) as f32, 0.0);
            tris.push([p(0, 0), p(1, 0), p(1, 1)]);
            tris.push([p(0, 0), p(1, 1), p(0, 1)]);
        }
    }
    let len = tris.len();
    for i in 0..len {
        tris.swap(i, (i * 7919 + 13) % len);
    }
    let bvh = Bvh::build(&tris);
    let mut rays = Vec::new();
    for y in 1..2 * n {
        for x in 1..2 * n {
            rays.push(BenchRay {
                origin: Vec3::new(x as f32 * 0.5, y as f32 * 0.5, 3.0),
                dir: Vec3::NEG_Z,
                tmax: f32::INFINITY,
            });
        }
    }
    let mut ties = 0;
    for r in &rays {
        let want = brute(&tris, r).expect("the grid is hit");
        let pre = RayPrecomp::new(r.origin, r.dir);
        ties += usize::from(
            tris.iter()
                .filter(|t| intersect_triangle(&pre, t[0], t[1], t[2], r.tmax).is_some())
                .count()
                > 1,
        );
        let got = bvh.intersect(r.origin, r.dir, r.tmax).expect("hit");
        assert_eq!((got.t, got.triangle), want, "ray {r:?}");
    }
    assert!(ties > rays.len() / 2, "only {ties} ties");
    check_coherent(&bvh, &rays);
    check_streams(&bvh, &rays);
}

#[test]
fn hit_beside_a_flat_box_at_a_concave_edge_is_found() {
    // The ray of `tests/stress.rs` 8 ulps from a box's floor–wall edge: the triangle test
    // puts its hit on the wall, just outside the wall's flat box (see the module doc).
    let unit = cubes(&[(-1.0, 1.0, true), (-4.0, 4.0, true)]);
    // Also 1e4 times larger and away from the world origin.
    for (scale, shift) in [(1.0, Vec3::ZERO), (1e4, Vec3::new(3e4, 0.0, 0.0))] {
        let tris: Vec<[Vec3; 3]> = unit.iter().map(|t| t.map(|v| v * scale + shift)).collect();
        let r = BenchRay {
            origin: Vec3::new(0.999_999, -0.999_999, 0.95) * scale + shift,
            dir: Vec3::new(0.369_826_35, -0.369_842_32, -0.852_317_45),
            tmax: f32::INFINITY,
        };
        let bvh = Bvh::build(&tris);
        let want = brute(&tris, &r).unwrap();
        assert!(want.0 < 1e-5 * scale, "{want:?}");
        let got = bvh.intersect(r.origin, r.dir, r.tmax).map(|h| h.t);
        assert_eq!(got, Some(want.0), "scale {scale}");
        assert!(bvh.occluded(r.origin, r.dir, 1e-5 * scale));
    }
}

#[test]
fn empty_and_single_triangle_scenes() {
    let empty = Bvh::build(&[]);
    assert!(
        empty
            .intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY)
            .is_none()
    );
    assert!(!empty.occluded(Vec3::ZERO, Vec3::Z, 1.0));
    let one = Bvh::build(&[[
        Vec3::new(-1.0, -1.0, 1.0),
        Vec3::new(1.0, -1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ]]);
    let h = one.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).unwrap();
    assert_eq!((h.t, h.triangle), (1.0, 0));
    assert!(one.occluded(Vec3::ZERO, Vec3::Z, 2.0));
    assert!(!one.occluded(Vec3::ZERO, Vec3::Z, 0.5));
}

/// Every node's and packet's bits, to compare two builds exactly.
fn layout(bvh: &Bvh) -> (Vec<u32>, Vec<u32>) {
    let nodes = bvh
        .nodes
        .iter()
        .flat_map(|n| {
            n.bounds
                .iter()
                .flatten()
                .flatten()
                .map(|x| x.to_bits())
                .chain(n.child)
                .collect::<Vec<_>>()
        })
        .collect();
    let packets = bvh
        .packets
        .iter()
        .flat_map(|p| {
            p.v.iter()
                .flatten()
                .flat_map(|v| v.to_array().map(f32::to_bits))
                .chain(p.id)
                .collect::<Vec<_>>()
        })
        .collect();
    (nodes, packets)
}

#[test]
fn build_is_the_same_on_any_number_of_threads() {
    // cbox-spheres (41k triangles, the slow preset: PLOC's parallel search and the parallel
    // reinsertion both run) and a displaced sphere under the medium preset.
    let scene = crate::scene::builtin::load("cbox-spheres").expect("built-in");
    let spheres: Vec<[Vec3; 3]> = (0..scene.triangle_count())
        .map(|i| scene.triangle(i))
        .collect();
    let sphere = displaced_sphere(48);
    let cases: [(&[[Vec3; 3]], BvhBuildParams); 2] = [
        (&spheres, BvhBuildParams::slow_build()),
        (&sphere, BvhBuildParams::medium_build()),
    ];
    for (tris, preset) in cases {
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            layout(&pool.install(|| Bvh::build_with(tris, preset)))
        };
        let one = on(1);
        assert!(!one.0.is_empty() && !one.1.is_empty());
        for threads in [2, 3] {
            assert!(
                on(threads) == one,
                "{} triangles: the BVH built on {threads} threads differs from one thread's",
                tris.len()
            );
        }
    }
}
