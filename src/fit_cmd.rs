//! `tandem fit`: sigma-lognormal strokes fitted to recorded trajectories.

use std::path::Path;

use serde::Serialize;
use tandem_human::fit::{fit_stroke, position_r2, Fit, POOR_SNR_DB};
use tandem_human::trajectory::{read_csv, Trial};

use crate::UsageError;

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

pub fn run(path: &Path, json: bool, per_trial: bool) -> Result<(), UsageError> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let recording = read_csv(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    for d in &recording.dropped {
        eprintln!("warning: {shown}: {d}");
    }
    let trials = recording.trials;
    let fit = |trials: &[&Trial]| {
        let data: Vec<_> = trials.iter().map(|t| t.velocity_trial()).collect();
        fit_stroke(&data).map_err(|e| UsageError(format!("{shown}: {e}")))
    };
    let output = if per_trial {
        let mut out = Vec::with_capacity(trials.len());
        for trial in &trials {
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
    println!(
        "{}",
        output.map_err(|e| UsageError(format!("writing the fit: {e}")))?
    );
    Ok(())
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
