//! The physical part of a scene file: table, objects, areas, robot, hand. SI units: metres,
//! kilograms, seconds, radians. World frame: Z up, the table top at z = 0.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A problem with the physical scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    #[error("{0}")]
    Syntax(String),
    #[error("{0}")]
    Invalid(String),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Fixed physics rate, steps per second.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
}

fn default_rate() -> f64 {
    240.0
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        PhysicsSpec {
            rate_hz: default_rate(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Extent along x and y, and thickness; the top is at z = 0, centred on the origin.
    pub size: [f64; 3],
}

#[derive(Debug, Clone, Deserialize)]
pub struct ObjectSpec {
    pub name: String,
    /// Box extents x, y, z.
    pub size: [f64; 3],
    pub mass: f64,
    /// Where it starts on the table (x, y); it rests on the top.
    pub start: [f64; 2],
    #[serde(default)]
    pub yaw: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaSpec {
    pub name: String,
    pub center: [f64; 2],
    pub size: [f64; 2],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The URDF, relative to the scene file.
    pub urdf: PathBuf,
    /// Position of the URDF root link, and its rotation about Z.
    pub base: [f64; 3],
    #[serde(default)]
    pub base_yaw: f64,
    /// The link the tool is mounted on, and the tool centre point in that link's frame.
    pub end_effector: String,
    #[serde(default)]
    pub tool_offset: [f64; 3],
    /// Joint angles at the start, one per movable joint in file order (default: zeros).
    #[serde(default)]
    pub home: Vec<f64>,
    /// Multiplies every joint's velocity and acceleration limit.
    #[serde(default = "one")]
    pub speed_scale: f64,
    /// Joint acceleration limit (URDF has none), rad/s² or m/s².
    #[serde(default = "default_acceleration")]
    pub max_acceleration: f64,
    /// The suction gripper's holding force, newtons (default: a Ø10 mm cup at −60 kPa,
    /// 60 kPa × π × (5 mm)² = 4.7 N).
    #[serde(default = "default_grasp_force")]
    pub grasp_force_n: f64,
    /// Friction coefficient between the cup and a part: what holds it sideways.
    #[serde(default = "default_grasp_friction")]
    pub grasp_friction: f64,
}

fn default_grasp_force() -> f64 {
    60e3 * std::f64::consts::PI * 0.005 * 0.005
}

fn default_grasp_friction() -> f64 {
    0.5
}

fn one() -> f64 {
    1.0
}

fn default_acceleration() -> f64 {
    6.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// The hand proxy is a ball of this radius.
    pub radius: f64,
    /// Its start; it moves at this height above the table.
    pub start: [f64; 3],
}

/// The physical scene, as written (one `[robot]` or several `[[robots]]`, read as a list).
#[derive(Debug, Clone)]
pub struct SceneSpec {
    pub physics: PhysicsSpec,
    pub table: TableSpec,
    pub objects: Vec<ObjectSpec>,
    pub areas: Vec<AreaSpec>,
    /// The arms, in scene order: `Agent::Robot(i)` is `robots[i]`.
    pub robots: Vec<RobotSpec>,
    pub hand: HandSpec,
    /// The worker's body (`[human]`: shoulder and segment lengths; defaults for a seated
    /// adult).
    pub body: crate::body::BodySpec,
    /// Where each action puts its object: `[task]` actions name an object and an area.
    pub task: Option<TaskAreas>,
}

/// The file's own shape: a single arm under `[robot]`, several under `[[robots]]`.
#[derive(Debug, Clone, Deserialize)]
struct SceneFile {
    #[serde(default)]
    physics: PhysicsSpec,
    table: TableSpec,
    objects: Vec<ObjectSpec>,
    areas: Vec<AreaSpec>,
    #[serde(default)]
    robot: Option<RobotSpec>,
    #[serde(default)]
    robots: Vec<RobotSpec>,
    hand: HandSpec,
    #[serde(default)]
    human: Option<crate::body::BodySpec>,
    #[serde(default)]
    task: Option<TaskAreas>,
}

impl SceneFile {
    fn into_spec(self) -> Result<SceneSpec, SceneError> {
        let robots = match (self.robot, self.robots.is_empty()) {
            (Some(one), true) => vec![one],
            (None, false) => self.robots,
            (Some(_), false) => {
                return Err(SceneError::Invalid(
                    "give either one [robot] or several [[robots]], not both".into(),
                ))
            }
            (None, true) => {
                return Err(SceneError::Invalid(
                    "the scene has no robot: add a [robot] table (or [[robots]] entries)".into(),
                ))
            }
        };
        let table_half_m = [self.table.size[0] / 2.0, self.table.size[1] / 2.0];
        Ok(SceneSpec {
            physics: self.physics,
            table: self.table,
            objects: self.objects,
            areas: self.areas,
            robots,
            hand: self.hand,
            body: crate::body::BodySpec {
                table_half_m,
                ..self.human.unwrap_or_default()
            },
            task: self.task,
        })
    }
}

/// The part of `[task]` the physics needs: which object goes to which area.
#[derive(Debug, Clone, Deserialize)]
pub struct TaskAreas {
    #[serde(default)]
    pub actions: Vec<ActionArea>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ActionArea {
    pub name: String,
    pub object: String,
    pub area: String,
}

/// A validated physical scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub spec: SceneSpec,
    /// Each robot's URDF path, resolved against the scene file's folder.
    pub urdfs: Vec<PathBuf>,
}

fn bad<T>(m: String) -> Result<T, SceneError> {
    Err(SceneError::Invalid(m))
}

fn positive(what: String, v: f64) -> Result<(), SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(format!("{what} must be > 0, got {v}"))
    }
}

fn finite(what: &str, values: &[f64]) -> Result<(), SceneError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        bad(format!("{what} must be finite numbers, got {values:?}"))
    }
}

/// One robot's numbers, named `name` in messages (`robot`, or `robots[i]`).
fn check_robot(name: &str, r: &RobotSpec) -> Result<(), SceneError> {
    finite(&format!("{name}.base"), &r.base)?;
    finite(&format!("{name}.base_yaw"), &[r.base_yaw])?;
    finite(&format!("{name}.tool_offset"), &r.tool_offset)?;
    finite(&format!("{name}.home"), &r.home)?;
    positive(format!("{name}.speed_scale"), r.speed_scale)?;
    positive(format!("{name}.max_acceleration"), r.max_acceleration)?;
    positive(format!("{name}.grasp_force_n"), r.grasp_force_n)?;
    positive(format!("{name}.grasp_friction"), r.grasp_friction)
}

impl Scene {
    /// Reads the physical part of the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::Syntax(format!("{}: {e}", path.display())))?;
        Scene::from_toml(&text, path.parent().unwrap_or(Path::new("."))).map_err(|e| match e {
            SceneError::Syntax(m) => SceneError::Syntax(format!("{}: {m}", path.display())),
            SceneError::Invalid(m) => SceneError::Invalid(format!("{}: {m}", path.display())),
        })
    }

    /// A bare scene with one arm at the origin and nothing else to do: for measuring the arm
    /// itself (`tandem robot --ik`, the IK tests and benchmark). `home` as in a scene file
    /// (empty: every joint at 0, or its nearest limit).
    pub fn arm_alone(
        urdf: &Path,
        end_effector: &str,
        tool_offset: [f64; 3],
        home: &[f64],
    ) -> Result<Scene, SceneError> {
        let home: Vec<String> = home.iter().map(|q| format!("{q:?}")).collect();
        let text = format!(
            "objects = []\nareas = []\n[table]\nsize = [2.0, 2.0, 0.05]\n\
             [hand]\nradius = 0.04\nstart = [0.0, -0.9, 0.1]\n\
             [robot]\nurdf = {:?}\nbase = [0.0, 0.0, 0.0]\nend_effector = {end_effector:?}\n\
             tool_offset = [{:?}, {:?}, {:?}]\nhome = [{}]\n",
            urdf.display().to_string(),
            tool_offset[0],
            tool_offset[1],
            tool_offset[2],
            home.join(", ")
        );
        Scene::from_toml(&text, urdf.parent().unwrap_or(Path::new(".")))
    }

    /// Reads a scene from text; relative paths count from `dir`.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {column}: ")
            });
            SceneError::Syntax(format!("{}{}", at.unwrap_or_default(), e.message()))
        })?;
        let spec = file.into_spec()?;
        positive("physics.rate_hz".into(), spec.physics.rate_hz)?;
        for (i, s) in spec.table.size.iter().enumerate() {
            positive(format!("table.size[{i}]"), *s)?;
        }
        let half = [spec.table.size[0] / 2.0, spec.table.size[1] / 2.0];
        let on_table = |p: [f64; 2]| p[0].abs() <= half[0] && p[1].abs() <= half[1];
        for o in &spec.objects {
            for (i, s) in o.size.iter().enumerate() {
                positive(format!("object `{}`: size[{i}]", o.name), *s)?;
            }
            positive(format!("object `{}`: mass", o.name), o.mass)?;
            if !on_table(o.start) {
                return bad(format!(
                    "object `{}`: start {:?} is off the table",
                    o.name, o.start
                ));
            }
        }
        for a in &spec.areas {
            if !on_table(a.center) {
                return bad(format!(
                    "area `{}`: center {:?} is off the table",
                    a.name, a.center
                ));
            }
            positive(format!("area `{}`: size[0]", a.name), a.size[0])?;
            positive(format!("area `{}`: size[1]", a.name), a.size[1])?;
        }
        if let Some(task) = &spec.task {
            for a in &task.actions {
                if !spec.areas.iter().any(|x| x.name == a.area) {
                    return bad(format!(
                        "action `{}` names area `{}`, which is not declared under [[areas]]",
                        a.name, a.area
                    ));
                }
            }
        }
        for (i, r) in spec.robots.iter().enumerate() {
            let name = if spec.robots.len() == 1 {
                "robot".to_string()
            } else {
                format!("robots[{i}]")
            };
            check_robot(&name, r)?;
        }
        finite("hand.start", &spec.hand.start)?;
        for o in &spec.objects {
            finite(&format!("object `{}`: yaw", o.name), &[o.yaw])?;
        }
        positive("hand.radius".into(), spec.hand.radius)?;
        spec.body.check().map_err(SceneError::Invalid)?;
        let urdfs = spec.robots.iter().map(|r| dir.join(&r.urdf)).collect();
        Ok(Scene { spec, urdfs })
    }

    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.spec.objects.iter().position(|o| o.name == name)
    }

    pub fn area(&self, name: &str) -> Option<&AreaSpec> {
        self.spec.areas.iter().find(|a| a.name == name)
    }

    /// The area an object goes to, from the task's actions.
    pub fn area_of(&self, object: &str) -> Option<&AreaSpec> {
        let action = self
            .spec
            .task
            .as_ref()?
            .actions
            .iter()
            .find(|a| a.object == object)?;
        self.area(&action.area)
    }
}
