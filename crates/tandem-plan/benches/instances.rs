//! Seeded random allocation problems shaped like an assembly line's horizon, shared by the
//! benchmarks, the planner sweep (`examples/sweep.rs`) and the tests.
//!
//! Human durations 1–3 s with σ 0.1–1 s, robots 1.5–4 s; the human can do 90 % of the actions
//! and each robot 85 % (every action has at least one agent); the human is 0.5–2 s into a
//! current action. Identical robots share robot 0's durations and abilities. The box regime
//! takes ε = 1e-9 (γ ≥ L up to L = 41); the budget regime the paper's ε = 0.005 (γ < L once
//! L > 10).

#![allow(dead_code)]

use tandem_plan::{Mode, PlanAction, Problem, UncertainDuration, DEFAULT_EPSILON};

/// Which uncertainty set binds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    Box,
    Budget,
}

/// One family of instances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    pub actions: usize,
    pub robots: usize,
    pub identical_robots: bool,
    pub regime: Regime,
}

impl Shape {
    pub fn epsilon(&self) -> f64 {
        match self.regime {
            Regime::Box => 1e-9,
            Regime::Budget => DEFAULT_EPSILON,
        }
    }

    pub fn label(&self) -> String {
        format!(
            "{:?} k={} R={}{}",
            self.regime,
            self.actions,
            self.robots,
            if self.identical_robots {
                " identical"
            } else {
                ""
            }
        )
        .to_lowercase()
    }
}

/// SplitMix64: a seeded generator, so every run builds the same instances.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// The instance of `shape` for `seed`, in `mode`.
pub fn instance(shape: Shape, seed: u64, mode: Mode) -> Problem {
    let mut rng = Rng(seed ^ 0x7A4D_E11A);
    let actions = (0..shape.actions)
        .map(|i| {
            let mut human = (rng.uniform() < 0.9).then(|| UncertainDuration {
                mean_s: rng.range(1.0, 3.0),
                sigma_s: rng.range(0.1, 1.0),
            });
            let mut robot_s: Vec<Option<f64>> = (0..shape.robots)
                .map(|_| (rng.uniform() < 0.85).then(|| rng.range(1.5, 4.0)))
                .collect();
            if shape.identical_robots {
                let first = robot_s[0];
                robot_s.iter_mut().for_each(|d| *d = first);
            }
            if human.is_none() && robot_s.iter().all(Option::is_none) {
                human = Some(UncertainDuration {
                    mean_s: 2.0,
                    sigma_s: 0.5,
                });
            }
            PlanAction {
                name: format!("a{i}"),
                human,
                robot_s,
            }
        })
        .collect();
    let current = Some(UncertainDuration {
        mean_s: rng.range(0.5, 2.0),
        sigma_s: rng.range(0.1, 0.8),
    });
    Problem::new(mode, shape.epsilon(), current, actions).expect("valid instance")
}

/// The sweep of the planner issue: 2–3 robots, k = 12–30, distinct and identical robots, both
/// regimes.
pub fn sweep_shapes() -> Vec<Shape> {
    let mut shapes = Vec::new();
    for regime in [Regime::Box, Regime::Budget] {
        for robots in [2, 3] {
            for identical_robots in [false, true] {
                for actions in [12, 18, 24, 30] {
                    shapes.push(Shape {
                        actions,
                        robots,
                        identical_robots,
                        regime,
                    });
                }
            }
        }
    }
    shapes
}
