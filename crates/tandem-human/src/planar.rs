//! The kinematic theory's planar model (the design document, §4.8): a movement is the vector
//! sum of overlapping strokes, each a lognormal speed profile along a direction that turns
//! from θs to θe as the stroke unfolds,
//!
//! `v(t) = Σᵢ Dᵢ Λ(t; t0ᵢ, μᵢ, σᵢ) [cos θᵢ(t), sin θᵢ(t)]`, `θᵢ(t) = θsᵢ + (θeᵢ − θsᵢ) Φ(zᵢ(t))`.
//!
//! Every stroke's path is a circular arc of length D, so its displacement has a closed form;
//! so have the derivatives of velocity and displacement with respect to the six parameters,
//! which [`crate::extract`] uses to refine all strokes at once.

use crate::lognormal::{normal_cdf, normal_pdf, Lognormal};

/// One stroke: arc length `d` (metres, ≥ 0 after extraction), timing `t0`, `mu`, `sigma` as
/// in [`Lognormal`], and the direction of motion at its start and end (radians).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanarStroke {
    pub d: f64,
    pub t0: f64,
    pub mu: f64,
    pub sigma: f64,
    pub theta_s: f64,
    pub theta_e: f64,
}

/// Below this turn (radians) an arc's displacement is computed from its Taylor series: the
/// closed forms divide by the turn.
const STRAIGHT: f64 = 1e-3;

/// A stroke at one instant: velocity, displacement since t0, and their derivatives with
/// respect to (D, t0, μ, σ, θs, θe).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeState {
    pub velocity: [f64; 2],
    pub displacement: [f64; 2],
    pub d_velocity: [[f64; 6]; 2],
    pub d_displacement: [[f64; 6]; 2],
}

/// The arc integrals of a stroke that has covered the fraction `p` of its length with turn
/// `delta`: `X = ∫₀ᵖ cos(θs + Δu) du`, `Y = ∫₀ᵖ sin(θs + Δu) du` and their derivatives with
/// respect to Δ, `−∫₀ᵖ u sin(θs + Δu) du` and `∫₀ᵖ u cos(θs + Δu) du`; from the sine and
/// cosine of θs and of the direction now, θs + Δp (the callers have the second already: the
/// trigonometry is the extraction's costliest part).
fn arc_from((ss, cs): (f64, f64), (s, c): (f64, f64), delta: f64, p: f64) -> [f64; 4] {
    if delta.abs() < STRAIGHT {
        let (d, d2) = (delta, delta * delta);
        let (p2, p3, p4) = (p * p, p * p * p, p * p * p * p);
        let x = p * cs - d * p2 / 2.0 * ss - d2 * p3 / 6.0 * cs;
        let y = p * ss + d * p2 / 2.0 * cs - d2 * p3 / 6.0 * ss;
        let xc1 = p2 / 2.0 * cs - d * p3 / 3.0 * ss - d2 * p4 / 8.0 * cs;
        let ys1 = p2 / 2.0 * ss + d * p3 / 3.0 * cs - d2 * p4 / 8.0 * ss;
        return [x, y, -ys1, xc1];
    }
    let x = (s - ss) / delta;
    let y = (cs - c) / delta;
    let xc1 = (p * s - y) / delta;
    let ys1 = (x - p * c) / delta;
    [x, y, -ys1, xc1]
}

impl PlanarStroke {
    /// The stroke's speed profile as a [`Lognormal`] (its `d` is the arc length).
    pub fn lognormal(&self) -> Lognormal {
        Lognormal {
            d: self.d,
            t0: self.t0,
            mu: self.mu,
            sigma: self.sigma,
        }
    }

    /// Direction of motion at `t`.
    pub fn angle(&self, t: f64) -> f64 {
        let p = self.lognormal().z(t).map_or(0.0, normal_cdf);
        self.theta_s + (self.theta_e - self.theta_s) * p
    }

    /// Velocity at `t`.
    pub fn velocity(&self, t: f64) -> [f64; 2] {
        self.kinematics(t).0
    }

    /// Displacement since the stroke started.
    pub fn displacement(&self, t: f64) -> [f64; 2] {
        self.kinematics(t).1
    }

    /// Velocity and displacement at `t` together (one normal CDF and one direction).
    pub fn kinematics(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let log = self.lognormal();
        let Some(z) = log.z(t) else {
            return ([0.0; 2], [0.0; 2]);
        };
        let (delta, p) = (self.theta_e - self.theta_s, normal_cdf(z));
        let speed = log.velocity(t);
        let now = (self.theta_s + delta * p).sin_cos();
        let [x, y, ..] = arc_from(self.theta_s.sin_cos(), now, delta, p);
        ([speed * now.1, speed * now.0], [self.d * x, self.d * y])
    }

    /// Velocity, displacement and both derivatives at `t`; `None` before the stroke starts
    /// (everything is zero there).
    pub fn state(&self, t: f64) -> Option<StrokeState> {
        let log = self.lognormal();
        let z = log.z(t)?;
        let (tau, sigma, delta) = (t - self.t0, self.sigma, self.theta_e - self.theta_s);
        let (p, density) = (normal_cdf(z), normal_pdf(z));
        let lambda = log.lambda(t);
        let (sn, cs) = (self.theta_s + delta * p).sin_cos();
        let speed = self.d * lambda;
        let velocity = [speed * cs, speed * sn];
        let [x, y, dx_ddelta, dy_ddelta] = arc_from(self.theta_s.sin_cos(), (sn, cs), delta, p);

        // With respect to q = t0, μ, σ: z, ln Λ and θ move.
        let dz = [-1.0 / (sigma * tau), -1.0 / sigma, -z / sigma];
        let dln_lambda = [(z / sigma + 1.0) / tau, z / sigma, (z * z - 1.0) / sigma];
        let mut dv = [[0.0; 6]; 2];
        let mut dp = [[0.0; 6]; 2];
        dv[0][0] = lambda * cs;
        dv[1][0] = lambda * sn;
        dp[0][0] = x;
        dp[1][0] = y;
        for q in 0..3 {
            let dtheta = delta * density * dz[q];
            dv[0][q + 1] = velocity[0] * dln_lambda[q] - velocity[1] * dtheta;
            dv[1][q + 1] = velocity[1] * dln_lambda[q] + velocity[0] * dtheta;
            dp[0][q + 1] = self.d * cs * density * dz[q];
            dp[1][q + 1] = self.d * sn * density * dz[q];
        }
        // θs and θe: the velocity turns with θ; the arc with θs at fixed turn and with the
        // turn Δ = θe − θs.
        dv[0][4] = -velocity[1] * (1.0 - p);
        dv[1][4] = velocity[0] * (1.0 - p);
        dv[0][5] = -velocity[1] * p;
        dv[1][5] = velocity[0] * p;
        dp[0][4] = self.d * (-y - dx_ddelta);
        dp[1][4] = self.d * (x - dy_ddelta);
        dp[0][5] = self.d * dx_ddelta;
        dp[1][5] = self.d * dy_ddelta;
        Some(StrokeState {
            velocity,
            displacement: [self.d * x, self.d * y],
            d_velocity: dv,
            d_displacement: dp,
        })
    }

    /// The same stroke with a non-negative length (a negative D runs the arc backwards, which
    /// is the arc turned by half a turn).
    pub fn with_positive_length(self) -> PlanarStroke {
        if self.d >= 0.0 {
            return self;
        }
        let pi = std::f64::consts::PI;
        PlanarStroke {
            d: -self.d,
            theta_s: self.theta_s + pi,
            theta_e: self.theta_e + pi,
            ..self
        }
    }

    /// The same stroke with θs in (−π, π] (θe moved by the same whole turns).
    pub fn with_start_angle_in_half_turn(self) -> PlanarStroke {
        let tau = 2.0 * std::f64::consts::PI;
        let turns = ((self.theta_s + std::f64::consts::PI) / tau).ceil() - 1.0;
        PlanarStroke {
            theta_s: self.theta_s - turns * tau,
            theta_e: self.theta_e - turns * tau,
            ..self
        }
    }
}

/// A movement: where it starts and its strokes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Movement {
    pub start: [f64; 2],
    pub strokes: Vec<PlanarStroke>,
}

impl Movement {
    pub fn velocity(&self, t: f64) -> [f64; 2] {
        self.kinematics(t).0
    }

    pub fn position(&self, t: f64) -> [f64; 2] {
        self.kinematics(t).1
    }

    /// Velocity and position at `t` together.
    pub fn kinematics(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        self.strokes
            .iter()
            .fold(([0.0; 2], self.start), |(v, p), s| {
                let (sv, sp) = s.kinematics(t);
                ([v[0] + sv[0], v[1] + sv[1]], [p[0] + sp[0], p[1] + sp[1]])
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CURVED: PlanarStroke = PlanarStroke {
        d: 0.4,
        t0: -0.1,
        mu: -0.8,
        sigma: 0.3,
        theta_s: 0.3,
        theta_e: 1.4,
    };

    fn params(s: &PlanarStroke) -> [f64; 6] {
        [s.d, s.t0, s.mu, s.sigma, s.theta_s, s.theta_e]
    }

    fn from(p: [f64; 6]) -> PlanarStroke {
        PlanarStroke {
            d: p[0],
            t0: p[1],
            mu: p[2],
            sigma: p[3],
            theta_s: p[4],
            theta_e: p[5],
        }
    }

    #[test]
    fn displacement_is_the_integral_of_velocity() {
        for stroke in [
            CURVED,
            PlanarStroke {
                theta_e: 0.3 + 4e-4,
                ..CURVED
            },
            PlanarStroke {
                theta_e: -2.0,
                ..CURVED
            },
        ] {
            let (mut p, dt) = ([0.0; 2], 1e-5);
            let mut t = stroke.t0;
            while t < 0.9 {
                let (a, b) = (stroke.velocity(t), stroke.velocity(t + dt));
                p[0] += 0.5 * (a[0] + b[0]) * dt;
                p[1] += 0.5 * (a[1] + b[1]) * dt;
                t += dt;
            }
            let exact = stroke.displacement(t);
            for k in 0..2 {
                assert!(
                    (p[k] - exact[k]).abs() < 1e-7,
                    "{stroke:?}: {p:?} vs {exact:?}"
                );
            }
            // The whole arc has length D: its chord is 2 D sin(Δ/2)/Δ.
            let end = stroke.displacement(1e3);
            let delta = stroke.theta_e - stroke.theta_s;
            let chord = 2.0 * stroke.d * (delta / 2.0).sin() / delta;
            assert!((end[0].hypot(end[1]) - chord.abs()).abs() < 1e-9);
        }
    }

    #[test]
    fn derivatives_agree_with_finite_differences() {
        // Turns on both sides of the series' threshold, and a straight stroke.
        for turn in [1.1, 5e-4, 0.0, -2.5] {
            let stroke = PlanarStroke {
                theta_e: CURVED.theta_s + turn,
                ..CURVED
            };
            for t in [0.05, 0.3, 0.6, 1.2] {
                let state = stroke.state(t).unwrap();
                for j in 0..6 {
                    let h = 1e-6;
                    let (mut up, mut down) = (params(&stroke), params(&stroke));
                    up[j] += h;
                    down[j] -= h;
                    let (su, sd) = (from(up), from(down));
                    for axis in 0..2 {
                        let dv = (su.velocity(t)[axis] - sd.velocity(t)[axis]) / (2.0 * h);
                        let dp = (su.displacement(t)[axis] - sd.displacement(t)[axis]) / (2.0 * h);
                        let (av, ap) = (state.d_velocity[axis][j], state.d_displacement[axis][j]);
                        assert!(
                            (dv - av).abs() < 1e-5 * (1.0 + av.abs()),
                            "turn {turn} t {t} ∂v{axis}/∂p{j}: {av} vs {dv}"
                        );
                        assert!(
                            (dp - ap).abs() < 1e-6 * (1.0 + ap.abs()),
                            "turn {turn} t {t} ∂p{axis}/∂p{j}: {ap} vs {dp}"
                        );
                    }
                }
                assert_eq!(state.velocity, stroke.velocity(t));
                let d = stroke.displacement(t);
                assert!((state.displacement[0] - d[0]).abs() < 1e-15);
            }
            assert_eq!(stroke.state(stroke.t0 - 0.01), None);
        }
    }

    #[test]
    fn the_start_angle_is_brought_within_a_half_turn_without_changing_the_path() {
        for theta_s in [
            -7.0,
            -3.2,
            -std::f64::consts::PI,
            0.3,
            std::f64::consts::PI,
            4.0,
            12.0,
        ] {
            let s = PlanarStroke {
                theta_s,
                theta_e: theta_s + 0.8,
                ..CURVED
            };
            let n = s.with_start_angle_in_half_turn();
            assert!(n.theta_s > -std::f64::consts::PI && n.theta_s <= std::f64::consts::PI);
            assert!((n.theta_e - n.theta_s - 0.8).abs() < 1e-12);
            let (a, b) = (s.displacement(0.5), n.displacement(0.5));
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn a_negative_length_is_the_arc_turned_half_a_turn() {
        let backwards = PlanarStroke { d: -0.4, ..CURVED };
        let flipped = backwards.with_positive_length();
        assert!(flipped.d > 0.0);
        for t in [0.1, 0.4, 2.0] {
            let (a, b) = (backwards.displacement(t), flipped.displacement(t));
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
    }
}
