//! The bench's outputs: `results.csv`, `results.json`, the plot(s), the table on stdout,
//! time-to-error interpolation, and the paper-style Markdown table.

use super::{Args, Config, Outcome, Role, Row, plot};
use crate::{Io, UsageError};
use crex_runtime::film::write_atomically;
use crex_runtime::metrics::{ATTENDED, REL_EPSILON, RegionErrors};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Fills in each row's speed-up: the baseline's (gold's, else the first crex's) time at the
/// same scene and spp over the row's. Time budgets have no speed-up: the time is the level.
pub fn speedups(rows: &mut [Row], configs: &[Config]) {
    let Some(base) = configs.first().map(|c| c.label.clone()) else {
        return;
    };
    let times: Vec<(String, u32, f64)> = rows
        .iter()
        .filter(|r| r.label == base && r.budget.is_none())
        .map(|r| (r.scene.clone(), r.spp, r.seconds))
        .collect();
    for r in rows.iter_mut().filter(|r| r.budget.is_none()) {
        r.speedup = times
            .iter()
            .find(|(s, spp, _)| *s == r.scene && *spp == r.spp)
            .map(|(_, _, t)| t / r.seconds);
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

const REGION_COLUMNS: [&str; 5] = ["rmse", "relmse", "flip", "mse", "corrected_mse"];

fn region_cells(r: Option<&RegionErrors>) -> Vec<String> {
    match r {
        Some(r) => vec![
            num(r.rmse),
            num(r.relmse),
            num(r.flip),
            num(r.mse),
            opt(r.corrected_mse),
        ],
        None => vec![String::new(); REGION_COLUMNS.len()],
    }
}

/// The CSV: one row per configuration and level; masked columns with an importance map.
pub fn csv(outcome: &Outcome) -> String {
    let mut header: Vec<String> = [
        "scene",
        "crex",
        "role",
        "spp",
        "budget_seconds",
        "seconds",
        "cpu_seconds",
        "repeats",
        "speedup",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend(REGION_COLUMNS.iter().map(|s| s.to_string()));
    if outcome.masked {
        for region in ["attended", "elsewhere"] {
            header.extend(REGION_COLUMNS.iter().map(|c| format!("{c}_{region}")));
        }
    }
    let mut out = header.join(",");
    out.push('\n');
    for r in &outcome.rows {
        let mut cells = vec![
            csv_field(&r.scene),
            csv_field(&r.label),
            r.role.name().to_string(),
            r.spp.to_string(),
            opt(r.budget),
            num(r.seconds),
            num(r.cpu_seconds),
            r.repeats.to_string(),
            opt(r.speedup),
        ];
        cells.extend(region_cells(Some(&r.errors.overall)));
        if outcome.masked {
            cells.extend(region_cells(r.errors.attended.as_ref()));
            cells.extend(region_cells(r.errors.elsewhere.as_ref()));
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn finite(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn region_json(r: Option<&RegionErrors>) -> Value {
    match r {
        Some(r) => json!({
            "pixels": r.pixels,
            "rmse": finite(r.rmse),
            "relmse": finite(r.relmse),
            "flip": finite(r.flip),
            "mse": finite(r.mse),
            "corrected_mse": r.corrected_mse.map(finite),
        }),
        None => Value::Null,
    }
}

/// Time to reach `target` RMSE for one configuration's rows: log–log interpolation between
/// the two levels (ordered by time) whose RMSEs bracket it. `Err` says why there is none.
pub fn time_to_rmse(points: &[(f64, f64)], target: f64) -> Result<f64, String> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(t, e)| *t > 0.0 && *e > 0.0 && t.is_finite() && e.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    for w in p.windows(2) {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        if (e0 - target) * (e1 - target) <= 0.0 && e0 != e1 {
            let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            return Ok((t0.ln() + f * (t1.ln() - t0.ln())).exp());
        }
        if e0 == target {
            return Ok(t0);
        }
    }
    let (lo, hi) = p.iter().fold((f64::INFINITY, 0.0f64), |(l, h), (_, e)| {
        (l.min(*e), h.max(*e))
    });
    if p.is_empty() {
        Err("no measurable levels".into())
    } else {
        Err(format!(
            "not bracketed: the levels reach RMSE {lo:.3e} to {hi:.3e}"
        ))
    }
}

fn targets(outcome: &Outcome, target: f64) -> Vec<(String, String, Result<f64, String>)> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in &outcome.rows {
        let k = (r.scene.clone(), r.label.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(scene, label)| {
            let points: Vec<(f64, f64)> = outcome
                .rows
                .iter()
                .filter(|r| r.scene == scene && r.label == label)
                .map(|r| (r.seconds, r.errors.overall.rmse))
                .collect();
            let t = time_to_rmse(&points, target);
            (scene, label, t)
        })
        .collect()
}

/// The machine, for the records: CPU model and cores the process may use.
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "{model}, {cores} cores available, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The command that reproduces this run (from the parsed options, so it is what ran).
pub fn command_line(args: &Args) -> String {
    let mut parts = vec!["crex".to_string(), "bench".to_string()];
    let mut flag = |name: &str, value: &str| {
        parts.push(name.to_string());
        parts.push(quote(value));
    };
    for s in &args.scene {
        flag("--scene", s);
    }
    if let Some(g) = &args.gold {
        flag("--gold", g);
    }
    for c in &args.crex {
        flag("--crex", c);
    }
    if let Some(t) = &args.time_list {
        flag("--time-list", t);
    } else {
        flag(
            "--spp-list",
            args.spp_list.as_deref().unwrap_or("1,4,16,64"),
        );
    }
    if let Some(s) = &args.size {
        flag("--size", s);
    }
    if let Some(d) = args.max_depth {
        flag("--max-depth", &d.to_string());
    }
    flag("--seed", &args.seed.to_string());
    flag("--repeat", &args.repeat.to_string());
    if let Some(r) = &args.reference {
        flag("--reference", &r.display().to_string());
    }
    if let Some(n) = args.reference_spp {
        flag("--reference-spp", &n.to_string());
    }
    if let Some(i) = &args.importance.importance {
        flag("--importance", i);
    }
    for p in &args.peer {
        flag("--peer", p);
    }
    if let Some(t) = &args.table {
        flag("--table", &t.display().to_string());
    }
    flag("--out", &args.out.display().to_string());
    parts.join(" ")
}

fn fmt_e(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "–".into()
    }
}

/// The table printed on stdout.
pub fn text_table(outcome: &Outcome) -> String {
    let many = outcome.references.len() > 1;
    let mut header = vec![];
    if many {
        header.push("scene".to_string());
    }
    header.extend(
        [
            "crex",
            "spp",
            "wall s",
            "cpu s",
            "speed-up",
            "RMSE",
            "relMSE",
            "FLIP",
            "MSE-noise",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    if outcome.masked {
        header.extend(
            ["RMSE att", "RMSE else", "FLIP att", "FLIP else"]
                .iter()
                .map(|s| s.to_string()),
        );
    }
    let mut lines = vec![header];
    for r in &outcome.rows {
        let mut l = vec![];
        if many {
            l.push(r.scene.clone());
        }
        let label = if r.role == Role::Gold {
            format!("{} (gold)", r.label)
        } else {
            r.label.clone()
        };
        l.extend([
            label,
            r.spp.to_string(),
            format!("{:.3}", r.seconds),
            format!("{:.3}", r.cpu_seconds),
            r.speedup
                .map(|s| format!("{s:.2}x"))
                .unwrap_or_else(|| "–".into()),
            fmt_e(r.errors.overall.rmse),
            fmt_e(r.errors.overall.relmse),
            format!("{:.4}", r.errors.overall.flip),
            r.errors.overall.corrected_mse.map_or("–".into(), fmt_e),
        ]);
        if outcome.masked {
            let a = r.errors.attended.as_ref();
            let e = r.errors.elsewhere.as_ref();
            l.extend([
                a.map_or("–".into(), |x| fmt_e(x.rmse)),
                e.map_or("–".into(), |x| fmt_e(x.rmse)),
                a.map_or("–".into(), |x| format!("{:.4}", x.flip)),
                e.map_or("–".into(), |x| format!("{:.4}", x.flip)),
            ]);
        }
        lines.push(l);
    }
    let cols = lines[0].len();
    let widths: Vec<usize> = (0..cols)
        .map(|c| {
            lines
                .iter()
                .map(|l| l[c].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for l in &lines {
        let cells: Vec<String> = l
            .iter()
            .enumerate()
            .map(|(c, s)| {
                let pad = widths[c] - s.chars().count();
                if c == usize::from(many) {
                    format!("{s}{}", " ".repeat(pad))
                } else {
                    format!("{}{s}", " ".repeat(pad))
                }
            })
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// The paper-style table (Debattista et al., Tables 1 and 4): per scene, the gold and each
/// selective crex at each spp with time, speed-up and error overall, attended and elsewhere.
pub fn markdown(args: &Args, outcome: &Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Gold against selective rendering\n");
    let _ = writeln!(s, "Generated by:\n\n```sh\n{}\n```\n", command_line(args));
    let _ = writeln!(s, "Machine: {}.\n", machine());
    let _ = writeln!(
        s,
        "Time is the median wall-clock time of {} render(s) per row (CPU time in `results.csv`); \
         speed-up is the gold (first) row's time over the row's at the same spp. Errors are \
         against the reference below; relMSE = mean((x − r)² / (r² + {REL_EPSILON})); ꟻLIP is the \
         mean of the LDR ꟻLIP map of sRGB-encoded, [0, 1]-clamped images at {} pixels per \
         degree.{}\n",
        args.repeat,
        args.flip_ppd,
        if outcome.masked {
            format!(
                " Attended pixels have importance ≥ {ATTENDED} (`--importance {}`), elsewhere the rest.",
                outcome.importance.as_deref().unwrap_or("")
            )
        } else {
            String::new()
        }
    );
    for r in &outcome.references {
        let _ = writeln!(s, "- Reference of {}", r.describe());
    }
    s.push('\n');
    let masked = outcome.masked;
    let mut header = vec![
        "scene", "crex", "spp", "time (s)", "speed-up", "RMSE", "relMSE", "ꟻLIP",
    ];
    if masked {
        header.extend([
            "RMSE attended",
            "RMSE elsewhere",
            "ꟻLIP attended",
            "ꟻLIP elsewhere",
        ]);
    }
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(
        s,
        "|{}",
        header
            .iter()
            .enumerate()
            .map(|(i, _)| if i < 2 { "---|" } else { "---:|" })
            .collect::<String>()
    );
    for r in &outcome.rows {
        let label = match r.role {
            Role::Gold => format!("`{}` (gold)", r.label),
            Role::Peer => format!("{} (peer)", r.label),
            Role::Crex => format!("`{}`", r.label),
        };
        let mut cells = vec![
            r.scene.clone(),
            label.replace('|', "\\|"),
            r.spp.to_string(),
            format!("{:.3}", r.seconds),
            r.speedup.map_or("–".into(), |x| format!("{x:.2}×")),
            fmt_e(r.errors.overall.rmse),
            fmt_e(r.errors.overall.relmse),
            format!("{:.4}", r.errors.overall.flip),
        ];
        if masked {
            let a = r.errors.attended.as_ref();
            let e = r.errors.elsewhere.as_ref();
            cells.extend([
                a.map_or("–".into(), |x| fmt_e(x.rmse)),
                e.map_or("–".into(), |x| fmt_e(x.rmse)),
                a.map_or("–".into(), |x| format!("{:.4}", x.flip)),
                e.map_or("–".into(), |x| format!("{:.4}", x.flip)),
            ]);
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    s
}

fn write_text(path: &Path, text: &str) -> Result<(), UsageError> {
    write_atomically(path, |tmp| {
        std::fs::write(tmp, text.as_bytes()).map_err(|e| e.to_string())
    })
    .map_err(|e| UsageError(format!("writing {e}")))
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes every output file and prints the table and references.
pub fn write_all(args: &Args, outcome: &Outcome, io: &mut Io<'_>) -> Result<(), UsageError> {
    let out = &args.out;
    write_text(&out.join("results.csv"), &csv(outcome))?;
    let target = args.target_rmse.map(|x| (x, targets(outcome, x)));
    let json = json!({
        "command": command_line(args),
        "machine": machine(),
        "mode": if outcome.time_mode { "time" } else { "spp" },
        "repeat": args.repeat,
        "seed": args.seed,
        "flip": {
            "pixels_per_degree": args.flip_ppd,
            "tone_mapping": "linear RGB clamped to [0, 1], sRGB transfer curve, 8 bits (LDR ꟻLIP)",
        },
        "relmse_epsilon": REL_EPSILON,
        "importance": outcome.importance,
        "attended_threshold": ATTENDED,
        "references": outcome.references.iter().zip(&outcome.sizes).map(|(r, size)| json!({
            "scene": r.scene,
            "kind": r.kind,
            "path": r.path.as_ref().map(|p| p.display().to_string()),
            "spp": r.spp,
            "crex": r.crex,
            "cached": r.cached,
            "size": [size.0, size.1],
            "downsampled_from": r.downsampled_from.map(|(w, h)| [w, h]),
            "noise_mse": r.noise_mse(),
            "noise_rmse": r.noise_mse().map(f64::sqrt),
        })).collect::<Vec<_>>(),
        "rows": outcome.rows.iter().map(|r| json!({
            "scene": r.scene,
            "crex": r.label,
            "role": r.role.name(),
            "spp": r.spp,
            "budget_seconds": r.budget,
            "seconds": finite(r.seconds),
            "cpu_seconds": finite(r.cpu_seconds),
            "repeats": r.repeats,
            "speedup": r.speedup.map(finite),
            "overall": region_json(Some(&r.errors.overall)),
            "attended": region_json(r.errors.attended.as_ref()),
            "elsewhere": region_json(r.errors.elsewhere.as_ref()),
        })).collect::<Vec<_>>(),
        "target_rmse": target.as_ref().map(|(x, ts)| json!({
            "rmse": x,
            "times": ts.iter().map(|(scene, label, t)| match t {
                Ok(t) => json!({"scene": scene, "crex": label, "seconds": t}),
                Err(why) => json!({"scene": scene, "crex": label, "seconds": null, "note": why}),
            }).collect::<Vec<_>>(),
        })),
    });
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| UsageError(format!("results.json: {e}")))?;
    write_text(&out.join("results.json"), &(text + "\n"))?;
    let scenes: Vec<&str> = outcome
        .references
        .iter()
        .map(|r| r.scene.as_str())
        .collect();
    let mut plots = Vec::new();
    for (i, arg) in args.scene.iter().enumerate() {
        let rows: Vec<&Row> = outcome.rows.iter().filter(|r| r.scene == *arg).collect();
        let stem = if args.scene.len() == 1 {
            out.join("error_vs_time")
        } else {
            out.join(format!("error_vs_time-{}", slug(arg)))
        };
        let title = format!(
            "{}: RMSE against time",
            scenes.get(i).copied().unwrap_or(arg.as_str())
        );
        plot::write(&stem, &title, &rows)?;
        plots.push(stem);
    }
    if let Some(t) = &args.table {
        if let Some(parent) = t.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .map_err(|e| UsageError(format!("--table `{}`: {e}", t.display())))?;
        }
        write_text(t, &markdown(args, outcome))?;
    }
    for r in &outcome.references {
        writeln!(io.stderr, "reference of {}", r.describe())?;
    }
    io.stdout.write_all(text_table(outcome).as_bytes())?;
    if let Some((x, ts)) = &target {
        writeln!(io.stdout, "\ntime to RMSE {x:.3e}:")?;
        for (scene, label, t) in ts {
            let prefix = if scenes.len() > 1 {
                format!("{scene} ")
            } else {
                String::new()
            };
            match t {
                Ok(t) => writeln!(io.stdout, "  {prefix}{label}: {t:.3} s")?,
                Err(why) => writeln!(io.stdout, "  {prefix}{label}: {why}")?,
            }
        }
    }
    if !args.quiet {
        writeln!(
            io.stderr,
            "wrote {}, {}{}{}",
            out.join("results.csv").display(),
            out.join("results.json").display(),
            plots
                .iter()
                .map(|p| format!(", {}.svg/.png", p.display()))
                .collect::<String>(),
            args.table
                .as_ref()
                .map(|t| format!(", {}", t.display()))
                .unwrap_or_default()
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_log_log_between_bracketing_levels() {
        // RMSE ∝ t^-1/2: halving the error takes four times the time.
        let pts = [(1.0, 0.1), (4.0, 0.05), (16.0, 0.025)];
        let t = time_to_rmse(&pts, 0.05 / 2f64.sqrt()).unwrap();
        assert!((t - 8.0).abs() < 1e-9, "{t}");
        assert!((time_to_rmse(&pts, 0.1).unwrap() - 1.0).abs() < 1e-12);
        let e = time_to_rmse(&pts, 0.01).unwrap_err();
        assert!(e.contains("not bracketed"), "{e}");
        assert!(time_to_rmse(&[], 0.1).is_err());
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("(DGSTRM)*"), "(DGSTRM)*");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
    }
}
