//! `tandem tune --svg`: completion time and the safety figures against the speed scale.

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::UsageError;
use tandem_lab::tune::{Episodes, Run};

/// A count over a speed's episodes.
type Count = fn(&Episodes) -> usize;

type Panel<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One panel: its caption, the speed-scale axis, values from 0 to `ymax`, with its mesh drawn.
fn panel<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    xs: &std::ops::Range<f64>,
    ymax: f64,
) -> Result<Panel<'a, 'b>, DrawingAreaErrorKind<std::io::Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(xs.clone(), 0.0..ymax)?;
    chart.configure_mesh().x_desc("speed scale").draw()?;
    Ok(chart)
}

/// Three panels sharing the speed-scale axis: completion time (mean and 95% interval), time
/// the safety override cost per episode, and protective stops and drops over the episodes.
pub fn write(path: &Path, runs: &[Run]) -> Result<(), UsageError> {
    let err = |e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", path.display()));
    let mut points: Vec<(f64, &Episodes)> = runs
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
    let top = |f: fn(&Episodes) -> f64| {
        points.iter().map(|(_, e)| f(e)).fold(0.0, f64::max) * 1.15 + 1e-9
    };
    // Completion time.
    let mut chart = panel(
        &panels[0],
        "completion time (s), mean and 95% interval",
        &xs,
        top(|e| e.ci95_s[1]),
    )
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
    let mut chart = panel(
        &panels[1],
        "time slowed by safety per episode (s)",
        &xs,
        top(|e| e.ssm_slowdown_s),
    )
    .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|(x, e)| (*x, e.ssm_slowdown_s)),
            &RED,
        ))
        .map_err(|e| err(&e))?;
    // Stops and drops, per episode.
    let per = |c: usize, e: &Episodes| c as f64 / e.n.max(1) as f64;
    let ymax = points
        .iter()
        .map(|(_, e)| per(e.protective_stops, e).max(per(e.drops, e)))
        .fold(0.0, f64::max)
        * 1.15
        + 0.1;
    let caption = "per episode: protective stops (red), dropped parts (black)";
    let mut chart = panel(&panels[2], caption, &xs, ymax).map_err(|e| err(&e))?;
    let series: [(Count, &RGBColor); 2] = [(|e| e.protective_stops, &RED), (|e| e.drops, &BLACK)];
    for (count, colour) in series {
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|(x, e)| (*x, per(count(e), e))),
                colour,
            ))
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
