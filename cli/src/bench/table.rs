//! The tables `crex bench` prints on stdout.

use crex_runtime::bench::markdown::fmt_e;
use crex_runtime::bench::{Results, Role, StressResults};

/// Cells right-aligned in columns, but for column `left`, left-aligned.
fn aligned(lines: &[Vec<String>], left: usize) -> String {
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
    for l in lines {
        let cells: Vec<String> = l
            .iter()
            .enumerate()
            .map(|(c, s)| {
                let pad = " ".repeat(widths[c] - s.chars().count());
                if c == left {
                    format!("{s}{pad}")
                } else {
                    format!("{pad}{s}")
                }
            })
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// One line per row: time, speed-up and errors (and their split under a mask).
pub fn levels(results: &Results) -> String {
    let many = results.references.len() > 1;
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
            "map s",
            "speed-up",
            "RMSE",
            "relMSE",
            "FLIP",
            "MSE-noise",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let masked = results.masked();
    if masked {
        header.extend(
            ["RMSE att", "RMSE else", "FLIP att", "FLIP else"]
                .iter()
                .map(|s| s.to_string()),
        );
    }
    let mut lines = vec![header];
    for r in &results.rows {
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
            format!("{:.3}", r.map_seconds),
            r.speedup
                .map(|s| format!("{s:.2}x"))
                .unwrap_or_else(|| "–".into()),
            fmt_e(r.errors.overall.rmse),
            fmt_e(r.errors.overall.relmse),
            format!("{:.4}", r.errors.overall.flip),
            r.errors.overall.corrected_mse.map_or("–".into(), fmt_e),
        ]);
        if masked {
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
    aligned(&lines, usize::from(many))
}

/// Each configuration's time to the target RMSE, or why there is none; empty without a
/// target.
pub fn targets(results: &Results) -> String {
    let Some(target) = &results.target_rmse else {
        return String::new();
    };
    let many = results.references.len() > 1;
    let mut out = format!("\ntime to RMSE {:.3e}:\n", target.rmse);
    for t in &target.times {
        let prefix = if many {
            format!("{} ", t.scene)
        } else {
            String::new()
        };
        match (t.seconds, &t.note) {
            (Some(s), _) => out.push_str(&format!("  {prefix}{}: {s:.3} s\n", t.crex)),
            (None, note) => out.push_str(&format!(
                "  {prefix}{}: {}\n",
                t.crex,
                note.as_deref().unwrap_or("no time")
            )),
        }
    }
    out
}

/// One line per variant and crex.
pub fn stress(results: &StressResults) -> String {
    let mut table = String::from(
        "variant         crex                 nan    inf  fireflies        mean  energy ratio  expected ratio\n",
    );
    for r in &results.rows {
        table.push_str(&format!(
            "{:<15} {:<18} {:>5} {:>6} {:>10} {:>11.4e} {:>13.4}  {}\n",
            r.variant, r.crex, r.nan, r.inf, r.fireflies, r.mean, r.energy_ratio, r.energy_expected
        ));
    }
    table
}
