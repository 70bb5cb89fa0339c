//! Speed-ups: the baseline's time at the same scene and level over each row's.

use super::results::Row;

/// Fills in each row's speed-up: the time of the `baseline` configuration's row at the same
/// scene and spp over the row's own. Rows of time budgets have none (their time is the
/// level), nor have rows whose scene and spp the baseline did not render.
pub fn speedups(rows: &mut [Row], baseline: &str) {
    let times: Vec<(String, u32, f64)> = rows
        .iter()
        .filter(|r| r.label == baseline && r.budget.is_none())
        .map(|r| (r.scene.clone(), r.spp, r.seconds))
        .collect();
    for r in rows.iter_mut().filter(|r| r.budget.is_none()) {
        r.speedup = times
            .iter()
            .find(|(s, spp, _)| *s == r.scene && *spp == r.spp)
            .map(|(_, _, t)| t / r.seconds);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::results::tests::row;

    #[test]
    fn the_baseline_time_over_the_rows_at_the_same_scene_and_spp() {
        let timed = |scene: &str, label: &str, spp: u32, seconds: f64| {
            let mut r = row(scene, label, spp);
            r.seconds = seconds;
            r
        };
        let mut budget = timed("cbox", "sel", 3, 0.5);
        budget.budget = Some(0.5);
        let mut rows = vec![
            timed("cbox", "gold", 4, 2.0),
            timed("cbox", "gold", 16, 8.0),
            timed("cbox", "sel", 4, 0.5),
            timed("cbox", "sel", 16, 4.0),
            timed("cbox", "sel", 64, 4.0),
            timed("corridor", "sel", 4, 1.0),
            budget,
        ];
        speedups(&mut rows, "gold");
        let s: Vec<Option<f64>> = rows.iter().map(|r| r.speedup).collect();
        assert_eq!(
            s,
            [Some(1.0), Some(1.0), Some(4.0), Some(2.0), None, None, None]
        );
    }
}
