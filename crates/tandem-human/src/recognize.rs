//! Which action has the human started? Goal inference over the enabled actions' objects.
//!
//! Each observation in which the hand moves faster than `min_speed` is evidence for the
//! objects it is heading to: the log-likelihood of object j grows by `κ cos θ_j`, θ_j the angle
//! between the hand's velocity and the direction from the hand to the object (a von Mises
//! model of heading). The posterior over the candidates starts uniform; an action is named when
//! its posterior passes `threshold`, or at once when the hand slows down within `grasp_radius`
//! of its object.

use crate::observe::Estimate;
use crate::path::Vec2;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecognizerConfig {
    /// Slower than this (m/s) the heading says nothing.
    pub min_speed: f64,
    /// κ, the concentration of the heading around the goal direction.
    pub concentration: f64,
    pub threshold: f64,
    /// Within this distance of an object (metres) and slower than `grasp_speed` (m/s) the
    /// hand is taking it.
    pub grasp_radius: f64,
    pub grasp_speed: f64,
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        RecognizerConfig {
            min_speed: 0.05,
            concentration: 1.0,
            threshold: 0.95,
            grasp_radius: 0.03,
            grasp_speed: 0.15,
        }
    }
}

/// The recogniser of one decision: which of these candidates is the human going for?
#[derive(Debug, Clone, PartialEq)]
pub struct Recognizer {
    config: RecognizerConfig,
    /// (caller's id, object position).
    candidates: Vec<(usize, Vec2)>,
    log_posterior: Vec<f64>,
}

impl Recognizer {
    pub fn new(candidates: Vec<(usize, Vec2)>, config: RecognizerConfig) -> Recognizer {
        let n = candidates.len();
        Recognizer {
            config,
            candidates,
            log_posterior: vec![0.0; n],
        }
    }

    /// The posterior probability of each candidate, in the order given.
    pub fn posterior(&self) -> Vec<f64> {
        let max = self
            .log_posterior
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = self.log_posterior.iter().map(|l| (l - max).exp()).collect();
        let sum: f64 = w.iter().sum();
        w.iter().map(|x| x / sum).collect()
    }

    /// Takes one observation; returns the id of the recognised candidate once there is one.
    pub fn observe(&mut self, e: &Estimate) -> Option<usize> {
        if self.candidates.is_empty() {
            return None;
        }
        let c = self.config;
        let distance =
            |o: &Vec2| ((o[0] - e.position[0]).powi(2) + (o[1] - e.position[1]).powi(2)).sqrt();
        let speed = (e.velocity[0].powi(2) + e.velocity[1].powi(2)).sqrt();
        // At an object and slowing down to take it (not passing over it on the way elsewhere).
        if speed < c.grasp_speed {
            if let Some((id, _)) = self
                .candidates
                .iter()
                .find(|(_, o)| distance(o) < c.grasp_radius)
            {
                return Some(*id);
            }
        }
        if speed > c.min_speed {
            for ((_, o), l) in self.candidates.iter().zip(&mut self.log_posterior) {
                let d = distance(o);
                let cos = ((o[0] - e.position[0]) * e.velocity[0]
                    + (o[1] - e.position[1]) * e.velocity[1])
                    / (d * speed);
                *l += c.concentration * cos;
            }
        }
        let p = self.posterior();
        let (best, top) = p
            .iter()
            .enumerate()
            .fold((0, 0.0), |m, (i, x)| if *x > m.1 { (i, *x) } else { m });
        (top >= c.threshold && self.candidates.len() > 1
            || self.candidates.len() == 1 && speed > c.min_speed)
            .then(|| self.candidates[best].0)
    }
}
