//! Determinism: images do not depend on the thread count, and the order in which component
//! queues run changes nothing but floating-point summation order.

use crex_runtime::film::Film;
use crex_runtime::render::in_pool;
use crex_runtime::wavefront::Queues;
mod common;

use common::render_full;
use crex_runtime::{Component, RenderOptions, Tracer, builtin};

#[test]
fn one_thread_equals_two_threads_bit_for_bit() {
    for name in builtin::NAMES {
        // Loaded on the render's threads too, as `crex render` loads: the BVH is built on
        // the pool's threads.
        let run = |threads| {
            let scene = in_pool(Some(threads), || builtin::load(name)).unwrap();
            let options = RenderOptions {
                seed: 42,
                threads: Some(threads),
                ..RenderOptions::default()
            };
            render_full(&scene, 2, &options)
        };
        let (a, b) = (run(1), run(2));
        assert!(a.image.all_finite(), "{name}: non-finite pixels");
        assert!(
            a.image.pixels.iter().flatten().all(|&v| v >= 0.0),
            "{name}: negative radiance"
        );
        assert_eq!(a.stats, b.stats, "{name}: different ray counts");
        assert!(
            a.image == b.image,
            "{name}: images differ between 1 and 2 threads"
        );
    }
}

#[test]
fn interleaved_traversal_gives_the_same_image_bit_for_bit() {
    // The built-in scenes are small, so their BVH traces rays one at a time; forced to
    // interleave (as on a large mesh) every ray must find the same hit and every shadow ray
    // the same answer, and the film must receive the same values in the same order.
    for name in builtin::NAMES {
        let scene = builtin::load(name).unwrap();
        assert!(
            !scene.bvh().interleaves(),
            "{name}: small scenes trace one ray at a time"
        );
        let options = RenderOptions {
            seed: 9,
            threads: Some(2),
            ..RenderOptions::default()
        };
        let single = render_full(&scene, 2, &options);
        let scene = scene.with_interleave(true);
        assert!(scene.bvh().interleaves());
        let interleaved = render_full(&scene, 2, &options);
        assert_eq!(
            single.stats, interleaved.stats,
            "{name}: different ray counts"
        );
        assert!(
            single.image == interleaved.image,
            "{name}: interleaving changed the image"
        );
    }
}

#[test]
fn queue_order_does_not_change_the_image() {
    // The same rays traced component by component in two different orders (and a different
    // batching) contribute the same values: random numbers are keyed by ray identity.
    let scene = builtin::load("cbox-spheres").unwrap();
    let tracer = Tracer::new(&scene, 7);
    let rect = (96, 120, 64, 48);
    let mut camera = Vec::new();
    tracer.camera_rays(rect, 0..2, &mut camera);
    let mut forward = Film::new(256, rect.0, rect.1, rect.2, rect.3);
    tracer.trace_all(&camera, &mut forward);

    let mut reversed = Film::new(256, rect.0, rect.1, rect.2, rect.3);
    let mut pending = Queues::default();
    for chunk in camera.chunks(333).rev() {
        tracer.trace(chunk, &mut reversed, &mut pending);
    }
    while !pending.is_empty() {
        for c in Component::ALL.into_iter().rev() {
            let batch = pending.take(c);
            tracer.trace(&batch, &mut reversed, &mut pending);
        }
    }
    for (a, b) in forward.sums.iter().zip(&reversed.sums) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-9 * (1.0 + a[c].abs()),
                "{a:?} vs {b:?}"
            );
        }
    }
}
