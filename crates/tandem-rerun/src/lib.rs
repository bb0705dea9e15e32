//! Headless rerun recordings of Tandem episodes (`.rrd` files for the rerun viewer).
//!
//! Entities, on the `sim_time` timeline (seconds of simulated time):
//!
//! | entity | what |
//! |---|---|
//! | `world` | right-handed, Z up (static view coordinates) |
//! | `world/table`, `world/areas/NAME` | the table and the designated areas (static; names on hover) |
//! | `world/objects/NAME` | each object's box in a colour of its own, moving (a held one rides with the hand or the gripper) |
//! | `world/robot` | the robot's root link in the world: the transform to the frame named after it (with several robots `world/robot0`, `world/robot1`, …, and their frames named `robot0/LINK`, …) |
//! | `world/robot/joints/JOINT` | each URDF joint: the transform from its parent link's frame to its child link's, updated every frame |
//! | `world/robot/links/LINK` | each link as it looks, in the frame named after the link: its visual meshes in their colours (simplified, see `looks`), or its collision shapes where it has no visuals |
//! | `world/robot/collision/LINK` | each link's collision shapes (what the physics uses); hidden in the default layout |
//! | `world/worker` | the worker's body (lower arm, upper arm, chest, head) as the safety layer's capsules |
//! | `world/hand`, `world/hand/trail` | the hand and the path it has taken |
//! | `world/plan` | the latest plan's marks above the objects not yet done: blue the human's, orange a robot's |
//! | `plots/joints/JOINT` | every movable joint's position (rad or m; `plots/joints/robotN/JOINT` with several robots) |
//! | `plots/arm_separation_m` | with several robots: the clearance between the two nearest arms |
//! | `plots/belief/t0`, `plots/belief/t0_interval/{upper,lower}` | the belief, every frame while the human is busy: t̄₀ and t̄₀ ± 3σ₀ of what remains of the human's current action (the lines break between actions) |
//! | `plots/belief/true_t0` | logged after the episode: what really remained at the instants the belief was scored |
//! | `plots/belief/beta/{time_scale,time_shift,amplitude_scale}` | the adapted β (mean of the axes) |
//! | `plots/plan/{t0,sigma0,sigma_h,makespan}` | at each plan: the planner's t̄₀ and σ₀ (its half-width for robust: calibrated, see DESIGN; 0 otherwise) as points, mean σ_h and makespan as steps |
//! | `plots/robot/{estimate_s,executed_s}` | at the end of each robot action (points): the duration the planner was given, the executed one |
//! | `plots/robot/half_width_s` | at each plan that starts a robot action: the half-width of the calibrated interval around its duration (robust planner; 0 for the others) |
//! | `plots/robot/safety_factor` | at each plan that starts a robot action: the safety forecast's factor on its planned motion |
//! | `plots/separation_m` | the body's true distance (every region, and the part the hand carries) to the nearest arm link or the part the arm carries |
//! | `plots/safety/{monitor_separation_m,protective_distance_m,speed_override,robot_speed_mps}` | every frame: the separation the safety monitor measured (the body as the tracker saw it), S_p of the nearest region, the speed override applied, the arm's fastest point speed |
//! | `plots/safety/contact_force_n` | every step of a contact (points): the force from its dynamics (and a `log` line at the onset naming the region) |
//! | `schedule/LANE`, `schedule/assignment` | at each plan: the planned schedule, one lane per agent (x: seconds from now), and the assignment as text |
//! | `log` | recognitions, revisions, plans, conflicts, failures |
//!
//! Every recording carries a blueprint (see `blueprint`): the layout the viewer opens it
//! with. Series are styled as what they are (see `series`).
//!
//! The arm is logged from the model Tandem loads (not with rerun's URDF importer, which would
//! cost the build its importer feature and knows neither the scene's base pose nor the joint
//! states): one named frame per URDF link, joined by the joints' transforms.
//!
//! rerun's math types are not rapier's (different glam versions): poses go through arrays.

mod blueprint;
mod looks;
mod series;

use std::collections::VecDeque;
use std::path::Path;

use rerun::{RecordingStream, RecordingStreamBuilder};

/// The archetypes and datatypes we log, by the names the `rerun` crate gives them.
mod rr {
    pub use re_sdk_types::archetypes::{
        Boxes2D, Boxes3D, Capsules3D, Clear, CoordinateFrame, LineStrips3D, Mesh3D, Points2D,
        Points3D, Scalars, TextDocument, TextLog, Transform3D, ViewCoordinates,
    };
    pub use re_sdk_types::components::Color;
    pub use re_sdk_types::datatypes::{Quaternion, Rgba32};
}
use tandem_cosim::{
    Agent, BeliefSample, EpisodeResult, PlanEvent, Recorder, SafetySample, Setup, STILL_MPS,
};
use tandem_sim::body::{Keypoints, Region};
use tandem_sim::world::World;

#[derive(Debug, thiserror::Error)]
#[error("recording: {0}")]
pub struct RecordError(String);

/// Frames are logged at this rate (the physics runs faster), Hz.
pub const FRAME_RATE_HZ: f64 = 30.0;
/// Points kept in the hand's trail.
const TRAIL: usize = 240;
/// The worker's skin, and the hand a shade darker so that it stands out.
const SKIN: [u8; 3] = [224, 172, 138];
const HAND: [u8; 3] = [196, 128, 92];
/// The objects' colours, in the scene's order (Tableau 10, without the agents' blue and orange).
const PALETTE: [[u8; 3]; 8] = [
    [89, 161, 79],
    [225, 87, 89],
    [176, 122, 161],
    [237, 201, 72],
    [118, 183, 178],
    [255, 157, 167],
    [156, 117, 95],
    [186, 176, 172],
];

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
    /// The safety monitor's latest decision and the body's pose (logged with each frame), and
    /// whether the body touched an arm in the last step.
    safety: Option<SafetySample>,
    touching: bool,
    /// The body's dimensions and its shoulder at rest, from the scene.
    body: tandem_sim::body::BodySpec,
    shoulder: rapier3d::math::Vector,
    /// The latest belief sample's time and action (a new action, or a pause, breaks the line).
    last_belief: Option<(f64, String)>,
    /// The schedule's lanes in the latest plan.
    lanes: Vec<Agent>,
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
            body: Default::default(),
            shoulder: rapier3d::math::Vector::ZERO,
            last_belief: None,
            lanes: Vec::new(),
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
            &rr::Points3D::new([hand])
                .with_radii([world.hand.radius])
                .with_colors([rgb(HAND)]),
        );
        keep(&mut self.error, r);
        // Before the first step the body is where the truth starts it: settled at rest.
        let body = match self.safety {
            Some(s) => s.body,
            None => self.body.pose_settled(self.shoulder, world.hand_position()),
        };
        self.worker_frame(&body, world.hand.radius);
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

    /// The body's regions but the hand (drawn as `world/hand`) as capsules.
    fn worker_frame(&mut self, body: &Keypoints, hand_radius: f32) {
        let capsules: Vec<_> = body
            .capsules(&self.body, hand_radius)
            .into_iter()
            .filter(|(region, _)| *region != Region::Hand)
            .map(|(_, c)| c)
            .collect();
        let z = rapier3d::math::Vector::Z;
        let lengths = capsules.iter().map(|c| (c.b - c.a).length());
        let radii = capsules.iter().map(|c| c.radius);
        let at = capsules.iter().map(|c| c.a.to_array());
        let turned = capsules.iter().map(|c| {
            let axis = (c.b - c.a).normalize_or_zero();
            let q = if axis == rapier3d::math::Vector::ZERO {
                rapier3d::math::Rotation::IDENTITY
            } else {
                rapier3d::math::Rotation::from_rotation_arc(z, axis)
            };
            rr::Quaternion::from_xyzw(q.to_array())
        });
        let r = self.rec.log(
            "world/worker",
            &rr::Capsules3D::from_lengths_and_radii(lengths, radii)
                .with_translations(at)
                .with_quaternions(turned)
                .with_colors([rgb(SKIN)])
                .with_fill_mode(re_sdk_types::components::FillMode::Solid),
        );
        keep(&mut self.error, r);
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
                .with_show_labels(false)
                .with_colors(colors)
                .with_radii([0.012]),
        );
        keep(&mut self.error, r);
    }

    /// Every arm, as in [`RerunRecorder::arm_start`].
    /// Returns the arms' entities.
    fn robots_start(&mut self, setup: &Setup, world: &World) -> Vec<String> {
        self.joints.clear();
        self.joint_plots.clear();
        let mut entities = Vec::new();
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
            entities.push(entity);
        }
        entities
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
        self.arm_meshes(robot, entity, frames);
    }

    /// Each link as it looks, and its collision shapes (hidden by the layout), in the link's
    /// frame; a log line names the links drawn from their collision shapes and why.
    fn arm_meshes(&mut self, robot: &tandem_sim::robot::RobotModel, entity: &str, frames: &str) {
        let looks = looks::robot_looks(robot);
        let mut undrawn = Vec::new();
        let mut plain = Vec::new();
        for (i, link) in looks.links.iter().enumerate() {
            let urdf_name = &robot.urdf.links[i].name;
            let frame = format!("{frames}{urdf_name}");
            if !link.from_visuals && !link.visual.is_empty() {
                plain.push(urdf_name.as_str());
            }
            let link_entity = format!("{entity}/links/{urdf_name}");
            let r = self.rec.log_static(
                link_entity.as_str(),
                &rr::CoordinateFrame::new(frame.as_str()),
            );
            keep(&mut self.error, r);
            for (k, piece) in link.visual.iter().enumerate() {
                self.mesh(&format!("{link_entity}/{k}"), piece, &frame);
            }
            if link.collision.iter().any(Option::is_none) {
                undrawn.push(frame.clone());
            }
            for (k, piece) in link.collision.iter().flatten().enumerate() {
                let at = format!("{entity}/collision/{urdf_name}/{k}");
                self.mesh(&at, piece, &frame);
            }
        }
        let mut notes: Vec<String> = looks
            .unread
            .iter()
            .map(|e| format!("visual mesh not drawn, its link shows its collision shapes: {e}"))
            .collect();
        if !plain.is_empty() {
            notes.push(format!(
                "drawn from their collision shapes (no visual meshes): {}",
                plain.join(", ")
            ));
        }
        if !undrawn.is_empty() {
            notes.push(format!(
                "not drawn (no triangle form): shapes of {}",
                undrawn.join(", ")
            ));
        }
        // (At the start, not static: a static line would be replaced by the next.)
        for note in notes {
            let r = self.rec.log("log", &rr::TextLog::new(note));
            keep(&mut self.error, r);
        }
    }

    /// A mesh, static, in the named frame.
    fn mesh(&mut self, entity: &str, piece: &looks::Piece, frame: &str) {
        let c = piece
            .rgba
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
        let mut mesh = rr::Mesh3D::new(piece.vertices.iter().copied())
            .with_triangle_indices(piece.faces.iter().copied())
            .with_albedo_factor(rr::Rgba32::from_unmultiplied_rgba(c[0], c[1], c[2], c[3]));
        if !piece.normals.is_empty() {
            mesh = mesh.with_vertex_normals(piece.normals.iter().copied());
        }
        let r = self.rec.log_static(
            entity,
            &[
                &mesh as &dyn rerun::AsComponents,
                &rr::CoordinateFrame::new(frame),
            ],
        );
        keep(&mut self.error, r);
    }

    /// The schedule's lane names, left of the lanes, and room below the last lane for its
    /// boxes' labels (a transparent point: the view fits what is drawn, not the labels).
    fn lanes(&mut self, robots: usize) {
        let mut at = vec![[-0.6, 0.0]];
        let mut names = vec![Agent::Human.to_string()];
        let mut colors = vec![agent_color(true)];
        for r in 0..robots {
            at.push([-0.6, 1.0 + r as f32]);
            names.push(Agent::Robot(r).to_string());
            colors.push(agent_color(false));
        }
        at.push([0.0, robots as f32 + 0.9]);
        names.push(String::new());
        colors.push(rr::Color::from_unmultiplied_rgba(0, 0, 0, 0));
        let r = self.rec.log_static(
            "schedule/lanes",
            &rr::Points2D::new(at)
                .with_labels(names)
                .with_colors(colors)
                .with_radii([0.02]),
        );
        keep(&mut self.error, r);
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
        for (k, ((name, _, who), (d, sigma))) in
            event.assignment.iter().zip(&event.planned).enumerate()
        {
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
            // A schedule says when each action starts (its mean durations); an allocation
            // puts them back to back, each at the top of its interval.
            let scheduled = event.start_s.as_ref().and_then(|s| s.get(k).copied());
            let (start, width) = match scheduled {
                Some(start) => (start, *d),
                None => (lane.next_s, d + sigma),
            };
            lane.mins.push([start as f32, y - 0.35]);
            lane.sizes.push([width as f32, 0.7]);
            lane.labels.push(name.clone());
            lane.next_s = start + width;
        }
        // A lane the plan leaves empty is cleared (its old boxes are not the plan any more).
        for stale in self
            .lanes
            .iter()
            .filter(|a| !lanes.iter().any(|l| l.agent == **a))
        {
            let r = self
                .rec
                .log(format!("schedule/{stale}"), &rr::Clear::flat());
            keep(&mut self.error, r);
        }
        self.lanes = lanes.iter().map(|l| l.agent).collect();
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

/// The belief's lines, broken between actions.
const BELIEF_LINES: [&str; 3] = [
    "plots/belief/t0",
    "plots/belief/t0_interval/upper",
    "plots/belief/t0_interval/lower",
];

/// Keeps the first logging error (a recorder cannot fail a step; `finish` reports it).
fn keep<T, E: std::fmt::Display>(error: &mut Option<String>, r: Result<T, E>) {
    if let (Err(e), None) = (r, &error) {
        *error = Some(e.to_string());
    }
}

fn rgb(c: [u8; 3]) -> rr::Color {
    rr::Color::from_rgb(c[0], c[1], c[2])
}

/// The 3D view's camera: behind and above the worker's shoulder, a little to its working
/// side, looking at the middle of what there is to do (the objects and the areas).
fn camera(setup: &Setup) -> blueprint::Camera {
    use rapier3d::math::Vector;
    let spec = &setup.scene.spec;
    let points: Vec<[f64; 2]> = spec
        .objects
        .iter()
        .map(|o| o.start)
        .chain(spec.areas.iter().map(|a| a.center))
        .collect();
    let n = points.len().max(1) as f64;
    let (x, y) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let target = Vector::new(x as f32, y as f32, 0.05);
    let shoulder = spec.body.rest_shoulder(spec.hand.start);
    let mut back = shoulder - target;
    back.z = 0.0;
    let back = back.normalize_or(Vector::NEG_Y);
    let side = Vector::Z.cross(back);
    let eye = target + back * 1.0 - side * 0.95 + Vector::Z * 1.25;
    blueprint::Camera {
        eye: eye.to_array(),
        target: target.to_array(),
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
            .with_colors([rr::Color::from_rgb(190, 170, 140)])
            .with_fill_mode(re_sdk_types::components::FillMode::Solid),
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
                &rr::LineStrips3D::new([outline])
                    .with_labels([a.name.as_str()])
                    .with_show_labels(false)
                    .with_colors([rr::Color::from_rgb(90, 90, 90)]),
            );
            keep(&mut self.error, r);
        }
        self.objects = world.objects.iter().map(|o| o.name.clone()).collect();
        for (i, o) in world.objects.iter().enumerate() {
            let h = o.half_extents.to_array();
            let r = self.rec.log_static(
                format!("world/objects/{}", o.name),
                &rr::Boxes3D::from_half_sizes([h])
                    .with_labels([o.name.as_str()])
                    .with_show_labels(false)
                    .with_colors([rgb(PALETTE[i % PALETTE.len()])])
                    .with_fill_mode(re_sdk_types::components::FillMode::Solid),
            );
            keep(&mut self.error, r);
        }
        self.body = spec.body;
        self.shoulder = spec.body.rest_shoulder(spec.hand.start);
        for s in series::SERIES {
            let r = self.rec.log_static(s.path, s.style().as_ref());
            keep(&mut self.error, r);
        }
        self.lanes(setup.robots.len());
        let arms = self.robots_start(setup, world);
        let layout = blueprint::layout(&arms, camera(setup));
        if let Err(e) = blueprint::send(&self.rec, &layout) {
            keep(&mut self.error, Err::<(), _>(e));
        }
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
        let scalars: [(&str, Option<f64>); 6] = [
            ("plots/plan/t0", event.current.map(|c| c.0)),
            ("plots/plan/sigma0", event.current.map(|c| c.1)),
            ("plots/plan/sigma_h", Some(event.sigma_h_mean_s)),
            ("plots/plan/makespan", Some(event.makespan_s)),
            (
                "plots/robot/half_width_s",
                event.robot_starts.first().map(|s| s.half_width_s),
            ),
            (
                "plots/robot/safety_factor",
                event.robot_starts.first().map(|s| s.safety_factor),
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
        // A new action, or a pause in the samples (the human idle), breaks the lines: what
        // remains of one action is not joined to what remains of the next.
        if let Some((t, action)) = &self.last_belief {
            let period = 1.0 / FRAME_RATE_HZ;
            if *action != s.action || s.t - t > 1.5 * period {
                self.rec
                    .set_duration_secs("sim_time", (t + period).min(s.t - 1e-3));
                for path in BELIEF_LINES {
                    let r = self.rec.log(path, &rr::Clear::flat());
                    keep(&mut self.error, r);
                }
            }
        }
        self.last_belief = Some((s.t, s.action.clone()));
        self.rec.set_duration_secs("sim_time", s.t);
        self.scalar("plots/belief/t0", s.remaining_s);
        self.scalar(
            "plots/belief/t0_interval/upper",
            s.remaining_s + 3.0 * s.sigma_s,
        );
        self.scalar(
            "plots/belief/t0_interval/lower",
            (s.remaining_s - 3.0 * s.sigma_s).max(0.0),
        );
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
