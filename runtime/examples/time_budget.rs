//! The seed paper's Figure 5 under time constraints (§3.2.1): the rays-per-pixel policy
//! (at most 16 rays per pixel, gold crex), the component policy (4 rays per pixel,
//! `MT{TRSGD}3`) and the combined policy, each given a fraction of the gold render's time
//! (gold: `MT(TRSGD)3` at 16 spp), with saliency importance; errors against the gold crex
//! converged, overall and on attended pixels. Also the cost model's predicted against
//! measured time of uniform renders.
//!
//! cargo run --release -p crex-runtime --example time_budget -- OUT_DIR [repeats] [reference-spp]
//! cargo run --release -p crex-runtime --example time_budget -- --cost-model OUT_DIR [repeats]
//!
//! With `--cost-model`, only the cost model's table is measured and written.
//!
//! Writes `OUT_DIR/time-budget-figure5.md` (the tables), `OUT_DIR/time-budget-figure5.svg`
//! (attended RMSE against budget) and `OUT_DIR/time-budget-cost-model.md`. Every run is timed
//! from before its importance map to the end of its last piece; the worst overrun over all
//! runs is reported. Repeats are interleaved (every budget and policy once, then again), and
//! errors and times are medians over them. Two threads, as the documentation's measurements.

use std::fmt::Write as _;
use std::time::Instant;

use crex_runtime::cost::CostModel;
use crex_runtime::importance::{Context, Source, Viewing};
use crex_runtime::metrics::{self, Errors};
use crex_runtime::render::{RenderOptions, SampleBudget, render};
use crex_runtime::schedule::{Policy, TimeBudget, render_scheduled};
use crex_runtime::{ImportanceMap, Scene, ScenePlan};

const THREADS: usize = 2;
const GOLD: &str = "MT(TRSGD)3";
const SELECTIVE: &str = "MT{TRSGD}3";
const GOLD_SPP: u32 = 16;
const FRACTIONS: [f64; 6] = [0.05, 0.1, 0.25, 0.5, 0.75, 1.0];

struct Setup {
    name: &'static str,
    size: (u32, u32),
}

const SCENES: [Setup; 2] = [
    Setup {
        name: "corridor",
        size: (320, 240),
    },
    Setup {
        name: "cbox-spheres",
        size: (256, 256),
    },
];

fn policies() -> [(Policy, &'static str); 3] {
    [
        (
            Policy::Rays {
                max: 16,
                by_importance: true,
            },
            GOLD,
        ),
        (Policy::Components { rpp: 4 }, SELECTIVE),
        (Policy::Combined { max: 16 }, SELECTIVE),
    ]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn saliency(scene: &Scene, plan: &ScenePlan, options: &RenderOptions) -> ImportanceMap {
    let tags = crex_runtime::scene::file::ObjectTags::default();
    let cx = Context {
        scene,
        plan,
        tags: &tags,
        viewing: Viewing::default(),
        options,
        history: None,
    };
    let source: Source = "saliency".parse().expect("a source");
    source.evaluate(&cx).expect("saliency").map
}

struct Run {
    fraction: f64,
    policy: &'static str,
    seconds: f64,
    errors: Errors,
    mean_rpp: f64,
}

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    let cost_only = args.next_if(|a| a == "--cost-model").is_some();
    let out = std::path::PathBuf::from(args.next().expect("usage: time_budget OUT_DIR"));
    let repeats: usize = args.next().map_or(3, |s| s.parse().expect("repeats"));
    if cost_only {
        let cost_table = cost_model_table(repeats);
        std::fs::write(out.join("time-budget-cost-model.md"), cost_table).expect("write");
        return;
    }
    let reference_spp: u32 = args.next().map_or(256, |s| s.parse().expect("spp"));
    let mut table = String::new();
    let cost_table = cost_model_table(repeats);
    let mut svg_series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut worst = (f64::NEG_INFINITY, String::new());
    let started = chrono_now();
    for setup in &SCENES {
        let scene = crex_runtime::builtin::load(setup.name).expect("built-in");
        let options = RenderOptions {
            size: Some(setup.size),
            threads: Some(THREADS),
            ..RenderOptions::default()
        };
        let bind = |c: &str| ScenePlan::bind(&scene, &crex::check_str(c).expect("valid"));
        let (gold, selective) = (bind(GOLD), bind(SELECTIVE));
        let (w, h) = setup.size;
        eprintln!("{}: reference at {reference_spp} spp", setup.name);
        let reference = render(
            &scene,
            &gold,
            None,
            &SampleBudget::Uniform(reference_spp),
            0..reference_spp,
            &options,
        )
        .expect("renders")
        .image;
        let gold_times: Vec<f64> = (0..repeats)
            .map(|_| {
                render(
                    &scene,
                    &gold,
                    None,
                    &SampleBudget::Uniform(GOLD_SPP),
                    0..GOLD_SPP,
                    &options,
                )
                .expect("renders")
                .seconds
            })
            .collect();
        let gold_seconds = median(gold_times);
        // The attended mask: the saliency map (the same for every policy: of the snapshot
        // of the selective crex's pre-selective part).
        let mask = saliency(&scene, &selective, &options);
        let mut runs: Vec<Run> = Vec::new();
        for _ in 0..repeats {
            for &fraction in &FRACTIONS {
                for (policy, crex) in policies() {
                    let plan = if crex == GOLD { &gold } else { &selective };
                    let seconds = fraction * gold_seconds;
                    let budget = TimeBudget {
                        start: Instant::now(),
                        seconds,
                        reserve: 0.0,
                    };
                    let map = saliency(&scene, &selective, &options);
                    let done = render_scheduled(
                        &scene,
                        plan,
                        Some(&map),
                        policy,
                        &budget,
                        &options,
                        &mut |_, _, _| {},
                        &mut |_, _| Ok(()),
                    );
                    let elapsed = budget.start.elapsed().as_secs_f64();
                    let done = match done {
                        Ok(d) => d,
                        Err(e) => {
                            eprintln!("{} {fraction} {}: {e}", setup.name, policy.name());
                            continue;
                        }
                    };
                    let over = elapsed / seconds - 1.0;
                    if over > worst.0 {
                        worst = (
                            over,
                            format!(
                                "{} at {:.0}% ({seconds:.3} s), {}: {elapsed:.3} s",
                                setup.name,
                                fraction * 100.0,
                                policy.name()
                            ),
                        );
                    }
                    let ppd = Viewing::default().pixels_per_degree(w) as f32;
                    let errors =
                        metrics::compare(&done.image, &reference, None, Some(mask.values()), ppd)
                            .expect("same size");
                    let n = done.counts.len() as f64;
                    runs.push(Run {
                        fraction,
                        policy: policy.name(),
                        seconds: elapsed,
                        errors,
                        mean_rpp: done.counts.iter().map(|&c| f64::from(c)).sum::<f64>() / n,
                    });
                    eprintln!(
                        "{} {:.0}% {}: {elapsed:.3} / {seconds:.3} s",
                        setup.name,
                        fraction * 100.0,
                        policy.name()
                    );
                }
            }
        }
        writeln!(
            table,
            "\n### {} {w}×{h}, gold `{GOLD}` at {GOLD_SPP} spp: {gold_seconds:.3} s (median of {repeats})\n",
            setup.name
        )
        .unwrap();
        writeln!(
            table,
            "| budget | policy | wall (s) | mean rays/pixel | RMSE | relMSE | ꟻLIP | attended RMSE | attended relMSE | attended ꟻLIP |\n|---|---|---|---|---|---|---|---|---|---|"
        )
        .unwrap();
        for &fraction in &FRACTIONS {
            for (policy, _) in policies() {
                let of: Vec<&Run> = runs
                    .iter()
                    .filter(|r| r.fraction == fraction && r.policy == policy.name())
                    .collect();
                if of.is_empty() {
                    writeln!(
                        table,
                        "| {:.0}% | {} | refused: the budget holds no base pass | | | | | | | |",
                        fraction * 100.0,
                        policy.name()
                    )
                    .unwrap();
                    continue;
                }
                let m = |f: &dyn Fn(&Run) -> f64| median(of.iter().map(|r| f(r)).collect());
                let att = |f: &dyn Fn(&metrics::RegionErrors) -> f64| {
                    m(&|r: &Run| r.errors.attended.as_ref().map_or(f64::NAN, f))
                };
                writeln!(
                    table,
                    "| {:.0}% ({:.3} s) | {} | {:.3} | {:.2} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                    fraction * 100.0,
                    fraction * gold_seconds,
                    policy.name(),
                    m(&|r| r.seconds),
                    m(&|r| r.mean_rpp),
                    m(&|r| r.errors.overall.rmse),
                    m(&|r| r.errors.overall.relmse),
                    m(&|r| r.errors.overall.flip),
                    att(&|e| e.rmse),
                    att(&|e| e.relmse),
                    att(&|e| e.flip),
                )
                .unwrap();
            }
        }
        for (policy, _) in policies() {
            let points: Vec<(f64, f64)> = FRACTIONS
                .iter()
                .filter_map(|&f| {
                    let v: Vec<f64> = runs
                        .iter()
                        .filter(|r| r.fraction == f && r.policy == policy.name())
                        .filter_map(|r| r.errors.attended.as_ref().map(|e| e.rmse))
                        .collect();
                    (!v.is_empty()).then(|| (f, median(v)))
                })
                .collect();
            svg_series.push((format!("{} {}", setup.name, policy.name()), points));
        }
    }
    let header = format!(
        "Generated by `cargo run --release -p crex-runtime --example time_budget -- docs {repeats} {reference_spp}` ({started}), {THREADS} threads. Worst budget overrun over all runs: {:+.1}% ({}).\n",
        worst.0 * 100.0,
        worst.1
    );
    std::fs::write(
        out.join("time-budget-figure5.md"),
        format!("{header}{table}"),
    )
    .expect("write");
    std::fs::write(out.join("time-budget-cost-model.md"), cost_table).expect("write");
    std::fs::write(out.join("time-budget-figure5.svg"), svg(&svg_series)).expect("write");
    eprintln!("{header}");
}

/// The cost model's predictions against measured uniform renders on every built-in scene,
/// as `crex dry-run --scene S --threads 2` predicts them (a probe of 3 renders taking at
/// least 0.1 s each). Each repeat probes and renders every case once, interleaved;
/// predictions and times are medians, and the fastest of each (the machine's least
/// disturbed probe against its least disturbed render) are compared too.
fn cost_model_table(repeats: usize) -> String {
    const CASES: [(&str, u32); 4] = [
        (GOLD, 1),
        (GOLD, GOLD_SPP),
        ("(DGSTRM)*", 4),
        ("T{RSGM}", 4),
    ];
    let mut table = format!(
        "| scene | crex | spp | predicted (s, median of {repeats}) | measured (s, median of {repeats}) | predicted / measured | fastest predicted / fastest measured |\n|---|---|---|---|---|---|---|\n"
    );
    let mut worst: f64 = 0.0;
    let mut worst_fastest: f64 = 0.0;
    let fastest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    for name in crex_runtime::builtin::NAMES {
        let scene = crex_runtime::builtin::load(name).expect("built-in");
        let size = SCENES
            .iter()
            .find(|s| s.name == name)
            .map_or((256, 256), |s| s.size);
        let options = RenderOptions {
            size: Some(size),
            threads: Some(THREADS),
            ..RenderOptions::default()
        };
        let probe_options = RenderOptions {
            seed: 1,
            ..options.clone()
        };
        let depth = crex_runtime::cost::dry_run_depth(&scene, &options);
        let plans: Vec<ScenePlan> = CASES
            .iter()
            .map(|(c, _)| ScenePlan::bind(&scene, &crex::check_str(c).expect("valid")))
            .collect();
        let mut predicted = vec![Vec::new(); CASES.len()];
        let mut measured = vec![Vec::new(); CASES.len()];
        for _ in 0..repeats {
            let (model, _) = CostModel::probe(&scene, 0.1, 3, &probe_options).expect("probe");
            for (i, ((_, spp), plan)) in CASES.iter().zip(&plans).enumerate() {
                let camera = u64::from(size.0) * u64::from(size.1) * u64::from(*spp);
                predicted[i].push(
                    model
                        .predict(
                            plan.plan(),
                            plan.graph(),
                            depth,
                            crex::verify::dry_run::Importance::Fixed(crex::plan::Ratio::ONE),
                            camera,
                        )
                        .expect("dry run")
                        .seconds,
                );
                measured[i].push(
                    render(
                        &scene,
                        plan,
                        None,
                        &SampleBudget::Uniform(*spp),
                        0..*spp,
                        &options,
                    )
                    .expect("renders")
                    .seconds,
                );
            }
        }
        for (i, (crex, spp)) in CASES.iter().enumerate() {
            let (p, m) = (median(predicted[i].clone()), median(measured[i].clone()));
            let f = fastest(&predicted[i]) / fastest(&measured[i]);
            worst = worst.max((p / m - 1.0).abs());
            worst_fastest = worst_fastest.max((f - 1.0).abs());
            writeln!(
                table,
                "| {name} {}×{} | `{crex}` | {spp} | {p:.3} | {m:.3} | {:.2} | {f:.2} |",
                size.0,
                size.1,
                p / m
            )
            .unwrap();
            eprintln!("cost model {name} {crex} {spp}: {p:.3} / {m:.3}");
        }
    }
    writeln!(
        table,
        "\nLargest |predicted / measured − 1| over the table: {:.1}% of the medians, {:.1}% of the fastest.",
        worst * 100.0,
        worst_fastest * 100.0
    )
    .unwrap();
    table
}

fn chrono_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = secs / 86_400;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Attended RMSE against the budget (share of gold's time), one line per scene and policy,
/// on a log error axis.
fn svg(series: &[(String, Vec<(f64, f64)>)]) -> String {
    let (w, h, left, bottom, top, right) = (720.0, 420.0, 70.0, 50.0, 20.0, 230.0);
    let values: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .log10()
        .floor();
    let hi = values
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .log10()
        .ceil();
    let hi = if hi <= lo { lo + 1.0 } else { hi };
    let x = |f: f64| left + f * (w - left - right);
    let y = |v: f64| top + (hi - v.log10()) / (hi - lo) * (h - top - bottom);
    let colours = ["#1f77b4", "#d62728", "#2ca02c"];
    let dashes = ["", "6,4"];
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    let (x0, x1, y0, y1) = (x(0.0), x(1.0), y(10f64.powf(lo)), y(10f64.powf(hi)));
    writeln!(
        s,
        "<line x1=\"{x0}\" y1=\"{y0}\" x2=\"{x1}\" y2=\"{y0}\" stroke=\"black\"/>"
    )
    .unwrap();
    writeln!(
        s,
        "<line x1=\"{x0}\" y1=\"{y0}\" x2=\"{x0}\" y2=\"{y1}\" stroke=\"black\"/>"
    )
    .unwrap();
    for f in FRACTIONS {
        let px = x(f);
        writeln!(
            s,
            "<text x=\"{px}\" y=\"{}\" text-anchor=\"middle\">{:.0}%</text>",
            y0 + 18.0,
            f * 100.0
        )
        .unwrap();
    }
    let mut e = lo;
    while e <= hi {
        let py = y(10f64.powf(e));
        writeln!(
            s,
            "<text x=\"{}\" y=\"{py}\" text-anchor=\"end\">1e{e}</text><line x1=\"{x0}\" y1=\"{py}\" x2=\"{x1}\" y2=\"{py}\" stroke=\"#ddd\"/>",
            x0 - 6.0
        )
        .unwrap();
        e += 1.0;
    }
    writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">budget (share of the gold render's time)</text>",
        (x0 + x1) / 2.0,
        h - 10.0
    )
    .unwrap();
    writeln!(
        s,
        "<text x=\"16\" y=\"{}\" transform=\"rotate(-90 16 {})\" text-anchor=\"middle\">attended RMSE</text>",
        (y0 + y1) / 2.0,
        (y0 + y1) / 2.0
    )
    .unwrap();
    for (i, (name, points)) in series.iter().enumerate() {
        let colour = colours[i % 3];
        let dash = dashes[(i / 3) % 2];
        let path: Vec<String> = points
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|&(f, v)| format!("{:.1},{:.1}", x(f), y(v)))
            .collect();
        writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/>",
            path.join(" ")
        )
        .unwrap();
        let ly = top + 18.0 * i as f64 + 10.0;
        writeln!(
            s,
            "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/><text x=\"{}\" y=\"{}\">{name}</text>",
            w - right + 10.0,
            w - right + 40.0,
            w - right + 46.0,
            ly + 4.0
        )
        .unwrap();
    }
    s.push_str("</svg>\n");
    s
}
