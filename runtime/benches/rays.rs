//! Ray throughput on one thread (criterion reports elements/s = rays/s): closest-hit rays of
//! three sets (camera, bounce, random; see `crex_runtime::bench::workload`) and unoccluded
//! shadow segments, on `cbox` and on a generated 1M-triangle displaced sphere, plus BVH build
//! times. `cargo bench -p crex-runtime --bench rays`; `examples/rays.rs` prints the same
//! figures as a table without criterion.

use crex_runtime::bench::workload::{
    BenchRay, bounce_rays, bounds, camera_rays, displaced_sphere_scene, random_rays,
    shadow_segments, trace_closest, trace_occluded,
};
use crex_runtime::builtin;
use crex_runtime::geometry::Bvh;
use crex_runtime::scene::Scene;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use std::time::Duration;

/// 20·224² = 1 003 520 triangles.
const SPHERE_N: u32 = 224;

fn triangles(scene: &Scene) -> Vec<[Vec3; 3]> {
    (0..scene.triangle_count())
        .map(|i| scene.triangle(i))
        .collect()
}

fn ray_sets(c: &mut Criterion, name: &str, scene: &Scene) {
    let tris = triangles(scene);
    let (lo, hi) = bounds(&tris);
    let bvh = scene.bvh();
    let camera = camera_rays(&scene.camera);
    let sets: [(&str, Vec<BenchRay>); 3] = [
        ("camera", camera.clone()),
        ("bounce", bounce_rays(scene, 1, 1)),
        ("random", random_rays(lo, hi, 1 << 16, 1)),
    ];
    let mut g = c.benchmark_group(format!("rays/{name}"));
    g.sample_size(20);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(3));
    for (set, rays) in &sets {
        g.throughput(Throughput::Elements(rays.len() as u64));
        g.bench_function(*set, |b| b.iter(|| trace_closest(bvh, black_box(rays))));
    }
    let shadow = shadow_segments(bvh, &camera);
    g.throughput(Throughput::Elements(shadow.len() as u64));
    g.bench_function("shadow", |b| {
        b.iter(|| trace_occluded(bvh, black_box(&shadow)))
    });
    g.finish();

    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10);
    g.throughput(Throughput::Elements(tris.len() as u64));
    g.bench_function(name, |b| b.iter(|| Bvh::build(black_box(&tris))));
    g.finish();
}

fn bench(c: &mut Criterion) {
    let cbox = builtin::load("cbox").expect("cbox loads");
    ray_sets(c, "cbox", &cbox);
    let sphere = displaced_sphere_scene(SPHERE_N);
    ray_sets(c, "sphere1M", &sphere);
}

criterion_group!(benches, bench);
criterion_main!(benches);
