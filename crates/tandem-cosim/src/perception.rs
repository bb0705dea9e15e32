//! What the decision side can know of the world: typed observations, made by sensors that
//! sit on the truth side. A hand tracker gives a noisy position of the hand every physics
//! step; a camera gives a noisy position of every object at its own, lower rate; a skeleton
//! tracker gives the body's keypoints, late; each working robot reports its vacuum sensor
//! (noisy, lagging the cup's seal) and where its executor is.
//!
//! These are the only values that cross from the truth to the decision side. They carry no
//! label and no truth: nothing says which action the hand is doing, whether the part is where
//! it should be, or who is on it.

use rand_distr::{Distribution, Normal};
use tandem_human::rng::ForkableRng;
use tandem_sim::pick::{Phase, Status};
use tandem_sim::world::World;

/// One noisy sample of the hand's position: in the table plane, and its height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSample {
    pub t: f64,
    pub position: [f64; 2],
    pub height: f64,
}

/// One noisy sighting of an object's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectSighting {
    pub object: usize,
    pub position: [f64; 3],
}

/// One frame of the skeleton tracker: the body's keypoints (hand, elbow, shoulder, neck,
/// head, pelvis; [`tandem_sim::body::Keypoints`] order) with their noise, as captured at `t`
/// (it arrives `tracker_latency_s` later).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    pub t: f64,
    pub keypoints: [[f64; 3]; tandem_sim::body::Keypoints::COUNT],
}

/// Where a robot's executor is (its own state, as its controller reads it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ExecutorStatus {
    /// Moving, in this phase of its motion.
    Moving(Phase),
    /// At the grasp pose, vacuum on, waiting for its controller.
    AtGrasp,
    /// Its motion is done.
    Done,
    /// Stopped on its controller's word.
    Halted,
    /// The motion ran out of time.
    TimedOut,
    /// A joint could not follow (its gravity torque above its effort limit).
    EffortLimited { joint: String },
}

impl ExecutorStatus {
    pub(crate) fn of(status: &Status) -> ExecutorStatus {
        use tandem_sim::pick::Outcome;
        match status {
            Status::Moving(phase) => ExecutorStatus::Moving(*phase),
            Status::AtGrasp => ExecutorStatus::AtGrasp,
            Status::Done => ExecutorStatus::Done,
            Status::Halted => ExecutorStatus::Halted,
            Status::Fault(Outcome::EffortLimited { joint, .. }) => ExecutorStatus::EffortLimited {
                joint: joint.clone(),
            },
            Status::Fault(_) => ExecutorStatus::TimedOut,
        }
    }
}

/// What a working robot's own sensors report after a step.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReading {
    /// Which robot (its index in the scene).
    pub robot: usize,
    /// The vacuum sensor: the pressure below ambient in the cup, kPa.
    pub vacuum_kpa: f64,
    pub status: ExecutorStatus,
}

/// What the robot's own truth gives its sensors: where its executor is, and whether its cup
/// holds a seal.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RobotTruth {
    pub robot: usize,
    pub status: Status,
    pub sealed: bool,
}

/// The vacuum a sealed cup reaches, kPa below ambient; the sensor's time constant, s, and
/// noise, kPa.
pub const SEALED_KPA: f64 = 60.0;
const VACUUM_TAU_S: f64 = 0.03;
const VACUUM_NOISE_KPA: f64 = 0.5;

/// Everything observed after one physics step.
#[derive(Debug, Clone, PartialEq)]
pub struct Percepts {
    pub hand: HandSample,
    /// Every object, when the camera took a frame this step.
    pub objects: Option<Vec<ObjectSighting>>,
    /// Every working robot's own sensors, by robot.
    pub robots: Vec<RobotReading>,
    /// The tracker's frame that arrived this step, if one did.
    pub body: Option<BodyFrame>,
    /// The arms whose collision detection senses a contact (each arm's own joint torque
    /// monitoring), by arm.
    pub contact_sensed: Vec<bool>,
}

/// The sensors' settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Standard deviation of the hand tracker's noise, metres.
    pub hand_noise_m: f64,
    /// Standard deviation of the camera's noise on object positions, metres.
    pub object_noise_m: f64,
    /// The camera's frame rate, Hz.
    pub camera_hz: f64,
    /// The skeleton tracker: frame rate (Hz), latency (s), noise per coordinate (m).
    pub tracker_hz: f64,
    pub tracker_latency_s: f64,
    pub tracker_noise_m: f64,
}

/// The sensors: seeded, so that the same episode sees the same noise.
#[derive(Debug, Clone)]
pub(crate) struct Sensors {
    config: SensorConfig,
    hand: Normal<f64>,
    object: Normal<f64>,
    rng: ForkableRng,
    next_frame_s: f64,
    /// The tracker draws from its own generator, so that adding it changed no other noise.
    tracker: Normal<f64>,
    tracker_rng: ForkableRng,
    next_body_s: f64,
    /// Frames captured and not yet delivered, oldest first.
    in_transit: std::collections::VecDeque<BodyFrame>,
    /// Each robot's cup pressure, kPa (it follows the seal with a lag), and the vacuum
    /// sensors' noise.
    vacuum: Vec<f64>,
    vacuum_noise: Normal<f64>,
    vacuum_rng: ForkableRng,
    /// Tests: the camera sees this object this far off; the vacuum sensors read this.
    #[cfg(test)]
    pub(crate) camera_bias: Option<(usize, [f64; 3])>,
    #[cfg(test)]
    pub(crate) vacuum_stuck_kpa: Option<f64>,
}

/// The seeds of the sensors' generators.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SensorSeeds {
    pub hand_and_camera: u64,
    pub tracker: u64,
    pub vacuum: u64,
}

impl Sensors {
    pub(crate) fn new(config: SensorConfig, seeds: SensorSeeds, robots: usize) -> Sensors {
        let normal = |sd: f64| {
            Normal::new(0.0, sd.max(0.0)).unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("0"))
        };
        Sensors {
            hand: normal(config.hand_noise_m),
            object: normal(config.object_noise_m),
            rng: ForkableRng::seed_from_u64(seeds.hand_and_camera),
            next_frame_s: 0.0,
            tracker: normal(config.tracker_noise_m),
            tracker_rng: ForkableRng::seed_from_u64(seeds.tracker),
            next_body_s: 0.0,
            in_transit: std::collections::VecDeque::new(),
            vacuum: vec![0.0; robots],
            vacuum_noise: normal(VACUUM_NOISE_KPA),
            vacuum_rng: ForkableRng::seed_from_u64(seeds.vacuum),
            #[cfg(test)]
            camera_bias: None,
            #[cfg(test)]
            vacuum_stuck_kpa: None,
            config,
        }
    }

    /// Observes `world` and the body posed as `body` as they are after a step; `robots` is
    /// each working robot's executor and cup, `contacts` what each arm's collision detection
    /// senses.
    pub(crate) fn sense(
        &mut self,
        world: &World,
        body: &tandem_sim::body::Keypoints,
        robots: &[RobotTruth],
        contact_sensed: Vec<bool>,
    ) -> Percepts {
        let robots = self.read_robots(world.dt as f64, robots);
        let p = world.hand_position();
        let hand = HandSample {
            t: world.time,
            position: [
                p.x as f64 + self.hand.sample(&mut self.rng),
                p.y as f64 + self.hand.sample(&mut self.rng),
            ],
            height: p.z as f64 + self.hand.sample(&mut self.rng),
        };
        let objects = (world.time >= self.next_frame_s).then(|| {
            self.next_frame_s = world.time + 1.0 / self.config.camera_hz;
            (0..world.objects.len())
                .map(|i| {
                    let c = world.object_position(i);
                    #[allow(unused_mut)]
                    let mut position =
                        [c.x, c.y, c.z].map(|v| v as f64 + self.object.sample(&mut self.rng));
                    #[cfg(test)]
                    if let Some((_, d)) = self.camera_bias.filter(|b| b.0 == i) {
                        (0..3).for_each(|k| position[k] += d[k]);
                    }
                    ObjectSighting {
                        object: i,
                        position,
                    }
                })
                .collect()
        });
        if world.time >= self.next_body_s {
            self.next_body_s = world.time + 1.0 / self.config.tracker_hz;
            let keypoints = body.to_array().map(|p| {
                [p.x, p.y, p.z].map(|v| v as f64 + self.tracker.sample(&mut self.tracker_rng))
            });
            self.in_transit.push_back(BodyFrame {
                t: world.time,
                keypoints,
            });
        }
        let latency = self.config.tracker_latency_s;
        let mut delivered = None;
        while self
            .in_transit
            .front()
            .is_some_and(|f| f.t + latency <= world.time + 1e-9)
        {
            delivered = self.in_transit.pop_front();
        }
        Percepts {
            hand,
            objects,
            robots,
            body: delivered,
            contact_sensed,
        }
    }

    /// Every cup's pressure follows its seal (first order); the working robots' sensors read
    /// it with noise.
    fn read_robots(&mut self, dt: f64, robots: &[RobotTruth]) -> Vec<RobotReading> {
        let settle = 1.0 - (-dt / VACUUM_TAU_S).exp();
        for (r, p) in self.vacuum.iter_mut().enumerate() {
            let sealed = robots.iter().any(|x| x.robot == r && x.sealed);
            let target = if sealed { SEALED_KPA } else { 0.0 };
            *p += (target - *p) * settle;
        }
        robots
            .iter()
            .map(|x| {
                #[allow(unused_mut)]
                let mut vacuum_kpa = self.vacuum.get(x.robot).copied().unwrap_or(0.0)
                    + self.vacuum_noise.sample(&mut self.vacuum_rng);
                #[cfg(test)]
                if let Some(stuck) = self.vacuum_stuck_kpa {
                    vacuum_kpa = stuck;
                }
                RobotReading {
                    robot: x.robot,
                    vacuum_kpa,
                    status: ExecutorStatus::of(&x.status),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tracker's frames arrive `tracker_latency_s` after they were captured, at its rate:
    /// the latency the safety monitor's T_r accounts for is really there.
    #[test]
    fn the_skeleton_tracker_delivers_its_frames_late_at_its_rate() {
        let setup = crate::setup::scene("desktop_assembly.toml");
        let mut world = setup.world().unwrap();
        let spec = &setup.scene.spec;
        let shoulder = spec.body.rest_shoulder(spec.hand.start);
        let run = |latency: f64, world: &mut World| {
            let mut sensors = Sensors::new(
                SensorConfig {
                    hand_noise_m: 0.001,
                    object_noise_m: 0.002,
                    camera_hz: 30.0,
                    tracker_hz: 30.0,
                    tracker_latency_s: latency,
                    tracker_noise_m: 0.005,
                },
                SensorSeeds {
                    hand_and_camera: 1,
                    tracker: 5,
                    vacuum: 6,
                },
                1,
            );
            let mut arrivals = Vec::new();
            for _ in 0..240 {
                world.step();
                let body = spec.body.pose_settled(shoulder, world.hand_position());
                if let Some(f) = sensors.sense(world, &body, &[], vec![false]).body {
                    arrivals.push((world.time, f.t));
                }
            }
            arrivals
        };
        let late = run(0.05, &mut world);
        assert!((29..=31).contains(&late.len()), "{}", late.len());
        for (arrived, captured) in &late {
            let age = arrived - captured;
            assert!(
                (0.05 - 1e-9..0.05 + 1.0 / 240.0 + 1e-9).contains(&age),
                "{age}"
            );
        }
        let instant = run(0.0, &mut world);
        assert!(instant.iter().all(|(a, c)| a == c));
    }
}
