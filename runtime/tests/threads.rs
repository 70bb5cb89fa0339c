//! One thread means one thread: with `threads: Some(1)` every stage of a selective render —
//! loading the scene (in the caller's one-thread pool, as `crex render` loads it), the
//! snapshot, the saliency and task maps, the render — runs on one worker, and rayon's global
//! pool (one thread per core, which lives as long as the process) is never started.
//!
//! The test is alone in its binary so that no other test starts the global pool.

use crex_runtime::ScenePlan;
use crex_runtime::importance::{Context, Source, Viewing};
use crex_runtime::render::{RenderOptions, SampleBudget, Tiles, in_pool, render};
use crex_runtime::scene::builtin;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The threads of this process (Linux).
fn threads() -> usize {
    std::fs::read_dir("/proc/self/task").map_or(0, |d| d.count())
}

#[test]
fn threads_1_runs_the_snapshot_the_maps_and_the_render_on_one_thread() {
    let before = threads();
    // The scene builds on the pool it is loaded in (its BVH build is parallel).
    let (scene, tags) = in_pool(Some(1), || builtin::load_with_tags("corridor")).unwrap();
    let plan = ScenePlan::bind(&scene, &crex::check_str("TT{TTMRSGD}2").unwrap());
    // Per finished tile: the tile's number in its render call, its thread, and the size of
    // the pool it ran in.
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = Arc::clone(&seen);
    let options = RenderOptions {
        threads: Some(1),
        size: Some((48, 32)),
        progress: Some(Arc::new(move |t: Tiles| {
            record.lock().unwrap().push((
                t.done,
                std::thread::current().id(),
                rayon::current_num_threads(),
            ));
        })),
        ..RenderOptions::default()
    };
    let source: Source = "max:saliency,task".parse().unwrap();
    let cx = Context {
        scene: &scene,
        plan: &plan,
        tags: &tags,
        viewing: Viewing::default(),
        options: &options,
        history: None,
    };
    let map = source.evaluate(&cx).unwrap().map;
    let snapshot_tiles = seen.lock().unwrap().len();
    assert!(snapshot_tiles > 0, "the snapshot reports its tiles");
    let budget = SampleBudget::Uniform(2);
    let out = render(&scene, &plan, Some(&map), &budget, 0..2, &options);
    assert!(out.unwrap().image.all_finite());
    let tiles = seen.lock().unwrap().clone();
    assert!(
        tiles.len() > snapshot_tiles,
        "the render reports its tiles too"
    );
    // Every render call (its tiles numbered from 1) ran on one thread of a one-thread pool.
    let calls: Vec<_> = tiles.chunk_by(|_, b| b.0 != 1).collect();
    assert_eq!(calls.len(), 2, "the snapshot's render and the image's");
    for call in calls {
        assert!(
            call.iter().all(|t| t.1 == call[0].1),
            "a render call ran on several threads"
        );
        assert!(
            call.iter().all(|t| t.2 == 1),
            "a pool of more than one thread"
        );
    }
    // Each one-thread pool ends with its stage; the global pool would stay.
    let deadline = Instant::now() + Duration::from_secs(20);
    while threads() > before && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        threads() <= before,
        "{} threads alive after the render, {before} before: a stage used the global pool",
        threads()
    );
}
