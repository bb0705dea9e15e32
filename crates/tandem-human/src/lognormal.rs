//! One lognormal velocity profile along one axis, with its closed forms (the design document, §4.1).
//!
//! `v(t) = D Λ(t; t0, μ, σ)`, `Λ = exp(−(ln(t − t0) − μ)² / 2σ²) / (σ √(2π) (t − t0))` for
//! `t > t0`, zero before. With `z = (ln(t − t0) − μ) / σ` the travelled distance is `D Φ(z)`.

use statrs::function::erf::{erfc, erfc_inv};

/// The standard normal cumulative distribution Φ.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Its inverse Φ⁻¹, for `p` in (0, 1).
pub fn normal_quantile(p: f64) -> f64 {
    -std::f64::consts::SQRT_2 * erfc_inv(2.0 * p)
}

/// The standard normal density φ.
pub fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// A lognormal stroke along one axis: signed amplitude `d` (metres), time shift `t0` (seconds),
/// log-time mean `mu` and log-time standard deviation `sigma`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lognormal {
    pub d: f64,
    pub t0: f64,
    pub mu: f64,
    pub sigma: f64,
}

impl Lognormal {
    /// `z(t)`, or `None` before the stroke starts (`t ≤ t0`).
    pub fn z(&self, t: f64) -> Option<f64> {
        let tau = t - self.t0;
        (tau > 0.0).then(|| (tau.ln() - self.mu) / self.sigma)
    }

    /// The lognormal density Λ(t).
    pub fn lambda(&self, t: f64) -> f64 {
        match self.z(t) {
            Some(z) => normal_pdf(z) / (self.sigma * (t - self.t0)),
            None => 0.0,
        }
    }

    /// Velocity along the axis, m/s.
    pub fn velocity(&self, t: f64) -> f64 {
        self.d * self.lambda(t)
    }

    /// Distance travelled since the stroke started, `D Φ(z)`.
    pub fn travel(&self, t: f64) -> f64 {
        self.z(t).map_or(0.0, |z| self.d * normal_cdf(z))
    }

    /// Time of the velocity peak, `t0 + exp(μ − σ²)`.
    pub fn peak_time(&self) -> f64 {
        self.t0 + (self.mu - self.sigma * self.sigma).exp()
    }

    /// Peak speed, `|D| exp(−μ + σ²/2) / (σ √(2π))`.
    pub fn peak_speed(&self) -> f64 {
        self.d.abs() * (-self.mu + 0.5 * self.sigma * self.sigma).exp()
            / (self.sigma * (2.0 * std::f64::consts::PI).sqrt())
    }

    /// The first time the travel still to go is below `tolerance`:
    /// `t0 + exp(μ + σ Φ⁻¹(1 − r/|D|))`; `None` when `|D| ≤ r` (nothing to travel).
    pub fn completion_time(&self, tolerance: f64) -> Option<f64> {
        (self.d.abs() > tolerance)
            .then(|| self.t0 + (self.mu + self.sigma * self.quantile(tolerance)).exp())
    }

    /// `Φ⁻¹(1 − r/|D|)`, the z at which the stroke completes.
    pub(crate) fn quantile(&self, tolerance: f64) -> f64 {
        -normal_quantile(tolerance / self.d.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REFERENCE: Lognormal = Lognormal {
        d: 50.0,
        t0: -0.17290046,
        mu: -1.07559856,
        sigma: 0.22648023,
    };

    #[test]
    fn the_design_reference_value() {
        assert!(
            (REFERENCE.lambda(0.01) - 0.2184794).abs() < 1e-6,
            "{}",
            REFERENCE.lambda(0.01)
        );
        assert!((REFERENCE.velocity(0.01) - 10.92397).abs() < 1e-4);
    }

    #[test]
    fn closed_forms_agree_with_integration() {
        let s = Lognormal {
            d: -0.3,
            t0: -0.05,
            mu: -0.6,
            sigma: 0.3,
        };
        // Travel is the integral of velocity (trapezoid rule, fine step).
        let (mut x, dt) = (0.0, 1e-5);
        let mut t = s.t0;
        while t < 1.0 {
            x += 0.5 * (s.velocity(t) + s.velocity(t + dt)) * dt;
            t += dt;
        }
        assert!((x - s.travel(1.0)).abs() < 1e-6, "{x} vs {}", s.travel(1.0));
        assert!((s.travel(50.0) - s.d).abs() < 1e-9, "∫ v dt = D");
        // The peak: zero derivative, and the closed-form speed.
        let tp = s.peak_time();
        assert!(s.velocity(tp).abs() > s.velocity(tp - 1e-3).abs());
        assert!(s.velocity(tp).abs() > s.velocity(tp + 1e-3).abs());
        assert!((s.velocity(tp).abs() - s.peak_speed()).abs() < 1e-12);
        // Completion: exactly r left to go.
        let tf = s.completion_time(0.002).unwrap();
        assert!(((s.d - s.travel(tf)).abs() - 0.002).abs() < 1e-12);
        assert_eq!(Lognormal { d: 0.001, ..s }.completion_time(0.002), None);
        assert_eq!(s.velocity(s.t0 - 0.1), 0.0);
        assert_eq!(s.travel(s.t0), 0.0);
    }

    #[test]
    fn normal_functions_invert() {
        for p in [1e-6, 0.003, 0.2, 0.5, 0.9, 0.999] {
            assert!((normal_cdf(normal_quantile(p)) - p).abs() < 1e-12 * p.max(1e-3) * 1e3);
        }
        // statrs' erfc is good to about 1e-11.
        assert!(
            (normal_cdf(1.0) - 0.8413447460685429).abs() < 1e-10,
            "{}",
            normal_cdf(1.0)
        );
    }
}
