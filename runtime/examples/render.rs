//! Renders a built-in scene and reports time, ray throughput and the error against its
//! Mitsuba reference.
//!
//! cargo run --release --example render -- [scene] [spp] [out-prefix] [threads] [seed]
//! e.g. `cargo run --release --example render -- cbox 64 /tmp/cbox` writes /tmp/cbox.exr and
//! /tmp/cbox.png. The spp are rendered as 16 (or 4) independent sub-renders (the same samples
//! with different seeds: the sample ranges of one seed are stratified against each other) so
//! the image's own noise can be estimated and the error corrected for it.

use crex_runtime::reference::{Reference, compare, mean_and_variance};
use crex_runtime::{RenderOptions, SampleBudget, ScenePlan, builtin, render};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("cbox", String::as_str);
    let spp: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let out = args.get(2).filter(|s| !s.is_empty()).map(PathBuf::from);
    let threads = args.get(3).and_then(|s| s.parse().ok());
    let seed = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);

    let t0 = std::time::Instant::now();
    let scene = match builtin::load(name) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "scene {name}: {} triangles, loaded + BVH in {:.2} s",
        scene.triangle_count(),
        t0.elapsed().as_secs_f64()
    );

    let options = RenderOptions {
        seed,
        threads,
        ..RenderOptions::default()
    };
    let parts = [16, 4]
        .into_iter()
        .find(|&p| spp.is_multiple_of(p))
        .unwrap_or(1);
    let step = spp / parts;
    let full = ScenePlan::full(&scene);
    let mut subs = Vec::new();
    let (mut seconds, mut rays) = (0.0, 0u64);
    for k in 0..parts {
        let options = RenderOptions {
            seed: (seed << 16) | u64::from(k),
            ..options.clone()
        };
        let budget = SampleBudget::Uniform(step);
        let r = render(&scene, &full, None, &budget, 0..step, &options)
            .expect("the full crex renders its scene");
        seconds += r.seconds;
        rays += r.stats.total();
        subs.push(r.image);
    }
    let (image, variance) = if parts > 1 {
        let (m, v) = mean_and_variance(&subs);
        (m, Some(v))
    } else {
        (subs.remove(0), None)
    };
    println!(
        "{spp} spp in {seconds:.2} s: {:.1} M rays ({:.2} Mrays/s), {} threads",
        rays as f64 / 1e6,
        rays as f64 / 1e6 / seconds,
        threads.unwrap_or_else(rayon::current_num_threads)
    );
    if !image.all_finite() {
        println!("WARNING: non-finite pixels");
    }

    match Reference::load_builtin(name) {
        Ok(reference) => {
            let c = compare(&image, &reference, variance.as_ref(), spp);
            let rm = reference.image.mean_rgb();
            let im = image.mean_rgb();
            println!(
                "mean RGB {:.6} {:.6} {:.6} (reference {:.6} {:.6} {:.6})",
                im[0], im[1], im[2], rm[0], rm[1], rm[2]
            );
            print!(
                "mean ratio {:.5} {:.5} {:.5}",
                c.mean_ratio[0], c.mean_ratio[1], c.mean_ratio[2]
            );
            if let Some(s) = c.mean_ratio_sigma {
                print!("  (noise sigma {:.5} {:.5} {:.5})", s[0], s[1], s[2]);
            }
            println!();
            println!(
                "MSE {:.4e}, reference noise {:.4e}, corrected MSE {:.4e}",
                c.mse, c.ref_noise, c.corrected_mse
            );
            if let (Some(own), Some(z)) = (c.own_noise, c.excess_z) {
                println!(
                    "own noise {own:.4e}: corrected/own = {:.4}, excess z = {z:.2}",
                    c.corrected_mse / own
                );
            }
            if let Some(r) = c.noise_ratio {
                println!("own noise / noise expected from the reference at this spp = {r:.4}");
            }
            if let (Some(chi2), Some(f3), Some(mz)) =
                (c.block_chi2, c.block_frac_over_3, c.block_max_z)
            {
                println!(
                    "8x8 blocks: mean z^2 = {chi2:.3}, |z|>3: {:.2}%, max |z| = {mz:.2}",
                    100.0 * f3
                );
            }
            for b in c.worst_blocks.iter().take(5) {
                println!(
                    "  block x {:3} y {:3} ch {}: diff {:+.5} z {:+.2}",
                    b.x, b.y, b.channel, b.diff, b.z
                );
            }
        }
        Err(e) => eprintln!("no reference: {e}"),
    }

    if let Some(prefix) = out {
        for (ext, r) in [
            ("exr", image.write_exr(&prefix.with_extension("exr"))),
            ("png", image.write_png(&prefix.with_extension("png"))),
        ] {
            match r {
                Ok(()) => println!("wrote {}", prefix.with_extension(ext).display()),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    }
    ExitCode::SUCCESS
}
