//! Time to a target RMSE on `cbox`: renders at increasing spp on all cores, measures the
//! process's CPU seconds (user + system, all threads) and the RMSE against the Mitsuba
//! reference `scenes/cbox/ref.exr`, and interpolates the CPU time at RMSE 0.0233 (Mitsuba
//! 3.9.1 `llvm_ad_rgb` at 64 spp, 2.07 CPU-s on this machine) and 0.02.
//!
//! cargo run --release --example time_to_rmse -- [scene] [max-spp] [seeds] [sampler]
//!
//! `sampler` is `sobol` (the default), `independent`, or `both`: both samplers at each spp and
//! seed, interleaved, so that their CPU times are taken under the same machine load.
//!
//! RMSE is over all pixels and channels, sqrt(mean((img − ref)²)); the reference's own noise
//! (mean variance 3.7e-6) is included, as in Mitsuba's figure. Each spp is rendered with
//! `seeds` different seeds (default 3) and the MSE and CPU time averaged, since one render's
//! RMSE is itself noisy. Interpolation is linear in log(CPU) against log(RMSE) between the
//! two bracketing spp (the bench's [`time_to_rmse`]); a least-squares power law over all
//! points is printed as a check.

use crex_runtime::bench::target::time_to_rmse;
use crex_runtime::reference::Reference;
use crex_runtime::{RenderOptions, SampleBudget, Sampler, ScenePlan, builtin, render};
use std::time::Instant;

/// CPU seconds of this process so far (all threads, user + system), from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses and may contain spaces).
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the whole line: 12 and 13 after the name.
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("cbox", String::as_str);
    let max_spp: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(128);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let samplers: Vec<Sampler> = match args.get(3).map_or("sobol", String::as_str) {
        "sobol" => vec![Sampler::Sobol],
        "independent" => vec![Sampler::Independent],
        "both" => vec![Sampler::Sobol, Sampler::Independent],
        other => panic!("unknown sampler {other:?} (sobol, independent, both)"),
    };
    let scene = builtin::load(name).expect("built-in scene");
    let reference = Reference::load_builtin(name).expect("reference");
    println!(
        "{name}: {} threads; sampler, spp, CPU s, wall s, RMSE (mean of {seeds} seeds)",
        rayon::current_num_threads()
    );
    let mut points = vec![Vec::new(); samplers.len()];
    let full = ScenePlan::full(&scene);
    let mut spp = 4;
    while spp <= max_spp {
        let mut sums = vec![(0.0, 0.0, 0.0); samplers.len()];
        for seed in 0..seeds {
            for (k, &sampler) in samplers.iter().enumerate() {
                let options = RenderOptions {
                    seed: 1000 + seed,
                    sampler,
                    ..RenderOptions::default()
                };
                let (c0, w0) = (cpu_seconds(), Instant::now());
                let out = render(
                    &scene,
                    &full,
                    None,
                    &SampleBudget::Uniform(spp),
                    0..spp,
                    &options,
                )
                .expect("the full crex renders its scene");
                sums[k].0 += cpu_seconds() - c0;
                sums[k].1 += w0.elapsed().as_secs_f64();
                sums[k].2 += out.image.mse(&reference.image);
            }
        }
        let n = seeds as f64;
        for (k, &(cpu, wall, mse)) in sums.iter().enumerate() {
            let (cpu, wall, rmse) = (cpu / n, wall / n, (mse / n).sqrt());
            println!(
                "{:<12} {spp:5} {cpu:9.3} {wall:8.3} {rmse:.5}",
                format!("{:?}", samplers[k])
            );
            points[k].push((spp, cpu, rmse));
        }
        spp *= 2;
    }
    for (k, points) in points.iter().enumerate() {
        report(&format!("{:?}", samplers[k]), points);
    }
}

/// The interpolated and the fitted CPU time at the target RMSEs.
fn report(sampler: &str, points: &[(u32, f64, f64)]) {
    let cpu: Vec<(f64, f64)> = points.iter().map(|p| (p.1, p.2)).collect();
    let spp: Vec<(f64, f64)> = points.iter().map(|p| (f64::from(p.0), p.2)).collect();
    for target in [0.0233, 0.02] {
        match (time_to_rmse(&cpu, target), time_to_rmse(&spp, target)) {
            (Ok(cpu), Ok(spp)) => println!(
                "{sampler}: RMSE {target}: {cpu:.3} CPU-s (≈ {spp:.1} spp); {:.3}× Mitsuba's 2.07 CPU-s",
                cpu / 2.07
            ),
            (Err(why), _) | (_, Err(why)) => println!("{sampler}: RMSE {target}: {why}"),
        }
    }
    // Power-law fit log(rmse) = a + b·log(cpu) over all points.
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.1.ln(), y + p.2.ln()));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(xy, xx), p| {
        let (dx, dy) = (p.1.ln() - mx, p.2.ln() - my);
        (xy + dx * dy, xx + dx * dx)
    });
    let b = sxy / sxx;
    let a = my - b * mx;
    for target in [0.0233f64, 0.02] {
        println!(
            "{sampler}: fit rmse ∝ cpu^{b:.3}: RMSE {target} at {:.3} CPU-s",
            ((target.ln() - a) / b).exp()
        );
    }
}
