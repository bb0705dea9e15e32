//! Sampling-based uncertainty of the human's durations (the paper's estimator).
//!
//! β ~ N(β̂, C) with `C = diag(w ⊙ |dβ/dt|)`, the running mean of how fast the gradient steps
//! of eq. 4 and eq. 5 are moving β: the more the model is being adapted, the wider the
//! spread. For each of n samples, the remaining time of the current action and the duration of
//! every future action are recomputed; their sample standard deviations are σ_t0 and σ_th,i,
//! and the planner takes 3σ.
//!
//! The paper writes `C = diag(w ⊙ |∇β v̂ + ∇β K|)`. Taken literally that does
//! not behave as the paper says it should: `∇β v̂` does not vanish when the model is right (mid-
//! stroke it is large for a perfect worker), and for a slow worker it is *smaller* (its
//! velocities are lower). We use the gradient information through the steps it produces —
//! each step is the gradient scaled by eq. 4's or eq. 5's Levenberg–Marquardt denominator —
//! averaged over the last `spread_time_s` before taking the magnitude, so that observation
//! noise, which pushes both ways, cancels, and a real deviation, which pushes one way, adds up.
//! The spread is large while the model is being adapted and falls once it has converged,
//! which is the paper's intuition ("the less we can trust the duration prediction before the
//! adaptation converges").

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::adapt::Adapter;
use crate::lognormal::normal_quantile;
use crate::model::{dwell_under, ActionModel, Beta, Phase};

/// The number of samples, and the weights w of C per parameter (S_t, s_t, S_D), in seconds:
/// a rate of 1 s⁻¹ in S_t gives it a variance of w.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EstimatorConfig {
    pub samples: usize,
    pub weights: [f64; 3],
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            samples: 500,
            weights: [0.02, 0.02, 0.002],
        }
    }
}

/// Nominal durations under β̂ and their sample standard deviations, seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct DurationEstimate {
    /// t̄_0: what remains of the current action.
    pub remaining_s: f64,
    /// σ_t0 (one standard deviation; the planner takes 3σ).
    pub remaining_sigma_s: f64,
    /// (t̄_h,i, σ_th,i) for each future action.
    pub future: Vec<(f64, f64)>,
}

/// Where the human is in the current action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentAction<'a> {
    pub model: &'a ActionModel,
    pub phase: Phase,
    /// Seconds since the phase began.
    pub clock: f64,
}

/// The estimator: a seeded generator, so the same observations give the same numbers.
#[derive(Debug)]
pub struct Estimator {
    config: EstimatorConfig,
    rng: ChaCha8Rng,
    samples: Vec<Beta>,
}

impl Estimator {
    pub fn new(config: EstimatorConfig, seed: u64) -> Estimator {
        Estimator {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            samples: Vec::new(),
        }
    }

    /// Samples β around the adapter's estimate and returns the durations' spread.
    pub fn estimate(
        &mut self,
        adapter: &Adapter,
        current: CurrentAction,
        future: &[ActionModel],
    ) -> DurationEstimate {
        let beta = adapter.beta();
        let axes = beta.len();
        let r = adapter.config().tolerance;
        let n = self.config.samples.max(2);
        // The standard deviation of each parameter of each axis, from C.
        let sd: Vec<[f64; 3]> = adapter
            .spread()
            .iter()
            .map(|s| std::array::from_fn(|j| (self.config.weights[j] * s[j]).sqrt()))
            .collect();
        let bounds = adapter.config().bounds;
        self.samples.clear();
        for _ in 0..n {
            for axis in 0..axes {
                let mean = beta[axis].to_array();
                let draw: [f64; 3] = std::array::from_fn(|j| {
                    let x: f64 = StandardNormal.sample(&mut self.rng);
                    (mean[j] + sd[axis][j] * x).clamp(bounds[j].0, bounds[j].1)
                });
                self.samples.push(Beta::from_array(draw));
            }
        }
        // Each sample's completion times, through the precomputed terms of every stroke.
        let log_sd: Vec<f64> = self
            .samples
            .iter()
            .map(|b| b.amplitude_scale.ln())
            .collect();
        let range: Vec<(f64, f64)> = (0..axes)
            .map(|a| {
                let xs = log_sd.iter().skip(a).step_by(axes);
                xs.fold((f64::INFINITY, f64::NEG_INFINITY), |m, x| {
                    (m.0.min(*x), m.1.max(*x))
                })
            })
            .collect();
        let plan = |m: &ActionModel| [&m.reach, &m.carry].map(|s| StrokeTerms::new(s, r, &range));
        let (now, later): ([StrokeTerms; 2], Vec<[StrokeTerms; 2]>) =
            (plan(current.model), future.iter().map(plan).collect());
        let remaining = |reach: f64, dwell: f64, carry: f64| match current.phase {
            Phase::Reach => (reach - current.clock).max(0.0) + dwell + carry,
            Phase::Dwell => (dwell - current.clock).max(0.0) + carry,
            Phase::Carry => (carry - current.clock).max(0.0),
        };
        let mut stats_now = Moments::default();
        let mut stats_later = vec![Moments::default(); future.len()];
        for (k, b) in self.samples.chunks_exact(axes).enumerate() {
            let x = &log_sd[k * axes..(k + 1) * axes];
            let dwell = dwell_under(current.model.dwell_s, b);
            stats_now.add(remaining(
                now[0].completion(b, x),
                dwell,
                now[1].completion(b, x),
            ));
            for ((terms, m), stats) in later.iter().zip(future).zip(&mut stats_later) {
                stats.add(
                    terms[0].completion(b, x)
                        + dwell_under(m.dwell_s, b)
                        + terms[1].completion(b, x),
                );
            }
        }
        DurationEstimate {
            remaining_s: current
                .model
                .remaining(beta, r, current.phase, current.clock),
            remaining_sigma_s: stats_now.sd(),
            future: future
                .iter()
                .zip(&stats_later)
                .map(|(m, st)| (m.duration(beta, r), st.sd()))
                .collect(),
        }
    }
}

/// Running sums for a sample standard deviation.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: f64,
    sum: f64,
    sq: f64,
}

impl Moments {
    fn add(&mut self, x: f64) {
        self.n += 1.0;
        self.sum += x;
        self.sq += x * x;
    }

    fn sd(&self) -> f64 {
        if self.n < 2.0 {
            return 0.0;
        }
        let mean = self.sum / self.n;
        ((self.sq / self.n - mean * mean).max(0.0) * self.n / (self.n - 1.0)).sqrt()
    }
}

/// One axis of one stroke under a sampled β: `t_f = S_t A(S_D) + s_t` with
/// `A(S_D) = t0 + e^μ e^{σ q}`, `q = −Φ⁻¹(r / (S_D |D|))`. Only A needs the (costly) normal
/// quantile, and it depends on S_D alone, whose samples span a narrow range: A is replaced by a
/// cubic in ln S_D through four Chebyshev nodes of that range, kept only if it matches A at
/// both ends of the range to 1e-10 (else A is evaluated exactly for every sample).
#[derive(Debug, Clone)]
struct Term {
    axis: usize,
    t0: f64,
    e_mu: f64,
    sigma: f64,
    /// r / |D|.
    u: f64,
    /// Newton form of the cubic: nodes and divided differences.
    cubic: Option<([f64; 4], [f64; 4])>,
}

impl Term {
    fn exact(&self, log_sd: f64) -> Option<f64> {
        let p = self.u / log_sd.exp();
        (p < 1.0).then(|| self.t0 + self.e_mu * (-self.sigma * normal_quantile(p)).exp())
    }

    fn new(
        axis: usize,
        a: &crate::lognormal::Lognormal,
        r: f64,
        (lo, hi): (f64, f64),
    ) -> Option<Term> {
        if a.d == 0.0 {
            return None;
        }
        let mut term = Term {
            axis,
            t0: a.t0,
            e_mu: a.mu.exp(),
            sigma: a.sigma,
            u: r / a.d.abs(),
            cubic: None,
        };
        let mid = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo);
        let nodes: [f64; 4] = std::array::from_fn(|j| {
            mid + half * ((2 * j + 1) as f64 * std::f64::consts::PI / 8.0).cos()
        });
        let values: Option<Vec<f64>> = nodes.iter().map(|x| term.exact(*x)).collect();
        if let (Some(values), true) = (values, half > 0.0) {
            let mut dd = [values[0], values[1], values[2], values[3]];
            for level in 1..4 {
                for j in (level..4).rev() {
                    dd[j] = (dd[j] - dd[j - 1]) / (nodes[j] - nodes[j - level]);
                }
            }
            let cubic = (nodes, dd);
            let fits = [lo, hi].iter().all(|x| match term.exact(*x) {
                Some(exact) => (newton(&cubic, *x) - exact).abs() <= 1e-10 * exact.abs().max(1.0),
                None => false,
            });
            if fits {
                term.cubic = Some(cubic);
            }
        }
        Some(term)
    }

    fn a(&self, log_sd: f64) -> Option<f64> {
        match &self.cubic {
            Some(c) => Some(newton(c, log_sd)),
            None => self.exact(log_sd),
        }
    }
}

fn newton((nodes, dd): &([f64; 4], [f64; 4]), x: f64) -> f64 {
    let mut v = dd[3];
    for j in (0..3).rev() {
        v = v * (x - nodes[j]) + dd[j];
    }
    v
}

/// The terms of one movement, a term per stroke and axis: its completion time for a sample is
/// the latest term's, slowed by the hand's speed bound as far as the sample's β needs
/// (`Beta::within_bound`).
#[derive(Debug, Clone)]
struct StrokeTerms {
    terms: Vec<Term>,
    peak_over_bound: Option<f64>,
}

impl StrokeTerms {
    fn new(stroke: &crate::model::Stroke, r: f64, range: &[(f64, f64)]) -> StrokeTerms {
        StrokeTerms {
            terms: stroke
                .components()
                .filter(|(axis, _)| *axis < range.len())
                .filter_map(|(axis, a)| Term::new(axis, a, r, range[axis]))
                .collect(),
            peak_over_bound: stroke.peak_over_bound,
        }
    }

    /// Completion time under sample `b` (one β per axis, `log_sd[axis] = ln S_D`); never
    /// before the stroke's start, as `Stroke::completion_time`.
    fn completion(&self, b: &[Beta], log_sd: &[f64]) -> f64 {
        self.terms
            .iter()
            .filter_map(|t| {
                let b = &b[t.axis];
                let c = b.bound_stretch(self.peak_over_bound);
                t.a(log_sd[t.axis])
                    .map(|a| c * (b.time_scale * a + b.time_shift))
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adapt::{AdaptConfig, Observation};
    use crate::model::Stroke;

    fn stroke(dx: f64, dy: f64) -> Stroke {
        Stroke::toward(&Stroke::example(), &[dx, dy])
    }

    /// A movement of two strokes: a primary one and a correction.
    fn two_strokes(dx: f64, dy: f64) -> Stroke {
        Stroke::toward(&Stroke::corrected_example(), &[dx, dy])
    }

    /// A stroke whose nominal peak is `rho` times the hand's speed bound.
    fn bounded(s: Stroke, rho: f64) -> Stroke {
        let peak = s.planar_peak_speed();
        s.within_speed(peak / rho)
    }

    /// The interpolated completion times give the same σ as evaluating every sample exactly,
    /// with the hand's speed bound limiting none, some or all of the samples, for movements of
    /// one stroke and of two.
    #[test]
    fn fast_path_matches_exact_evaluation() {
        let current = ActionModel {
            reach: stroke(0.3, 0.2),
            dwell_s: 0.3,
            carry: bounded(two_strokes(-0.1, 0.004), 1.2),
        };
        let future: Vec<ActionModel> = (0..5)
            .map(|i| ActionModel {
                reach: bounded(stroke(0.1 * i as f64, 0.25), 0.6 + 0.5 * i as f64),
                dwell_s: 0.2,
                carry: if i % 2 == 0 {
                    two_strokes(-0.2, 0.1 * i as f64)
                } else {
                    bounded(two_strokes(0.4, -0.3), 0.8 + 0.3 * i as f64)
                },
            })
            .collect();
        let mut adapter = Adapter::new(2, AdaptConfig::default());
        // A slow, off-target reach, so every parameter has some spread.
        for k in 1..150 {
            let t = k as f64 / 240.0;
            let obs = Observation {
                t,
                to_go: vec![0.3 - 0.05 * t, 0.25],
                velocity: vec![0.05, 0.02],
            };
            adapter.observe(&current.reach, &obs);
        }
        assert!(
            adapter.spread().iter().all(|s| s.iter().all(|x| *x > 0.0)),
            "{:?}",
            adapter.spread()
        );
        let mut est = Estimator::new(EstimatorConfig::default(), 9);
        for (phase, clock) in [
            (Phase::Reach, 0.6),
            (Phase::Dwell, 0.1),
            (Phase::Carry, 0.2),
        ] {
            let e = est.estimate(
                &adapter,
                CurrentAction {
                    model: &current,
                    phase,
                    clock,
                },
                &future,
            );
            let r = adapter.config().tolerance;
            let exact = |f: &dyn Fn(&[Beta]) -> f64| {
                let mut m = Moments::default();
                for b in est.samples.chunks_exact(2) {
                    m.add(f(b));
                }
                m.sd()
            };
            let sd0 = exact(&|b| current.remaining(b, r, phase, clock));
            assert!(
                (e.remaining_sigma_s - sd0).abs() <= 1e-8 * sd0.max(1e-3),
                "{} vs {sd0}",
                e.remaining_sigma_s
            );
            for (m, (_, sd)) in future.iter().zip(&e.future) {
                let want = exact(&|b| m.duration(b, r));
                assert!((sd - want).abs() <= 1e-8 * want.max(1e-3), "{sd} vs {want}");
            }
        }
    }
}
