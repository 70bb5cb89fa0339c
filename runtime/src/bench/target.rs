//! Time to a target error: for each configuration, log–log interpolation between the two
//! levels whose errors bracket the target.

use super::results::{Row, TargetTime};

/// The time at which `target` RMSE is reached, from `(time, rmse)` points: log–log
/// interpolation between the two points (ordered by time) whose RMSEs bracket it. "Time" may
/// be any positive measure of work that grows along the points (wall or CPU seconds, samples
/// per pixel). Points with a non-positive or non-finite coordinate are left out. `Err` says
/// why there is no time.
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

/// Each scene's and configuration's wall-clock time to `target` RMSE, in the rows' order.
pub fn targets(rows: &[Row], target: f64) -> Vec<TargetTime> {
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        let k = (r.scene.as_str(), r.label.as_str());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(scene, label)| {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.scene == scene && r.label == label)
                .map(|r| (r.seconds, r.errors.overall.rmse))
                .collect();
            let t = time_to_rmse(&points, target);
            TargetTime {
                scene: scene.to_string(),
                crex: label.to_string(),
                seconds: t.as_ref().ok().copied(),
                note: t.err(),
            }
        })
        .collect()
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
        assert!((time_to_rmse(&pts, 0.025).unwrap() - 16.0).abs() < 1e-9);
        // Unordered points and unusable ones are sorted and dropped first.
        let messy = [
            (16.0, 0.025),
            (f64::NAN, 0.07),
            (1.0, 0.1),
            (0.0, 0.06),
            (4.0, 0.05),
        ];
        assert!((time_to_rmse(&messy, 0.05 / 2f64.sqrt()).unwrap() - 8.0).abs() < 1e-9);
        let e = time_to_rmse(&pts, 0.01).unwrap_err();
        assert!(e.contains("not bracketed") && e.contains("2.500e-2"), "{e}");
        assert_eq!(time_to_rmse(&[], 0.1).unwrap_err(), "no measurable levels");
    }

    #[test]
    fn each_configuration_gets_its_own_time() {
        let row = |label: &str, seconds: f64, rmse: f64| {
            let mut r = crate::bench::results::tests::row("cbox", label, 1);
            r.seconds = seconds;
            r.errors.overall.rmse = rmse;
            r
        };
        let rows = [
            row("a", 1.0, 0.1),
            row("b", 2.0, 0.1),
            row("a", 4.0, 0.05),
            row("b", 8.0, 0.05),
        ];
        let t = targets(&rows, 0.05 * 2f64.sqrt());
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].crex.as_str(), t[1].crex.as_str()), ("a", "b"));
        assert!((t[0].seconds.unwrap() - 2.0).abs() < 1e-9);
        assert!((t[1].seconds.unwrap() - 4.0).abs() < 1e-9);
        let none = targets(&rows, 0.01);
        assert!(none[0].seconds.is_none() && none[0].note.is_some());
    }
}
