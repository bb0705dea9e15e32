//! `tandem fit`: sigma-lognormal strokes fitted to recorded trajectories.

use std::path::Path;

use serde::Serialize;
use tandem_human::fit::{fit_stroke, Fit};
use tandem_human::trajectory::{read_csv, Trial};

use crate::UsageError;

#[derive(Serialize)]
struct Axis {
    #[serde(rename = "D")]
    d: f64,
    t0: f64,
    mu: f64,
    sigma: f64,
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

/// The fitted axes, with t0 moved by `time_origin` into the file's time base.
fn axes(fit: &Fit, time_origin: f64) -> Vec<Axis> {
    fit.stroke
        .axes
        .iter()
        .map(|a| Axis {
            d: a.d,
            t0: a.t0 + time_origin,
            mu: a.mu,
            sigma: a.sigma,
        })
        .collect()
}

pub fn run(path: &Path, json: bool, per_trial: bool) -> Result<(), UsageError> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let trials = read_csv(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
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
                axes: axes(&f, trial.t[0]),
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
        let f = fit(&trials.iter().collect::<Vec<_>>())?;
        let pooled = Pooled {
            axes: axes(&f, 0.0),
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
        println!(
            "  {name}: D {:+.4} m  t0 {:+.3} s  mu {:+.3}  sigma {:.3}",
            a.d, a.t0, a.mu, a.sigma
        );
    }
}
