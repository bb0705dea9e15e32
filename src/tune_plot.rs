//! `tandem tune --svg`: completion time and the safety figures against the speed scale.

use std::path::Path;

use plotters::prelude::*;

use crate::tune_cmd::Run;
use crate::UsageError;

/// Three panels sharing the speed-scale axis: completion time (mean and 95% interval), time
/// the safety override cost per episode, and protective stops and drops over the episodes.
pub fn write(path: &Path, runs: &[Run]) -> Result<(), UsageError> {
    let err = |e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", path.display()));
    let mut points: Vec<(f64, &crate::tune_cmd::Episodes)> = runs
        .iter()
        .filter_map(|r| Some((r.speed_scale, r.episodes.as_ref()?)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    if points.is_empty() {
        return Err(UsageError("--svg: no episodes to plot".into()));
    }
    let (lo, hi) = (points[0].0, points[points.len() - 1].0);
    let pad = ((hi - lo) * 0.05).max(0.05);
    let xs = (lo - pad)..(hi + pad);
    let root = SVGBackend::new(path, (720, 840)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let panels = root.split_evenly((3, 1));
    let top = |f: fn(&crate::tune_cmd::Episodes) -> f64| {
        points.iter().map(|(_, e)| f(e)).fold(0.0, f64::max) * 1.15 + 1e-9
    };
    // Completion time.
    let mut chart = ChartBuilder::on(&panels[0])
        .caption(
            "completion time (s), mean and 95% interval",
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xs.clone(), 0.0..top(|e| e.ci95_s[1]))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("speed scale")
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, e)| (*x, e.mean_s)),
            &BLUE,
        ))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(
            points
                .iter()
                .map(|(x, e)| PathElement::new(vec![(*x, e.ci95_s[0]), (*x, e.ci95_s[1])], BLUE)),
        )
        .map_err(|e| err(&e))?;
    // Time lost to the safety override.
    let mut chart = ChartBuilder::on(&panels[1])
        .caption("time slowed by safety per episode (s)", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xs.clone(), 0.0..top(|e| e.ssm_slowdown_s))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("speed scale")
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, e)| (*x, e.ssm_slowdown_s)),
            &RED,
        ))
        .map_err(|e| err(&e))?;
    // Stops and drops, per episode.
    let per = |c: usize, e: &crate::tune_cmd::Episodes| c as f64 / e.n.max(1) as f64;
    let ymax = points
        .iter()
        .map(|(_, e)| per(e.protective_stops, e).max(per(e.drops, e)))
        .fold(0.0, f64::max)
        * 1.15
        + 0.1;
    let mut chart = ChartBuilder::on(&panels[2])
        .caption(
            "per episode: protective stops (red), dropped parts (black)",
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xs, 0.0..ymax)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("speed scale")
        .draw()
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, e)| (*x, per(e.protective_stops, e))),
            &RED,
        ))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, e)| (*x, per(e.drops, e))),
            &BLACK,
        ))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
