//! The demand-driven farm over in-process links: the same master and workers as over MPI,
//! each worker a thread with its own render threads. Its image is the single-process image
//! bit for bit, whoever renders which tile; a worker's failure is reported with its rank and
//! tile and stops every rank; ranks with other inputs are refused before any tile.

use std::ops::Range;
use std::thread;

use crex_runtime::ScenePlan;
use crex_runtime::farm::local::{LocalLink, links};
use crex_runtime::farm::{
    FarmError, FarmStats, Master, Served, Work, inputs_hash, serve, tile_renderer,
};
use crex_runtime::importance::ImportanceMap;
use crex_runtime::irradiance::{CacheSettings, IrradianceCache, build_cache, render_cached};
use crex_runtime::render::{
    RenderOptions, Rendered, RenderedTile, SampleBudget, render, tile_rects,
};
use crex_runtime::scene::{Scene, builtin};
use crex_runtime::tiles::Rect;

const W: u32 = 40;
const H: u32 = 30;

struct Setup {
    scene: Scene,
    plan: ScenePlan,
    map: ImportanceMap,
    budget: SampleBudget,
    samples: Range<u32>,
}

/// cbox-spheres at 40×30 with an attended corner: more samples and every `{ }` item there.
fn setup() -> Setup {
    let scene = builtin::load("cbox-spheres").unwrap();
    let plan = ScenePlan::bind(&scene, &crex::check_str("TTM{RSGDTTRSG}").unwrap());
    let values: Vec<f32> = (0..W * H)
        .map(|p| if p % W < 12 && p / W < 10 { 1.0 } else { 0.3 })
        .collect();
    let budget = SampleBudget::PerPixel(
        values
            .iter()
            .map(|&v| if v == 1.0 { 6 } else { 2 })
            .collect(),
    );
    Setup {
        scene,
        plan,
        map: ImportanceMap::new(W, H, values).unwrap(),
        budget,
        samples: 0..6,
    }
}

fn options(threads: usize) -> RenderOptions {
    RenderOptions {
        size: Some((W, H)),
        seed: 5,
        threads: Some(threads),
        tile: 8,
        ..RenderOptions::default()
    }
}

/// What the master and each worker returned.
type Outcome = (
    Result<(Rendered, FarmStats), FarmError>,
    Vec<Result<Served, FarmError>>,
);

type Renderer<'a> = dyn Fn(&mut Work, Rect) -> Result<RenderedTile, String> + Sync + 'a;

/// Runs a farm of `workers` workers (`threads` render threads each), worker `rank` rendering
/// with `renderer(rank)` and saying hello with `hello(rank)`.
fn farm<'a>(
    s: &'a Setup,
    master_options: &RenderOptions,
    cache: Option<&IrradianceCache>,
    workers: usize,
    threads: usize,
    hello: &(dyn Fn(usize) -> Result<u64, String> + Sync),
    renderer: &(dyn Fn(usize) -> Box<Renderer<'a>> + Sync),
) -> Outcome {
    farm_with_own(
        s,
        master_options,
        cache,
        workers,
        threads,
        0,
        hello,
        renderer,
    )
}

/// [`farm`] whose master renders tiles on `own` threads of its own too.
#[allow(clippy::too_many_arguments)]
fn farm_with_own<'a>(
    s: &'a Setup,
    master_options: &RenderOptions,
    cache: Option<&IrradianceCache>,
    workers: usize,
    threads: usize,
    own: usize,
    hello: &(dyn Fn(usize) -> Result<u64, String> + Sync),
    renderer: &(dyn Fn(usize) -> Box<Renderer<'a>> + Sync),
) -> Outcome {
    let mut all = links(workers + 1);
    let worker_links: Vec<LocalLink> = all.drain(1..).collect();
    let master_link = all.pop().unwrap();
    thread::scope(|scope| {
        let handles: Vec<_> = worker_links
            .into_iter()
            .enumerate()
            .map(|(i, link)| {
                let rank = i + 1;
                scope.spawn(move || {
                    let r = renderer(rank);
                    serve(link, hello(rank), threads, &*r)
                })
            })
            .collect();
        let mut master = Master::new(master_link).with_own_threads(own);
        let out = master
            .agree(inputs_hash(&s.scene, &s.plan, master_options))
            .and_then(|()| {
                master.render(
                    &s.scene,
                    &s.plan,
                    Some(&s.map),
                    &s.budget,
                    s.samples.clone(),
                    master_options,
                    cache,
                )
            });
        drop(master);
        let served = handles.into_iter().map(|h| h.join().unwrap()).collect();
        (out, served)
    })
}

/// `render` taking at least 2 ms a tile: the test images' tiles take a tenth of that, and one
/// worker could then render them all before another has started, which is demand-driven
/// scheduling but leaves the other workers with nothing to show.
fn paced<'a>(
    render: impl Fn(&mut Work, Rect) -> Result<RenderedTile, String> + Sync + 'a,
) -> Box<Renderer<'a>> {
    Box::new(move |work: &mut Work, rect: Rect| {
        std::thread::sleep(std::time::Duration::from_millis(2));
        render(work, rect)
    })
}

#[test]
fn a_farm_renders_the_single_process_image_bit_for_bit() {
    let s = setup();
    let alone = render(
        &s.scene,
        &s.plan,
        Some(&s.map),
        &s.budget,
        s.samples.clone(),
        &options(2),
    )
    .unwrap();
    for (workers, threads, balanced) in [(1, 1, None), (2, 2, None), (3, 1, Some(11))] {
        let opts = RenderOptions {
            balanced_tiles: balanced,
            ..options(threads)
        };
        let hash = inputs_hash(&s.scene, &s.plan, &opts);
        let (out, served) = farm(&s, &opts, None, workers, threads, &|_| Ok(hash), &|_| {
            paced(tile_renderer(&s.scene, &s.plan, &opts))
        });
        let (image, stats) = out.unwrap();
        let what = format!("{workers} workers of {threads} threads, balanced {balanced:?}");
        assert_eq!(image.image.pixels, alone.image.pixels, "{what}");
        assert_eq!(image.stats, alone.stats, "{what}: the same rays");
        assert_eq!(image.plan_stats, alone.plan_stats, "{what}");
        assert!(
            served.iter().all(|r| matches!(r, Ok(Served::Finished))),
            "{what}"
        );
        // Every tile came back exactly once, and each worker's count adds up.
        let tiles = match balanced {
            Some(n) => n as usize,
            None => (W.div_ceil(8) * H.div_ceil(8)) as usize,
        };
        let mut seen: Vec<u32> = stats.tiles.iter().map(|t| t.index).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..tiles as u32).collect::<Vec<_>>(), "{what}");
        assert_eq!(
            stats
                .workers
                .iter()
                .map(|w| w.tiles as usize)
                .sum::<usize>(),
            tiles
        );
        assert_eq!(stats.ranks, workers + 1);
        assert!(stats.load_balance >= 1.0, "{what}: {}", stats.load_balance);
        for w in &stats.workers {
            assert!(w.bytes_received >= stats.job_bytes, "{what}: {w:?}");
            assert!(w.bytes_sent > 0 && w.busy_seconds > 0.0, "{what}: {w:?}");
            assert!(
                w.busy_seconds <= f64::from(w.threads) * w.wall_seconds * 1.05 + 1e-3,
                "{what}: busy beyond its threads' time: {w:?}"
            );
        }
        // Handed out most expensive first (by predicted cost).
        assert!(
            stats
                .tiles
                .windows(2)
                .all(|p| p[0].predicted >= p[1].predicted)
                || stats.tiles.len() < 2,
            "{what}"
        );
    }
}

/// A master with threads of its own renders tiles beside its workers (as rank 0), and the
/// image is still the single-process one.
#[test]
fn a_master_with_threads_of_its_own_renders_tiles_too() {
    let s = setup();
    let opts = options(1);
    let alone = render(
        &s.scene,
        &s.plan,
        Some(&s.map),
        &s.budget,
        s.samples.clone(),
        &opts,
    )
    .unwrap();
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    let (out, served) = farm_with_own(&s, &opts, None, 2, 1, 1, &|_| Ok(hash), &|_| {
        paced(tile_renderer(&s.scene, &s.plan, &opts))
    });
    let (image, stats) = out.unwrap();
    assert_eq!(image.image.pixels, alone.image.pixels);
    assert_eq!(image.stats, alone.stats);
    assert!(served.iter().all(|r| matches!(r, Ok(Served::Finished))));
    assert_eq!(stats.ranks, 3);
    let ranks: Vec<usize> = stats.workers.iter().map(|w| w.rank).collect();
    assert_eq!(ranks, [1, 2, 0]);
    let tiles = (W.div_ceil(8) * H.div_ceil(8)) as usize;
    assert_eq!(stats.tiles.len(), tiles);
    assert_eq!(
        stats
            .workers
            .iter()
            .map(|w| w.tiles as usize)
            .sum::<usize>(),
        tiles
    );
    // The master's own threads render unpaced, faster than the workers: it takes tiles.
    assert!(stats.workers[2].tiles > 0, "{:?}", stats.workers);
    assert!(stats.tiles.iter().any(|t| t.rank == 0));
}

#[test]
fn a_farm_through_the_masters_irradiance_cache_renders_the_cached_image_bit_for_bit() {
    let s = setup();
    let opts = options(2);
    let settings = CacheSettings::with_accuracy(0.3);
    let alone = render_cached(
        &s.scene,
        &s.plan,
        Some(&s.map),
        &s.budget,
        s.samples.clone(),
        &opts,
        &settings,
    )
    .unwrap();
    let (cache, _) =
        build_cache(&s.scene, &s.plan, Some(&s.map), &s.budget, &opts, &settings).unwrap();
    assert!(cache.record_count() > 0);
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    let (out, served) = farm(&s, &opts, Some(&cache), 2, 1, &|_| Ok(hash), &|_| {
        Box::new(tile_renderer(&s.scene, &s.plan, &opts))
    });
    let (image, stats) = out.unwrap();
    assert_eq!(image.image.pixels, alone.rendered.image.pixels);
    assert_eq!(image.stats, alone.rendered.stats);
    assert!(served.iter().all(|r| matches!(r, Ok(Served::Finished))));
    // The records went to every worker with the job.
    assert!(
        stats.job_bytes > 100 * cache.record_count() as u64,
        "{}",
        stats.job_bytes
    );
    // Without the cache the image differs: the records are what the workers read.
    let plain = render(
        &s.scene,
        &s.plan,
        Some(&s.map),
        &s.budget,
        s.samples.clone(),
        &opts,
    )
    .unwrap();
    assert_ne!(plain.image.pixels, image.image.pixels);
}

#[test]
fn a_worker_that_fails_a_tile_stops_the_farm_with_its_rank_and_tile() {
    let s = setup();
    let opts = options(1);
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    // Rank 2 panics on the tile at (8, 8) and fails every other; the others render, slowly
    // enough that rank 2 is handed tiles.
    let (out, served) = farm(&s, &opts, None, 3, 1, &|_| Ok(hash), &|rank| {
        let good = paced(tile_renderer(&s.scene, &s.plan, &opts));
        Box::new(move |work: &mut Work, rect: Rect| {
            if rank == 2 {
                assert!(rect.0 != 8 || rect.1 != 8, "a fault on the node");
                return Err(format!("could not render {rect:?}"));
            }
            good(work, rect)
        })
    });
    match out {
        Err(FarmError::Tile {
            rank,
            tile,
            rect,
            message,
        }) => {
            assert_eq!(rank, 2);
            assert!(
                message.contains("could not render") || message.contains("a fault on the node"),
                "{message}"
            );
            // The tile named is the one that failed, as the render cuts the image.
            assert_eq!(rect, tile_rects(W, H, 8)[tile as usize]);
            assert!(message.contains(&format!("{rect:?}")) || message.contains("panicked"));
        }
        other => panic!("expected a tile failure, got {other:?}"),
    }
    // Every worker stopped (none waits for ever): the failed one and the others alike.
    assert_eq!(served.len(), 3);
    for r in served {
        assert!(matches!(r, Err(FarmError::Aborted(1))), "{r:?}");
    }
}

#[test]
fn a_panic_in_a_tile_is_reported_as_that_tile() {
    let s = setup();
    let opts = options(1);
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    let (out, served) = farm(&s, &opts, None, 1, 2, &|_| Ok(hash), &|_| {
        let good = tile_renderer(&s.scene, &s.plan, &opts);
        Box::new(move |work: &mut Work, rect: Rect| {
            assert!(rect != (16, 8, 8, 8), "the BVH is corrupt");
            good(work, rect)
        })
    });
    match out {
        Err(e @ FarmError::Tile { .. }) => {
            let text = e.to_string();
            assert!(text.contains("rank 1"), "{text}");
            assert!(text.contains("8x8 at (16, 8)"), "{text}");
            assert!(text.contains("panicked: the BVH is corrupt"), "{text}");
        }
        other => panic!("expected a tile failure, got {other:?}"),
    }
    assert!(matches!(served[0], Err(FarmError::Aborted(1))));
}

#[test]
fn ranks_that_cannot_load_or_differ_are_refused_before_any_tile() {
    let s = setup();
    let opts = options(1);
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    let never = |_: usize| -> Box<Renderer<'_>> {
        Box::new(|_: &mut Work, _: Rect| panic!("no tile may be rendered"))
    };
    // Rank 3 loaded another scene; rank 2 could not load one: the smaller rank is reported.
    let (out, served) = farm(
        &s,
        &opts,
        None,
        3,
        1,
        &|rank| match rank {
            2 => Err("scene `missing.toml`: no such file".into()),
            3 => Ok(hash ^ 1),
            _ => Ok(hash),
        },
        &never,
    );
    let e = out.unwrap_err();
    assert_eq!(e.to_string(), "rank 2: scene `missing.toml`: no such file");
    assert!(
        served
            .iter()
            .all(|r| matches!(r, Err(FarmError::Aborted(2))))
    );

    let (out, _) = farm(
        &s,
        &opts,
        None,
        2,
        1,
        &|rank| Ok(if rank == 2 { hash ^ 1 } else { hash }),
        &never,
    );
    assert!(matches!(out, Err(FarmError::InputsMismatch { rank: 2 })));

    // Other options (the seed) are other inputs too.
    let reseeded = RenderOptions {
        seed: 6,
        ..opts.clone()
    };
    assert_ne!(inputs_hash(&s.scene, &s.plan, &reseeded), hash);
    let other_plan = ScenePlan::bind(&s.scene, &crex::check_str("TTM{RSGD}").unwrap());
    assert_ne!(inputs_hash(&s.scene, &other_plan, &opts), hash);
    let other_scene = builtin::load("cbox").unwrap();
    let plan = ScenePlan::bind(&other_scene, &crex::check_str("TTM{RSGDTTRSG}").unwrap());
    assert_ne!(inputs_hash(&other_scene, &plan, &opts), hash);
}

#[test]
fn a_master_that_fails_before_rendering_stops_its_workers() {
    let s = setup();
    let opts = options(1);
    let hash = inputs_hash(&s.scene, &s.plan, &opts);
    let mut all = links(3);
    let workers: Vec<LocalLink> = all.drain(1..).collect();
    let master = Master::new(all.pop().unwrap());
    thread::scope(|scope| {
        let handles: Vec<_> = workers
            .into_iter()
            .map(|link| {
                scope.spawn(|| {
                    let r = tile_renderer(&s.scene, &s.plan, &opts);
                    serve(link, Ok(hash), 1, &r)
                })
            })
            .collect();
        // The master's importance map failed, say: it returns without rendering.
        let mut master = master;
        master.set_abort_code(2);
        drop(master);
        for h in handles {
            assert!(matches!(h.join().unwrap(), Err(FarmError::Aborted(2))));
        }
    });
}
