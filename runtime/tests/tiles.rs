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
    for n in [1, 7, 37] {
        let balanced = RenderOptions {
            balanced_tiles: Some(n),
            ..fixed.clone()
        };
        let b = render(&scene, &plan, Some(&map), &budget, 0..8, &balanced).unwrap();
        assert_eq!(a.image.pixels, b.image.pixels, "{n} balanced tiles");
        assert_eq!(a.stats, b.stats, "{n} balanced tiles trace the same rays");
    }
    // The predicted cost is higher where the map asks for more: 8 samples and all four
    // items of `{RSGDTTRSG}`'s band against 2 samples and fewer items.
    let cost = predicted_cost(&plan, Some(&map), &budget, &(0..8), w, h);
    assert!(
        cost[0] > 4.0 * cost[(w * h - 1) as usize],
        "{} {}",
        cost[0],
        cost[(w * h - 1) as usize]
    );
}
