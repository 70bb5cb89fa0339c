//! The irradiance cache against path-traced `D`: time against error at equal time, across
//! accuracies, the importance-modulated cache against a uniform one, and 8×8-block error.
//!
//! `cargo bench -p crex-runtime --bench irradiance -- [--quick] [--out DIR]`
//!
//! Per scene (cbox, cbox-spheres, corridor), crex `(DGSTRM)*`, a saliency map of the scene
//! for the attended region (I ≥ 0.5) and the modulation:
//! * a reference: the uncached render at `REF_SPP` samples in two halves of other seeds
//!   (its per-pixel noise from their difference): the image the cache converges to;
//! * path-traced rows at several spp, cached rows at several accuracies and spp; every row
//!   rendered `REPEATS` times, the repeats going round the rows, the median wall time
//!   reported (the cache's build included);
//! * each cached row's error against the path-traced error at the same time, interpolated
//!   log-log between the path-traced rows that bracket it;
//! * block error: per 8×8 block and channel z = mean difference / its noise (the
//!   reference's plus the row's own, from a second render of another seed); for an unbiased
//!   image z is about N(0, 1), blotches show as |z| > 3.
//!
//! With `--out DIR` (relative to the workspace root: cargo runs benches in the package's
//! folder) the tables go to `DIR/irradiance-results.md` and the plot to
//! `DIR/irradiance-time-error.svg` (written together or not at all).

use crex_runtime::film::Image;
use crex_runtime::importance::{Context, ImportanceMap, Source, Viewing};
use crex_runtime::irradiance::{CacheSettings, render_cached};
use crex_runtime::metrics::{self, ATTENDED, DEFAULT_PPD, Errors};
use crex_runtime::output::Outputs;
use crex_runtime::scene::builtin;
use crex_runtime::{RenderOptions, SampleBudget, Scene, ScenePlan, render};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

const REPEATS: usize = 3;

#[derive(Clone, Debug)]
enum Kind {
    PathTraced,
    Cached(CacheSettings),
}

#[derive(Clone, Debug)]
struct Row {
    label: String,
    kind: Kind,
    spp: u32,
    times: Vec<f64>,
    records: usize,
    errors: Option<Errors>,
    blocks: Option<(f64, f64)>,
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run(
    scene: &Scene,
    plan: &ScenePlan,
    map: &ImportanceMap,
    row: &Row,
    options: &RenderOptions,
) -> (Image, f64, usize) {
    let start = Instant::now();
    let budget = SampleBudget::Uniform(row.spp);
    match &row.kind {
        Kind::PathTraced => {
            let out = render(scene, plan, Some(map), &budget, 0..row.spp, options).unwrap();
            (out.image, start.elapsed().as_secs_f64(), 0)
        }
        Kind::Cached(s) => {
            let out =
                render_cached(scene, plan, Some(map), &budget, 0..row.spp, options, s).unwrap();
            let n = out.cache.record_count();
            (out.rendered.image, start.elapsed().as_secs_f64(), n)
        }
    }
}

/// Share of attended 8×8 blocks (and channels) with |z| > 3, and mean z² over them.
fn block_error(
    image: &Image,
    second: &Image,
    reference: &Image,
    ref_var: &Image,
    map: &ImportanceMap,
) -> (f64, f64) {
    let (w, h) = (image.width, image.height);
    let (mut over, mut z2, mut n) = (0usize, 0.0f64, 0usize);
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let mut attended = 0;
            let mut d = [0.0f64; 3];
            let mut v = [0.0f64; 3];
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    let i = y * w + x;
                    attended += usize::from(map.get(i as u32) >= ATTENDED);
                    for c in 0..3 {
                        let a = f64::from(image.pixels[i][c]);
                        let b = f64::from(second.pixels[i][c]);
                        d[c] += a - f64::from(reference.pixels[i][c]);
                        // The row's own variance from two independent renders, plus the
                        // reference's.
                        v[c] += (a - b) * (a - b) / 2.0 + f64::from(ref_var.pixels[i][c]);
                    }
                }
            }
            if attended * 2 < 64 {
                continue;
            }
            for c in 0..3 {
                let z = (d[c] / 64.0) / (v[c] / 4096.0).sqrt().max(1e-12);
                over += usize::from(z.abs() > 3.0);
                z2 += z * z;
                n += 1;
            }
        }
    }
    let n = n.max(1) as f64;
    (over as f64 / n, z2 / n)
}

/// log-log interpolation of the path-traced `value` at time `t` (None outside their range).
fn at_time(pt: &[(f64, f64)], t: f64) -> Option<f64> {
    pt.windows(2).find_map(|w| {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        (t0 <= t && t <= t1).then(|| {
            let f = (t.ln() - t0.ln()) / (t1.ln() - t0.ln());
            (e0.ln() + f * (e1.ln() - e0.ln())).exp()
        })
    })
}

struct SceneResult {
    name: String,
    size: (u32, u32),
    rows: Vec<Row>,
}

fn bench_scene(name: &str, size: (u32, u32), quick: bool, modulation: bool) -> SceneResult {
    let (scene, tags) = builtin::load_with_tags(name).unwrap();
    let plan = ScenePlan::full(&scene);
    let options = RenderOptions {
        size: Some(size),
        ..RenderOptions::default()
    };
    let map = Source::Saliency
        .evaluate(&Context {
            scene: &scene,
            plan: &plan,
            tags: &tags,
            viewing: Viewing::default(),
            options: &options,
            history: None,
        })
        .unwrap()
        .map;
    let ref_spp = if quick { 128 } else { 1024 };
    eprintln!("{name}: reference at {ref_spp} spp");
    let half = |seed: u64| {
        let o = RenderOptions {
            seed,
            ..options.clone()
        };
        render(
            &scene,
            &plan,
            Some(&map),
            &SampleBudget::Uniform(ref_spp / 2),
            0..ref_spp / 2,
            &o,
        )
        .unwrap()
        .image
    };
    let (a, b) = (half(1001), half(1002));
    let mut reference = a.clone();
    let mut ref_var = a.clone();
    for i in 0..a.pixels.len() {
        for c in 0..3 {
            let (x, y) = (a.pixels[i][c], b.pixels[i][c]);
            reference.pixels[i][c] = 0.5 * (x + y);
            ref_var.pixels[i][c] = 0.25 * (x - y) * (x - y);
        }
    }
    let mut rows = Vec::new();
    let pt_spp: &[u32] = if quick {
        &[4, 16]
    } else {
        &[4, 8, 16, 32, 64, 128]
    };
    for &spp in pt_spp {
        rows.push(Row {
            label: format!("path-traced D, {spp} spp"),
            kind: Kind::PathTraced,
            spp,
            times: Vec::new(),
            records: 0,
            errors: None,
            blocks: None,
        });
    }
    let accuracies: &[f32] = if quick { &[0.2] } else { &[0.4, 0.2, 0.1] };
    let ic_spp: &[u32] = if quick { &[4] } else { &[4, 16] };
    for &a in accuracies {
        for &spp in ic_spp {
            rows.push(Row {
                label: format!("cache a = {a} (spread 1), {spp} spp"),
                kind: Kind::Cached(CacheSettings {
                    accuracy: a,
                    spread: 1.0,
                    ..CacheSettings::default()
                }),
                spp,
                times: Vec::new(),
                records: 0,
                errors: None,
                blocks: None,
            });
        }
    }
    if modulation {
        for &a in if quick {
            &[0.1f32][..]
        } else {
            &[0.2, 0.1, 0.05][..]
        } {
            rows.push(Row {
                label: format!("cache a = {a} (spread 4), 16 spp"),
                kind: Kind::Cached(CacheSettings {
                    accuracy: a,
                    spread: 4.0,
                    ..CacheSettings::default()
                }),
                spp: 16,
                times: Vec::new(),
                records: 0,
                errors: None,
                blocks: None,
            });
        }
    }
    for repeat in 0..REPEATS {
        for row in rows.iter_mut() {
            let (image, t, records) = run(&scene, &plan, &map, row, &options);
            row.times.push(t);
            row.records = records;
            if repeat == 0 {
                let other = RenderOptions {
                    seed: 7,
                    ..options.clone()
                };
                let (second, _, _) = run(&scene, &plan, &map, row, &other);
                row.errors = Some(
                    metrics::compare(
                        &image,
                        &reference,
                        Some(&ref_var),
                        Some(map.values()),
                        DEFAULT_PPD,
                    )
                    .unwrap(),
                );
                row.blocks = Some(block_error(&image, &second, &reference, &ref_var, &map));
                eprintln!("{name}: {} {:.3} s", row.label, t);
            }
        }
    }
    SceneResult {
        name: name.into(),
        size,
        rows,
    }
}

fn tables(results: &[SceneResult]) -> String {
    let mut s = String::new();
    for r in results {
        let pt: Vec<(f64, f64, f64, f64, f64)> = r
            .rows
            .iter()
            .filter(|row| matches!(row.kind, Kind::PathTraced))
            .map(|row| {
                let e = row.errors.unwrap();
                let att = e.attended.unwrap_or(e.overall);
                (
                    median(&row.times),
                    e.overall.rmse,
                    e.overall.relmse,
                    e.overall.flip,
                    att.rmse,
                )
            })
            .collect();
        let curve = |f: fn(&(f64, f64, f64, f64, f64)) -> f64| -> Vec<(f64, f64)> {
            pt.iter().map(|p| (p.0, f(p))).collect()
        };
        let (c_rmse, c_rel, c_flip, c_att) = (
            curve(|p| p.1),
            curve(|p| p.2),
            curve(|p| p.3),
            curve(|p| p.4),
        );
        let _ = writeln!(
            s,
            "\n### {} ({}×{}, crex `(DGSTRM)*`, saliency map)\n",
            r.name, r.size.0, r.size.1
        );
        let _ = writeln!(
            s,
            "| row | median s | records | RMSE | relMSE | ꟻLIP | RMSE attended | RMSE ÷ path-traced at equal time | relMSE ÷ | ꟻLIP ÷ | attended RMSE ÷ | attended blocks \\|z\\| > 3 | attended block mean z² |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for row in &r.rows {
            let e = row.errors.unwrap();
            let att = e.attended.unwrap_or(e.overall);
            let t = median(&row.times);
            let ratio = |curve: &[(f64, f64)], v: f64| match at_time(curve, t) {
                Some(p) if matches!(row.kind, Kind::Cached(_)) => format!("{:.2}", v / p),
                _ => "—".into(),
            };
            let (over, z2) = row.blocks.unwrap();
            let _ = writeln!(
                s,
                "| {} | {:.3} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {} | {} | {} | {:.1} % | {:.2} |",
                row.label,
                t,
                row.records,
                e.overall.rmse,
                e.overall.relmse,
                e.overall.flip,
                att.rmse,
                ratio(&c_rmse, e.overall.rmse),
                ratio(&c_rel, e.overall.relmse),
                ratio(&c_flip, e.overall.flip),
                ratio(&c_att, att.rmse),
                100.0 * over,
                z2
            );
        }
    }
    s
}

/// RMSE against time, log-log, one panel per scene.
fn svg(results: &[SceneResult]) -> String {
    let (pw, ph, m) = (300.0, 220.0, 45.0);
    let width = results.len() as f64 * (pw + m) + m;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
        ph + 2.0 * m + 20.0
    );
    for (k, r) in results.iter().enumerate() {
        let x0 = m + k as f64 * (pw + m);
        let y0 = m;
        let pts: Vec<(f64, f64, bool, bool)> = r
            .rows
            .iter()
            .map(|row| {
                let spread = matches!(&row.kind, Kind::Cached(c) if c.spread > 1.0);
                (
                    median(&row.times),
                    row.errors.unwrap().overall.rmse,
                    matches!(row.kind, Kind::Cached(_)),
                    spread,
                )
            })
            .collect();
        let (tmin, tmax) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (emin, emax) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let sx = |t: f64| x0 + (t.ln() - tmin.ln()) / (tmax.ln() - tmin.ln()).max(1e-9) * pw;
        let sy = |e: f64| y0 + ph - (e.ln() - emin.ln()) / (emax.ln() - emin.ln()).max(1e-9) * ph;
        let _ = writeln!(
            s,
            "<rect x=\"{x0}\" y=\"{y0}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#888\"/>\n<text x=\"{x0}\" y=\"{}\">{} — RMSE (log) against median seconds (log, {:.2} to {:.2} s)</text>\n<text x=\"{x0}\" y=\"{}\">RMSE {:.4} to {:.4}</text>",
            y0 - 8.0,
            r.name,
            tmin,
            tmax,
            y0 + ph + 14.0,
            emin,
            emax
        );
        let pt: Vec<String> = pts
            .iter()
            .filter(|p| !p.2)
            .map(|p| format!("{:.1},{:.1}", sx(p.0), sy(p.1)))
            .collect();
        let _ = writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"#444\"/>",
            pt.join(" ")
        );
        for p in &pts {
            let colour = match (p.2, p.3) {
                (false, _) => "#444",
                (true, false) => "#1f77b4",
                (true, true) => "#d62728",
            };
            let _ = writeln!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"{colour}\"/>",
                sx(p.0),
                sy(p.1)
            );
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{m}\" y=\"{}\">grey: path-traced D (line through spp); blue: uniform cache; red: importance-modulated cache (spread 4)</text>\n</svg>",
        ph + 2.0 * m + 10.0
    );
    s
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .map(|d| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(d));
    let results = vec![
        bench_scene("cbox", (96, 96), quick, false),
        bench_scene("cbox-spheres", (96, 96), quick, false),
        bench_scene("corridor", (128, 96), quick, true),
    ];
    let text = tables(&results);
    println!("{text}");
    if let Some(dir) = out {
        let mut o = Outputs::new();
        let header = format!(
            "<!-- written by `cargo bench -p crex-runtime --bench irradiance -- --out docs`{} -->\n",
            if quick { " --quick" } else { "" }
        );
        o.stage(&dir.join("irradiance-results.md"), |f| {
            f.write_all(header.as_bytes())
                .and_then(|_| f.write_all(text.as_bytes()))
                .map_err(|e| e.to_string())
        })
        .unwrap();
        let plot = svg(&results);
        o.stage(&dir.join("irradiance-time-error.svg"), |f| {
            f.write_all(plot.as_bytes()).map_err(|e| e.to_string())
        })
        .unwrap();
        o.commit().unwrap();
    }
}
