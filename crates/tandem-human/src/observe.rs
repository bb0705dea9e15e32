//! Observing the hand: noisy positions, and velocities estimated from them.
//!
//! Velocities come from positions by a local least-squares line over a window of samples
//! (for evenly spaced samples this is the Savitzky–Golay first derivative, which averages the
//! noise down by the window's length). Online, only past samples exist, so the window trails
//! the present and its estimate belongs to the window's mean time, not to now: attributing it
//! to now would make every observed movement look late.

use std::collections::VecDeque;

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use crate::path::Vec2;

/// The slope and the mean time and value of a least-squares line through `(t, x)` samples.
fn line_fit(samples: impl Iterator<Item = (f64, f64)> + Clone) -> Option<(f64, f64, f64)> {
    let n = samples.clone().count() as f64;
    if n < 2.0 {
        return None;
    }
    let (st, sx) = samples
        .clone()
        .fold((0.0, 0.0), |a, (t, x)| (a.0 + t, a.1 + x));
    let (mt, mx) = (st / n, sx / n);
    let (mut stt, mut stx) = (0.0, 0.0);
    for (t, x) in samples {
        stt += (t - mt) * (t - mt);
        stx += (t - mt) * (x - mx);
    }
    (stt > 0.0).then(|| (stx / stt, mt, mx))
}

/// Velocities of a recorded trajectory, each from a centred window of `2 half + 1` samples
/// (shorter at the ends). `times` must increase.
pub fn velocities(times: &[f64], positions: &[f64], half: usize) -> Vec<f64> {
    (0..times.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(times.len()));
            let window = times[lo..hi]
                .iter()
                .copied()
                .zip(positions[lo..hi].iter().copied());
            line_fit(window).map_or(0.0, |(slope, _, _)| slope)
        })
        .collect()
}

/// One estimate from the online observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The time the estimate describes (the window's mean time).
    pub t: f64,
    pub position: Vec2,
    pub velocity: Vec2,
}

/// Samples the true hand with Gaussian noise and estimates its state from a trailing window.
#[derive(Debug)]
pub struct Observer {
    noise: Normal<f64>,
    rng: ChaCha8Rng,
    window: usize,
    recent: VecDeque<(f64, Vec2)>,
}

impl Observer {
    /// `noise_m`: standard deviation of the position noise; `window`: samples per estimate.
    pub fn new(noise_m: f64, window: usize, seed: u64) -> Observer {
        let noise = Normal::new(0.0, noise_m.max(0.0))
            .unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("zero noise"));
        Observer {
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
            window: window.max(2),
            recent: VecDeque::new(),
        }
    }

    /// Forgets the past samples (the hand's motion changes character, e.g. a new stroke).
    pub fn reset(&mut self) {
        self.recent.clear();
    }

    /// An observer of samples that are already noisy (a sensor made them): it only filters.
    pub fn filter(window: usize) -> Observer {
        Observer::new(0.0, window, 0)
    }

    /// Takes a sample of the true position at time t, adding the observer's noise; returns
    /// the estimate once the window has filled.
    pub fn sample(&mut self, t: f64, true_position: Vec2) -> Option<Estimate> {
        let noisy = [
            true_position[0] + self.noise.sample(&mut self.rng),
            true_position[1] + self.noise.sample(&mut self.rng),
        ];
        self.estimate(t, noisy)
    }

    /// Takes a measured (noisy) position at time t; returns the estimate once the window has
    /// filled.
    pub fn estimate(&mut self, t: f64, measured: Vec2) -> Option<Estimate> {
        self.recent.push_back((t, measured));
        if self.recent.len() > self.window {
            self.recent.pop_front();
        }
        if self.recent.len() < self.window {
            return None;
        }
        let axis = |i: usize| line_fit(self.recent.iter().map(move |(t, p)| (*t, p[i])));
        let (vx, mt, mx) = axis(0)?;
        let (vy, _, my) = axis(1)?;
        Some(Estimate {
            t: mt,
            position: [mx, my],
            velocity: [vx, vy],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_of_a_line_are_exact_and_noise_averages_out() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.01).collect();
        let x: Vec<f64> = t.iter().map(|t| 0.3 * t + 1.0).collect();
        assert!(velocities(&t, &x, 3).iter().all(|v| (v - 0.3).abs() < 1e-9));
        let mut obs = Observer::new(0.001, 9, 1);
        let mut last = None;
        for (i, ti) in t.iter().enumerate() {
            last = obs.sample(*ti, [x[i], 0.0]).or(last);
        }
        let e = last.unwrap();
        assert!((e.velocity[0] - 0.3).abs() < 0.1, "{e:?}");
        // The estimate describes the middle of the last nine samples.
        assert!((e.t - 0.45).abs() < 1e-9, "{e:?}");
    }
}
