//! The phases of a human action from the observed hand alone: when it starts moving (onset),
//! arrives and stops at the object (grasp), leaves with it (carry), and stops in the area
//! (release).
//!
//! Nothing here knows when the simulated worker really grasped or let go: the tracker sees
//! filtered estimates of the hand ([`crate::observe`]) and where the recognised action's object
//! and area are. An onset is a run of `onset_samples` estimates faster than `onset_speed`
//! (dated at the run's first estimate) after the hand was seen still (slower than half the
//! onset speed: the tail of the last carry is not a new reach); an arrival is the hand slower
//! than `stop_speed` within
//! `stop_radius` of the object; a release is the hand slower than `stop_speed` inside the area
//! (grown by `area_margin`).

use crate::model::{Beta, Stroke};
use crate::observe::Estimate;
use crate::path::Vec2;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseConfig {
    pub onset_speed: f64,
    pub onset_samples: usize,
    pub stop_speed: f64,
    pub stop_radius: f64,
    pub area_margin: f64,
}

impl Default for PhaseConfig {
    fn default() -> Self {
        PhaseConfig {
            onset_speed: 0.10,
            onset_samples: 4,
            stop_speed: 0.06,
            stop_radius: 0.03,
            area_margin: 0.02,
        }
    }
}

/// What the tracker saw happen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseEvent {
    /// The hand started to move at `t` (a reach begins).
    Onset { t: f64 },
    /// The hand stopped at the object (the grasp dwell begins).
    Arrived { t: f64 },
    /// The hand left the object (the carry begins), moving since `t`.
    Departed { t: f64 },
    /// The hand stopped in the area (the action is over).
    Released { t: f64 },
}

/// Where the tracker is in an action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tracked {
    /// Waiting for the hand to move.
    Idle,
    Reaching {
        onset_s: f64,
    },
    Dwelling {
        arrived_s: f64,
    },
    Carrying {
        onset_s: f64,
    },
}

/// The recognised action's targets, as last observed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    pub object: Vec2,
    pub area_center: Vec2,
    pub area_half: Vec2,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PhaseTracker {
    config: PhaseConfig,
    state: Tracked,
    /// The first estimate of the current run of fast ones, and the run's length.
    fast_since: Option<f64>,
    fast_run: usize,
    /// Seen still since the last action ended: a new onset may count.
    armed: bool,
}

impl PhaseTracker {
    pub fn new(config: PhaseConfig) -> PhaseTracker {
        PhaseTracker {
            config,
            state: Tracked::Idle,
            fast_since: None,
            fast_run: 0,
            armed: true,
        }
    }

    pub fn state(&self) -> Tracked {
        self.state
    }

    pub fn config(&self) -> &PhaseConfig {
        &self.config
    }

    /// Back to waiting for an onset (the action ended, or was given up).
    pub fn reset(&mut self) {
        self.state = Tracked::Idle;
        self.fast_since = None;
        self.fast_run = 0;
        self.armed = false;
    }

    /// Takes one estimate of the hand; `targets` are those of the recognised action (none
    /// yet: the hand cannot be seen to arrive).
    pub fn observe(&mut self, e: &Estimate, targets: Option<&Targets>) -> Option<PhaseEvent> {
        let c = self.config;
        let speed = e.velocity[0].hypot(e.velocity[1]);
        if speed > c.onset_speed {
            self.fast_since.get_or_insert(e.t);
            self.fast_run += 1;
        } else {
            self.fast_since = None;
            self.fast_run = 0;
        }
        let moving_since = (self.fast_run >= c.onset_samples)
            .then_some(self.fast_since)
            .flatten();
        if speed < 0.5 * c.onset_speed {
            self.armed = true;
        }
        match self.state {
            Tracked::Idle => {
                if !self.armed {
                    return None;
                }
                let t = moving_since?;
                self.state = Tracked::Reaching { onset_s: t };
                Some(PhaseEvent::Onset { t })
            }
            Tracked::Reaching { .. } => {
                let o = targets?.object;
                let near = (o[0] - e.position[0]).hypot(o[1] - e.position[1]) < c.stop_radius;
                (near && speed < c.stop_speed).then(|| {
                    self.state = Tracked::Dwelling { arrived_s: e.t };
                    PhaseEvent::Arrived { t: e.t }
                })
            }
            Tracked::Dwelling { .. } => {
                let t = moving_since?;
                self.state = Tracked::Carrying { onset_s: t };
                Some(PhaseEvent::Departed { t })
            }
            Tracked::Carrying { .. } => {
                let a = targets?;
                let inside = (0..2).all(|i| {
                    (e.position[i] - a.area_center[i]).abs() <= a.area_half[i] + c.area_margin
                });
                (inside && speed < c.stop_speed).then(|| {
                    self.reset();
                    PhaseEvent::Released { t: e.t }
                })
            }
        }
    }
}

/// When the nominal `stroke` (its own clock) first moves faster than `speed`: the tracker dates
/// an onset by that crossing, so a stroke clock starts `crossing_time` before it. 0 when the
/// stroke never gets that fast.
pub fn crossing_time(stroke: &Stroke, speed: f64) -> f64 {
    let beta = vec![Beta::NOMINAL; stroke.axes.len()];
    let end = stroke.completion_time(&beta, crate::model::DEFAULT_TOLERANCE_M);
    let mut v = Vec::new();
    let steps = 2000;
    for k in 0..=steps {
        let t = end * k as f64 / steps as f64;
        stroke.velocity(&beta, t, &mut v);
        if v.iter().map(|x| x * x).sum::<f64>().sqrt() > speed {
            return t;
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64, position: Vec2, velocity: Vec2) -> Estimate {
        Estimate {
            t,
            position,
            velocity,
        }
    }

    #[test]
    fn a_reach_dwell_and_carry_are_told_apart() {
        let mut tr = PhaseTracker::new(PhaseConfig::default());
        let targets = Targets {
            object: [0.3, 0.0],
            area_center: [0.3, 0.3],
            area_half: [0.05, 0.05],
        };
        let mut events = Vec::new();
        let mut push = |tr: &mut PhaseTracker, e: Estimate| {
            if let Some(ev) = tr.observe(&e, Some(&targets)) {
                events.push(ev);
            }
        };
        for k in 0..10 {
            push(&mut tr, at(k as f64 * 0.01, [0.0, 0.0], [0.0, 0.0]));
        }
        for k in 0..30 {
            let t = 0.1 + k as f64 * 0.01;
            push(&mut tr, at(t, [0.01 * k as f64, 0.0], [0.5, 0.0]));
        }
        push(&mut tr, at(0.5, [0.295, 0.0], [0.05, 0.0]));
        for k in 0..10 {
            let t = 0.6 + k as f64 * 0.01;
            push(&mut tr, at(t, [0.3, 0.03 * k as f64], [0.0, 0.4]));
        }
        push(&mut tr, at(1.2, [0.3, 0.29], [0.0, 0.02]));
        assert_eq!(
            events,
            [
                PhaseEvent::Onset { t: 0.1 },
                PhaseEvent::Arrived { t: 0.5 },
                PhaseEvent::Departed { t: 0.6 },
                PhaseEvent::Released { t: 1.2 },
            ]
        );
        assert_eq!(tr.state(), Tracked::Idle);
    }

    #[test]
    fn a_pause_away_from_the_object_is_not_an_arrival() {
        let mut tr = PhaseTracker::new(PhaseConfig::default());
        let targets = Targets {
            object: [0.3, 0.0],
            area_center: [0.3, 0.3],
            area_half: [0.05, 0.05],
        };
        for k in 0..10 {
            tr.observe(
                &at(k as f64 * 0.01, [0.01 * k as f64, 0.0], [0.5, 0.0]),
                None,
            );
        }
        assert!(matches!(tr.state(), Tracked::Reaching { .. }));
        for k in 0..100 {
            let e = at(0.1 + k as f64 * 0.01, [0.1, 0.0], [0.0, 0.0]);
            assert_eq!(tr.observe(&e, Some(&targets)), None);
        }
        assert!(matches!(tr.state(), Tracked::Reaching { .. }));
    }
}
