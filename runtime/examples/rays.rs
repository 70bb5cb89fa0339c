//! Ray throughput on one thread: closest-hit Mrays/s for camera, bounce and random rays on
//! `cbox` and on a generated 1M-triangle displaced sphere, occlusion rays, whole path-traced
//! frames (`render`: rays of every kind per second, shading included), and BVH build times. The workloads are those of `crex_runtime::bench::workload` (see there for what
//! each ray set is); `benches/rays.rs` measures the same with criterion.
//!
//! cargo run --release --example rays -- [--dump DIR] [--single | --interleave] [--camera N]
//!     [--spp N] [filter] [reps] [sphere-n]
//!
//! `filter` keeps the lines whose name contains it (e.g. `cbox`, `sphere/camera`, `build`);
//! `reps` repeats each measurement and keeps the fastest (default 5; 1 under callgrind);
//! `sphere-n` is the grid of the displaced sphere, 20·n² triangles (default 224: 1 003 520).
//!
//! `camera-beam` is the camera set traced as the renderer traces camera rays, in beams of
//! eight consecutive rays ([`Bvh::intersect_coherent`]); the other sets go through
//! [`Bvh::intersect_stream`] / [`Bvh::occluded_stream`].
//!
//! `--single` (anywhere on the line) traces the ray sets one ray at a time, as
//! [`Bvh::intersect`] does, instead of as streams that interleave rays on a large mesh (see
//! [`Bvh::intersect_stream`]); both find the same hits. `--interleave` makes the streams
//! interleave rays whatever the mesh's size.
//!
//! `--spp N` (anywhere on the line) makes the `render` frames N samples per pixel (default
//! 1): a pixel's samples are traced together, so with more of them a beam's rays are more
//! alike.
//!
//! `--camera N` (anywhere on the line) makes the camera sets N×N rays of the scene's
//! camera instead of its own resolution (256×256 for both scenes): at a higher resolution
//! neighbouring rays are more alike, which packets and beams exploit.
//!
//! `--dump DIR` (anywhere on the line, or `--dump=DIR`) measures nothing: it writes the
//! triangles and ray sets that the lines selected by `filter` would use, so that another
//! engine (`bench/embree/`) can trace exactly the same rays. The positional arguments keep
//! their meaning (`reps` is unused). The files, all little-endian:
//!
//! * `DIR/SCENE.tris`: a u64 triangle count, then per triangle 9 f32: v0, v1, v2 (x, y, z
//!   each), in the order of the scene's triangle list (the order our BVH is built from).
//! * `DIR/SCENE.SET.rays` (SET one of camera, bounce, random, shadow): a u64 ray count, then
//!   per ray 7 f32: origin x, y, z, direction x, y, z (unit length), tmax. The rays are traced
//!   over 0 < t < tmax; tmax is +infinity for the closest-hit sets and the segment's end for
//!   `shadow`, which is traced for occlusion.
//!
//! Raw f32 bits are written, so the other engine reads the very values we trace (a text format
//! would round them).

use crex_runtime::bench::workload::{
    BenchRay, bounce_rays, bounds, camera_rays, displaced_sphere_scene, random_rays,
    shadow_segments, trace_closest, trace_coherent, trace_occluded,
};
use crex_runtime::film::Film;
use crex_runtime::geometry::Bvh;
use crex_runtime::scene::Scene;
use crex_runtime::{Sampler, Tracer, builtin};
use glam::Vec3;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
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

/// Writes `DIR/NAME`: a little-endian u64 record count then the records' f32 values (see the
/// module comment for the layouts).
fn dump_records<const K: usize>(path: &Path, records: impl ExactSizeIterator<Item = [f32; K]>) {
    let write = || -> std::io::Result<()> {
        let mut out = BufWriter::new(File::create(path)?);
        out.write_all(&(records.len() as u64).to_le_bytes())?;
        for r in records {
            for x in r {
                out.write_all(&x.to_le_bytes())?;
            }
        }
        out.flush()
    };
    if let Err(e) = write() {
        eprintln!("cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
}

fn dump_triangles(path: &Path, tris: &[[Vec3; 3]]) {
    dump_records(
        path,
        tris.iter().map(|t| {
            let [a, b, c] = t.map(|v| v.to_array());
            [a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]]
        }),
    );
}

fn dump_rays(path: &Path, rays: &[BenchRay]) {
    dump_records(
        path,
        rays.iter().map(|r| {
            let (o, d) = (r.origin, r.dir);
            [o.x, o.y, o.z, d.x, d.y, d.z, r.tmax]
        }),
    );
}

/// Removes `--NAME VALUE` / `--NAME=VALUE` from the arguments and returns the value, so that
/// the positional ones keep their places whether or not the flag is given.
fn take_value(args: &mut Vec<String>, name: &str) -> Option<String> {
    let (flag, prefix) = (format!("--{name}"), format!("--{name}="));
    let i = args
        .iter()
        .position(|a| *a == flag || a.starts_with(&prefix))?;
    let arg = args.remove(i);
    if let Some(value) = arg.strip_prefix(&prefix) {
        return Some(value.to_string());
    }
    if i >= args.len() {
        eprintln!("{flag} needs a value");
        std::process::exit(2);
    }
    Some(args.remove(i))
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let dump = take_value(&mut args, "dump").map(PathBuf::from);
    let camera_side: Option<u32> = take_value(&mut args, "camera").map(|n| match n.parse() {
        Ok(n) if (1..=8192).contains(&n) => n,
        _ => {
            eprintln!("--camera {n}: expected a side of 1 to 8192 rays");
            std::process::exit(2);
        }
    });
    let spp: u32 = take_value(&mut args, "spp").map_or(1, |n| match n.parse() {
        Ok(n) if (1..=1024).contains(&n) => n,
        _ => {
            eprintln!("--spp {n}: expected 1 to 1024 samples per pixel");
            std::process::exit(2);
        }
    });
    let mut flag = |name: &str| match args.iter().position(|a| a == name) {
        Some(i) => {
            args.remove(i);
            true
        }
        None => false,
    };
    let single = flag("--single");
    let interleave = flag("--interleave");
    if let Some(dir) = &dump {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("cannot create {}: {e}", dir.display());
            std::process::exit(1);
        }
    }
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
    if dump.is_none() {
        println!(
            "{:<24} {:>10} {:>10} {:>9} {:>8}",
            "set", "rays", "seconds", "Mrays/s", "hit %"
        );
    }
    for (scene_name, make) in &scenes {
        let sets = ["camera", "camera-beam", "bounce", "random", "shadow"];
        let any = sets.iter().any(|s| want(&format!("{scene_name}/{s}")))
            || want(&format!("{scene_name}/build"))
            || (dump.is_none() && want(&format!("{scene_name}/render")));
        if !any {
            continue;
        }
        let t = Instant::now();
        let mut scene = make();
        if single || interleave {
            scene = scene.with_interleave(interleave);
        }
        let made = t.elapsed().as_secs_f64();
        let tris = triangles(&scene);
        if let Some(dir) = &dump {
            let path = dir.join(format!("{scene_name}.tris"));
            dump_triangles(&path, &tris);
            println!("{} ({} triangles)", path.display(), tris.len());
        }
        if dump.is_none() && want(&format!("{scene_name}/build")) {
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
        if dump.is_none() && want(&format!("{scene_name}/render")) {
            // A whole path-traced frame, `--spp` samples per pixel, on this thread: every ray
            // the renderer traces (camera, continuation and shadow rays) with its shading.
            let tracer = Tracer::new(&scene, 1).with_sampler(Sampler::Independent);
            let (w, h) = (scene.camera.width, scene.camera.height);
            let mut camera = Vec::new();
            tracer.camera_rays((0, 0, w, h), 0..spp, &mut camera);
            let (s, stats) = best_of(reps, || {
                let mut film = Film::new(w, 0, 0, w, h);
                tracer.trace_all(&camera, &mut film)
            });
            println!(
                "{:<24} {:>10} {:>10.4} {:>9.2} {:>8}   (all rays: camera, continuation, shadow)",
                format!("{scene_name}/render"),
                stats.total(),
                s,
                stats.total() as f64 / s / 1e6,
                "",
            );
        }
        let (lo, hi) = bounds(&tris);
        for set in sets {
            let name = format!("{scene_name}/{set}");
            // The beam line traces the camera set again: nothing more to dump.
            if !want(&name) || (dump.is_some() && set == "camera-beam") {
                continue;
            }
            let rays: Vec<BenchRay> = match set {
                "camera" | "camera-beam" => match camera_side {
                    Some(n) => camera_rays(&scene.camera.with_size(n, n)),
                    None => camera_rays(&scene.camera),
                },
                // Occlusion up to 0.9 of the camera rays' hit distance: never occluded.
                "shadow" => shadow_segments(scene.bvh(), &camera_rays(&scene.camera)),
                "bounce" => bounce_rays(&scene, 1, 1),
                _ => random_rays(lo, hi, 1 << 18, 1),
            };
            if let Some(dir) = &dump {
                let path = dir.join(format!("{scene_name}.{set}.rays"));
                dump_rays(&path, &rays);
                println!("{} ({} rays)", path.display(), rays.len());
                continue;
            }
            let (s, hits) = if set == "shadow" {
                best_of(reps, || trace_occluded(scene.bvh(), &rays))
            } else if set == "camera-beam" {
                let (s, (h, _)) = best_of(reps, || trace_coherent(scene.bvh(), &rays));
                (s, h)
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
