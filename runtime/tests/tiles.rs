//! How the image is cut into tiles changes where the work goes, not the image: a pixel's
//! samples are keyed by their index and summed in index order whatever tile holds it, so a
//! render with balanced tiles equals the render with fixed ones bit for bit — the property a
//! farm handing out tiles relies on.

use crex_runtime::ScenePlan;
use crex_runtime::importance::ImportanceMap;
use crex_runtime::render::{RenderOptions, SampleBudget, predicted_cost, render};
use crex_runtime::scene::builtin;

#[test]
fn balanced_tiles_render_the_image_of_fixed_tiles_bit_for_bit() {
    let scene = builtin::load("cbox-spheres").unwrap();
    let plan = ScenePlan::bind(&scene, &crex::check_str("TTM{RSGDTTRSG}").unwrap());
    let (w, h) = (40u32, 30u32);
    // A map with an attended corner: its pixels get more samples and every `{ }` item.
    let values: Vec<f32> = (0..w * h)
        .map(|p| if p % w < 12 && p / w < 10 { 1.0 } else { 0.2 })
        .collect();
    let map = ImportanceMap::new(w, h, values.clone()).unwrap();
    let budget = SampleBudget::PerPixel(
        values
            .iter()
            .map(|&v| if v == 1.0 { 8 } else { 2 })
            .collect(),
    );
    let fixed = RenderOptions {
        size: Some((w, h)),
        seed: 3,
        threads: Some(2),
        ..RenderOptions::default()
    };
    let a = render(&scene, &plan, Some(&map), &budget, 0..8, &fixed).unwrap();
    for (n, guided) in [(1, false), (7, false), (37, false), (7, true), (37, true)] {
        let balanced = RenderOptions {
            balanced_tiles: Some(n),
            guided,
            ..fixed.clone()
        };
        let b = render(&scene, &plan, Some(&map), &budget, 0..8, &balanced).unwrap();
        assert_eq!(a.image.pixels, b.image.pixels, "{n} tiles, guided {guided}");
        assert_eq!(
            a.stats, b.stats,
            "{n} tiles, guided {guided}: the same rays"
        );
    }
    // The predicted cost is higher where the map asks for more: 8 samples and all four
    // items of `{RSGDTTRSG}`'s band against 2 samples and fewer items.
    let cost = predicted_cost(&plan, Some(&map), &budget, &(0..8), w, h, None);
    assert!(
        cost[0] > 4.0 * cost[(w * h - 1) as usize],
        "{} {}",
        cost[0],
        cost[(w * h - 1) as usize]
    );
    // A measured cost per sample scales each pixel's prediction; one of the wrong size is
    // ignored.
    let measured: Vec<f32> = (0..w * h)
        .map(|p| if p % 2 == 0 { 0.5 } else { 2.0 })
        .collect();
    let weighed = predicted_cost(&plan, Some(&map), &budget, &(0..8), w, h, Some(&measured));
    for p in [0usize, 1, 7, (w * h - 1) as usize] {
        assert_eq!(weighed[p], cost[p] * f64::from(measured[p]));
    }
    let ignored = predicted_cost(
        &plan,
        Some(&map),
        &budget,
        &(0..8),
        w,
        h,
        Some(&measured[1..]),
    );
    assert_eq!(ignored, cost);
}

/// The snapshot's measured cost per sample: one value per pixel of mean 1, lowest where a
/// path ends at its first hit (cbox's light: the direct-light snapshot of a crex without
/// `{ }` does not go on from an emitter), higher where it goes on.
#[test]
fn the_snapshot_measures_what_a_sample_costs_where() {
    let scene = builtin::load("cbox").unwrap();
    let plan = ScenePlan::bind(&scene, &crex::check_str("(DGSTRM)*").unwrap());
    let options = RenderOptions {
        size: Some((48, 36)),
        seed: 1,
        ..RenderOptions::default()
    };
    let shot = crex_runtime::importance::measured_snapshot(&scene, &plan, &options).unwrap();
    assert_eq!(
        shot.image,
        crex_runtime::importance::snapshot(&scene, &plan, &options).unwrap()
    );
    let c = &shot.sample_cost;
    assert_eq!(c.len(), 48 * 36);
    let mean = c.iter().map(|&v| f64::from(v)).sum::<f64>() / c.len() as f64;
    assert!((mean - 1.0).abs() < 1e-4, "mean {mean}");
    let (lo, hi) = c
        .iter()
        .fold((f32::MAX, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(lo > 0.0 && hi > 2.0 * lo, "{lo} .. {hi}");
}
