//! What an irradiance cache for the `D` child of camera hits can remove at most: on a scene,
//! the path-traced render's RMSE against a converged reference, the cached render's with
//! records of many hemisphere rays (nearly noise-free, so what is left is the light the
//! cache does not stand for), and the direct light's alone (`M`: the camera hits' next-event
//! estimation and the mirror's), at equal samples per pixel.
//!
//! cargo run --release -p crex-runtime --example cache_floor -- [scene] [reference-spp]
//!
//! Two threads, 128×96, crex `(DGSTRM)*`; the reference under another seed.

use crex_runtime::ScenePlan;
use crex_runtime::irradiance::{CacheSettings, render_cached};
use crex_runtime::render::{RenderOptions, SampleBudget, render};

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "corridor".into());
    let reference_spp: u32 = args.next().map_or(4096, |s| s.parse().expect("spp"));
    let scene = crex_runtime::builtin::load(&name).expect("a built-in scene");
    let options = RenderOptions {
        size: Some((128, 96)),
        threads: Some(2),
        ..RenderOptions::default()
    };
    let reference_options = RenderOptions {
        seed: 99,
        ..options.clone()
    };
    let bind = |c: &str| ScenePlan::bind(&scene, &crex::check_str(c).expect("valid"));
    let rmse = |image: &crex_runtime::Image, reference: &crex_runtime::Image| {
        crex_runtime::metrics::compare(image, reference, None, None, 10.0)
            .expect("same size")
            .overall
            .rmse
    };
    let uniform = |spp: u32| SampleBudget::Uniform(spp);
    println!("{name} 128x96, reference {reference_spp} spp");
    println!(
        "| spp | path traced | cached, a = 0.1, 4096 rays per record | direct light (`M`) | cached / path traced |"
    );
    println!("|---|---|---|---|---|");
    let full = bind("(DGSTRM)*");
    let direct = bind("M");
    let reference = |plan: &ScenePlan| {
        render(
            &scene,
            plan,
            None,
            &uniform(reference_spp),
            0..reference_spp,
            &reference_options,
        )
        .expect("renders")
        .image
    };
    let (full_ref, direct_ref) = (reference(&full), reference(&direct));
    let settings = CacheSettings {
        accuracy: 0.1,
        spread: 1.0,
        rays: 4096,
        ..CacheSettings::default()
    };
    for spp in [16, 64] {
        let traced = render(&scene, &full, None, &uniform(spp), 0..spp, &options).expect("renders");
        let cached = render_cached(
            &scene,
            &full,
            None,
            &uniform(spp),
            0..spp,
            &options,
            &settings,
        )
        .expect("renders");
        let lit = render(&scene, &direct, None, &uniform(spp), 0..spp, &options).expect("renders");
        let (t, c, d) = (
            rmse(&traced.image, &full_ref),
            rmse(&cached.rendered.image, &full_ref),
            rmse(&lit.image, &direct_ref),
        );
        println!("| {spp} | {t:.4} | {c:.4} | {d:.4} | {:.2} |", c / t);
    }
}
