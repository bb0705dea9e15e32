//! `tandem fit`: sigma-lognormal strokes fitted to recorded trajectories — the planar
//! strokes of the kinematic theory (several per movement) or one lognormal per axis.

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;
use tandem_human::extract::{extract, StrokeCount};
use tandem_human::fit::{fit_stroke, position_r2, Fit, POOR_SNR_DB};
use tandem_human::trajectory::{read_csv, Trial};
use tandem_lab::fit::TrialReport;

use crate::UsageError;

/// What `--strokes` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strokes {
    Planar(StrokeCount),
    PerAxis,
}

impl std::str::FromStr for Strokes {
    type Err = String;

    fn from_str(s: &str) -> Result<Strokes, String> {
        match s {
            "per-axis" => Ok(Strokes::PerAxis),
            n => tandem_lab::fit::stroke_count(n)
                .map(Strokes::Planar)
                .map_err(|e| e.to_string()),
        }
    }
}

#[derive(Serialize)]
struct Axis {
    #[serde(rename = "D")]
    d: f64,
    t0: f64,
    mu: f64,
    sigma: f64,
    /// Velocity SNR of this axis, dB, and R² of the positions it predicts.
    snr_db: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    r2: Option<f64>,
}

#[derive(Serialize)]
struct Pooled {
    axes: Vec<Axis>,
    snr_db: f64,
}

#[derive(Serialize)]
struct PerTrial {
    trial: String,
    axes: Vec<Axis>,
    snr_db: f64,
}

#[derive(Serialize)]
struct Trials {
    trials: Vec<PerTrial>,
}

/// The fitted axes, with t0 moved by `time_origin` into the file's time base; R² over the
/// trials given (per-trial fits: that trial).
fn axes(fit: &Fit, time_origin: f64, trials: &[&Trial]) -> Vec<Axis> {
    fit.stroke
        .axes
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let r2: Vec<f64> = trials
                .iter()
                .filter_map(|tr| {
                    let t: Vec<f64> = tr.t.iter().map(|t| t - tr.t[0]).collect();
                    position_r2(a, &t, if i == 0 { &tr.x } else { &tr.y })
                })
                .collect();
            Axis {
                d: a.d,
                t0: a.t0 + time_origin,
                mu: a.mu,
                sigma: a.sigma,
                snr_db: fit.axis_snr_db.get(i).copied().unwrap_or(f64::NAN),
                r2: (!r2.is_empty()).then(|| r2.iter().sum::<f64>() / r2.len() as f64),
            }
        })
        .collect()
}

pub fn run(path: &Path, json: bool, per_trial: bool, strokes: Strokes) -> Result<(), UsageError> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let recording = read_csv(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    for d in &recording.dropped {
        eprintln!("warning: {shown}: {d}");
    }
    match strokes {
        Strokes::Planar(count) => planar(path, &recording.trials, count, json, per_trial),
        Strokes::PerAxis => per_axis(path, &recording.trials, json, per_trial),
    }
}

/// The summary over trials that `tandem fit` prints without `--per-trial`.
#[derive(Serialize)]
struct PlanarSummary {
    trials: usize,
    strokes_per_trial: Range,
    snr_velocity_db: Range,
    snr_trajectory_db: Range,
    /// The worst R² over the trials, per axis.
    r2_min: [Option<f64>; 2],
    poor_trials: Vec<String>,
}

#[derive(Serialize)]
struct Range {
    median: f64,
    min: f64,
    max: f64,
}

impl Range {
    fn of(values: impl Iterator<Item = f64>) -> Range {
        let mut v: Vec<f64> = values.collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Range {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// Planar strokes extracted from every trial (side by side: each trial is its own problem).
fn planar(
    path: &Path,
    trials: &[Trial],
    count: StrokeCount,
    json: bool,
    per_trial: bool,
) -> Result<(), UsageError> {
    // Side by side, collected in file order: the error reported is the first trial's.
    let results: Vec<Result<TrialReport, UsageError>> = trials
        .par_iter()
        .map(|trial| {
            extract(&trial.t, &trial.x, &trial.y, count)
                .map(|e| TrialReport::new(&trial.name, &e))
                .map_err(|e| {
                    UsageError(format!(
                        "{}: trial `{}` (from line {}): {e}",
                        path.display(),
                        trial.name,
                        trial.first_line
                    ))
                })
        })
        .collect();
    let extracted: Vec<TrialReport> = results.into_iter().collect::<Result<_, _>>()?;
    let output = if per_trial {
        if !json {
            extracted.iter().for_each(print_trial);
            return Ok(());
        }
        serde_json::to_string(&serde_json::json!({ "trials": extracted }))
    } else {
        let worst = |axis: usize| extracted.iter().filter_map(|t| t.r2[axis]).reduce(f64::min);
        let summary = PlanarSummary {
            trials: extracted.len(),
            strokes_per_trial: Range::of(extracted.iter().map(|t| t.strokes.len() as f64)),
            snr_velocity_db: Range::of(extracted.iter().map(|t| t.snr_velocity_db)),
            snr_trajectory_db: Range::of(extracted.iter().map(|t| t.snr_trajectory_db)),
            r2_min: [worst(0), worst(1)],
            poor_trials: extracted
                .iter()
                .filter(|t| t.poor())
                .map(|t| t.trial.clone())
                .collect(),
        };
        if !json {
            print_summary(&summary);
            return Ok(());
        }
        serde_json::to_string(&summary)
    };
    print_json(output)
}

fn r2_text(r2: Option<f64>) -> String {
    r2.map_or("—".to_string(), |r| format!("{r:.5}"))
}

fn print_trial(t: &TrialReport) {
    let poor = if t.poor() {
        "  POOR FIT: the strokes do not explain this trial well"
    } else {
        ""
    };
    println!(
        "trial {}: {} strokes  SNR velocity {:.1} dB, trajectory {:.1} dB  R² x {} y {}{poor}",
        t.trial,
        t.strokes.len(),
        t.snr_velocity_db,
        t.snr_trajectory_db,
        r2_text(t.r2[0]),
        r2_text(t.r2[1])
    );
    for (i, s) in t.strokes.iter().enumerate() {
        println!(
            "  {:>2}: D {:.4} m  t0 {:+.3} s  mu {:+.3}  sigma {:.3}  theta {:+.1}° → {:+.1}°",
            i + 1,
            s.d,
            s.t0,
            s.mu,
            s.sigma,
            s.theta_s.to_degrees(),
            s.theta_e.to_degrees()
        );
    }
}

fn print_summary(s: &PlanarSummary) {
    println!(
        "{} trials: {:.0} strokes a trial (median; {:.0}–{:.0})",
        s.trials, s.strokes_per_trial.median, s.strokes_per_trial.min, s.strokes_per_trial.max
    );
    for (name, r) in [
        ("velocity", &s.snr_velocity_db),
        ("trajectory", &s.snr_trajectory_db),
    ] {
        println!(
            "  {name} SNR: median {:.1} dB ({:.1}–{:.1})",
            r.median, r.min, r.max
        );
    }
    println!(
        "  worst R²: x {} y {}",
        r2_text(s.r2_min[0]),
        r2_text(s.r2_min[1])
    );
    if !s.poor_trials.is_empty() {
        println!(
            "  POOR FIT in trials {}: see --per-trial",
            s.poor_trials.join(", ")
        );
    }
}

/// One lognormal per axis (the paper's eq. 2), pooled over trials or per trial.
fn per_axis(path: &Path, trials: &[Trial], json: bool, per_trial: bool) -> Result<(), UsageError> {
    let shown = path.display();
    let fit = |trials: &[&Trial]| {
        let data: Vec<_> = trials.iter().map(|t| t.velocity_trial()).collect();
        fit_stroke(&data).map_err(|e| UsageError(format!("{shown}: {e}")))
    };
    let output = if per_trial {
        let mut out = Vec::with_capacity(trials.len());
        for trial in trials {
            let f = fit(&[trial])?;
            out.push(PerTrial {
                trial: trial.name.clone(),
                axes: axes(&f, trial.t[0], &[trial]),
                snr_db: f.snr_db,
            });
        }
        if !json {
            for t in &out {
                print_axes(&format!("trial {}", t.trial), &t.axes, t.snr_db);
            }
            return Ok(());
        }
        serde_json::to_string(&Trials { trials: out })
    } else {
        let all: Vec<&Trial> = trials.iter().collect();
        let f = fit(&all)?;
        let pooled = Pooled {
            axes: axes(&f, 0.0, &all),
            snr_db: f.snr_db,
        };
        if !json {
            print_axes(
                &format!(
                    "{} trials (times from each trial's first sample)",
                    trials.len()
                ),
                &pooled.axes,
                pooled.snr_db,
            );
            return Ok(());
        }
        serde_json::to_string(&pooled)
    };
    print_json(output)
}

fn print_axes(title: &str, axes: &[Axis], snr_db: f64) {
    println!("{title}: SNR {snr_db:.1} dB");
    for (name, a) in ["x", "y"].iter().zip(axes) {
        let r2 = a.r2.map_or("—".to_string(), |r| format!("{r:.3}"));
        let poor = if a.snr_db < POOR_SNR_DB || a.r2.is_some_and(|r| r < 0.9) {
            "  POOR FIT: one lognormal does not explain this axis well"
        } else {
            ""
        };
        println!(
            "  {name}: D {:+.4} m  t0 {:+.3} s  mu {:+.3}  sigma {:.3}  SNR {:.1} dB  R² {r2}{poor}",
            a.d, a.t0, a.mu, a.sigma, a.snr_db
        );
    }
}

fn print_json(output: serde_json::Result<String>) -> Result<(), UsageError> {
    println!(
        "{}",
        output.map_err(|e| UsageError(format!("writing the fit: {e}")))?
    );
    Ok(())
}
