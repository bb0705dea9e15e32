//! Headless rerun recordings of Tandem episodes (`.rrd` files for the rerun viewer).
//!
//! Entities, on the `sim_time` timeline (seconds of simulated time):
//!
//! | entity | what |
//! |---|---|
//! | `world/table`, `world/areas/NAME` | the table and the designated areas (static) |
//! | `world/objects/NAME` | each object's box, moving |
//! | `world/arm/LINK/K` | the arm's collision shapes (convex hulls), moving |
//! | `world/hand`, `world/hand/trail` | the hand proxy and the path it has taken |
//! | `world/plan` | the latest plan's "h" / "r" marks above the objects |
//! | `plots/t0`, `plots/sigma0`, `plots/time_scale` | the belief, 4 Hz: t̄₀ and one σ₀ of what remains of the human's current action, the adapted tempo S_t |
//! | `plots/plan_t0`, `plots/plan_sigma0`, `plots/sigma_h`, `plots/makespan` | at each plan: the planner's t̄₀ and σ₀ (3σ for robust, 0 otherwise), mean σ_h, makespan |
//! | `log` | planning and progress events |
//!
//! rerun's math types are not rapier's (different glam versions): poses go through arrays.

use std::collections::VecDeque;
use std::path::Path;

use rerun::{RecordingStream, RecordingStreamBuilder};

/// The archetypes and datatypes we log, by the names the `rerun` crate gives them.
mod rr {
    pub use re_sdk_types::archetypes::{
        Boxes3D, LineStrips3D, Mesh3D, Points3D, Scalars, TextLog, Transform3D,
    };
    pub use re_sdk_types::components::Color;
    pub use re_sdk_types::datatypes::{Quaternion, Rgba32};
}
use tandem_cosim::{Agent, BeliefSample, PlanEvent, Recorder, Setup};
use tandem_sim::world::World;

#[derive(Debug, thiserror::Error)]
#[error("recording: {0}")]
pub struct RecordError(String);

/// Frames are logged at this rate (the physics runs faster), Hz.
pub const FRAME_RATE_HZ: f64 = 30.0;
/// Points kept in the hand's trail.
const TRAIL: usize = 240;

/// A recorder writing to a rerun stream.
pub struct RerunRecorder {
    rec: RecordingStream,
    objects: Vec<String>,
    /// For each arm collider: its entity path.
    arm: Vec<String>,
    trail: VecDeque<[f32; 3]>,
    /// The latest plan's marks: object index and "h" or "r".
    marks: Vec<(usize, &'static str)>,
    next_frame: f64,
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
            arm: Vec::new(),
            trail: VecDeque::new(),
            marks: Vec::new(),
            next_frame: 0.0,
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

    fn keep<T, E: std::fmt::Display>(&mut self, r: Result<T, E>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e.to_string());
        }
    }

    fn frame(&mut self, world: &World) {
        self.rec.set_duration_secs("sim_time", world.time);
        for (i, name) in self.objects.clone().iter().enumerate() {
            let pose = world.bodies[world.objects[i].body].position();
            let r = self.rec.log(
                format!("world/objects/{name}"),
                &transform(pose.translation.to_array(), pose.rotation.to_array()),
            );
            self.keep(r);
        }
        for (k, path) in self.arm.clone().iter().enumerate() {
            let pose = world.colliders[world.arm.colliders[k]].position();
            let r = self.rec.log(
                path.as_str(),
                &transform(pose.translation.to_array(), pose.rotation.to_array()),
            );
            self.keep(r);
        }
        let hand = world.hand_position().to_array();
        self.trail.push_back(hand);
        if self.trail.len() > TRAIL {
            self.trail.pop_front();
        }
        let r = self.rec.log(
            "world/hand",
            &rr::Points3D::new([hand]).with_radii([world.hand.radius]),
        );
        self.keep(r);
        let trail: Vec<[f32; 3]> = self.trail.iter().copied().collect();
        let r = self
            .rec
            .log("world/hand/trail", &rr::LineStrips3D::new([trail]));
        self.keep(r);
        if !self.marks.is_empty() {
            let at: Vec<[f32; 3]> = self
                .marks
                .iter()
                .map(|(o, _)| {
                    let p = world.object_position(*o);
                    [p.x, p.y, p.z + world.objects[*o].half_extents.z + 0.04]
                })
                .collect();
            let labels: Vec<&str> = self.marks.iter().map(|m| m.1).collect();
            let colors: Vec<rr::Color> = labels
                .iter()
                .map(|l| {
                    if *l == "h" {
                        rr::Color::from_rgb(76, 155, 232)
                    } else {
                        rr::Color::from_rgb(242, 142, 43)
                    }
                })
                .collect();
            let r = self.rec.log(
                "world/plan",
                &rr::Points3D::new(at)
                    .with_labels(labels)
                    .with_colors(colors)
                    .with_radii([0.012]),
            );
            self.keep(r);
        }
    }
}

fn transform(t: [f32; 3], q: [f32; 4]) -> rr::Transform3D {
    rr::Transform3D::from_translation_rotation(t, rr::Quaternion::from_xyzw(q))
}

impl Recorder for RerunRecorder {
    fn start(&mut self, setup: &Setup, world: &World) {
        self.rec.set_duration_secs("sim_time", world.time);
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
        self.keep(r);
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
            self.keep(r);
        }
        self.objects = world.objects.iter().map(|o| o.name.clone()).collect();
        for o in &world.objects {
            let h = o.half_extents.to_array();
            let r = self.rec.log_static(
                format!("world/objects/{}", o.name),
                &rr::Boxes3D::from_half_sizes([h]).with_labels([o.name.as_str()]),
            );
            self.keep(r);
        }
        // The arm's shapes, each in its collider's frame (visual meshes are not shipped: the
        // collision geometry is what is shown).
        let names: Vec<&str> = setup
            .robot
            .urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .collect();
        self.arm.clear();
        for (k, handle) in world.arm.colliders.iter().enumerate() {
            let c = &world.colliders[*handle];
            let link = c
                .parent()
                .and_then(|b| world.arm.links.iter().position(|l| *l == b))
                .map_or("link", |i| names[i]);
            let path = format!("world/arm/{link}/{k}");
            let shape = c.shape();
            let logged = if let Some(hull) = shape.as_convex_polyhedron() {
                let (vertices, indices) = hull.to_trimesh();
                let vertices: Vec<[f32; 3]> = vertices.iter().map(|v| v.to_array()).collect();
                self.rec.log_static(
                    path.as_str(),
                    &rr::Mesh3D::new(vertices)
                        .with_triangle_indices(indices)
                        .with_albedo_factor(rr::Rgba32::from_rgb(160, 170, 185)),
                )
            } else if let Some(cuboid) = shape.as_cuboid() {
                self.rec.log_static(
                    path.as_str(),
                    &rr::Boxes3D::from_half_sizes([cuboid.half_extents.to_array()]),
                )
            } else {
                Ok(())
            };
            self.keep(logged);
            self.arm.push(path);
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

    fn plan(&mut self, event: &PlanEvent) {
        self.rec.set_duration_secs("sim_time", event.t);
        let scalars: [(&str, Option<f64>); 4] = [
            ("plots/plan_t0", event.current.map(|c| c.0)),
            ("plots/plan_sigma0", event.current.map(|c| c.1)),
            ("plots/sigma_h", Some(event.sigma_h_mean_s)),
            ("plots/makespan", Some(event.makespan_s)),
        ];
        for (path, value) in scalars {
            if let Some(v) = value {
                let r = self.rec.log(path, &rr::Scalars::single(v));
                self.keep(r);
            }
        }
        let text = event
            .assignment
            .iter()
            .map(|(a, _, who)| format!("{a}:{}", if *who == Agent::Human { "h" } else { "r" }))
            .collect::<Vec<_>>()
            .join(" ");
        let starts = event
            .robot_starts
            .as_deref()
            .map_or(String::new(), |a| format!("; robot starts {a}"));
        let r = self.rec.log(
            "log",
            &rr::TextLog::new(format!(
                "plan: {text}, makespan {:.2} s{starts}",
                event.makespan_s
            )),
        );
        self.keep(r);
        self.marks = event
            .assignment
            .iter()
            .map(|(_, o, who)| (*o, if *who == Agent::Human { "h" } else { "r" }))
            .collect();
    }

    fn belief(&mut self, s: &BeliefSample) {
        self.rec.set_duration_secs("sim_time", s.t);
        for (path, v) in [
            ("plots/t0", s.remaining_s),
            ("plots/sigma0", s.sigma_s),
            ("plots/time_scale", s.time_scale),
        ] {
            let r = self.rec.log(path, &rr::Scalars::single(v));
            self.keep(r);
        }
    }

    fn log(&mut self, t: f64, text: &str) {
        self.rec.set_duration_secs("sim_time", t);
        let r = self.rec.log("log", &rr::TextLog::new(text));
        self.keep(r);
    }
}
