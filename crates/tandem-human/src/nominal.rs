//! The nominal human model: what the planner assumes about a person before it has seen them,
//! fitted to demonstrations (never a constant in code).
//!
//! A demonstration is one whole action recorded as `trial,t,x,y` rows (the format of
//! `tandem fit`): the hand reaches for an object, stays while it grasps, and carries it to
//! its area. Each trial is cut at its grasp dwell (the interior stretch where the hand is
//! still) into a reach and a carry. Every stroke's velocity is divided, axis by axis, by the
//! stroke's displacement on that axis, so all strokes have unit amplitude, and the strokes are
//! put on a common clock whose zero is where their speed first reaches a tenth of its peak.
//! One stroke timing (t0, μ, σ per axis) is then fitted to all of them at once by
//! Levenberg–Marquardt ([`crate::fit`]), and a second overlapping stroke per axis where it
//! explains them 1 dB better (a primary movement and a correction, [`fit_two_strokes`]); the
//! nominal dwell is the median still stretch.
//! The scene moves this timing to each action's displacement ([`Stroke::toward`]).
//!
//! *A speed bound.* A person's hand has a top speed: a long reach is not a short one scaled up,
//! but as fast as it can go for longer. Where many demonstrated strokes peak at the same
//! planar speed (at least a quarter of them within 3 % of the 90th percentile's), that speed is taken as
//! the hand's bound: the timing is fitted to the strokes under it (the others only say that the
//! bound was reached), and an action's strokes are slowed in time to stay within it
//! ([`Stroke::within_speed`]). Demonstrations whose fastest strokes are spread out show no
//! bound, and none is assumed.
//!
//! A scene names its demonstrations under `[human]`:
//!
//! ```toml
//! [human]
//! demonstrations = "desktop_demonstrations.csv"   # relative to the scene file
//! ```
//!
//! or a stroke already fitted (`tandem fit --strokes per-axis --json`) with its dwell:
//!
//! ```toml
//! [human]
//! strokes = "fitted.json"
//! dwell_s = 0.25
//! ```

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::fit::{axis_error, fit_stroke, fit_two_strokes, Fit, VelocityTrial};
use crate::lognormal::Lognormal;
use crate::model::{ActionModel, Stroke};
use crate::observe::velocities;
use crate::path::Vec2;
use crate::trajectory::{read_csv, Trial};

/// Slower than this (m/s, after smoothing) the hand counts as still.
const STILL_SPEED: f64 = 0.04;
/// A stroke axis that travels less than this (m) says little about timing: left out.
const MIN_AXIS_TRAVEL_M: f64 = 0.03;
/// Half-width of the velocity window used to segment (samples).
const SEGMENT_HALF_WINDOW: usize = 6;
/// Strokes within this fraction of the 90th percentile's peak speed sit at the hand's bound...
const BOUND_BAND: f64 = 0.03;
/// ...if at least this share of the strokes do,
const BOUND_SHARE: f64 = 0.25;
/// and at least this many do (a few demonstrations say nothing of a bound),
const MIN_BOUND_STROKES: usize = 6;
/// and at least this many strokes lie under the band, to fit the timing to.
const MIN_FREE_STROKES: usize = 6;
/// A second stroke per axis is kept if it raises the axis's SNR by this much (as a stroke of
/// the extraction must, `extract`).
const SECOND_STROKE_GAIN_DB: f64 = 1.0;

/// The nominal model: one movement timing (unit amplitudes; one stroke per axis, or two) and
/// the grasp dwell.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalModel {
    pub timing: Stroke,
    pub dwell_s: f64,
    /// The hand's planar speed bound seen in the demonstrations, m/s (`None`: none seen).
    pub speed_bound_mps: Option<f64>,
    /// Where it came from, for the user.
    pub source: Source,
}

/// How the nominal model was obtained.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// Fitted here to `strokes` strokes of `trials` demonstrations, with this SNR.
    Demonstrations {
        path: PathBuf,
        trials: usize,
        strokes: usize,
        snr_db: f64,
        dropped_rows: usize,
        /// How many strokes peaked at the speed bound (0: no bound).
        at_bound: usize,
    },
    /// A stroke fitted elsewhere (`tandem fit --strokes per-axis --json`), with the dwell the scene gives.
    Strokes { path: PathBuf },
}

/// What is wrong with the `[human]` part of a scene or the files it names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NominalError {
    #[error("{file}: [human]: {message}")]
    Spec { file: PathBuf, message: String },
    #[error("{file}: {message}")]
    Data { file: PathBuf, message: String },
}

#[derive(serde::Deserialize)]
struct SceneFile {
    human: Option<HumanSpec>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct HumanSpec {
    demonstrations: Option<PathBuf>,
    strokes: Option<PathBuf>,
    dwell_s: Option<f64>,
    // The body's dimensions are the physical scene's (tandem-sim reads them).
    #[allow(dead_code)]
    shoulder: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    upper_arm_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    forearm_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    shoulder_width_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    torso_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    head_height_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    lower_arm_radius_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    upper_arm_radius_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    chest_radius_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    head_radius_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    max_lean_m: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    lean_speed_mps: Option<serde::de::IgnoredAny>,
}

#[derive(serde::Deserialize)]
struct StrokeFile {
    axes: Vec<AxisJson>,
}

#[derive(serde::Deserialize)]
struct AxisJson {
    #[serde(rename = "D")]
    d: f64,
    t0: f64,
    mu: f64,
    sigma: f64,
}

impl NominalModel {
    /// Reads the `[human]` table of the scene file `scene` (its text is `source`) and builds
    /// the nominal model it names.
    pub fn from_scene(scene: &Path, source: &str) -> Result<NominalModel, NominalError> {
        let spec_error = |message: String| NominalError::Spec {
            file: scene.to_path_buf(),
            message,
        };
        let file: SceneFile = toml::from_str(source).map_err(|e| spec_error(e.to_string()))?;
        let spec = file.human.ok_or_else(|| {
            spec_error(
                "missing: name the demonstrations the nominal human model is fitted to \
                 (`demonstrations = \"FILE.csv\"`) or a fitted stroke (`strokes = \"FILE.json\"` \
                 with `dwell_s`)"
                    .into(),
            )
        })?;
        let dir = scene.parent().unwrap_or(Path::new("."));
        match (spec.demonstrations, spec.strokes, spec.dwell_s) {
            (Some(demos), None, None) => {
                let path = dir.join(demos);
                let text = std::fs::read_to_string(&path).map_err(|e| NominalError::Data {
                    file: path.clone(),
                    message: e.to_string(),
                })?;
                NominalModel::from_demonstrations_csv(&path, &text)
            }
            (None, Some(strokes), Some(dwell_s)) => {
                if !(dwell_s.is_finite() && dwell_s >= 0.0) {
                    return Err(spec_error(format!(
                        "dwell_s must be a finite number >= 0, got {dwell_s}"
                    )));
                }
                let path = dir.join(strokes);
                let data = |message: String| NominalError::Data {
                    file: path.clone(),
                    message,
                };
                let text = std::fs::read_to_string(&path).map_err(|e| data(e.to_string()))?;
                let parsed: StrokeFile =
                    serde_json::from_str(&text).map_err(|e| data(e.to_string()))?;
                let axes: Vec<Lognormal> = parsed
                    .axes
                    .iter()
                    .map(|a| Lognormal {
                        d: a.d.signum(),
                        t0: a.t0,
                        mu: a.mu,
                        sigma: a.sigma,
                    })
                    .collect();
                if axes.len() != 2
                    || axes
                        .iter()
                        .any(|a| !(a.t0.is_finite() && a.mu.is_finite() && a.sigma > 0.0))
                {
                    return Err(data(
                        "expected two axes with finite t0, mu and sigma > 0".into(),
                    ));
                }
                Ok(NominalModel {
                    timing: Stroke::unbounded(axes),
                    dwell_s,
                    speed_bound_mps: None,
                    source: Source::Strokes { path },
                })
            }
            (Some(_), Some(_), _) => Err(spec_error(
                "give either demonstrations or strokes, not both".into(),
            )),
            (Some(_), None, Some(_)) => Err(spec_error(
                "dwell_s goes with strokes; with demonstrations the dwell is measured".into(),
            )),
            (None, Some(_), None) => Err(spec_error("strokes needs dwell_s".into())),
            (None, None, _) => Err(spec_error(
                "name the demonstrations (`demonstrations = \"FILE.csv\"`) or a fitted stroke"
                    .into(),
            )),
        }
    }

    /// Fits the model to the demonstrations in the CSV text `text` (read from `path`).
    pub fn from_demonstrations_csv(path: &Path, text: &str) -> Result<NominalModel, NominalError> {
        let data = |message: String| NominalError::Data {
            file: path.to_path_buf(),
            message,
        };
        let recording = read_csv(text).map_err(|e| data(e.to_string()))?;
        let fitted = fit_demonstrations(&recording.trials).map_err(|e| data(e.to_string()))?;
        Ok(NominalModel {
            timing: fitted.fit.stroke,
            dwell_s: fitted.dwell_s,
            speed_bound_mps: fitted.bound.map(|b| b.0),
            source: Source::Demonstrations {
                path: path.to_path_buf(),
                trials: recording.trials.len(),
                strokes: fitted.strokes,
                snr_db: fitted.fit.snr_db,
                dropped_rows: recording.dropped.len(),
                at_bound: fitted.bound.map_or(0, |b| b.1),
            },
        })
    }

    /// The nominal model of an action from hand position `from` via `object` to `area`.
    pub fn action(&self, from: Vec2, object: Vec2, area: Vec2) -> ActionModel {
        ActionModel {
            reach: self.stroke(&[object[0] - from[0], object[1] - from[1]]),
            dwell_s: self.dwell_s,
            carry: self.stroke(&[area[0] - object[0], area[1] - object[1]]),
        }
    }

    /// The nominal stroke over `displacement`, within the hand's speed bound.
    pub fn stroke(&self, displacement: &[f64]) -> Stroke {
        let stroke = Stroke::toward(&self.timing, displacement);
        match self.speed_bound_mps {
            Some(bound) => stroke.within_speed(bound),
            None => stroke,
        }
    }
}

/// Why demonstrations could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemonstrationError {
    #[error("trial `{0}`: no grasp dwell found (the hand never stops between reach and carry)")]
    NoDwell(String),
    #[error("no stroke moves far enough on axis {0} to fit its timing")]
    NoMotion(usize),
    #[error("fitting the strokes: {0}")]
    Fit(String),
}

/// A stroke cut out of a trial: times from its alignment point, positions.
struct Piece {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Piece {
    /// Its fastest planar speed, m/s, from the velocities the fit uses.
    fn peak_speed(&self) -> f64 {
        let vx = velocities(&self.t, &self.x, 3);
        let vy = velocities(&self.t, &self.y, 3);
        vx.iter()
            .zip(&vy)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0, f64::max)
    }
}

/// One axis of the pooled strokes, at unit amplitude, fitted: its lognormals (one, or two
/// where the second buys at least [`SECOND_STROKE_GAIN_DB`]) and their SNR.
fn fit_axis_of(
    pieces: &[Piece],
    axis: usize,
    max_strokes: usize,
) -> Result<(Vec<Lognormal>, f64), DemonstrationError> {
    let normalised: Vec<VelocityTrial> = pieces
        .iter()
        .filter_map(|p| {
            let pos = if axis == 0 { &p.x } else { &p.y };
            let travel = pos.last()? - pos.first()?;
            (travel.abs() >= MIN_AXIS_TRAVEL_M).then(|| {
                let v = velocities(&p.t, pos, 3);
                VelocityTrial {
                    t: p.t.clone(),
                    v: vec![v.iter().map(|v| v / travel).collect()],
                }
            })
        })
        .collect();
    if normalised.is_empty() {
        return Err(DemonstrationError::NoMotion(axis));
    }
    let fit = fit_stroke(&normalised).map_err(|e| DemonstrationError::Fit(e.to_string()))?;
    let one = fit.stroke.axes[0];
    let signal: f64 = normalised
        .iter()
        .flat_map(|tr| &tr.v[0])
        .map(|v| v * v)
        .sum();
    let snr = |error: f64| crate::fit::snr(signal, error);
    let single = snr(axis_error(&normalised, 0, &[one]));
    if max_strokes < 2 {
        return Ok((vec![one], single));
    }
    match fit_two_strokes(&normalised, 0, &one, SECOND_STROKE_GAIN_DB) {
        Some((two, error)) if snr(error) >= single + SECOND_STROKE_GAIN_DB => {
            Ok((two.to_vec(), snr(error)))
        }
        _ => Ok((vec![one], single)),
    }
}

/// Demonstrations fitted: the stroke timing, how many strokes it was fitted to, the median
/// dwell, and the hand's speed bound with how many strokes reached it and were left out of the
/// fit (`None`: no bound seen).
#[derive(Debug, Clone)]
pub struct FittedDemonstrations {
    pub fit: Fit,
    pub strokes: usize,
    pub dwell_s: f64,
    pub bound: Option<(f64, usize)>,
}

/// Cuts each trial into reach and carry, finds the hand's speed bound if the strokes show one,
/// pools the strokes under it at unit amplitude and fits one movement timing to them: one
/// stroke per axis, or two where the second raises the axis's SNR by
/// [`SECOND_STROKE_GAIN_DB`].
pub fn fit_demonstrations(trials: &[Trial]) -> Result<FittedDemonstrations, DemonstrationError> {
    fit_demonstrations_with(trials, 2)
}

/// [`fit_demonstrations`] with at most `max_strokes` strokes per axis (1, or 2 for anything
/// more).
pub fn fit_demonstrations_with(
    trials: &[Trial],
    max_strokes: usize,
) -> Result<FittedDemonstrations, DemonstrationError> {
    let mut pieces = Vec::new();
    let mut dwells = Vec::new();
    for trial in trials {
        let (reach, carry, dwell) = split(trial)?;
        dwells.push(dwell);
        pieces.push(reach);
        pieces.push(carry);
    }
    let peaks: Vec<f64> = pieces.iter().map(Piece::peak_speed).collect();
    // A bound is kept only with enough strokes under it to fit the timing to; the strokes
    // left out are those at it (or above: noise) and counted as such.
    let under = |p: f64, bound_mps: f64| p < bound_mps * (1.0 - BOUND_BAND);
    let bound = speed_bound(&peaks)
        .filter(|&b| peaks.iter().filter(|&&p| under(p, b)).count() >= MIN_FREE_STROKES);
    if let Some(b) = bound {
        pieces = pieces
            .into_iter()
            .zip(&peaks)
            .filter(|&(_, &p)| under(p, b))
            .map(|(piece, _)| piece)
            .collect();
    }
    let bound = bound.map(|b| (b, peaks.len() - pieces.len()));
    // The two axes are fitted independently, so side by side (same answer, half the wait).
    let fits: Vec<_> = (0..2)
        .into_par_iter()
        .map(|axis| fit_axis_of(&pieces, axis, max_strokes))
        .collect();
    // The first axis's error first, as a sequential fit would report it.
    let axes: Vec<(Vec<Lognormal>, f64)> = fits.into_iter().collect::<Result<_, _>>()?;
    let snr_db = axes.iter().map(|a| a.1).sum::<f64>() / axes.len() as f64;
    let stroke = movement(axes.iter().map(|a| &a.0[..]).collect());
    dwells.sort_by(f64::total_cmp);
    let dwell = dwells[dwells.len() / 2];
    Ok(FittedDemonstrations {
        fit: Fit {
            stroke,
            snr_db,
            axis_snr_db: axes.iter().map(|a| a.1).collect(),
        },
        strokes: pieces.len(),
        dwell_s: dwell,
        bound,
    })
}

/// A movement from each axis's strokes (first the larger): the first of every axis makes the
/// first stroke, the second (where an axis has one) the further stroke, an axis without one
/// taking a stroke of no travel there.
fn movement(axes: Vec<&[Lognormal]>) -> Stroke {
    let mut stroke = Stroke::unbounded(axes.iter().map(|a| a[0]).collect());
    if axes.iter().any(|a| a.len() > 1) {
        stroke.further.push(
            axes.iter()
                .map(|a| a.get(1).copied().unwrap_or(Lognormal { d: 0.0, ..a[0] }))
                .collect(),
        );
    }
    stroke
}

/// The hand's speed bound from the strokes' peak speeds, m/s: where at least [`BOUND_SHARE`]
/// of them, and [`MIN_BOUND_STROKES`] at least, lie within [`BOUND_BAND`] of the 90th
/// percentile's (the fastest few may be noise), the median of those.
fn speed_bound(peaks: &[f64]) -> Option<f64> {
    let mut sorted: Vec<f64> = peaks.iter().copied().filter(|p| p.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let top = *sorted.get(sorted.len() * 9 / 10)?;
    let near: Vec<f64> = sorted
        .into_iter()
        .filter(|p| (p - top).abs() <= top * BOUND_BAND)
        .collect();
    let enough =
        near.len() >= MIN_BOUND_STROKES && near.len() as f64 >= BOUND_SHARE * peaks.len() as f64;
    let bound = near[near.len() / 2];
    (enough && bound > 0.0).then_some(bound)
}

/// Splits one demonstration at its longest interior still stretch.
fn split(trial: &Trial) -> Result<(Piece, Piece, f64), DemonstrationError> {
    let t: Vec<f64> = trial.t.iter().map(|t| t - trial.t[0]).collect();
    let vx = velocities(&t, &trial.x, SEGMENT_HALF_WINDOW);
    let vy = velocities(&t, &trial.y, SEGMENT_HALF_WINDOW);
    let speed: Vec<f64> = vx.iter().zip(&vy).map(|(a, b)| a.hypot(*b)).collect();
    let peak = speed.iter().copied().fold(0.0, f64::max);
    let n = speed.len();
    // Still runs strictly inside the trial: after the first motion and before the last.
    let first_move = speed.iter().position(|s| *s > 0.3 * peak);
    let last_move = speed.iter().rposition(|s| *s > 0.3 * peak);
    let no_dwell = || DemonstrationError::NoDwell(trial.name.clone());
    let (Some(lo), Some(hi)) = (first_move, last_move) else {
        return Err(no_dwell());
    };
    let mut best: Option<(usize, usize)> = None;
    let mut k = lo;
    while k < hi {
        if speed[k] < STILL_SPEED {
            let start = k;
            while k < hi && speed[k] < STILL_SPEED {
                k += 1;
            }
            if best.is_none_or(|(a, b)| k - start > b - a) {
                best = Some((start, k));
            }
        }
        k += 1;
    }
    let (still_start, still_end) = best.ok_or_else(no_dwell)?;
    let piece = |range: std::ops::Range<usize>| {
        let sp = &speed[range.clone()];
        let top = sp.iter().copied().fold(0.0, f64::max);
        let onset = sp.iter().position(|s| *s >= 0.1 * top).unwrap_or(0);
        let origin = t[range.start + onset];
        Piece {
            t: t[range.clone()].iter().map(|x| x - origin).collect(),
            x: trial.x[range.clone()].to_vec(),
            y: trial.y[range].to_vec(),
        }
    };
    let reach = piece(0..still_start);
    let carry = piece(still_end..n);
    Ok((reach, carry, t[still_end] - t[still_start]))
}

#[cfg(test)]
mod tests {
    use super::speed_bound;

    /// A pile-up of peak speeds is a bound; a few demonstrations, spread-out peaks, peaks that
    /// are not numbers or a pile-up at 0 are not.
    #[test]
    fn a_speed_bound_needs_many_strokes_at_one_speed() {
        let mut peaks: Vec<f64> = (0..20).map(|i| 0.6 + 0.04 * i as f64).collect();
        assert_eq!(speed_bound(&peaks), None, "spread out");
        peaks.extend([1.90, 1.91, 1.91, 1.92, 1.92, 1.93, 1.94, 1.98]);
        let b = speed_bound(&peaks).expect("a pile-up");
        assert!((1.90..1.94).contains(&b), "{b}");
        assert_eq!(speed_bound(&[1.9, 1.9, 1.91]), None, "three strokes");
        assert_eq!(speed_bound(&[]), None);
        assert_eq!(speed_bound(&[0.0; 30]), None, "no motion");
        let mut noisy = peaks.clone();
        noisy.extend([f64::NAN, f64::INFINITY]);
        assert_eq!(speed_bound(&noisy), speed_bound(&peaks));
    }
}
