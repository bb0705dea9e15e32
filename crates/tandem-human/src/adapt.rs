//! Online adaptation of β to the observed worker (eq. 4 and eq. 5 of the paper), with the
//! analytic gradients it needs.
//!
//! Notation, for a nominal axis `(D, t0, μ, σ)` under β: `τ = t − (S_t t0 + s_t)`,
//! `z = (ln τ − μ − ln S_t) / σ`, `v̂ = S_D D φ(z) / (σ τ)`.

use crate::lognormal::{normal_cdf, normal_pdf, Lognormal};
use crate::model::{Beta, Stroke};

/// A value and its gradient with respect to β = (S_t, s_t, S_D).
pub type WithGradient = (f64, [f64; 3]);

/// Predicted velocity v̂(t) and ∂v̂/∂β.
pub fn velocity_gradient(nominal: &Lognormal, b: &Beta, t: f64) -> WithGradient {
    let s = b.apply(nominal);
    let Some(z) = s.z(t) else {
        return (0.0, [0.0; 3]);
    };
    let tau = t - s.t0;
    let v = s.velocity(t);
    let k = z / s.sigma + 1.0;
    (
        v,
        [
            v * (k * nominal.t0 / tau + z / (s.sigma * b.time_scale)),
            v * k / tau,
            v / b.amplitude_scale,
        ],
    )
}

/// ∂v̂/∂t at t.
fn velocity_slope(s: &Lognormal, t: f64) -> f64 {
    match s.z(t) {
        Some(z) => -s.velocity(t) * (z / s.sigma + 1.0) / (t - s.t0),
        None => 0.0,
    }
}

/// Travel the model still predicts after t, `D'(1 − Φ(z))`, and its gradient.
pub fn remaining_gradient(nominal: &Lognormal, b: &Beta, t: f64) -> WithGradient {
    let s = b.apply(nominal);
    let Some(z) = s.z(t) else {
        return (s.d, [0.0, 0.0, nominal.d]);
    };
    let tau = t - s.t0;
    let tail = 1.0 - normal_cdf(z);
    let density = s.d * normal_pdf(z) / s.sigma;
    (
        s.d * tail,
        [
            density * (nominal.t0 / tau + 1.0 / b.time_scale),
            density / tau,
            nominal.d * tail,
        ],
    )
}

/// Completion time `t_f = t0' + S_t exp(μ + σ q)`, `q = Φ⁻¹(1 − r/(S_D|D|))`, and its gradient;
/// `None` when the axis has nothing to travel.
pub fn completion_gradient(nominal: &Lognormal, b: &Beta, tolerance: f64) -> Option<WithGradient> {
    let s = b.apply(nominal);
    let tf = s.completion_time(tolerance)?;
    let q = s.quantile(tolerance);
    let e = (nominal.mu + nominal.sigma * q).exp();
    let dq = tolerance / (b.amplitude_scale * b.amplitude_scale * nominal.d.abs()) / normal_pdf(q);
    Some((
        tf,
        [nominal.t0 + e, 1.0, b.time_scale * e * nominal.sigma * dq],
    ))
}

/// `f` summed over the strokes of one axis, value and gradient.
fn summed(strokes: &[Lognormal], f: impl Fn(&Lognormal) -> WithGradient) -> WithGradient {
    strokes
        .iter()
        .map(f)
        .fold((0.0, [0.0; 3]), |(v, g), (w, h)| {
            (v + w, std::array::from_fn(|j| g[j] + h[j]))
        })
}

/// The velocity one axis's strokes together predict at the movement's completion time (its
/// latest stroke's), `v̂(t_f(β); β)`, and its total gradient (J3 of eq. 5 wants it zero: the
/// profile should have ended by then).
pub fn end_velocity_gradient(strokes: &[Lognormal], b: &Beta, tolerance: f64) -> WithGradient {
    let latest = strokes
        .iter()
        .filter_map(|n| completion_gradient(n, b, tolerance))
        .max_by(|x, y| x.0.total_cmp(&y.0));
    let Some((tf, dtf)) = latest else {
        return (0.0, [0.0; 3]);
    };
    let (v, dv) = summed(strokes, |n| velocity_gradient(n, b, tf));
    let slope: f64 = strokes
        .iter()
        .map(|n| velocity_slope(&b.apply(n), tf))
        .sum();
    (v, std::array::from_fn(|j| dv[j] + slope * dtf[j]))
}

/// [`velocity_gradient`] of one axis's strokes together under the hand's speed bound
/// (`peak_over_bound`, see [`Beta::within_bound`]): the effective β's gradient carried back
/// to β.
pub fn bounded_velocity_gradient(
    nominal: &[Lognormal],
    b: &Beta,
    peak_over_bound: Option<f64>,
    t: f64,
) -> WithGradient {
    let (effective, jacobian) = b.within_bound_jacobian(peak_over_bound);
    let (v, g) = summed(nominal, |n| velocity_gradient(n, &effective, t));
    (v, chain(g, &jacobian))
}

/// [`scene_objective`] of one axis's strokes under the hand's speed bound, its gradient in β.
pub fn bounded_scene_objective(
    nominal: &[Lognormal],
    b: &Beta,
    peak_over_bound: Option<f64>,
    (t, to_go, v): (f64, f64, f64),
    c: &AdaptConfig,
) -> WithGradient {
    let (effective, jacobian) = b.within_bound_jacobian(peak_over_bound);
    let (k, g) = scene_objective(nominal, &effective, t, to_go, v, c);
    (k, chain(g, &jacobian))
}

/// A gradient in the effective β carried back to β: `g_j = Σ_k g'_k ∂β'_k/∂β_j`.
fn chain(g: [f64; 3], jacobian: &[[f64; 3]; 3]) -> [f64; 3] {
    std::array::from_fn(|j| (0..3).map(|k| g[k] * jacobian[k][j]).sum())
}

/// Tuning of the adaptation. Units: J1 is in m², J2 and J3 in (m/s)².
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptConfig {
    /// λ of eq. 4, per parameter (S_t, s_t, S_D).
    pub damping: [f64; 3],
    /// λ' of eq. 5.
    pub scene_damping: [f64; 3],
    /// γ1, γ2, γ3: weights of J1 (distance to go), J2 (velocity error), J3 (end velocity).
    pub gammas: [f64; 3],
    /// Largest change of each parameter in one update: the steps are per-component Newton
    /// steps, which one noisy sample must not throw far.
    pub max_step: [f64; 3],
    /// Bounds on β: S_t, s_t (seconds), S_D.
    pub bounds: [(f64, f64); 3],
    /// Travel tolerance r, metres.
    pub tolerance: f64,
    /// Time constant of the running mean of dβ/dt that feeds the uncertainty estimate, seconds.
    pub spread_time_s: f64,
}

impl Default for AdaptConfig {
    fn default() -> Self {
        AdaptConfig {
            // S_D is pinned mostly by the distance still to go (J1): damp the velocity error's
            // pull on it, and on the shift, so that slowness shows up as tempo.
            damping: [0.5, 5.0, 50.0],
            scene_damping: [0.05, 0.5, 5.0],
            gammas: [100.0, 1.0, 1.0],
            max_step: [0.05, 0.01, 0.002],
            bounds: [(0.2, 8.0), (-2.0, 20.0), (0.5, 2.0)],
            tolerance: crate::model::DEFAULT_TOLERANCE_M,
            spread_time_s: 0.5,
        }
    }
}

/// One observation of the hand during a stroke.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Stroke clock, seconds since the stroke's phase began.
    pub t: f64,
    /// Distance still to go to the stroke's goal, per axis (goal − hand, signed like D).
    pub to_go: Vec<f64>,
    /// Measured velocity per axis.
    pub velocity: Vec<f64>,
}

/// The scene objective of one axis (its strokes together), `K = γ1 J1 + γ2 J2 + γ3 J3`, and
/// its gradient.
pub fn scene_objective(
    nominal: &[Lognormal],
    b: &Beta,
    t: f64,
    to_go: f64,
    v: f64,
    c: &AdaptConfig,
) -> WithGradient {
    let (p, dp) = summed(nominal, |n| remaining_gradient(n, b, t));
    let (vh, dvh) = summed(nominal, |n| velocity_gradient(n, b, t));
    let (ve, dve) = end_velocity_gradient(nominal, b, c.tolerance);
    let [g1, g2, g3] = c.gammas;
    let (e1, e2) = (to_go - p, vh - v);
    let k = g1 * e1 * e1 + g2 * e2 * e2 + g3 * ve * ve;
    let grad = std::array::from_fn(|j| {
        -2.0 * g1 * e1 * dp[j] + 2.0 * g2 * e2 * dvh[j] + 2.0 * g3 * ve * dve[j]
    });
    (k, grad)
}

/// What one update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateReport {
    /// K summed over the axes at this observation: before the update, after the velocity
    /// step of eq. 4, and after the scene step of eq. 5.
    pub k_before: f64,
    pub k_velocity_step: f64,
    pub k_after: f64,
}

/// The adapted worker model: β per axis, shared by every action (the worker's tempo).
#[derive(Debug, Clone, PartialEq)]
pub struct Adapter {
    config: AdaptConfig,
    beta: Vec<Beta>,
    /// Running mean of dβ/dt, the rate at which the two steps move β, per axis; its magnitude
    /// is the diagonal of C before the weights.
    pull: Vec<[f64; 3]>,
    /// The running mean's total weight, to correct its start-up bias.
    pull_weight: f64,
    last_t: Option<f64>,
    updates: usize,
}

impl Adapter {
    pub fn new(axes: usize, config: AdaptConfig) -> Adapter {
        Adapter {
            config,
            beta: vec![Beta::NOMINAL; axes],
            pull: vec![[0.0; 3]; axes],
            pull_weight: 0.0,
            last_t: None,
            updates: 0,
        }
    }

    pub fn beta(&self) -> &[Beta] {
        &self.beta
    }

    pub fn config(&self) -> &AdaptConfig {
        &self.config
    }

    /// `|mean dβ/dt|` over the recent observations, per axis and parameter: how fast the
    /// gradient steps of eq. 4 and eq. 5 are moving the model, which the uncertainty estimate
    /// samples with. The mean is taken before the magnitude, so observation noise, which pulls
    /// both ways, averages out, while a real deviation, which pulls one way, adds up.
    pub fn spread(&self) -> Vec<[f64; 3]> {
        let w = self.pull_weight;
        self.pull
            .iter()
            .map(|p| p.map(|x| if w > 0.0 { (x / w).abs() } else { 0.0 }))
            .collect()
    }

    pub fn updates(&self) -> usize {
        self.updates
    }

    /// A new stroke begins: its clock restarts (β and the spread carry over).
    pub fn start_stroke(&mut self) {
        self.last_t = None;
    }

    /// Updates β with one observation of `stroke` (the nominal stroke toward the current goal):
    /// the damped step of eq. 4 on the velocity error, then the scene step of eq. 5 on K.
    pub fn observe(&mut self, stroke: &Stroke, obs: &Observation) {
        self.update(stroke, obs, None);
    }

    /// As [`Adapter::observe`], and reports K before the update and after each of its two
    /// steps (two more evaluations of K per axis, for analysis).
    pub fn observe_reporting(&mut self, stroke: &Stroke, obs: &Observation) -> UpdateReport {
        let mut report = UpdateReport {
            k_before: 0.0,
            k_velocity_step: 0.0,
            k_after: 0.0,
        };
        self.update(stroke, obs, Some(&mut report));
        report
    }

    fn update(
        &mut self,
        stroke: &Stroke,
        obs: &Observation,
        mut report: Option<&mut UpdateReport>,
    ) {
        let c = self.config;
        let dt = self.last_t.map_or(0.0, |last| (obs.t - last).max(0.0));
        self.last_t = Some(obs.t);
        let keep = (-dt / c.spread_time_s).exp();
        let bound = stroke.peak_over_bound;
        for axis in 0..stroke.axes.len() {
            // One stroke (the common case) without gathering the axis's strokes.
            let several;
            let nominal = if stroke.further.is_empty() {
                std::slice::from_ref(&stroke.axes[axis])
            } else {
                several = stroke.axis(axis);
                &several[..]
            };
            let (to_go, v) = (obs.to_go[axis], obs.velocity[axis]);
            let seen = (obs.t, to_go, v);
            let mut b = self.beta[axis].to_array();
            let k_at = |b: &[f64; 3]| {
                bounded_scene_objective(nominal, &Beta::from_array(*b), bound, seen, &c)
            };
            if let Some(r) = report.as_deref_mut() {
                r.k_before += k_at(&b).0;
            }

            // Eq. 4: β ← β − (v̂ − v) ∇v̂ ⊘ ((∇v̂)² + λ).
            let (vh, dv) = bounded_velocity_gradient(nominal, &Beta::from_array(b), bound, obs.t);
            let e = vh - v;
            let steps: [f64; 3] =
                std::array::from_fn(|j| -e * dv[j] / (dv[j] * dv[j] + c.damping[j]));
            self.step(&mut b, steps);
            // Eq. 5 on K, as a descent: β ← β − K ∇K ⊘ ((∇K)² + λ'). (The paper prints +.)
            let (k, dk) = k_at(&b);
            let steps: [f64; 3] =
                std::array::from_fn(|j| -k * dk[j] / (dk[j] * dk[j] + c.scene_damping[j]));
            self.step(&mut b, steps);
            let beta = Beta::from_array(b);
            if let Some(r) = report.as_deref_mut() {
                r.k_velocity_step += k;
                r.k_after += k_at(&b).0;
            }
            if dt > 0.0 {
                let before = self.beta[axis].to_array();
                let pull = &mut self.pull[axis];
                for j in 0..3 {
                    pull[j] = keep * pull[j] + (1.0 - keep) * (b[j] - before[j]) / dt;
                }
            }
            self.beta[axis] = beta;
        }
        if dt > 0.0 {
            self.pull_weight = keep * self.pull_weight + (1.0 - keep);
        }
        self.updates += 1;
    }

    /// Adds `steps` to β, each within its step limit and bounds (a non-finite step is skipped).
    fn step(&self, b: &mut [f64; 3], steps: [f64; 3]) {
        let c = &self.config;
        for (j, delta) in steps.into_iter().enumerate() {
            if delta.is_finite() {
                let limited = delta.clamp(-c.max_step[j], c.max_step[j]);
                b[j] = (b[j] + limited).clamp(c.bounds[j].0, c.bounds[j].1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central finite differences of `f` in β, for checking the analytic gradients.
    fn numeric(f: impl Fn(&Beta) -> f64, b: Beta) -> [f64; 3] {
        std::array::from_fn(|j| {
            let h = 1e-6;
            let (mut up, mut down) = (b.to_array(), b.to_array());
            up[j] += h;
            down[j] -= h;
            (f(&Beta::from_array(up)) - f(&Beta::from_array(down))) / (2.0 * h)
        })
    }

    fn close(analytic: [f64; 3], numeric: [f64; 3], what: &str) {
        for j in 0..3 {
            let scale = analytic[j].abs().max(numeric[j].abs()).max(1e-3);
            assert!(
                (analytic[j] - numeric[j]).abs() < 1e-5 * scale,
                "{what}[{j}]: {analytic:?} vs {numeric:?}"
            );
        }
    }

    #[test]
    fn analytic_gradients_match_finite_differences() {
        let nominal = Lognormal {
            d: -0.35,
            t0: -0.06,
            mu: -0.55,
            sigma: 0.28,
        };
        let correction = Lognormal {
            d: -0.04,
            t0: 0.9,
            mu: -1.3,
            sigma: 0.2,
        };
        let c = AdaptConfig::default();
        for b in [
            Beta::NOMINAL,
            Beta {
                time_scale: 2.2,
                time_shift: 0.15,
                amplitude_scale: 0.9,
            },
        ] {
            for t in [0.2, 0.5, 0.9, 1.6] {
                close(
                    velocity_gradient(&nominal, &b, t).1,
                    numeric(|b| velocity_gradient(&nominal, b, t).0, b),
                    "v̂",
                );
                close(
                    remaining_gradient(&nominal, &b, t).1,
                    numeric(|b| remaining_gradient(&nominal, b, t).0, b),
                    "P",
                );
                // One stroke, and a movement of two (a correction starting late and ending
                // last: the end velocity follows it).
                for strokes in [vec![nominal], vec![nominal, correction]] {
                    let k = |b: &Beta| scene_objective(&strokes, b, t, -0.2, -0.3, &c).0;
                    close(
                        scene_objective(&strokes, &b, t, -0.2, -0.3, &c).1,
                        numeric(k, b),
                        "K",
                    );
                }
            }
            let r = c.tolerance;
            let tf = |b: &Beta| completion_gradient(&nominal, b, r).unwrap().0;
            close(
                completion_gradient(&nominal, &b, r).unwrap().1,
                numeric(tf, b),
                "t_f",
            );
            for strokes in [vec![nominal], vec![nominal, correction]] {
                close(
                    end_velocity_gradient(&strokes, &b, r).1,
                    numeric(|b| end_velocity_gradient(&strokes, b, r).0, b),
                    "v̂(t_f)",
                );
            }
        }
    }

    /// Under the hand's speed bound the adapter's gradients are the derivatives of the bounded
    /// stroke's velocity and objective, at a worker the bound slows and at one it does not.
    #[test]
    fn bounded_gradients_match_finite_differences() {
        let nominal = Lognormal {
            d: -0.9,
            t0: -0.06,
            mu: -0.55,
            sigma: 0.28,
        };
        let c = AdaptConfig::default();
        let bound = Some(1.6);
        let at_bound = Beta {
            time_scale: 1.1,
            time_shift: 0.08,
            amplitude_scale: 1.05,
        };
        let slow = Beta {
            time_scale: 2.4,
            ..at_bound
        };
        assert!(at_bound.bound_stretch(bound) > 1.0 && slow.bound_stretch(bound) == 1.0);
        let correction = Lognormal {
            d: -0.1,
            t0: 0.8,
            mu: -1.2,
            sigma: 0.22,
        };
        for b in [at_bound, slow] {
            for t in [0.3, 0.6, 1.1, 1.8] {
                for strokes in [vec![nominal], vec![nominal, correction]] {
                    close(
                        bounded_velocity_gradient(&strokes, &b, bound, t).1,
                        numeric(|b| bounded_velocity_gradient(&strokes, b, bound, t).0, b),
                        "bounded v̂",
                    );
                    let seen = (t, -0.4, -0.5);
                    close(
                        bounded_scene_objective(&strokes, &b, bound, seen, &c).1,
                        numeric(
                            |b| bounded_scene_objective(&strokes, b, bound, seen, &c).0,
                            b,
                        ),
                        "bounded K",
                    );
                }
            }
        }
    }
}
