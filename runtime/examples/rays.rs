//! Ray throughput on one thread: closest-hit Mrays/s for camera, bounce and random rays on
//! `cbox` and on a generated 1M-triangle displaced sphere, occlusion rays, and BVH build
//! times. The workloads are those of `crex_runtime::geometry::workload` (see there for what
//! each ray set is); `benches/rays.rs` measures the same with criterion.
//!
//! cargo run --release --example rays -- [filter] [reps] [sphere-n]
//!
//! `filter` keeps the lines whose name contains it (e.g. `cbox`, `sphere/camera`, `build`);
//! `reps` repeats each measurement and keeps the fastest (default 5; 1 under callgrind);
//! `sphere-n` is the grid of the displaced sphere, 20·n² triangles (default 224: 1 003 520).

use crex_runtime::builtin;
use crex_runtime::geometry::Bvh;
use crex_runtime::geometry::workload::{
    BenchRay, bounce_rays, bounds, camera_rays, displaced_sphere_scene, random_rays,
    shadow_segments, trace_closest, trace_occluded,
};
use crex_runtime::scene::Scene;
use glam::Vec3;
use std::time::Instant;

fn best_of<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("at least one repetition"))
}

/// A named scene, built only when one of its lines is wanted.
type SceneMaker = (&'static str, Box<dyn Fn() -> Scene>);

fn triangles(scene: &Scene) -> Vec<[Vec3; 3]> {
    (0..scene.triangle_count())
        .map(|i| scene.triangle(i))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let filter = args.first().cloned().unwrap_or_default();
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let n: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(224);
    let want = |name: &str| name.contains(filter.as_str());

    // Sets are built only when some line of that scene is wanted.
    let scenes: [SceneMaker; 2] = [
        (
            "cbox",
            Box::new(|| builtin::load("cbox").expect("cbox loads")),
        ),
        ("sphere", Box::new(move || displaced_sphere_scene(n))),
    ];
    println!(
        "{:<24} {:>10} {:>10} {:>9} {:>8}",
        "set", "rays", "seconds", "Mrays/s", "hit %"
    );
    for (scene_name, make) in &scenes {
        let sets = ["camera", "bounce", "random", "shadow"];
        let any = sets.iter().any(|s| want(&format!("{scene_name}/{s}")))
            || want(&format!("{scene_name}/build"));
        if !any {
            continue;
        }
        let t = Instant::now();
        let scene = make();
        let made = t.elapsed().as_secs_f64();
        let tris = triangles(&scene);
        if want(&format!("{scene_name}/build")) {
            let (s, bvh) = best_of(reps.min(3), || Bvh::build(&tris));
            drop(bvh);
            println!(
                "{:<24} {:>10} {:>10.4} {:>9} {:>8}   ({} triangles; scene made in {made:.2} s)",
                format!("{scene_name}/build"),
                "",
                s,
                "",
                "",
                tris.len()
            );
        }
        let (lo, hi) = bounds(&tris);
        for set in sets {
            let name = format!("{scene_name}/{set}");
            if !want(&name) {
                continue;
            }
            let rays: Vec<BenchRay> = match set {
                "camera" => camera_rays(&scene.camera),
                // Occlusion up to 0.9 of the camera rays' hit distance: never occluded.
                "shadow" => shadow_segments(scene.bvh(), &camera_rays(&scene.camera)),
                "bounce" => bounce_rays(&scene, 1, 1),
                _ => random_rays(lo, hi, 1 << 18, 1),
            };
            let (s, hits) = if set == "shadow" {
                best_of(reps, || trace_occluded(scene.bvh(), &rays))
            } else {
                let (s, (h, _)) = best_of(reps, || trace_closest(scene.bvh(), &rays));
                (s, h)
            };
            let hits = (hits, rays.len());
            let count = hits.1 as f64;
            println!(
                "{name:<24} {:>10} {:>10.4} {:>9.2} {:>8.2}",
                hits.1,
                s,
                count / s / 1e6,
                100.0 * hits.0 as f64 / count
            );
        }
    }
}
