//! Accuracy against the Mitsuba 3.9.1 references of the built-in scenes, and of the benchmark
//! scene `bench/scenes/cbox-glass/` (not built in: read from disk as a user's scene is).
//!
//! Each scene is rendered at 64 spp as 16 independent sub-renders of 4 spp (16 seeds; the
//! sample ranges of one seed are stratified against each other, hence not independent),
//! whose spread gives the image's own per-pixel variance. For an unbiased image:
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
//!
//! Both samplers are checked. The independent one is as noisy as the reference's, so the
//! checks apply as they stand. The default stratified (Sobol) one is less noisy (noise ratio
//! about 0.6 on cbox at 64 spp), and not in the same proportion everywhere, so the
//! reference-derived variance would misjudge it (measured, block mean z² 1.34 on cbox with
//! the reference's variance scaled by the global ratio: stratification gains least at edges
//! and at the lamp). Its expected variance comes instead from a calibration render made the
//! same way with other seeds: n sub-renders of 4 spp give the variance of one sub-render,
//! divided by 16 for the tested mean of 16. More samples than the tested image's catch the
//! rare caustic paths that its own 16-seed spread misses (with 16 calibration seeds, block
//! mean z² was 4.25 on cbox-spheres). A variance estimated from too few seeds is still too
//! small where rare bright paths dominate, and the block z² then comes out too large: on
//! cbox-spheres (seed 1) block mean z² / share beyond 3σ were 1.387 / 1.95 % with 64
//! calibration seeds, 1.153 / 1.14 % with 128, 1.082 / 0.88 % with 192 and 1.007 / 0.85 % with
//! 256, for the same tested image (another set of 64 seeds: 1.513 / 1.50 %). In the blocks
//! beyond 3σ with 64 seeds the 256-seed variance was a median 5× larger, against 1.05× over
//! all blocks. The sampler is not biased there: a 1024-spp Sobol render (256 seeds) has
//! 0.62 % of its blocks beyond 3σ of its own noise against the reference, 0.10 % against a
//! 1024-spp independent render. So cbox-spheres calibrates with 128 seeds, cbox (no caustics)
//! with 64. Then the same checks apply, the noise ratio included (it checks that the tested
//! render is as noisy as the calibration says).

mod common;

use std::path::{Path, PathBuf};

use crex_runtime::reference::{Comparison, Reference, compare_with_noise, mean_and_variance};
use crex_runtime::scene::json;
use crex_runtime::shading::Bsdf;
use crex_runtime::{Sampler, Scene, builtin};

/// `calibration_seeds`: sub-renders of the Sobol sampler's calibration (unused with the
/// independent sampler).
fn check(name: &str, seed: u64, sampler: Sampler, calibration_seeds: u32) {
    let scene = builtin::load(name).unwrap();
    let reference = Reference::load_builtin(name).unwrap();
    let c = compare(
        name,
        &scene,
        &reference,
        64,
        seed,
        sampler,
        calibration_seeds,
    );
    let failed = failures(name, &c);
    assert!(failed.is_empty(), "{}", failed.join("; "));
}

/// `scene` rendered with `spp` samples as 16 independent sub-renders, compared with
/// `reference` (and printed).
fn compare(
    name: &str,
    scene: &Scene,
    reference: &Reference,
    spp: u32,
    seed: u64,
    sampler: Sampler,
    calibration_seeds: u32,
) -> Comparison {
    let render = |seed: u64| {
        let subs = common::sub_renders_with(scene, spp, 16, seed, sampler);
        mean_and_variance(&subs)
    };
    let expected = match sampler {
        Sampler::Independent => None,
        Sampler::Sobol => {
            let n = calibration_seeds;
            let calibration = common::sub_renders_with(scene, 4 * n, n, seed + 1000, sampler);
            let (_, mut variance) = mean_and_variance(&calibration);
            // The variance of a mean of n sub-renders, as that of a mean of 16.
            for p in variance.pixels.iter_mut().flatten() {
                *p *= n as f32 / 16.0;
            }
            Some(variance)
        }
    };
    let start = std::time::Instant::now();
    let (image, variance) = render(seed);
    let seconds = start.elapsed().as_secs_f64();
    assert!(image.all_finite(), "{name}: non-finite pixels");
    let c = compare_with_noise(&image, reference, Some(&variance), spp, expected.as_ref());
    println!(
        "{name} ({sampler:?}): {spp} spp in {seconds:.1} s; mean ratio {:.5} {:.5} {:.5} (σ {:.5?}); \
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
    c
}

/// The checks `c` fails, each as a message (none for an image that matches its reference).
fn failures(name: &str, c: &Comparison) -> Vec<String> {
    let mut failed = Vec::new();
    let sigma = c.mean_ratio_sigma.unwrap();
    for (ch, (&ratio, &sigma)) in c.mean_ratio.iter().zip(&sigma).enumerate() {
        let dev = ratio - 1.0;
        if dev.abs() >= 0.005 {
            failed.push(format!("{name} channel {ch}: mean ratio {ratio}"));
        }
        if dev.abs() >= 4.0 * sigma {
            failed.push(format!(
                "{name} channel {ch}: mean off by {:.1}σ",
                dev / sigma
            ));
        }
    }
    let z = c.excess_z.unwrap();
    if z.abs() >= 4.0 {
        failed.push(format!("{name}: MSE exceeds noise, z = {z:.2}"));
    }
    let nr = c.noise_ratio.unwrap();
    if !(0.8..1.25).contains(&nr) {
        failed.push(format!("{name}: noise ratio {nr:.3}"));
    }
    let chi2 = c.block_chi2.unwrap();
    if chi2 >= 1.3 {
        failed.push(format!(
            "{name}: block mean z² = {chi2:.3}: {:?}",
            c.worst_blocks
        ));
    }
    let f3 = c.block_frac_over_3.unwrap();
    if f3 >= 0.02 {
        failed.push(format!("{name}: {:.2} % of blocks beyond 3σ", 100.0 * f3));
    }
    failed
}

#[test]
fn cbox_matches_mitsuba_reference() {
    check("cbox", 1, Sampler::Sobol, 64);
}

#[test]
fn cbox_spheres_matches_mitsuba_reference() {
    check("cbox-spheres", 1, Sampler::Sobol, 128);
}

#[test]
fn cbox_matches_mitsuba_reference_with_independent_samples() {
    check("cbox", 1, Sampler::Independent, 0);
}

#[test]
fn cbox_spheres_matches_mitsuba_reference_with_independent_samples() {
    check("cbox-spheres", 1, Sampler::Independent, 0);
}

#[test]
fn cbox_glossy_matches_mitsuba_reference_with_independent_samples() {
    check("cbox-glossy", 1, Sampler::Independent, 0);
}

/// The desk has three lights of very different radiance; we pick a light by area, the
/// reference uniformly by shape, so near its lamp (whose bulb is 1.7 % of the emitting area)
/// our independent-sampler image is noisier than the reference's (a noise ratio of 1.25 with
/// seed 1) and the reference's variance does not describe it: it is checked against its own
/// calibrated noise only.
#[test]
fn desk_matches_mitsuba_reference() {
    check("desk", 1, Sampler::Sobol, 64);
}

#[test]
fn tables_matches_mitsuba_reference_with_independent_samples() {
    check("tables", 1, Sampler::Independent, 0);
}

/// The benchmark scene `cbox-glass` (not built in: bench/scenes/cbox-glass/, its description
/// read from disk as `crex render --scene` reads it) and its Mitsuba reference.
fn cbox_glass() -> (Scene, Reference) {
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bench/scenes/cbox-glass");
    let (scene, _) = json::resolve(&dir.join("cbox-glass.json").to_string_lossy()).expect("loads");
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let reference = Reference::load(&dir).expect("reference");
    (scene, reference)
}

/// A glass sphere of index 1.33 whose caustic on the floor comes from BSDF sampling alone,
/// and a flat mirror that shows it: the same checks as the built-in scenes'.
#[test]
fn cbox_glass_matches_mitsuba_reference_with_independent_samples() {
    let (scene, reference) = cbox_glass();
    let c = compare(
        "cbox-glass",
        &scene,
        &reference,
        64,
        1,
        Sampler::Independent,
        0,
    );
    let failed = failures("cbox-glass", &c);
    assert!(failed.is_empty(), "{}", failed.join("; "));
}

/// The checks above can fail on this scene: with the glass of index 1.5 (cbox-spheres' glass)
/// instead of 1.33 the same render fails them (measured with seed 1: block mean z² 3.05,
/// 3.7 % of blocks beyond 3σ, the caustic's block at 32σ, while the global MSE's z is only
/// 2.3: the caustic's heavy-tailed noise hides the bias from a whole-image MSE), and with the
/// mirror panel black even a quarter of the samples does.
#[test]
fn cbox_glass_with_another_glass_or_without_its_mirror_does_not_match() {
    let (_, reference) = cbox_glass();
    let edited = |name: &str, bsdf: Bsdf| {
        let (mut s, _) = cbox_glass();
        let m = s.materials.iter_mut().find(|m| m.name == name).expect(name);
        m.bsdf = bsdf;
        s
    };
    let black = Bsdf::Diffuse {
        albedo: glam::Vec3::ZERO,
    };
    for (what, s, spp) in [
        (
            "index 1.5",
            edited("glass", Bsdf::Dielectric { eta: 1.5 }),
            64,
        ),
        ("black mirror", edited("mirror", black), 16),
    ] {
        let c = compare(what, &s, &reference, spp, 1, Sampler::Independent, 0);
        let failed = failures(what, &c);
        println!("{what}: fails {failed:?}");
        // The bias shows where it is: in the 8x8 blocks of the caustic (index 1.5), of the
        // mirror (black), far beyond their noise.
        assert!(
            failed.iter().any(|f| f.contains("block mean z²")),
            "{what}: {failed:?}"
        );
    }
}
