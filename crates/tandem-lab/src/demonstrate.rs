//! Demonstrations of a simulated worker, for a scene's nominal human model (`tandem
//! demonstrate`). The desktop scene's `desktop_demonstrations.csv` was made by
//! `tandem demonstrate --worker efficient --trials 24 --seed 0 --out scenes/desktop_demonstrations.csv`.

use std::path::Path;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use tandem_human::trajectory::write_csv;
use tandem_human::worker::{demonstrate, ActionGeometry};

use crate::LabError;

/// How to record.
pub struct Recording {
    pub trials: usize,
    pub seed: u64,
    pub rate_hz: f64,
    pub noise_m: f64,
}

/// Records `rec.trials` demonstrations of `worker` doing random actions of the scene into
/// `out` (the CSV `tandem fit` and a scene's `[human] demonstrations` read); how many.
pub fn demonstrations(
    scene: &Path,
    worker: &str,
    rec: Recording,
    out: &Path,
) -> Result<usize, LabError> {
    if rec.trials == 0 {
        return Err(LabError::Option("--trials must be at least 1".into()));
    }
    if !(rec.rate_hz.is_finite() && rec.rate_hz >= 20.0) {
        return Err(LabError::Option(format!(
            "--rate-hz must be at least 20, got {}",
            rec.rate_hz
        )));
    }
    if !(rec.noise_m.is_finite() && rec.noise_m >= 0.0) {
        return Err(LabError::Option(format!(
            "--noise-m must be a finite number >= 0, got {}",
            rec.noise_m
        )));
    }
    let profile = crate::worker(scene, worker)?;
    let physical =
        tandem_sim::scene::Scene::load(scene).map_err(|e| LabError::Scene(e.to_string()))?;
    let spec = &physical.spec;
    if spec.objects.is_empty() || spec.areas.is_empty() {
        return Err(LabError::file(
            scene,
            "no objects or areas to demonstrate with",
        ));
    }
    // Random actions of the scene: a start near the hand's, an object, an area.
    let mut rng = ChaCha8Rng::seed_from_u64(rec.seed);
    let hand = spec.hand.start;
    let geometries: Vec<ActionGeometry> = (0..rec.trials)
        .map(|_| {
            let o = &spec.objects[rng.random_range(0..spec.objects.len())];
            let a = &spec.areas[rng.random_range(0..spec.areas.len())];
            ActionGeometry {
                start: [
                    hand[0] + rng.random_range(-0.15..0.15),
                    hand[1] + rng.random_range(-0.05..0.05),
                ],
                object: o.start,
                area: a.center,
            }
        })
        .collect();
    let trials = demonstrate(&profile, &geometries, rec.rate_hz, rec.noise_m, rec.seed)
        .map_err(|e| LabError::Scene(e.to_string()))?;
    std::fs::write(out, write_csv(&trials)).map_err(|e| LabError::file(out, e))?;
    Ok(trials.len())
}
