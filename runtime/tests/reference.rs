//! Accuracy against the Mitsuba 3.9.1 references of the built-in scenes.
//!
//! Each scene is rendered at 64 spp as 16 independent sub-renders of 4 spp (disjoint sample
//! ranges), whose spread gives the image's own per-pixel variance. For an unbiased image:
//! * MSE(img, ref) − mean(ref_var) equals the image's own noise: the excess z-score is N(0,1);
//! * the mean radiance of each channel is within 0.5 % of the reference's (and within 4σ of
//!   the combined noise of both images);
//! * 8×8-block means agree with the reference's within noise. The block noise is the
//!   reference's variance scaled to 64 spp: a 4-spp sub-render spread under-estimates the
//!   variance exactly where rare bright paths were missed (caustics, light edges), which would
//!   turn those blocks into false alarms. The scaling assumes our estimator is as noisy as the
//!   reference's, which the test checks globally (`noise_ratio`). Even with the right
//!   variance, block means of caustic regions are heavy-tailed at 64 spp, so the share of
//!   |z| > 3 is bounded at 2 % rather than the Gaussian 0.27 %, and mean z² at 1.3.

mod common;

use crex_runtime::builtin;
use crex_runtime::reference::{Reference, compare, mean_and_variance};

fn check(name: &str, seed: u64) {
    let spp = 64;
    let scene = builtin::load(name).unwrap();
    let start = std::time::Instant::now();
    let subs = common::sub_renders(&scene, spp, 16, seed);
    let seconds = start.elapsed().as_secs_f64();
    let (image, variance) = mean_and_variance(&subs);
    assert!(image.all_finite(), "{name}: non-finite pixels");
    let reference = Reference::load_builtin(name).unwrap();
    let c = compare(&image, &reference, Some(&variance), spp);
    println!(
        "{name}: {spp} spp in {seconds:.1} s; mean ratio {:.5} {:.5} {:.5} (σ {:.5?}); \
         corrected MSE {:.4e} vs own noise {:.4e} (z {:.2}); noise ratio {:.3}; \
         blocks mean z² {:.3}, |z|>3 {:.2} %, max |z| {:.2}",
        c.mean_ratio[0],
        c.mean_ratio[1],
        c.mean_ratio[2],
        c.mean_ratio_sigma.unwrap(),
        c.corrected_mse,
        c.own_noise.unwrap(),
        c.excess_z.unwrap(),
        c.noise_ratio.unwrap(),
        c.block_chi2.unwrap(),
        100.0 * c.block_frac_over_3.unwrap(),
        c.block_max_z.unwrap(),
    );
    let sigma = c.mean_ratio_sigma.unwrap();
    for (ch, (&ratio, &sigma)) in c.mean_ratio.iter().zip(&sigma).enumerate() {
        let dev = ratio - 1.0;
        assert!(
            dev.abs() < 0.005,
            "{name} channel {ch}: mean ratio {}",
            c.mean_ratio[ch]
        );
        assert!(
            dev.abs() < 4.0 * sigma,
            "{name} channel {ch}: mean off by {:.1}σ",
            dev / sigma
        );
    }
    let z = c.excess_z.unwrap();
    assert!(z.abs() < 4.0, "{name}: MSE exceeds noise, z = {z:.2}");
    let nr = c.noise_ratio.unwrap();
    assert!((0.8..1.25).contains(&nr), "{name}: noise ratio {nr:.3}");
    let chi2 = c.block_chi2.unwrap();
    assert!(
        chi2 < 1.3,
        "{name}: block mean z² = {chi2:.3}: {:?}",
        c.worst_blocks
    );
    let f3 = c.block_frac_over_3.unwrap();
    assert!(f3 < 0.02, "{name}: {:.2} % of blocks beyond 3σ", 100.0 * f3);
}

#[test]
fn cbox_matches_mitsuba_reference() {
    check("cbox", 1);
}

#[test]
fn cbox_spheres_matches_mitsuba_reference() {
    check("cbox-spheres", 1);
}
