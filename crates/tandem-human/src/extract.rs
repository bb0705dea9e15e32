//! Multi-stroke extraction: the planar strokes ([`crate::planar`]) that explain a recorded
//! trajectory (the design document, §4.8).
//!
//! Analysis by synthesis, as the sigma-lognormal extractors do (Robust XZero, iDeLog):
//!
//! 1. **A new stroke from the residual.** Where the speed still unexplained peaks, the peak
//!    and the points either side where that speed has fallen to half (or to the local minimum
//!    that bounds the peak, if it comes first) fix σ, μ and t0 in closed form: in log-time a
//!    lognormal is a Gaussian, so the two level points sit `σ √(−2 ln f)` either side of the
//!    peak. D follows from the peak speed; θs and θe from the directions at the three points.
//! 2. **All strokes refined together** by Levenberg–Marquardt on velocity and trajectory at
//!    once (iDeLog's point: a stroke fitted once and frozen passes its error to the next), with
//!    the start position free. The velocity is estimated from the samples (a centred 7-sample
//!    least-squares line); the positions are the samples as given, weighted so both halves of
//!    the signal count alike.
//! 3. **Strokes are added** while each buys at least [`MIN_GAIN_DB`] of the combined SNR (one
//!    short of it is kept on trial if the next brings the two to twice that), or up to the
//!    number asked for.
//!
//! The quality figures are the field's: velocity SNR against the estimated velocities,
//! trajectory SNR `10 log10(Σ|p − p̄|² / Σ|p − p̂|²)` against the positions as given (about
//! their mean, so the origin does not matter), and R² of each axis's positions.

use nalgebra_lm::{DMatrix, DVector};

use crate::fit::{MIN_SAMPLES, SIGMA_RANGE};
use crate::lognormal::normal_cdf;
use crate::normal_lm::{self, LeastSquares};
use crate::observe::velocities;
use crate::planar::{Movement, PlanarStroke};

/// How many strokes to extract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokeCount {
    /// Add strokes while each buys at least [`MIN_GAIN_DB`] (or two together twice that).
    Auto,
    /// This many (at least one; fewer only if the speed left unexplained is zero everywhere).
    Exactly(usize),
}

/// A stroke that buys less than this (dB of the combined velocity-and-trajectory SNR) is not
/// added in [`StrokeCount::Auto`], unless the next one brings the two to twice this.
pub const MIN_GAIN_DB: f64 = 1.0;

/// Each stroke needs at least this many samples of its own.
const SAMPLES_PER_STROKE: usize = 6;

/// No more strokes than this, however long the recording.
pub const MAX_STROKES: usize = 24;

/// The refinement stops when a step lowers the cost by less than this fraction and the linear
/// model predicted no more: the stroke-adding loop asks for whole decibels; 1e-5 is 0.00004 dB.
const FTOL: f64 = 1e-5;
/// At most this many residual evaluations in one refinement (at least two per parameter): on
/// recorded motion the last of a longer search crawl along directions the data hardly pin down
/// (a stroke's t0 and σ trading off).
const MAX_EVALUATIONS: usize = 120;

/// Candidate peaks tried for each new stroke before the search gives up.
const TRIES: usize = 3;

/// The level (fraction of the peak speed) whose crossings time a new stroke.
const LEVEL: f64 = 0.5;

/// The extracted movement and how well it explains the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Extraction {
    /// Strokes in order of their start, on the recording's clock.
    pub movement: Movement,
    pub snr_velocity_db: f64,
    pub snr_trajectory_db: f64,
    /// R² of the positions on each axis; `None` for an axis whose positions do not vary.
    pub r2: [Option<f64>; 2],
}

/// Why a recording cannot be extracted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExtractError {
    #[error("{x} x and {y} y positions for {t} times")]
    Shape { t: usize, x: usize, y: usize },
    #[error("{got} samples; at least {min} are needed")]
    TooShort { got: usize, min: usize },
    #[error("sample {index} is not a finite number")]
    NotFinite { index: usize },
    #[error("sample {index}: time does not increase ({t} after {previous})")]
    TimeNotIncreasing { index: usize, t: f64, previous: f64 },
    #[error("the positions never change (or vary too little to measure): there is no movement to extract")]
    Flat,
    #[error("{asked} strokes asked for: between 1 and {max} for {samples} samples")]
    StrokeCount {
        asked: usize,
        max: usize,
        samples: usize,
    },
}

/// Extracts the strokes of the trajectory `(t, x, y)`.
pub fn extract(
    t: &[f64],
    x: &[f64],
    y: &[f64],
    count: StrokeCount,
) -> Result<Extraction, ExtractError> {
    check(t, x, y)?;
    let data = Data::new(t, x, y);
    let most = (t.len() / SAMPLES_PER_STROKE).clamp(1, MAX_STROKES);
    let target = match count {
        StrokeCount::Auto => most,
        StrokeCount::Exactly(n) if (1..=most).contains(&n) => n,
        StrokeCount::Exactly(n) => {
            return Err(ExtractError::StrokeCount {
                asked: n,
                max: most,
                samples: t.len(),
            })
        }
    };
    let movement = data.search_thinned_first(count, target);
    Ok(data.finish(movement))
}

/// A search on thinned samples whose answer explains the trajectory to less than this is done
/// again on every sample: good extractions of handwriting reach 20–30 dB.
const QUICK_ENOUGH_DB: f64 = 20.0;

/// The stroke search samples a recording at about this rate: a human stroke of a few tenths
/// of a second still has a dozen samples or more, and a faster recording adds rows to every
/// refinement's factorisation without telling its strokes apart any better.
const SEARCH_RATE_HZ: f64 = 40.0;

/// Every how many samples the search looks at: as many of the median interval as fit in one
/// interval at [`SEARCH_RATE_HZ`], at least one (2 at 80 and 100 Hz, 3 at 120 Hz; below 80 Hz
/// every sample).
fn search_step(t: &[f64]) -> usize {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    ((1.0 / SEARCH_RATE_HZ) / median).floor().max(1.0) as usize
}

fn check(t: &[f64], x: &[f64], y: &[f64]) -> Result<(), ExtractError> {
    if x.len() != t.len() || y.len() != t.len() {
        return Err(ExtractError::Shape {
            t: t.len(),
            x: x.len(),
            y: y.len(),
        });
    }
    if t.len() < MIN_SAMPLES {
        return Err(ExtractError::TooShort {
            got: t.len(),
            min: MIN_SAMPLES,
        });
    }
    if let Some(index) =
        (0..t.len()).find(|&k| !(t[k].is_finite() && x[k].is_finite() && y[k].is_finite()))
    {
        return Err(ExtractError::NotFinite { index });
    }
    if let Some(k) = (1..t.len()).find(|&k| t[k] <= t[k - 1]) {
        return Err(ExtractError::TimeNotIncreasing {
            index: k,
            t: t[k],
            previous: t[k - 1],
        });
    }
    // Spread about the mean, as the trajectory SNR measures it: zero (or so small or large
    // that it is not a finite number) leaves nothing to measure a fit against.
    let spread = |p: &[f64]| {
        let mean = p.iter().sum::<f64>() / p.len() as f64;
        p.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
    };
    let moves = |p: &[f64]| p.iter().any(|v| *v != p[0]);
    let total = spread(x) + spread(y);
    if !((moves(x) || moves(y)) && total > 0.0 && total.is_finite()) {
        return Err(ExtractError::Flat);
    }
    Ok(())
}

/// The recording on its own clock (t = 0 at the first sample), with estimated velocities and
/// the weight that puts positions on the velocities' scale.
struct Data {
    origin: f64,
    t: Vec<f64>,
    p: [Vec<f64>; 2],
    v: [Vec<f64>; 2],
    mean: [f64; 2],
    weight: f64,
}

impl Data {
    fn new(t: &[f64], x: &[f64], y: &[f64]) -> Data {
        let origin = t[0];
        let t: Vec<f64> = t.iter().map(|s| s - origin).collect();
        let v = [velocities(&t, x, 3), velocities(&t, y, 3)];
        let n = t.len() as f64;
        let mean = [x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n];
        let spread: f64 = (0..t.len())
            .map(|k| (x[k] - mean[0]).powi(2) + (y[k] - mean[1]).powi(2))
            .sum();
        let energy: f64 = (0..t.len())
            .map(|k| v[0][k].powi(2) + v[1][k].powi(2))
            .sum();
        Data {
            origin,
            weight: (energy / spread).sqrt(),
            t,
            p: [x.to_vec(), y.to_vec()],
            v,
            mean,
        }
    }

    /// [`Data::search`], on every k-th sample of a fast recording ([`search_step`]; its
    /// velocities estimated at the full rate first) if the thinned samples still number at
    /// least [`MIN_SAMPLES`] and hold the strokes asked for (in `Auto`, at most one for every
    /// [`SAMPLES_PER_STROKE`] of them); the strokes found are then refined jointly on every
    /// sample.
    fn search_thinned_first(&self, count: StrokeCount, target: usize) -> Movement {
        let step = search_step(&self.t);
        let thinned = (step > 1).then(|| self.every(step));
        let Some((coarse, most)) = thinned
            .map(|c| {
                let most = (c.t.len() / SAMPLES_PER_STROKE).min(MAX_STROKES);
                (c, most)
            })
            .filter(|(c, most)| {
                c.t.len() >= MIN_SAMPLES
                    && *most >= 1
                    && (count == StrokeCount::Auto || target <= *most)
            })
        else {
            return self.search(count, target);
        };
        let quick = self.refine(coarse.search(count, target.min(most)));
        // The greedy search can go astray on the thinned samples where it would not on all of
        // them (one of the 38 mouse trials: a first stroke that drifts across the whole
        // recording, 3.7 dB): a quick answer that explains the data poorly is checked against
        // the full search's.
        if self.trajectory_snr_db(&quick) >= QUICK_ENOUGH_DB {
            return quick;
        }
        let full = self.search(count, target);
        if self.cost(&full) < self.cost(&quick) {
            full
        } else {
            quick
        }
    }

    /// Every `step`-th sample, with the velocities estimated from all of them.
    fn every(&self, step: usize) -> Data {
        let pick = |v: &[f64]| v.iter().step_by(step).copied().collect::<Vec<f64>>();
        Data {
            origin: self.origin,
            t: pick(&self.t),
            p: [pick(&self.p[0]), pick(&self.p[1])],
            v: [pick(&self.v[0]), pick(&self.v[1])],
            mean: self.mean,
            weight: self.weight,
        }
    }

    /// Strokes added one at a time until `target`, or in [`StrokeCount::Auto`] until strokes
    /// stop buying [`MIN_GAIN_DB`] each: an addition that gains less is kept on trial, and the
    /// search goes on only if the next one brings the two to twice that (a correction can take
    /// two strokes where one alone explains little: one of the mouse trials stopped at six
    /// strokes and R² 0.9944; the search now goes on to eleven, 0.9997). A stroke that makes
    /// things worse ends the search. Each candidate comes from one of the
    /// largest unexplained speed peaks and is refined locally, with the strokes it overlaps;
    /// after each addition all strokes are also refined jointly. The search goes on from the
    /// local refinement (a joint one can settle one stroke across two peaks, and leave no
    /// clean peak for the next), and the answer is the best joint refinement — in `Auto`,
    /// whichever number of strokes explains the data best; otherwise the last.
    fn search(&self, count: StrokeCount, target: usize) -> Movement {
        let mut movement = Movement {
            start: [self.p[0][0], self.p[1][0]],
            strokes: Vec::new(),
        };
        let mut cost = self.cost(&movement);
        let mut answer: Option<(f64, Movement)> = None;
        // The cost and movement before an addition that gained less than its decibel, while it
        // is on trial.
        let mut on_trial: Option<(f64, Movement)> = None;
        while movement.strokes.len() < target {
            // What this addition must gain to be kept outright: its decibel, or what the stroke
            // on trial left of the two's.
            let needed = on_trial.as_ref().map_or(MIN_GAIN_DB, |(before, _)| {
                2.0 * MIN_GAIN_DB - 10.0 * (before / cost).log10()
            });
            let mut best: Option<(f64, Movement)> = None;
            for guess in self.new_strokes(&movement) {
                let mut candidate = movement.clone();
                candidate.strokes.push(guess);
                let new = candidate.strokes.len() - 1;
                let candidate = self.refine_around(candidate, new);
                let new_cost = self.cost(&candidate);
                if best.as_ref().is_none_or(|b| new_cost < b.0) {
                    best = Some((new_cost, candidate));
                }
                if 10.0 * (cost / new_cost).log10() >= needed {
                    break;
                }
            }
            let Some((new_cost, candidate)) = best else {
                break;
            };
            let gain_db = |before: f64| 10.0 * (before / new_cost).log10();
            // A NaN gain (nothing left to explain) stops it too.
            let short_of =
                |gain: f64, needed: f64| gain.partial_cmp(&needed).is_none_or(|o| o.is_lt());
            if count == StrokeCount::Auto {
                match &on_trial {
                    // Nothing left to explain (NaN), or a stroke that makes things worse.
                    None if gain_db(cost).is_nan() || gain_db(cost) <= 0.0 => break,
                    None if short_of(gain_db(cost), MIN_GAIN_DB) => {
                        // Kept on trial: no answer from it until the next addition pays for both.
                        let before = std::mem::replace(&mut movement, candidate);
                        on_trial = Some((cost, before));
                        cost = new_cost;
                        continue;
                    }
                    Some((before, _)) if short_of(gain_db(*before), 2.0 * MIN_GAIN_DB) => break,
                    _ => on_trial = None,
                }
            }
            let joint = self.refine(candidate.clone());
            let joint_cost = self.cost(&joint);
            if count != StrokeCount::Auto || answer.as_ref().is_none_or(|a| joint_cost < a.0) {
                answer = Some((joint_cost, joint));
            }
            movement = candidate;
            cost = new_cost;
        }
        // Without an answer, the movement as it was before a stroke on trial.
        answer.map_or_else(|| on_trial.map_or(movement, |t| t.1), |a| a.1)
    }

    /// Sum of squared residuals: velocities, and positions times the weight.
    fn cost(&self, m: &Movement) -> f64 {
        let (v, p) = self.errors(m);
        v + self.weight * self.weight * p
    }

    /// The trajectory SNR of `m`, as [`Data::finish`] reports it.
    fn trajectory_snr_db(&self, m: &Movement) -> f64 {
        snr_db(self.spread(0) + self.spread(1), self.errors(m).1)
    }

    /// Σ(p − p̄)² on `axis`.
    fn spread(&self, axis: usize) -> f64 {
        self.p[axis]
            .iter()
            .map(|p| (p - self.mean[axis]).powi(2))
            .sum()
    }

    /// Σ|v − v̂|² and Σ|p − p̂|².
    fn errors(&self, m: &Movement) -> (f64, f64) {
        let (mut ev, mut ep) = (0.0, 0.0);
        for (k, &t) in self.t.iter().enumerate() {
            let (v, p) = m.kinematics(t);
            for a in 0..2 {
                ev += (self.v[a][k] - v[a]).powi(2);
                ep += (self.p[a][k] - p[a]).powi(2);
            }
        }
        (ev, ep)
    }

    /// Candidate strokes for the [`TRIES`] largest peaks of the speed `m` leaves unexplained.
    fn new_strokes(&self, m: &Movement) -> Vec<PlanarStroke> {
        let residual: Vec<[f64; 2]> = (0..self.t.len())
            .map(|k| {
                let v = m.velocity(self.t[k]);
                [self.v[0][k] - v[0], self.v[1][k] - v[1]]
            })
            .collect();
        let speed: Vec<f64> = residual.iter().map(|r| r[0].hypot(r[1])).collect();
        let n = speed.len();
        let mut peaks: Vec<usize> = (0..n)
            .filter(|&k| {
                speed[k] > 0.0
                    && (k == 0 || speed[k] > speed[k - 1])
                    && (k + 1 == n || speed[k] >= speed[k + 1])
            })
            .collect();
        peaks.sort_by(|a, b| speed[*b].total_cmp(&speed[*a]));
        peaks.truncate(TRIES);
        peaks
            .into_iter()
            .map(|peak| self.stroke_at(&speed, &residual, peak))
            .collect()
    }

    /// The stroke whose speed peaks at sample `peak` of the residual.
    fn stroke_at(&self, speed: &[f64], residual: &[[f64; 2]], peak: usize) -> PlanarStroke {
        let left = self.level_point(speed, peak, -1);
        let right = self.level_point(speed, peak, 1);
        let (sigma, mu, t0) = timing(self.t[peak], left, right, self.t[1] - self.t[0]);
        let d = speed[peak]
            * sigma
            * (2.0 * std::f64::consts::PI).sqrt()
            * (mu - sigma * sigma / 2.0).exp();
        let angle = |time: f64| {
            let k = self.t.partition_point(|s| *s < time).min(self.t.len() - 1);
            residual[k][1].atan2(residual[k][0])
        };
        let z = |time: f64| ((time - t0).max(1e-12).ln() - mu) / sigma;
        let points: Vec<(f64, f64)> = [left.0, self.t[peak], right.0]
            .into_iter()
            .map(|time| (normal_cdf(z(time)), angle(time)))
            .collect();
        let (theta_s, theta_e) = turn(&points);
        PlanarStroke {
            d,
            t0,
            mu,
            sigma,
            theta_s,
            theta_e,
        }
    }

    /// Walking from `peak` in `step` direction: the time where `speed` falls to [`LEVEL`] of
    /// the peak (interpolated), or the local minimum or end reached first, with its level.
    fn level_point(&self, speed: &[f64], peak: usize, step: isize) -> (f64, f64) {
        let top = speed[peak];
        let mut k = peak;
        loop {
            let next = k as isize + step;
            if next < 0 || next as usize >= speed.len() || speed[next as usize] > speed[k] {
                return (self.t[k], speed[k] / top);
            }
            let n = next as usize;
            if speed[n] <= LEVEL * top {
                let f = (speed[k] - LEVEL * top) / (speed[k] - speed[n]);
                return (self.t[k] + f * (self.t[n] - self.t[k]), LEVEL);
            }
            k = n;
        }
    }

    /// All strokes and the start refined together; the refinement's end point if it explains
    /// the data better than where it began.
    fn refine(&self, start: Movement) -> Movement {
        self.refine_with(start, false)
    }

    /// [`Data::refine`], the start held where it is if `fixed_start`.
    fn refine_with(&self, start: Movement, fixed_start: bool) -> Movement {
        let fixed = fixed_start.then_some(start.start);
        let problem = Problem {
            data: self,
            fixed_start: fixed,
        };
        let params = encode(&start, fixed_start);
        let settings = normal_lm::Settings {
            ftol: FTOL,
            max_evaluations: MAX_EVALUATIONS.max(2 * (params.len() + 1)),
        };
        let solved = normal_lm::minimize(&problem, params, settings);
        let refined = decode(&solved, fixed);
        let (a, b) = (self.cost(&refined), self.cost(&start));
        if a.is_finite() && a < b {
            refined
        } else {
            start
        }
    }

    /// Stroke `new` of `m` refined with the strokes it overlaps, on the samples they span,
    /// the others held: judging a candidate costs about the same however many strokes there
    /// are. The window ends where the free strokes do, though their displacement carries on to
    /// the later samples: the full cost that judges the candidate, and the joint refinement
    /// after it, see those.
    fn refine_around(&self, mut m: Movement, new: usize) -> Movement {
        let span = |s: &PlanarStroke| {
            let (a, b) = (s.mu - 3.0 * s.sigma, s.mu + 3.0 * s.sigma);
            (s.t0 + a.exp(), s.t0 + b.exp())
        };
        let (a, b) = span(&m.strokes[new]);
        let free: Vec<usize> = (0..m.strokes.len())
            .filter(|&i| {
                let (c, d) = span(&m.strokes[i]);
                c < b && d > a
            })
            .collect();
        let (lo, hi) = free.iter().fold((a, b), |(lo, hi), &i| {
            let (c, d) = span(&m.strokes[i]);
            (lo.min(c), hi.max(d))
        });
        let (ka, kb) = (
            self.t.partition_point(|t| *t < lo),
            self.t.partition_point(|t| *t <= hi),
        );
        let everything = free.len() == m.strokes.len() && ka == 0 && kb == self.t.len();
        if kb <= ka || everything {
            return self.refine(m);
        }
        let held = Movement {
            start: m.start,
            strokes: (0..m.strokes.len())
                .filter(|i| !free.contains(i))
                .map(|i| m.strokes[i])
                .collect(),
        };
        // What the held strokes leave to explain, on the window's samples.
        let window = Data {
            origin: self.origin,
            t: self.t[ka..kb].to_vec(),
            p: [0, 1].map(|axis| {
                (ka..kb)
                    .map(|k| self.p[axis][k] - held.position(self.t[k])[axis])
                    .collect()
            }),
            v: [0, 1].map(|axis| {
                (ka..kb)
                    .map(|k| self.v[axis][k] - held.velocity(self.t[k])[axis])
                    .collect()
            }),
            mean: self.mean,
            weight: self.weight,
        };
        let local = Movement {
            start: [0.0; 2],
            strokes: free.iter().map(|&i| m.strokes[i]).collect(),
        };
        let refined = window.refine_with(local, true);
        for (slot, stroke) in free.iter().zip(refined.strokes) {
            m.strokes[*slot] = stroke;
        }
        m
    }

    /// The movement on the recording's clock, strokes in order of start, with its quality.
    fn finish(&self, mut m: Movement) -> Extraction {
        let (ev, ep) = self.errors(&m);
        let energy: f64 = (0..self.t.len())
            .map(|k| self.v[0][k].powi(2) + self.v[1][k].powi(2))
            .sum();
        let axis_error = |a: usize| -> f64 {
            (0..self.t.len())
                .map(|k| (self.p[a][k] - m.position(self.t[k])[a]).powi(2))
                .sum()
        };
        let r2 = [0, 1].map(|a| {
            let s = self.spread(a);
            (s > 0.0).then(|| 1.0 - axis_error(a) / s)
        });
        for s in &mut m.strokes {
            *s = s.with_positive_length().with_start_angle_in_half_turn();
            s.t0 += self.origin;
        }
        m.strokes.sort_by(|a, b| a.t0.total_cmp(&b.t0));
        Extraction {
            movement: m,
            snr_velocity_db: snr_db(energy, ev),
            snr_trajectory_db: snr_db(self.spread(0) + self.spread(1), ep),
            r2,
        }
    }
}

fn snr_db(signal: f64, error: f64) -> f64 {
    if error > 0.0 {
        10.0 * (signal / error).log10()
    } else {
        f64::INFINITY
    }
}

/// σ, μ and t0 of a lognormal peaking at `peak_t` whose speed has fallen to the levels
/// `left.1` and `right.1` at `left.0` and `right.0`. In log-time the profile is a Gaussian
/// of width σ, so a level f lies `σ w`, `w = √(−2 ln f)`, from the peak:
/// `(t₊ − t_p) / (t_p − t₋) = (e^{σ w₊} − 1) / (1 − e^{−σ w₋})`, increasing in σ. A side where
/// the speed hardly fell says nothing; `dt` (the sampling step) bounds the fallback.
fn timing(peak_t: f64, left: (f64, f64), right: (f64, f64), dt: f64) -> (f64, f64, f64) {
    let (lo, hi) = SIGMA_RANGE;
    let width = |f: f64| (f < 0.95).then(|| (-2.0 * f.max(1e-6).ln()).sqrt());
    let (wl, wr) = (width(left.1), width(right.1));
    let (dl, dr) = (peak_t - left.0, right.0 - peak_t);
    let (sigma, tau_peak) = match (wl, wr) {
        (Some(wl), Some(wr)) if dl > 0.0 && dr > 0.0 => {
            let ratio = |s: f64| ((s * wr).exp() - 1.0) / (1.0 - (-s * wl).exp());
            let target = dr / dl;
            let sigma = if target <= ratio(lo) {
                lo
            } else if target >= ratio(hi) {
                hi
            } else {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if ratio(m) < target {
                        a = m
                    } else {
                        b = m
                    }
                }
                0.5 * (a + b)
            };
            (sigma, dl / (1.0 - (-sigma * wl).exp()))
        }
        (Some(wl), _) if dl > 0.0 => (0.3, dl / (1.0 - (-0.3 * wl).exp())),
        (_, Some(wr)) if dr > 0.0 => (0.3, dr / ((0.3 * wr).exp() - 1.0)),
        _ => (0.3, 5.0 * dt.max(1e-3)),
    };
    let mu = tau_peak.ln() + sigma * sigma;
    (sigma, mu, peak_t - tau_peak)
}

/// θs and θe of `θ = θs + (θe − θs) Φ` through `(Φ, θ)` points by least squares, the angles
/// unwrapped around the middle one; the turn at most half a circle either way.
fn turn(points: &[(f64, f64)]) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let middle = points[points.len() / 2].1;
    let unwrapped: Vec<(f64, f64)> = points
        .iter()
        .map(|(p, a)| (*p, middle + (a - middle + pi).rem_euclid(2.0 * pi) - pi))
        .collect();
    let n = unwrapped.len() as f64;
    let mp = unwrapped.iter().map(|q| q.0).sum::<f64>() / n;
    let ma = unwrapped.iter().map(|q| q.1).sum::<f64>() / n;
    let spp: f64 = unwrapped.iter().map(|q| (q.0 - mp).powi(2)).sum();
    let spa: f64 = unwrapped.iter().map(|q| (q.0 - mp) * (q.1 - ma)).sum();
    let delta = if spp > 1e-6 {
        (spa / spp).clamp(-pi, pi)
    } else {
        0.0
    };
    let theta_s = ma - delta * mp;
    (theta_s, theta_s + delta)
}

/// Parameters per stroke in the refinement: D, t0, μ, b, θs, θe with
/// `σ = σ_min + (σ_max − σ_min) sigmoid(b)`; the start position first.
const PER_STROKE: usize = 6;

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The parameters of `m`; its start among them unless `fixed_start`.
fn encode(m: &Movement, fixed_start: bool) -> DVector<f64> {
    let (lo, hi) = SIGMA_RANGE;
    let mut p = if fixed_start {
        Vec::new()
    } else {
        vec![m.start[0], m.start[1]]
    };
    for s in &m.strokes {
        let u = ((s.sigma - lo) / (hi - lo)).clamp(1e-6, 1.0 - 1e-6);
        p.extend([s.d, s.t0, s.mu, (u / (1.0 - u)).ln(), s.theta_s, s.theta_e]);
    }
    DVector::from_vec(p)
}

/// The movement of parameters `p`, starting at `fixed_start` or where `p` says.
fn decode(p: &DVector<f64>, fixed_start: Option<[f64; 2]>) -> Movement {
    let (lo, hi) = SIGMA_RANGE;
    let first = if fixed_start.is_some() { 0 } else { 2 };
    let strokes = p.as_slice()[first..]
        .chunks_exact(PER_STROKE)
        .map(|c| PlanarStroke {
            d: c[0],
            t0: c[1],
            mu: c[2],
            sigma: lo + (hi - lo) * sigmoid(c[3]),
            theta_s: c[4],
            theta_e: c[5],
        })
        .collect();
    Movement {
        start: fixed_start.unwrap_or_else(|| [p[0], p[1]]),
        strokes,
    }
}

/// The joint least-squares problem: residuals `[v̂x − vx, v̂y − vy, w(x̂ − x), w(ŷ − y)]` per
/// sample.
struct Problem<'a> {
    data: &'a Data,
    /// The start, when it is not refined.
    fixed_start: Option<[f64; 2]>,
}

impl Problem<'_> {
    /// Index of stroke `i`'s first parameter.
    fn first(&self, i: usize) -> usize {
        PER_STROKE * i + if self.fixed_start.is_some() { 0 } else { 2 }
    }
}

impl LeastSquares for Problem<'_> {
    fn residuals(&self, params: &DVector<f64>) -> Option<DVector<f64>> {
        let m = decode(params, self.fixed_start);
        let d = self.data;
        let mut r = DVector::zeros(4 * d.t.len());
        for (k, &t) in d.t.iter().enumerate() {
            let (v, p) = m.kinematics(t);
            for a in 0..2 {
                r[4 * k + a] = v[a] - d.v[a][k];
                r[4 * k + 2 + a] = d.weight * (p[a] - d.p[a][k]);
            }
        }
        r.iter().all(|x| x.is_finite()).then_some(r)
    }

    fn jacobian(&self, params: &DVector<f64>) -> Option<DMatrix<f64>> {
        let m = decode(params, self.fixed_start);
        let d = self.data;
        let (lo, hi) = SIGMA_RANGE;
        let mut j = DMatrix::zeros(4 * d.t.len(), params.len());
        for (k, &t) in d.t.iter().enumerate() {
            // The start position moves every position residual one for one.
            if self.fixed_start.is_none() {
                j[(4 * k + 2, 0)] = d.weight;
                j[(4 * k + 3, 1)] = d.weight;
            }
            for (i, s) in m.strokes.iter().enumerate() {
                let Some(state) = s.state(t) else { continue };
                let g = sigmoid(params[self.first(i) + 3]);
                let chain = [1.0, 1.0, 1.0, (hi - lo) * g * (1.0 - g), 1.0, 1.0];
                for (q, link) in chain.iter().enumerate() {
                    let col = self.first(i) + q;
                    for a in 0..2 {
                        j[(4 * k + a, col)] = state.d_velocity[a][q] * link;
                        j[(4 * k + 2 + a, col)] = d.weight * state.d_displacement[a][q] * link;
                    }
                }
            }
        }
        j.iter().all(|x| x.is_finite()).then_some(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The refinement's Jacobian — stroke columns, σ's sigmoid, the start's columns or their
    /// absence — against central differences of its residuals.
    #[test]
    fn the_jacobian_is_the_residuals_derivative() {
        let m = Movement {
            start: [0.1, -0.2],
            strokes: vec![
                PlanarStroke {
                    d: 0.3,
                    t0: -0.1,
                    mu: -0.9,
                    sigma: 0.3,
                    theta_s: 0.4,
                    theta_e: 1.2,
                },
                PlanarStroke {
                    d: 0.1,
                    t0: 0.3,
                    mu: -1.3,
                    sigma: 0.2,
                    theta_s: 2.0,
                    theta_e: 1.9,
                },
            ],
        };
        let t: Vec<f64> = (0..60).map(|k| k as f64 / 50.0).collect();
        // Data off the model, so the residuals are not zero.
        let x: Vec<f64> = t
            .iter()
            .map(|t| m.position(*t)[0] + 0.01 * (7.0 * t).sin())
            .collect();
        let y: Vec<f64> = t.iter().map(|t| m.position(*t)[1] - 0.02 * t).collect();
        let data = Data::new(&t, &x, &y);
        for fixed_start in [false, true] {
            let fixed = fixed_start.then_some(m.start);
            let problem = Problem {
                data: &data,
                fixed_start: fixed,
            };
            let p0 = encode(&m, fixed_start);
            let j = problem.jacobian(&p0).unwrap();
            assert_eq!(j.ncols(), p0.len());
            for col in 0..p0.len() {
                let h = 1e-6;
                let mut p = p0.clone();
                p[col] += h;
                let up = problem.residuals(&p).unwrap();
                p[col] -= 2.0 * h;
                let down = problem.residuals(&p).unwrap();
                for row in 0..up.len() {
                    let numeric = (up[row] - down[row]) / (2.0 * h);
                    let analytic = j[(row, col)];
                    assert!(
                        (numeric - analytic).abs() < 1e-5 * (1.0 + analytic.abs()),
                        "fixed start {fixed_start}: row {row} column {col}: {analytic} vs {numeric}"
                    );
                }
            }
        }
    }
}
