//! Headless rerun recordings of Tandem episodes (`.rrd` files for the rerun viewer).
//!
//! Entities, on the `sim_time` timeline (seconds of simulated time):
//!
//! | entity | what |
//! |---|---|
//! | `world` | right-handed, Z up (static view coordinates) |
//! | `world/table`, `world/areas/NAME` | the table and the designated areas (static) |
//! | `world/objects/NAME` | each object's box, moving (a held one rides with the hand or the gripper) |
//! | `world/robot` | the robot's root link in the world: the transform to the frame named after it (with several robots `world/robot0`, `world/robot1`, …, and their frames named `robot0/LINK`, …) |
//! | `world/robot/joints/JOINT` | each URDF joint: the transform from its parent link's frame to its child link's, updated every frame |
//! | `world/robot/links/LINK` | each link's geometry, in the frame named after the link (the collision shapes: the visual meshes are not shipped) |
//! | `world/hand`, `world/hand/trail` | the hand proxy and the path it has taken |
//! | `world/plan` | the latest plan's "h" / "r" marks above the objects not yet done |
//! | `plots/joints/JOINT` | every movable joint's position (rad or m; `plots/joints/robotN/JOINT` with several robots) |
//! | `plots/arm_separation_m` | with several robots: the clearance between the two nearest arms |
//! | `plots/belief/t0`, `plots/belief/sigma0` | the belief, every frame while the human is busy: t̄₀ and one σ₀ of what remains of the human's current action |
//! | `plots/belief/true_t0` | logged after the episode: what really remained at those instants |
//! | `plots/belief/beta/{time_scale,time_shift,amplitude_scale}` | the adapted β (mean of the axes) |
//! | `plots/plan/{t0,sigma0,sigma_h,makespan}` | at each plan: the planner's t̄₀ and σ₀ (3σ for robust, 0 otherwise), mean σ_h, makespan |
//! | `plots/robot/{estimate_s,executed_s}` | at the end of each robot action: the duration the planner was given, the executed one |
//! | `plots/robot/sigma_s` | at each plan that starts a robot action: the timing model's σ (3σ half-width) for it |
//! | `plots/separation_m` | the body's true distance (every region, and the part the hand carries) to the nearest arm link or the part the arm carries |
//! | `plots/safety/{monitor_separation_m,protective_distance_m,speed_override,robot_speed_mps}` | every frame: the separation the safety monitor measured (the body as the tracker saw it), S_p of the nearest region, the speed override applied, the arm's fastest point speed |
//! | `plots/safety/contact_force_n` | every step of a contact: the force from its dynamics (and a `log` line at the onset naming the region) |
//! | `schedule/LANE`, `schedule/assignment` | at each plan: the planned schedule, one lane per agent (x: seconds from now), and the assignment as text |
//! | `log` | recognitions, revisions, plans, conflicts, failures |
//!
//! The arm is logged from the model Tandem loads (not with rerun's URDF importer, which would
//! cost the build its importer feature and knows neither the scene's base pose nor the joint
//! states): one named frame per URDF link, joined by the joints' transforms.
//!
//! rerun's math types are not rapier's (different glam versions): poses go through arrays.

use std::collections::VecDeque;
use std::path::Path;

use rerun::{RecordingStream, RecordingStreamBuilder};

/// The archetypes and datatypes we log, by the names the `rerun` crate gives them.
mod rr {
    pub use re_sdk_types::archetypes::{
        Boxes2D, Boxes3D, CoordinateFrame, LineStrips3D, Mesh3D, Points3D, Scalars, TextDocument,
        TextLog, Transform3D, ViewCoordinates,
    };
    pub use re_sdk_types::components::Color;
    pub use re_sdk_types::datatypes::{Quaternion, Rgba32};
}
use tandem_cosim::{
    Agent, BeliefSample, EpisodeResult, PlanEvent, Recorder, SafetySample, Setup, STILL_MPS,
};
use tandem_sim::world::World;

#[derive(Debug, thiserror::Error)]
#[error("recording: {0}")]
pub struct RecordError(String);

/// Frames are logged at this rate (the physics runs faster), Hz.
pub const FRAME_RATE_HZ: f64 = 30.0;
/// Points kept in the hand's trail.
const TRAIL: usize = 240;

/// A URDF joint as the recorder draws it: its entity, and the arm's link bodies it joins.
struct JointFrame {
    arm: usize,
    entity: String,
    parent: usize,
    child: usize,
    parent_name: String,
    child_name: String,
    fixed: bool,
}

impl JointFrame {
    /// The transform from the parent link's frame to the child link's, as the world has it.
    fn transform(&self, world: &World) -> rr::Transform3D {
        let arm = &world.arms[self.arm];
        let rel = arm
            .link_pose(&world.bodies, self.parent)
            .inv_mul(&arm.link_pose(&world.bodies, self.child));
        transform(rel.translation.to_array(), rel.rotation.to_array())
            .with_parent_frame(self.parent_name.as_str())
            .with_child_frame(self.child_name.as_str())
    }
}

/// A recorder writing to a rerun stream.
pub struct RerunRecorder {
    rec: RecordingStream,
    objects: Vec<String>,
    joints: Vec<JointFrame>,
    /// Per arm, its movable joints' plot paths, in the arm's order.
    joint_plots: Vec<Vec<String>>,
    trail: VecDeque<[f32; 3]>,
    /// The latest plan's marks: object index and "h" or "r".
    marks: Vec<(usize, &'static str)>,
    done: Vec<usize>,
    next_frame: f64,
    /// The safety monitor's latest decision (logged with each frame), and whether the hand
    /// touched the arm in the last step.
    safety: Option<SafetySample>,
    touching: bool,
    /// The first logging error, kept to report at the end (a recorder cannot fail a step).
    error: Option<String>,
}

impl RerunRecorder {
    /// Records into an `.rrd` file.
    pub fn to_file(path: &Path) -> Result<RerunRecorder, RecordError> {
        let rec = RecordingStreamBuilder::new("tandem")
            .save(path)
            .map_err(|e| RecordError(format!("{}: {e}", path.display())))?;
        Ok(RerunRecorder::new(rec))
    }

    /// Records into memory (for tests and tools that read the messages back).
    pub fn in_memory() -> Result<(RerunRecorder, rerun::sink::MemorySinkStorage), RecordError> {
        let (rec, storage) = RecordingStreamBuilder::new("tandem")
            .memory()
            .map_err(|e| RecordError(e.to_string()))?;
        Ok((RerunRecorder::new(rec), storage))
    }

    fn new(rec: RecordingStream) -> RerunRecorder {
        RerunRecorder {
            rec,
            objects: Vec::new(),
            joints: Vec::new(),
            joint_plots: Vec::new(),
            trail: VecDeque::new(),
            marks: Vec::new(),
            done: Vec::new(),
            next_frame: 0.0,
            safety: None,
            touching: false,
            error: None,
        }
    }

    /// Flushes the stream; reports the first error met while recording.
    pub fn finish(self) -> Result<(), RecordError> {
        self.rec
            .flush_blocking()
            .map_err(|e| RecordError(e.to_string()))?;
        match self.error {
            Some(e) => Err(RecordError(e)),
            None => Ok(()),
        }
    }

    /// Logs a scalar series point (the time must be set).
    fn scalar(&mut self, path: &str, v: f64) {
        let r = self.rec.log(path, &rr::Scalars::single(v));
        keep(&mut self.error, r);
    }

    fn frame(&mut self, world: &World) {
        self.rec.set_duration_secs("sim_time", world.time);
        for (i, name) in self.objects.clone().iter().enumerate() {
            let pose = world.bodies[world.objects[i].body].position();
            let r = self.rec.log(
                format!("world/objects/{name}"),
                &transform(pose.translation.to_array(), pose.rotation.to_array()),
            );
            keep(&mut self.error, r);
        }
        self.robot_frame(world);
        let hand = world.hand_position().to_array();
        let r = self.rec.log(
            "world/hand",
            &rr::Points3D::new([hand]).with_radii([world.hand.radius]),
        );
        keep(&mut self.error, r);
        self.trail.push_back(hand);
        if self.trail.len() > TRAIL {
            self.trail.pop_front();
        }
        let trail: Vec<[f32; 3]> = self.trail.iter().copied().collect();
        let r = self
            .rec
            .log("world/hand/trail", &rr::LineStrips3D::new([trail]));
        keep(&mut self.error, r);
        if let Some(s) = self.safety {
            self.scalar("plots/separation_m", s.separation_m);
        }
        if world.arms.len() > 1 {
            self.scalar("plots/arm_separation_m", world.arm_arm_distance as f64);
        }
        if let Some(s) = self.safety {
            let d = s.decision;
            if let Some(separation) = d.separation_m {
                self.scalar("plots/safety/monitor_separation_m", separation);
            }
            self.scalar(
                "plots/safety/protective_distance_m",
                s.protective_distance_m,
            );
            self.scalar("plots/safety/speed_override", d.speed_override);
            self.scalar("plots/safety/robot_speed_mps", s.robot_speed_mps);
        }
        self.marks_frame(world);
    }

    /// The joints' transforms (parent link frame → child link frame) and their positions.
    fn robot_frame(&mut self, world: &World) {
        for j in &self.joints {
            if j.fixed {
                continue;
            }
            let r = self.rec.log(j.entity.as_str(), &j.transform(world));
            keep(&mut self.error, r);
        }
        for (arm, plots) in world.arms.iter().zip(self.joint_plots.clone()) {
            let q = arm.joint_positions(&world.multibody_joints);
            for (path, v) in plots.iter().zip(q) {
                self.scalar(path, v as f64);
            }
        }
    }

    /// The latest plan's marks above the objects not yet done.
    fn marks_frame(&mut self, world: &World) {
        let marks: Vec<(usize, &str)> = self
            .marks
            .iter()
            .filter(|(o, _)| !self.done.contains(o))
            .copied()
            .collect();
        let at: Vec<[f32; 3]> = marks
            .iter()
            .map(|(o, _)| {
                let p = world.object_position(*o);
                [p.x, p.y, p.z + world.objects[*o].half_extents.z + 0.04]
            })
            .collect();
        let labels: Vec<&str> = marks.iter().map(|m| m.1).collect();
        let colors: Vec<rr::Color> = labels.iter().map(|l| agent_color(*l == "h")).collect();
        let r = self.rec.log(
            "world/plan",
            &rr::Points3D::new(at)
                .with_labels(labels)
                .with_colors(colors)
                .with_radii([0.012]),
        );
        keep(&mut self.error, r);
    }

    /// Every arm, as in [`RerunRecorder::arm_start`].
    fn robots_start(&mut self, setup: &Setup, world: &World) {
        self.joints.clear();
        self.joint_plots.clear();
        let several = setup.robots.len() > 1;
        for (i, robot) in setup.robots.iter().enumerate() {
            let (entity, frames, plots) = if several {
                (
                    format!("world/robot{i}"),
                    format!("robot{i}/"),
                    format!("plots/joints/robot{i}/"),
                )
            } else {
                ("world/robot".into(), String::new(), "plots/joints/".into())
            };
            self.arm_start(robot, world, i, &entity, &frames);
            let names = world.arms[i].joints.iter();
            self.joint_plots
                .push(names.map(|j| format!("{plots}{}", j.name)).collect());
        }
    }

    /// Arm `arm` as its URDF: the root link placed in the world, a transform per joint between
    /// the links' named frames (`frames` + the link's name), and each link's geometry in its
    /// own frame, all under `entity`.
    fn arm_start(
        &mut self,
        robot: &tandem_sim::robot::RobotModel,
        world: &World,
        arm: usize,
        entity: &str,
        frames: &str,
    ) {
        let link_name = |i: usize| format!("{frames}{}", robot.urdf.links[i].name);
        let first = self.joints.len();
        for j in &robot.urdf.joints {
            let (Ok(parent), Ok(child)) = (
                robot.link_index(&j.parent.link),
                robot.link_index(&j.child.link),
            ) else {
                continue;
            };
            self.joints.push(JointFrame {
                arm,
                entity: format!("{entity}/joints/{}", j.name),
                parent,
                child,
                parent_name: link_name(parent),
                child_name: link_name(child),
                fixed: matches!(j.joint_type, urdf_rs::JointType::Fixed),
            });
        }
        let own = &self.joints[first..];
        // The root: the link no joint has as its child.
        let root = (0..robot.urdf.links.len())
            .find(|i| !own.iter().any(|j| j.child == *i))
            .unwrap_or(0);
        let base = world.arms[arm].link_pose(&world.bodies, root);
        let r = self.rec.log_static(
            entity,
            &transform(base.translation.to_array(), base.rotation.to_array())
                .with_child_frame(link_name(root).as_str()),
        );
        keep(&mut self.error, r);
        // Fixed joints never move: their transforms are static.
        for j in &self.joints[first..] {
            if !j.fixed {
                continue;
            }
            let r = self.rec.log_static(j.entity.as_str(), &j.transform(world));
            keep(&mut self.error, r);
        }
        let mut undrawn = Vec::new();
        for (i, shapes) in robot.shapes.iter().enumerate() {
            let name = link_name(i);
            let link_entity = format!("{entity}/links/{}", robot.urdf.links[i].name);
            let r = self.rec.log_static(
                link_entity.as_str(),
                &rr::CoordinateFrame::new(name.as_str()),
            );
            keep(&mut self.error, r);
            for (k, s) in shapes.iter().enumerate() {
                let Some(tandem_sim::robot::Triangles { vertices, faces }) = s.triangles() else {
                    undrawn.push(name.clone());
                    continue;
                };
                let r = self.rec.log_static(
                    format!("{link_entity}/{k}"),
                    &[
                        &rr::Mesh3D::new(vertices)
                            .with_triangle_indices(faces)
                            .with_albedo_factor(rr::Rgba32::from_rgb(160, 170, 185))
                            as &dyn rerun::AsComponents,
                        &rr::CoordinateFrame::new(name.as_str()),
                    ],
                );
                keep(&mut self.error, r);
            }
        }
        if !undrawn.is_empty() {
            let r = self.rec.log_static(
                "log",
                &rr::TextLog::new(format!(
                    "not drawn (no triangle form): shapes of {}",
                    undrawn.join(", ")
                )),
            );
            keep(&mut self.error, r);
        }
    }

    /// The planned schedule: one lane per agent, boxes from the planned start to the end
    /// (seconds from the plan; a human box includes its σ), and the assignment as text.
    fn schedule(&mut self, event: &PlanEvent) {
        /// One agent's lane: where its next box starts, and the boxes.
        struct Lane {
            agent: Agent,
            next_s: f64,
            mins: Vec<[f32; 2]>,
            sizes: Vec<[f32; 2]>,
            labels: Vec<String>,
        }
        let mut lanes: Vec<Lane> = Vec::new();
        for ((name, _, who), (d, sigma)) in event.assignment.iter().zip(&event.planned) {
            let lane = match lanes.iter().position(|l| l.agent == *who) {
                Some(i) => &mut lanes[i],
                None => {
                    // The human starts after what remains of the current action.
                    let next_s = match who {
                        Agent::Human => event.current.map_or(0.0, |c| c.0 + c.1),
                        Agent::Robot(_) => 0.0,
                    };
                    lanes.push(Lane {
                        agent: *who,
                        next_s,
                        mins: Vec::new(),
                        sizes: Vec::new(),
                        labels: Vec::new(),
                    });
                    lanes.last_mut().expect("just pushed")
                }
            };
            let y = match who {
                Agent::Human => 0.0,
                Agent::Robot(r) => 1.0 + *r as f32,
            };
            lane.mins.push([lane.next_s as f32, y - 0.35]);
            lane.sizes.push([(d + sigma) as f32, 0.7]);
            lane.labels.push(name.clone());
            lane.next_s += d + sigma;
        }
        for l in lanes {
            let r = self.rec.log(
                format!("schedule/{}", l.agent),
                &rr::Boxes2D::from_mins_and_sizes(l.mins, l.sizes)
                    .with_labels(l.labels)
                    .with_colors([agent_color(l.agent == Agent::Human)]),
            );
            keep(&mut self.error, r);
        }
        let text = event
            .assignment
            .iter()
            .map(|(a, _, who)| format!("{a}: {who}"))
            .collect::<Vec<_>>()
            .join("\n");
        let r = self.rec.log(
            "schedule/assignment",
            &rr::TextDocument::new(format!(
                "plan at {:.2} s, makespan {:.2} s\n{text}",
                event.t, event.makespan_s
            )),
        );
        keep(&mut self.error, r);
    }
}

/// Keeps the first logging error (a recorder cannot fail a step; `finish` reports it).
fn keep<T, E: std::fmt::Display>(error: &mut Option<String>, r: Result<T, E>) {
    if let (Err(e), None) = (r, &error) {
        *error = Some(e.to_string());
    }
}

fn agent_color(human: bool) -> rr::Color {
    if human {
        rr::Color::from_rgb(76, 155, 232)
    } else {
        rr::Color::from_rgb(242, 142, 43)
    }
}

fn transform(t: [f32; 3], q: [f32; 4]) -> rr::Transform3D {
    rr::Transform3D::from_translation_rotation(t, rr::Quaternion::from_xyzw(q))
}

impl Recorder for RerunRecorder {
    fn start(&mut self, setup: &Setup, world: &World) {
        self.rec.set_duration_secs("sim_time", world.time);
        let r = self
            .rec
            .log_static("world", &rr::ViewCoordinates::RIGHT_HAND_Z_UP());
        keep(&mut self.error, r);
        let spec = &setup.scene.spec;
        let [tx, ty, tz] = spec.table.size.map(|v| v as f32);
        let r = self.rec.log_static(
            "world/table",
            &rr::Boxes3D::from_centers_and_half_sizes(
                [[0.0, 0.0, -tz / 2.0]],
                [[tx / 2.0, ty / 2.0, tz / 2.0]],
            )
            .with_colors([rr::Color::from_rgb(190, 170, 140)]),
        );
        keep(&mut self.error, r);
        for a in &spec.areas {
            let (cx, cy, hx, hy) = (
                a.center[0] as f32,
                a.center[1] as f32,
                a.size[0] as f32 / 2.0,
                a.size[1] as f32 / 2.0,
            );
            let outline = [
                [cx - hx, cy - hy, 0.001],
                [cx + hx, cy - hy, 0.001],
                [cx + hx, cy + hy, 0.001],
                [cx - hx, cy + hy, 0.001],
                [cx - hx, cy - hy, 0.001],
            ];
            let r = self.rec.log_static(
                format!("world/areas/{}", a.name),
                &rr::LineStrips3D::new([outline]).with_labels([a.name.as_str()]),
            );
            keep(&mut self.error, r);
        }
        self.objects = world.objects.iter().map(|o| o.name.clone()).collect();
        for o in &world.objects {
            let h = o.half_extents.to_array();
            let r = self.rec.log_static(
                format!("world/objects/{}", o.name),
                &rr::Boxes3D::from_half_sizes([h]).with_labels([o.name.as_str()]),
            );
            keep(&mut self.error, r);
        }
        self.robots_start(setup, world);
        self.frame(world);
        self.next_frame = world.time + 1.0 / FRAME_RATE_HZ;
    }

    fn step(&mut self, world: &World) {
        if world.time + 1e-9 >= self.next_frame {
            self.frame(world);
            self.next_frame += 1.0 / FRAME_RATE_HZ;
        }
    }

    fn safety(&mut self, s: &SafetySample) {
        self.safety = Some(*s);
        let touching = s.contact_n.is_some();
        if let Some(f) = s.contact_n {
            // The force through the contact, every step (its dynamics: it builds up and falls).
            self.rec.set_duration_secs("sim_time", s.t);
            self.scalar("plots/safety/contact_force_n", f);
        }
        if touching && !self.touching {
            let arm = if s.robot_speed_mps > STILL_MPS {
                "moving"
            } else {
                "standing"
            };
            let region = s.nearest_region.name();
            let r = self.rec.log(
                "log",
                &rr::TextLog::new(format!("contact: the {region} touched the {arm} arm")),
            );
            keep(&mut self.error, r);
        }
        self.touching = touching;
    }

    fn plan(&mut self, event: &PlanEvent) {
        self.rec.set_duration_secs("sim_time", event.t);
        let scalars: [(&str, Option<f64>); 5] = [
            ("plots/plan/t0", event.current.map(|c| c.0)),
            ("plots/plan/sigma0", event.current.map(|c| c.1)),
            ("plots/plan/sigma_h", Some(event.sigma_h_mean_s)),
            ("plots/plan/makespan", Some(event.makespan_s)),
            (
                "plots/robot/sigma_s",
                event.robot_starts.first().map(|s| s.sigma_s),
            ),
        ];
        for (path, value) in scalars {
            if let Some(v) = value {
                self.scalar(path, v);
            }
        }
        let text = event
            .assignment
            .iter()
            .map(|(a, _, who)| format!("{a}:{}", if *who == Agent::Human { "h" } else { "r" }))
            .collect::<Vec<_>>()
            .join(" ");
        let several = event.robot_starts.iter().any(|s| s.robot > 0);
        let starts: String = event
            .robot_starts
            .iter()
            .map(|s| match several {
                false => format!("; robot starts {}", s.action),
                true => format!("; {} starts {}", Agent::Robot(s.robot), s.action),
            })
            .collect();
        let r = self.rec.log(
            "log",
            &rr::TextLog::new(format!(
                "plan: {text}, makespan {:.2} s{starts}",
                event.makespan_s
            )),
        );
        keep(&mut self.error, r);
        self.marks = event
            .assignment
            .iter()
            .map(|(_, o, who)| (*o, if *who == Agent::Human { "h" } else { "r" }))
            .collect();
        self.schedule(event);
    }

    fn belief_period_s(&self) -> Option<f64> {
        Some(1.0 / FRAME_RATE_HZ)
    }

    fn belief(&mut self, s: &BeliefSample) {
        self.rec.set_duration_secs("sim_time", s.t);
        self.scalar("plots/belief/t0", s.remaining_s);
        self.scalar("plots/belief/sigma0", s.sigma_s);
        for (name, v) in ["time_scale", "time_shift", "amplitude_scale"]
            .iter()
            .zip(s.beta)
        {
            self.scalar(&format!("plots/belief/beta/{name}"), v);
        }
    }

    fn done(&mut self, _t: f64, object: usize) {
        self.done.push(object);
    }

    fn robot_action(&mut self, t: f64, name: &str, estimate_s: Option<f64>, executed_s: f64) {
        self.rec.set_duration_secs("sim_time", t);
        if let Some(e) = estimate_s {
            self.scalar("plots/robot/estimate_s", e);
        }
        self.scalar("plots/robot/executed_s", executed_s);
        let text = match estimate_s {
            Some(e) => format!("robot {name}: estimated {e:.2} s, executed {executed_s:.2} s"),
            None => format!("robot {name}: executed {executed_s:.2} s"),
        };
        let r = self.rec.log("log", &rr::TextLog::new(text));
        keep(&mut self.error, r);
    }

    fn end(&mut self, result: &EpisodeResult) {
        // What really remained, at the instants the belief was scored (after the fact).
        for p in &result.predictions {
            self.rec.set_duration_secs("sim_time", p.t);
            self.scalar("plots/belief/true_t0", p.true_s);
        }
    }

    fn log(&mut self, t: f64, text: &str) {
        self.rec.set_duration_secs("sim_time", t);
        let r = self.rec.log("log", &rr::TextLog::new(text));
        keep(&mut self.error, r);
    }
}
