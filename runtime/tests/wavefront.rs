//! The batch interface a plan interpreter drives: children land in the queue of the component
//! they were sampled from, a depth limit is respected, and running queues by hand in any
//! grouping reproduces the full path tracer.

use crex_runtime::film::{Film, Image};
use crex_runtime::wavefront::Queues;
use crex_runtime::{Component, RenderOptions, SampleBudget, ScenePlan, Tracer, builtin, render};

#[test]
fn children_are_queued_by_component_with_their_path() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let tracer = Tracer::new(&scene, 3);
    let mut camera = Vec::new();
    tracer.camera_rays((0, 0, 256, 256), 0..1, &mut camera);
    let mut film = Film::new(256, 0, 0, 256, 256);
    let mut queues = Queues::default();
    tracer.trace(&camera, &mut film, &mut queues);
    for c in Component::ALL {
        for ray in queues.get(c) {
            assert_eq!(ray.path.len(), 1);
            assert_eq!(ray.component(), Some(c));
            assert_eq!(ray.depth(), 2);
        }
    }
    // The scene has diffuse walls, a mirror and glass, and no rough or coated material.
    for c in [Component::D, Component::M, Component::R, Component::T] {
        assert!(!queues.get(c).is_empty(), "no {c} rays");
    }
    assert!(queues.get(Component::G).is_empty() && queues.get(Component::S).is_empty());
    // Second generation: path strings extend the parent's.
    let mirror = queues.take(Component::M);
    let mut next = Queues::default();
    tracer.trace(&mirror, &mut film, &mut next);
    for c in Component::ALL {
        for ray in next.get(c) {
            assert_eq!(ray.path.get(0), Some(Component::M));
            assert_eq!(ray.path.last(), Some(c));
        }
    }
}

#[test]
fn depth_limit_stops_spawning() {
    let scene = builtin::load("cbox").unwrap();
    let tracer = Tracer::new(&scene, 1).with_max_depth(3);
    let mut camera = Vec::new();
    tracer.camera_rays((100, 100, 16, 16), 0..4, &mut camera);
    let mut film = Film::new(256, 100, 100, 16, 16);
    let mut pending = Queues::default();
    tracer.trace(&camera, &mut film, &mut pending);
    let mut generation = 1;
    while !pending.is_empty() {
        let mut next = Queues::default();
        for c in Component::ALL {
            let batch = pending.take(c);
            for r in &batch {
                assert!(r.depth() <= 3);
            }
            tracer.trace(&batch, &mut film, &mut next);
        }
        pending = next;
        generation += 1;
    }
    assert_eq!(generation, 3, "camera + two continuations");
}

#[test]
fn a_manual_queue_loop_in_batches_reproduces_render() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let seed = 11;
    let tracer = Tracer::new(&scene, seed);
    let mut camera = Vec::new();
    tracer.camera_rays((0, 0, 256, 256), 0..2, &mut camera);
    let mut film = Film::new(256, 0, 0, 256, 256);
    let mut pending = Queues::default();
    // Batches of 5000 rays, each traced as it comes: the order of the plan interpreter's
    // tiles is not the order here, and the image is the same up to summation order.
    for batch in camera.chunks(5000) {
        tracer.trace(batch, &mut film, &mut pending);
    }
    while !pending.is_empty() {
        for c in Component::ALL {
            let queue = pending.take(c);
            for batch in queue.chunks(5000) {
                tracer.trace(batch, &mut film, &mut pending);
            }
        }
    }
    let mut manual = Image::new(256, 256);
    film.resolve_into(&mut manual, 2.0);
    let options = RenderOptions {
        seed,
        ..RenderOptions::default()
    };
    let full = ScenePlan::full(&scene);
    let rendered = render(
        &scene,
        &full,
        None,
        &SampleBudget::Uniform(2),
        0..2,
        &options,
    )
    .unwrap()
    .image;
    for (a, b) in manual
        .pixels
        .iter()
        .flatten()
        .zip(rendered.pixels.iter().flatten())
    {
        assert!((a - b).abs() <= 1e-5 * (1.0 + a.abs()), "{a} vs {b}");
    }
}
