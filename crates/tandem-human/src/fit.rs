//! Fitting a stroke to recorded trajectories by Levenberg–Marquardt (eq. 2 of the paper):
//! the parameters `{D, t0, μ, σ}` of each axis minimise the sum of squared velocity errors over
//! every sample of every trial.
//!
//! The axes are independent given the data, so each is fitted on its own (four parameters),
//! from closed-form starting points: the peak time and peak speed of the data give μ and t0
//! for a chosen σ, the integral of the velocity gives D. Several starts are tried per axis (six
//! σ, each with the peak time moved a little either way) and the best fit kept: on real, noisy
//! recordings a single start often ends in a poor local minimum.
//!
//! A lognormal with σ → 0 and t0 → −∞ tends to a Gaussian bump, and recorded motion (a long
//! rest before the movement) can pull a free fit there: parameters that explain the data but
//! mean nothing. So the fit works on bounded parameters: `σ = σ_min + (σ_max − σ_min)
//! sigmoid(b)` within [`SIGMA_RANGE`], and `t0 = t_peak − e^a`, before the data's peak. The `levenberg-marquardt` crate works on
//! nalgebra 0.34; that version stays inside this module.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{storage::Owned, DVector, Dyn, OMatrix, Vector4, U4};
use rayon::prelude::*;

use crate::lognormal::Lognormal;
use crate::model::Stroke;
use crate::normal_lm;

/// One trial: sample times (seconds, any origin) and the velocity on each axis at each.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityTrial {
    pub t: Vec<f64>,
    /// `v[axis][sample]`.
    pub v: Vec<Vec<f64>>,
}

impl VelocityTrial {
    /// Every `n`-th sample.
    fn every(&self, n: usize) -> VelocityTrial {
        VelocityTrial {
            t: self.t.iter().step_by(n).copied().collect(),
            v: self
                .v
                .iter()
                .map(|a| a.iter().step_by(n).copied().collect())
                .collect(),
        }
    }
}

/// A fitted stroke and how well it explains the data.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub stroke: Stroke,
    /// `10 log10(Σ|v|² / Σ|v − v̂|²)` over every fitted sample, the sigma-lognormal
    /// literature's measure of fit quality.
    pub snr_db: f64,
    /// The same per axis.
    pub axis_snr_db: Vec<f64>,
}

/// Below this SNR a fit explains the data poorly: callers should say so.
pub const POOR_SNR_DB: f64 = 10.0;

/// R² of the positions a fitted axis predicts, `c + D Φ(z(t))`, against recorded positions
/// `x` at times `t` (the offset c is the least-squares one): 1 is perfect, 0 no better than
/// the mean. `None` when the positions do not vary.
pub fn position_r2(axis: &Lognormal, t: &[f64], x: &[f64]) -> Option<f64> {
    let n = x.len().min(t.len());
    if n < 2 {
        return None;
    }
    let model: Vec<f64> = t[..n].iter().map(|t| axis.travel(*t)).collect();
    let offset = (0..n).map(|k| x[k] - model[k]).sum::<f64>() / n as f64;
    let mean = x[..n].iter().sum::<f64>() / n as f64;
    let sst: f64 = x[..n].iter().map(|v| (v - mean).powi(2)).sum();
    let sse: f64 = (0..n).map(|k| (x[k] - model[k] - offset).powi(2)).sum();
    (sst > 0.0).then(|| 1.0 - sse / sst)
}

pub(crate) fn snr(signal: f64, error: f64) -> f64 {
    if error > 0.0 {
        10.0 * (signal / error).log10()
    } else {
        f64::INFINITY
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("nothing to fit: no trials")]
    NoTrials,
    #[error("trial {trial} has {got} samples; at least {min} are needed")]
    TooFewSamples {
        trial: usize,
        got: usize,
        min: usize,
    },
    #[error("trial {trial}: axis {axis} has {got} velocity samples for {expected} times")]
    Shape {
        trial: usize,
        axis: usize,
        got: usize,
        expected: usize,
    },
    #[error("trial {trial}: sample times must increase")]
    TimeNotIncreasing { trial: usize },
    #[error("the data are not finite numbers")]
    NotFinite,
}

/// Fewer samples than this cannot pin four parameters down with any confidence.
pub const MIN_SAMPLES: usize = 10;

/// The range of σ a fitted stroke may take (human strokes lie well inside it).
pub const SIGMA_RANGE: (f64, f64) = (0.05, 1.2);

/// An axis that travels less than this (metres) is taken as not moving: D = 0.
const STILL_M: f64 = 1e-4;

/// Fits one stroke (one lognormal per axis) to every trial at once.
pub fn fit_stroke(trials: &[VelocityTrial]) -> Result<Fit, FitError> {
    let axes = trials.first().ok_or(FitError::NoTrials)?.v.len();
    for (i, tr) in trials.iter().enumerate() {
        if tr.t.len() < MIN_SAMPLES {
            return Err(FitError::TooFewSamples {
                trial: i,
                got: tr.t.len(),
                min: MIN_SAMPLES,
            });
        }
        if tr.t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FitError::TimeNotIncreasing { trial: i });
        }
        for axis in 0..axes {
            let got = tr.v.get(axis).map_or(0, Vec::len);
            if got != tr.t.len() {
                return Err(FitError::Shape {
                    trial: i,
                    axis,
                    got,
                    expected: tr.t.len(),
                });
            }
        }
        if tr
            .t
            .iter()
            .chain(tr.v.iter().flatten())
            .any(|x| !x.is_finite())
        {
            return Err(FitError::NotFinite);
        }
    }
    let mut stroke = Stroke::unbounded(Vec::with_capacity(axes));
    for axis in 0..axes {
        stroke.axes.push(fit_axis(trials, axis));
    }
    // Axes that did not move take the timing of the axis that moved most, so the stroke's
    // duration is still meaningful if the scene later asks them to move.
    if let Some(lead) = stroke
        .axes
        .iter()
        .copied()
        .max_by(|a, b| a.d.abs().total_cmp(&b.d.abs()))
    {
        for a in &mut stroke.axes {
            if a.d == 0.0 {
                *a = Lognormal { d: 0.0, ..lead };
            }
        }
    }
    let mut signal = vec![0.0; axes];
    let mut error = vec![0.0; axes];
    for tr in trials {
        for (k, &t) in tr.t.iter().enumerate() {
            for (axis, a) in stroke.axes.iter().enumerate() {
                let v = tr.v[axis][k];
                signal[axis] += v * v;
                error[axis] += (v - a.velocity(t)).powi(2);
            }
        }
    }
    let snr_db = snr(signal.iter().sum(), error.iter().sum());
    let axis_snr_db = (0..axes).map(|a| snr(signal[a], error[a])).collect();
    Ok(Fit {
        stroke,
        snr_db,
        axis_snr_db,
    })
}

/// The best of a few LM fits of one axis from closed-form starting points.
fn fit_axis(trials: &[VelocityTrial], axis: usize) -> Lognormal {
    // D: the mean travel (trapezoid integral of the velocity); the peak: medians over trials.
    let mut travel = Vec::new();
    let mut peaks = Vec::new();
    for tr in trials {
        let v = &tr.v[axis];
        let d: f64 =
            tr.t.windows(2)
                .zip(v.windows(2))
                .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
                .sum();
        travel.push(d);
        if let Some(k) =
            (0..v.len()).max_by(|a, b| (v[*a] * d.signum()).total_cmp(&(v[*b] * d.signum())))
        {
            peaks.push((tr.t[k], v[k].abs()));
        }
    }
    let d = median(&mut travel);
    if d.abs() < STILL_M {
        return Lognormal {
            d: 0.0,
            t0: 0.0,
            mu: -0.5,
            sigma: 0.3,
        };
    }
    let peak_t = median(&mut peaks.iter().map(|p| p.0).collect::<Vec<_>>());
    let peak_v = median(&mut peaks.iter().map(|p| p.1).collect::<Vec<_>>()).max(1e-9);
    // The movement's rough length, |D| / peak speed, scales the peak-time shifts of the starts.
    let span = d.abs() / peak_v;

    let starts: Vec<Lognormal> = [0.1, 0.2, 0.3, 0.45, 0.65, 0.9]
        .into_iter()
        .flat_map(|sigma| [0.0, -0.15, 0.15].map(move |shift| (sigma, shift)))
        .map(|(sigma, shift)| {
            let mu = -(peak_v * sigma * (2.0 * std::f64::consts::PI).sqrt() / d.abs()).ln()
                + 0.5 * sigma * sigma;
            let t0 = peak_t + shift * span - (mu - sigma * sigma).exp();
            Lognormal { d, t0, mu, sigma }
        })
        .collect();
    // Coarse to fine: every start is solved on every COARSE-th sample (in parallel, judged in
    // their fixed order, so the answer does not depend on the threads), and the best of them
    // is solved again on all the samples.
    let coarse: Vec<VelocityTrial> = trials.iter().map(|t| t.every(COARSE)).collect();
    let from_starts: Vec<[(f64, Lognormal); 2]> = starts
        .par_iter()
        .map(|start| solve_from(&coarse, axis, peak_t, start))
        .collect();
    let best_coarse = first_best(from_starts.into_iter().flatten());
    let best =
        best_coarse.and_then(|(_, s)| first_best(solve_from(trials, axis, peak_t, &s).into_iter()));
    best.map_or(
        Lognormal {
            d,
            t0: peak_t - 0.5,
            mu: -0.7,
            sigma: 0.3,
        },
        |b| b.1,
    )
}

/// Fit on every COARSE-th sample first (the data are sampled far finer than a stroke varies).
const COARSE: usize = 8;

/// LM from `start`: its end point and the start itself, each with its cost on `trials`.
fn solve_from(
    trials: &[VelocityTrial],
    axis: usize,
    peak_t: f64,
    start: &Lognormal,
) -> [(f64, Lognormal); 2] {
    let problem = AxisProblem {
        trials,
        axis,
        peak_t,
        p: AxisProblem::encode(start, peak_t),
    };
    let (solved, _report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    // Whichever explains the data better: LM's end point or, if it wandered off, its start.
    [solved.stroke(), *start].map(|c| (solved.cost(&c), c))
}

/// The candidate of least finite cost; the first of equal ones.
fn first_best<T>(candidates: impl Iterator<Item = (f64, T)>) -> Option<(f64, T)> {
    let mut best: Option<(f64, T)> = None;
    for (cost, candidate) in candidates {
        if cost.is_finite() && best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, candidate));
        }
    }
    best
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The least-squares problem of one axis: parameters (D, a, μ, b) with `t0 = t_peak − e^a`
/// and `σ = σ_min + (σ_max − σ_min) sigmoid(b)`.
struct AxisProblem<'a> {
    trials: &'a [VelocityTrial],
    axis: usize,
    peak_t: f64,
    p: Vector4<f64>,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl AxisProblem<'_> {
    fn encode(s: &Lognormal, peak_t: f64) -> Vector4<f64> {
        let (lo, hi) = SIGMA_RANGE;
        let u = ((s.sigma - lo) / (hi - lo)).clamp(1e-6, 1.0 - 1e-6);
        Vector4::new(
            s.d,
            (peak_t - s.t0).max(1e-6).ln(),
            s.mu,
            (u / (1.0 - u)).ln(),
        )
    }

    fn stroke(&self) -> Lognormal {
        let (lo, hi) = SIGMA_RANGE;
        Lognormal {
            d: self.p[0],
            t0: self.peak_t - self.p[1].exp(),
            mu: self.p[2],
            sigma: lo + (hi - lo) * sigmoid(self.p[3]),
        }
    }

    fn samples(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        axis_samples(self.trials, self.axis)
    }

    fn cost(&self, s: &Lognormal) -> f64 {
        axis_error(self.trials, self.axis, std::slice::from_ref(s))
    }
}

/// Every (time, velocity) sample of one axis of every trial.
fn axis_samples(trials: &[VelocityTrial], axis: usize) -> impl Iterator<Item = (f64, f64)> + '_ {
    trials
        .iter()
        .flat_map(move |tr| tr.t.iter().copied().zip(tr.v[axis].iter().copied()))
}

/// One lognormal's velocity at `t` differentiated by (D, t0, μ, σ): Λ, v (z/σ + 1)/τ, v z/σ
/// and v (z² − 1)/σ; `None` before the stroke starts.
fn velocity_partials(s: &Lognormal, t: f64) -> Option<[f64; 4]> {
    let z = s.z(t)?;
    let tau = t - s.t0;
    let v = s.velocity(t);
    Some([
        s.lambda(t),
        v * (z / s.sigma + 1.0) / tau,
        v * z / s.sigma,
        v * (z * z - 1.0) / s.sigma,
    ])
}

impl LeastSquaresProblem<f64, Dyn, U4> for AxisProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, p: &Vector4<f64>) {
        self.p = *p;
    }

    fn params(&self) -> Vector4<f64> {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let s = self.stroke();
        Some(DVector::from_iterator(
            self.samples().count(),
            self.samples().map(|(t, v)| s.velocity(t) - v),
        ))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        let s = self.stroke();
        let n = self.samples().count();
        let mut j = OMatrix::<f64, Dyn, U4>::zeros(n);
        for (row, (t, _)) in self.samples().enumerate() {
            let Some([dd, dt0, dmu, dsigma]) = velocity_partials(&s, t) else {
                continue;
            };
            // Through ∂t0/∂a = −e^a and ∂σ/∂b = (σ_max − σ_min) sigmoid(b) (1 − sigmoid(b)).
            let (lo, hi) = SIGMA_RANGE;
            let g = sigmoid(self.p[3]);
            j[(row, 0)] = dd;
            j[(row, 1)] = -dt0 * self.p[1].exp();
            j[(row, 2)] = dmu;
            j[(row, 3)] = dsigma * (hi - lo) * g * (1.0 - g);
        }
        Some(j)
    }
}

/// Two overlapping strokes on one axis, fitted to every trial at once from the one-stroke fit
/// `first`: the movement the kinematic theory describes when one lognormal is not enough (a
/// primary movement that stops short and a correction, or a reach that starts slowly). The
/// second stroke starts a little before, during or after the first one's peak, carrying a
/// tenth of the travel either way, and the first keeps the rest; each start is solved on
/// every [`TWO_STROKE_COARSE`]-th sample, and the best again on all of them if on those samples it
/// explains the data at least `min_gain_db` better than `first` does. The pair must be a
/// movement the data show: together about as far as `first` (within a fifth), neither
/// stroke more than half as far again, and both complete (to 1 % of their travel) before the
/// last sample; a second stroke that buys its decibel by stretching a slow tail past the data
/// would make every predicted movement end later than any recorded one. Returns the two
/// strokes, the larger first, and their squared velocity error; `None` if no start could be
/// solved or none gained enough.
pub fn fit_two_strokes(
    trials: &[VelocityTrial],
    axis: usize,
    first: &Lognormal,
    min_gain_db: f64,
) -> Option<([Lognormal; 2], f64)> {
    if first.d == 0.0 {
        return None;
    }
    let peak = first.peak_time();
    // The first stroke's length, from 5 % to 95 % of its travel.
    let span = first.mu.exp() * 2.0 * (1.645 * first.sigma).sinh();
    let starts: Vec<[Lognormal; 2]> = [-0.3, 0.3, 0.6, 0.9]
        .into_iter()
        .flat_map(|at| [0.1, -0.1].map(move |share| (at, share)))
        .map(|(at, share)| {
            let sigma = 0.25;
            let mu = first.mu + 0.4f64.ln();
            let second = Lognormal {
                d: share * first.d,
                t0: peak + at * span - (mu - sigma * sigma).exp(),
                mu,
                sigma,
            };
            let first = Lognormal {
                d: first.d - second.d,
                ..*first
            };
            [first, second]
        })
        .collect();
    let coarse: Vec<VelocityTrial> = trials.iter().map(|t| t.every(TWO_STROKE_COARSE)).collect();
    let solve = |data: &[VelocityTrial], start: &[Lognormal; 2]| {
        let problem = AxisStrokes { trials: data, axis };
        let p = normal_lm::minimize(&problem, AxisStrokes::encode(start), TWO_STROKE_SETTINGS);
        let strokes = AxisStrokes::decode(&p);
        let cost = problem.cost(&strokes);
        cost.is_finite().then_some((cost, strokes))
    };
    let solved: Vec<Option<(f64, [Lognormal; 2])>> =
        starts.par_iter().map(|s| solve(&coarse, s)).collect();
    let best = first_best(solved.into_iter().flatten())?;
    let one = axis_error(&coarse, axis, std::slice::from_ref(first));
    if 10.0 * (one / best.0).log10() < min_gain_db {
        return None;
    }
    let (cost, mut strokes) = solve(trials, &best.1)?;
    let last = trials
        .iter()
        .filter_map(|tr| tr.t.last())
        .fold(f64::NEG_INFINITY, |a, b| a.max(*b));
    let plausible = (strokes[0].d + strokes[1].d - first.d).abs() <= 0.2 * first.d.abs()
        && strokes.iter().all(|s| {
            s.d.abs() <= 1.5 * first.d.abs()
                && s.completion_time(0.01 * s.d.abs())
                    .is_some_and(|t| t <= last)
        });
    if !plausible {
        return None;
    }
    if strokes[1].d.abs() > strokes[0].d.abs() {
        strokes.swap(0, 1);
    }
    Some((strokes, cost))
}

/// The squared velocity error of `strokes` (summed) on one axis of every trial.
pub fn axis_error(trials: &[VelocityTrial], axis: usize, strokes: &[Lognormal]) -> f64 {
    AxisStrokes { trials, axis }.cost(strokes)
}

/// The two-stroke starts are solved on every this many samples (eight parameters: a few
/// hundred samples pin them down).
const TWO_STROKE_COARSE: usize = 16;

const TWO_STROKE_SETTINGS: normal_lm::Settings = normal_lm::Settings {
    ftol: 1e-6,
    max_evaluations: 80,
};

/// The strokes of one axis against every trial: their squared velocity error (any number of
/// strokes), and the least-squares problem of two: parameters (D, t0, μ, b) per stroke,
/// `σ = σ_min + (σ_max − σ_min) sigmoid(b)`.
struct AxisStrokes<'a> {
    trials: &'a [VelocityTrial],
    axis: usize,
}

impl AxisStrokes<'_> {
    fn encode(strokes: &[Lognormal; 2]) -> DVector<f64> {
        let (lo, hi) = SIGMA_RANGE;
        DVector::from_iterator(
            8,
            strokes.iter().flat_map(|s| {
                let u = ((s.sigma - lo) / (hi - lo)).clamp(1e-6, 1.0 - 1e-6);
                [s.d, s.t0, s.mu, (u / (1.0 - u)).ln()]
            }),
        )
    }

    fn decode(p: &DVector<f64>) -> [Lognormal; 2] {
        let (lo, hi) = SIGMA_RANGE;
        std::array::from_fn(|i| Lognormal {
            d: p[4 * i],
            t0: p[4 * i + 1],
            mu: p[4 * i + 2],
            sigma: lo + (hi - lo) * sigmoid(p[4 * i + 3]),
        })
    }

    fn samples(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        axis_samples(self.trials, self.axis)
    }

    /// The strokes' summed velocity less the sample's, at every sample.
    fn errors<'s>(&'s self, strokes: &'s [Lognormal]) -> impl Iterator<Item = f64> + 's {
        self.samples()
            .map(|(t, v)| strokes.iter().map(|s| s.velocity(t)).sum::<f64>() - v)
    }

    fn cost(&self, strokes: &[Lognormal]) -> f64 {
        self.errors(strokes).map(|e| e.powi(2)).sum()
    }
}

impl normal_lm::LeastSquares for AxisStrokes<'_> {
    fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>> {
        let strokes = Self::decode(p);
        let n = self.samples().count();
        let r = DVector::from_iterator(n, self.errors(&strokes));
        r.iter().all(|x| x.is_finite()).then_some(r)
    }

    fn jacobian(&self, p: &DVector<f64>) -> Option<nalgebra_lm::DMatrix<f64>> {
        let strokes = Self::decode(p);
        let (lo, hi) = SIGMA_RANGE;
        let n = self.samples().count();
        let mut j = nalgebra_lm::DMatrix::zeros(n, 8);
        for (row, (t, _)) in self.samples().enumerate() {
            for (i, s) in strokes.iter().enumerate() {
                let Some([dd, dt0, dmu, dsigma]) = velocity_partials(s, t) else {
                    continue;
                };
                let g = sigmoid(p[4 * i + 3]);
                j[(row, 4 * i)] = dd;
                j[(row, 4 * i + 1)] = dt0;
                j[(row, 4 * i + 2)] = dmu;
                j[(row, 4 * i + 3)] = dsigma * (hi - lo) * g * (1.0 - g);
            }
        }
        j.iter().all(|x| x.is_finite()).then_some(j)
    }
}
