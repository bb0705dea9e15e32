//! The arm's stopping behaviour, measured in the physics as ISO 10218-1 Annex B measures a
//! robot's: run a joint motion at a speed, command a stop, and time how long the arm takes to
//! come to rest and how far its fastest point travels meanwhile, for several speeds and
//! payloads.
//!
//! A stop is what the safety monitor commands: the speed override falls at its braking limit,
//! 1/T_b per second (T_b the time the time law takes to brake from top speed), and the motors
//! follow it. The arm comes to rest a little later than the override reaches 0 (the servo
//! lags), and travels a little farther than the time law alone would: [`StoppingModel`] bounds
//! both by what the tests measured, as T_s(k) = k T_b + lag and S_s(k) = k V (k T_b / 2 +
//! overrun), V the fastest point speed at full speed.

use rapier3d::prelude::*;

use crate::trajectory::Segment;
use crate::world::World;

/// Below this fastest point speed the arm counts as stopped, m/s (ISO/TS 15066's "moving"
/// threshold in Tandem's checks: 1 cm/s).
pub const STOPPED_MPS: f32 = 0.01;

/// One stopping test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StoppingTest {
    /// The speed override the arm ran at, and the payload it carried, kg.
    pub speed_fraction: f32,
    pub payload_kg: f32,
    /// The fastest point's speed when the stop was commanded, m/s.
    pub speed_mps: f32,
    /// From the stop command until every point is slower than [`STOPPED_MPS`], s.
    pub stop_time_s: f32,
    /// How far the fastest point travelled meanwhile, m.
    pub stop_distance_m: f32,
}

/// What the monitor uses of the tests: T_s(k) = k T_b + lag(k), S_s(k) = k V (k T_b / 2 +
/// overrun(k)), lag and overrun the largest measured at each tested speed (over the payloads),
/// joined by straight lines and never falling as the speed rises; below the slowest test they
/// are that test's, above the fastest that test's. A stop from standstill takes no time.
#[derive(Debug, Clone, PartialEq)]
pub struct StoppingModel {
    pub braking_s: f64,
    /// (speed fraction, lag s, overrun s) at each tested speed, slowest first.
    pub points: Vec<(f64, f64, f64)>,
}

impl StoppingModel {
    /// The model of an arm that stops exactly as its time law does (no lag, no overrun).
    pub fn ideal(braking_s: f64) -> StoppingModel {
        StoppingModel {
            braking_s,
            points: Vec::new(),
        }
    }

    /// lag(k) and overrun(k), s: below the slowest test, that test's (any motion may lag as
    /// much as the slowest tested did); between tests, the straight line.
    fn excess(&self, k: f64) -> (f64, f64) {
        if k <= 0.0 {
            return (0.0, 0.0);
        }
        let Some(&first) = self.points.first() else {
            return (0.0, 0.0);
        };
        if k <= first.0 {
            return (first.1, first.2);
        }
        let mut before = first;
        for &p in &self.points[1..] {
            if k <= p.0 {
                let f = if p.0 > before.0 {
                    (k - before.0) / (p.0 - before.0)
                } else {
                    1.0
                };
                return (
                    before.1 + f * (p.1 - before.1),
                    before.2 + f * (p.2 - before.2),
                );
            }
            before = p;
        }
        (before.1, before.2)
    }

    /// The stopping time from override k, s.
    pub fn time(&self, k: f64) -> f64 {
        let k = k.max(0.0);
        k * self.braking_s + self.excess(k).0
    }

    /// The stopping distance from override k of a point that moves at `full` m/s at k = 1.
    pub fn distance(&self, k: f64, full: f64) -> f64 {
        let k = k.max(0.0);
        k * full * (k * self.braking_s / 2.0 + self.excess(k).1)
    }

    /// The model that bounds every test.
    pub fn bounding(braking_s: f64, tests: &[StoppingTest]) -> StoppingModel {
        let mut speeds: Vec<f64> = tests.iter().map(|t| t.speed_fraction as f64).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let (mut lag, mut overrun) = (0.0f64, 0.0f64);
        let points = speeds
            .into_iter()
            .map(|k| {
                for t in tests.iter().filter(|t| t.speed_fraction as f64 == k) {
                    lag = lag.max(t.stop_time_s as f64 - k * braking_s);
                    if t.speed_mps > 0.0 {
                        let per_speed = t.stop_distance_m as f64 / t.speed_mps as f64;
                        overrun = overrun.max(per_speed - k * braking_s / 2.0);
                    }
                }
                (k, lag, overrun)
            })
            .collect();
        StoppingModel { braking_s, points }
    }
}

/// The speeds the tests run (ISO 10218-1 Annex B asks for 33, 66 and 100 % of speed, and of
/// payload; Tandem adds 10 %, since the monitor brakes from low speeds most, and carries the
/// scene's heaviest part as the payload).
pub const TEST_SPEEDS: [f32; 4] = [0.1, 0.33, 0.66, 1.0];

/// Runs the stopping tests of arm `arm` in a copy of `world`: at each speed of
/// [`TEST_SPEEDS`] without a payload, and at those of ISO 10218-1 (33, 66, 100 %) with object
/// `payload` (if given) in the gripper.
/// The motion turns the base, shoulder and elbow from the home pose at once.
pub fn stopping_tests(world: &World, arm: usize, payload: Option<usize>) -> Vec<StoppingTest> {
    let mut tests = Vec::new();
    for with_payload in [false, true] {
        if with_payload && payload.is_none() {
            continue;
        }
        for k in TEST_SPEEDS {
            if with_payload && k < 0.3 {
                continue;
            }
            let mut w = world.clone();
            let mass = match payload.filter(|_| with_payload) {
                Some(i) => attach(&mut w, arm, i),
                None => 0.0,
            };
            tests.push(one_test(&mut w, arm, k, mass));
        }
    }
    tests
}

/// Puts object `i` in the gripper of arm `arm` (at the tool, held rigidly). Returns its mass.
fn attach(w: &mut World, arm: usize, i: usize) -> f32 {
    let tool = w.arms[arm].tool_pose(&w.bodies).translation;
    let body = w.objects[i].body;
    let half = w.objects[i].half_extents.z;
    w.bodies[body].set_translation(tool - Vector::Z * half, true);
    w.bodies[body].set_linvel(Vector::ZERO, true);
    let ee = w.arms[arm].ee_body;
    w.fix_together(ee, body);
    w.held_by_robot[arm] = Some(i);
    w.bodies[body].mass()
}

fn one_test(w: &mut World, arm: usize, k: f32, payload_kg: f32) -> StoppingTest {
    let home = w.arms[arm].home.clone();
    let mut to = home.clone();
    for (j, delta) in [2.5f32, 0.4, -0.4].iter().enumerate() {
        if let Some(q) = to.get_mut(j) {
            *q += delta;
        }
    }
    let (v, a) = w.arms[arm].limits();
    let segment = Segment::fastest(&home, &to, &v, &a);
    let braking = w.arms[arm].braking_time();
    let dt = w.dt;
    let (mut position, mut velocity) = (Vec::new(), Vec::new());
    let (mut clock, mut override_k) = (0.0f32, k);
    let (mut stop_at, mut speed_at_stop, mut distance) = (None::<f64>, 0.0, 0.0);
    // Bounded: the segment at speed k, then the stop (well under a minute of motion).
    let steps = ((segment.duration / k + 10.0) / dt) as usize;
    for _ in 0..steps {
        // The stop comes once the time law cruises (its ramp is a quarter of the segment), with
        // a little time for the servo to settle onto it.
        if stop_at.is_none() && clock >= segment.duration * 0.3 {
            stop_at = Some(w.time);
            speed_at_stop = w.robot_speed(arm);
        }
        if stop_at.is_some() {
            override_k = (override_k - dt / braking).max(0.0);
        }
        segment.sample(clock, &mut position, &mut velocity);
        for q in &mut velocity {
            *q *= override_k;
        }
        w.arms[arm].track(&mut w.multibody_joints, &position, &velocity, dt);
        w.step();
        clock += dt * override_k;
        let speed = w.robot_speed(arm);
        if let Some(t0) = stop_at {
            distance += speed * dt;
            if override_k <= 0.0 && speed < STOPPED_MPS {
                return StoppingTest {
                    speed_fraction: k,
                    payload_kg,
                    speed_mps: speed_at_stop,
                    stop_time_s: (w.time - t0) as f32,
                    stop_distance_m: distance,
                };
            }
        }
    }
    // Never came to rest within the bound: report it as stopping at the bound (the model
    // then covers it, and the test shows it).
    StoppingTest {
        speed_fraction: k,
        payload_kg,
        speed_mps: speed_at_stop,
        stop_time_s: stop_at.map_or(f32::INFINITY, |t0| (w.time - t0) as f32),
        stop_distance_m: distance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_bounds_the_tests_it_is_made_from() {
        let tests = [
            StoppingTest {
                speed_fraction: 1.0,
                payload_kg: 0.0,
                speed_mps: 2.0,
                stop_time_s: 0.6,
                stop_distance_m: 0.6,
            },
            StoppingTest {
                speed_fraction: 0.5,
                payload_kg: 0.5,
                speed_mps: 1.0,
                stop_time_s: 0.35,
                stop_distance_m: 0.2,
            },
        ];
        let m = StoppingModel::bounding(0.5, &tests);
        for t in &tests {
            let k = t.speed_fraction as f64;
            assert!(m.time(k) >= t.stop_time_s as f64 - 1e-9);
            let full = t.speed_mps as f64 / k;
            assert!(m.distance(k, full) >= t.stop_distance_m as f64 - 1e-9);
        }
        // Lags 0.1 s at both speeds: 0.1 s below the slowest too, 0 from standstill.
        assert!((m.time(1.0) - 0.6).abs() < 1e-6, "{m:?}");
        assert!((m.time(0.25) - (0.125 + 0.1)).abs() < 1e-6, "{m:?}");
        assert_eq!(m.time(0.0), 0.0);
        // Never less as the speed rises.
        let times: Vec<f64> = (0..=20).map(|i| m.time(i as f64 / 20.0)).collect();
        assert!(times.windows(2).all(|w| w[1] >= w[0]));
    }
}
