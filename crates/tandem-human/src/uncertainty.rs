//! Sampling-based uncertainty of the human's durations (the paper's estimator).
//!
//! β ~ N(β̂, C) with `C = diag(w ⊙ |dβ/dt|)`, the running mean of how fast the gradient steps
//! of eq. 4 and eq. 5 are moving β: the more the model is being adapted, the wider the
//! spread. For each of n samples, the remaining time of the current action and the duration of
//! every future action are recomputed; their sample standard deviations are σ_t0 and σ_th,i,
//! and the planner takes 3σ.
//!
//! The paper (and DESIGN.md) write `C = diag(w ⊙ |∇β v̂ + ∇β K|)`. Taken literally that does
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
use crate::model::{ActionModel, Beta, Phase};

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
        let spread = |f: &dyn Fn(&[Beta]) -> f64| {
            let (mut sum, mut sq) = (0.0, 0.0);
            for s in self.samples.chunks_exact(axes) {
                let x = f(s);
                sum += x;
                sq += x * x;
            }
            let mean = sum / n as f64;
            ((sq / n as f64 - mean * mean).max(0.0) * n as f64 / (n - 1) as f64).sqrt()
        };
        let remaining = |b: &[Beta]| current.model.remaining(b, r, current.phase, current.clock);
        DurationEstimate {
            remaining_s: remaining(beta),
            remaining_sigma_s: spread(&remaining),
            future: future
                .iter()
                .map(|m| (m.duration(beta, r), spread(&|b: &[Beta]| m.duration(b, r))))
                .collect(),
        }
    }
}
