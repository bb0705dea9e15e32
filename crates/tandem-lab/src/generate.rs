//! A random assembly line on the desk (`tandem scene generate`), written as a self-contained
//! scene folder (scene file, the UR5's description, demonstrations for the human model).
//!
//! The task tree nests sequential, parallel and independent nodes at random over N
//! pick-and-place actions. Parts lie on a grid in the human's half of the table, areas on a grid
//! in the robots'; one to three UR5s stand side by side along the far edge. Every action no
//! robot can plan from its home pose (IK and the time law, as the co-simulation plans) is left
//! to the human. The demonstrations are recorded from the
//! simulated efficient worker, as the desktop scene's were.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use crate::demonstrate::{demonstrations, Recording};
use crate::LabError;

/// Where parts may lie (the human's half) and areas may be (within the UR5's reach): grid
/// columns and rows, metres. Every reach from the hand's rest and every carry is at least 0.2 m,
/// long enough for the nominal fit to find the grasp dwell between them; neighbouring areas are
/// 3–4 cm apart and parts at most 7 cm across, so a part set down in its area does not land on
/// its neighbour's.
const PART_XS: (f64, f64, usize) = (-0.55, 0.55, 11);
const PART_YS: [f64; 2] = [-0.22, -0.12];
const AREA_XS: (f64, f64, usize) = (-0.42, 0.42, 7);
const AREA_YS: [f64; 3] = [0.06, 0.19, 0.32];
const AREA_SIZE_M: f64 = 0.10;
/// How many sets of demonstrations to try before giving up.
const DEMONSTRATION_ATTEMPTS: u64 = 5;

/// The most actions the grids hold.
pub fn max_actions() -> usize {
    (PART_XS.2 * PART_YS.len()).min(AREA_XS.2 * AREA_YS.len())
}

/// What to generate.
pub struct Request<'a> {
    pub actions: usize,
    pub robots: usize,
    pub seed: u64,
    pub out: &'a Path,
}

/// What was generated: the scene file, its actions, and how many of them only the human can
/// do (no robot plans them from its home pose).
pub struct Generated {
    pub scene: PathBuf,
    pub actions: usize,
    pub human_only: usize,
}

/// Writes the line `r` asks for; `recorded` hears of each set of demonstrations as it is
/// written (how many, where; a set in which the fit finds no grasp dwell is recorded again).
pub fn generate(r: Request, recorded: &mut dyn FnMut(usize, &Path)) -> Result<Generated, LabError> {
    if r.actions == 0 || r.actions > max_actions() {
        return Err(LabError::Option(format!(
            "--actions must be between 1 and {} (the desk's grid), got {}",
            max_actions(),
            r.actions
        )));
    }
    if !(1..=MAX_ROBOTS).contains(&r.robots) {
        return Err(LabError::Option(format!(
            "--robots must be between 1 and {MAX_ROBOTS} (UR5s side by side along the desk's far \
             edge), got {}",
            r.robots
        )));
    }
    let at = LabError::file;
    std::fs::create_dir_all(r.out).map_err(|e| at(r.out, e))?;
    copy_robot(&r.out.join("robots"))?;
    let mut rng = ChaCha8Rng::seed_from_u64(r.seed);
    let line = Line::random(r.actions, r.robots, &mut rng);
    let scene = r.out.join("scene.toml");
    // First with every action open to the robot; then those it cannot plan go to the human.
    std::fs::write(&scene, line.toml(r.seed, &[])).map_err(|e| at(&scene, e))?;
    let unreachable = unreachable_actions(&scene, &line)?;
    std::fs::write(&scene, line.toml(r.seed, &unreachable)).map_err(|e| at(&scene, e))?;
    // The demonstrations; a set in which the fit finds no grasp dwell in some trial (a noisy
    // recording can hide one) is recorded again with the next seeds, a bounded number of times.
    let demonstrations_csv = r.out.join("demonstrations.csv");
    let mut loaded = Err(LabError::Scene("no demonstrations recorded".into()));
    for attempt in 0..DEMONSTRATION_ATTEMPTS {
        let recording = Recording {
            trials: 24,
            seed: r.seed.wrapping_add(attempt),
            rate_hz: 120.0,
            noise_m: 0.001,
        };
        let n = demonstrations(&scene, "efficient", recording, &demonstrations_csv)?;
        recorded(n, &demonstrations_csv);
        // The scene must load as a whole (task, physics, robot, human model).
        loaded = tandem_cosim::Setup::load(&scene).map_err(LabError::from);
        if loaded.is_ok() {
            break;
        }
    }
    loaded?;
    Ok(Generated {
        scene,
        actions: r.actions,
        human_only: unreachable.len(),
    })
}

/// The most arms a generated desk holds, and where their bases stand along its far edge (x,
/// metres, by the number of arms; y is the desktop scene's 0.42).
const MAX_ROBOTS: usize = 3;
const ROBOT_XS: [&[&str]; MAX_ROBOTS] = [&["0.0"], &["-0.35", "0.35"], &["-0.5", "0.0", "0.5"]];

/// One generated line: the parts and areas (by action), the task tree, the arms.
struct Line {
    robots: usize,
    parts: Vec<Part>,
    areas: Vec<[f64; 2]>,
    /// The tree's inner nodes: name, kind, children (node or action names).
    nodes: Vec<(String, &'static str, Vec<String>)>,
}

struct Part {
    at: [f64; 2],
    size: [f64; 3],
    mass: f64,
    yaw: f64,
}

impl Line {
    fn random(n: usize, robots: usize, rng: &mut ChaCha8Rng) -> Line {
        let grid = |(lo, hi, k): (f64, f64, usize), ys: &[f64]| -> Vec<[f64; 2]> {
            let step = (hi - lo) / (k - 1) as f64;
            ys.iter()
                .flat_map(|&y| (0..k).map(move |i| [lo + step * i as f64, y]))
                .collect()
        };
        let part_slots = shuffled(grid(PART_XS, &PART_YS), rng);
        let area_slots = shuffled(grid(AREA_XS, &AREA_YS), rng);
        let parts = part_slots[..n]
            .iter()
            .map(|&at| Part {
                at,
                size: [
                    rng.random_range(0.04..0.07),
                    rng.random_range(0.03..0.07),
                    rng.random_range(0.01..0.03),
                ],
                mass: rng.random_range(0.02..0.10),
                yaw: rng.random_range(-0.3..0.3),
            })
            .collect();
        let mut nodes = Vec::new();
        let names: Vec<String> = (0..n).map(|i| format!("a{i:02}")).collect();
        let root = tree(&names, &mut nodes, rng);
        // The root must be a node; a single action gets one of its own.
        if nodes.is_empty() {
            nodes.push(("line".into(), "sequential", vec![root]));
        }
        Line {
            robots,
            parts,
            areas: area_slots[..n].to_vec(),
            nodes,
        }
    }

    /// The scene file; the actions in `human_only` are not offered to the robot.
    fn toml(&self, seed: u64, human_only: &[usize]) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# A generated assembly line: `tandem scene generate --actions {} --robots {} --seed {seed}`.\n\
             # {} pick-and-place actions; SI units, Z up, the table top at z = 0, the human on the -y\n\
             # side, the {} on the +y side.\n",
            self.parts.len(),
            self.robots,
            self.parts.len(),
            if self.robots == 1 { "robot" } else { "robots" }
        );
        for (i, p) in self.parts.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[objects]]\nname = \"part{i:02}\"\nsize = [{:.3}, {:.3}, {:.3}]\nmass = {:.3}\n\
                 start = [{:.3}, {:.3}]\nyaw = {:.3}\n",
                p.size[0], p.size[1], p.size[2], p.mass, p.at[0], p.at[1], p.yaw
            );
        }
        let root = &self.nodes[self.nodes.len() - 1].0;
        let _ = writeln!(s, "[task]\nroot = \"{root}\"\n");
        for (name, kind, children) in &self.nodes {
            let list: Vec<String> = children.iter().map(|c| format!("\"{c}\"")).collect();
            let _ = writeln!(
                s,
                "[[task.nodes]]\nname = \"{name}\"\nkind = \"{kind}\"\nchildren = [{}]\n",
                list.join(", ")
            );
        }
        for i in 0..self.parts.len() {
            let agents = if human_only.contains(&i) {
                "[\"human\"]"
            } else {
                "[\"human\", \"robot\"]"
            };
            let _ = writeln!(
                s,
                "[[task.actions]]\nname = \"a{i:02}\"\nobject = \"part{i:02}\"\n\
                 area = \"area{i:02}\"\nagents = {agents}\n"
            );
        }
        s.push_str(DESK);
        s.push_str(&robots_toml(self.robots));
        s.push_str(HAND_AND_SAFETY);
        for (i, a) in self.areas.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[areas]]\nname = \"area{i:02}\"\ncenter = [{:.3}, {:.3}]\nsize = [{AREA_SIZE_M}, {AREA_SIZE_M}]\n",
                a[0], a[1]
            );
        }
        s.push_str("[human]\ndemonstrations = \"demonstrations.csv\"\n");
        s
    }
}

/// The parts of the scene every generated line shares: physics, table; the hand, safety (a
/// shared desk, as the desktop scene's: power and force limiting).
const DESK: &str = r#"[physics]
rate_hz = 240

[table]
size = [1.4, 1.0, 0.05]

"#;

const HAND_AND_SAFETY: &str = r#"[hand]
radius = 0.04
start = [-0.10, -0.42, 0.10]

[safety]
mode = "pfl"

"#;

/// The UR5s: one under `[robot]`, several under `[[robots]]`, bases along the far edge.
fn robots_toml(robots: usize) -> String {
    let table = if robots == 1 { "[robot]" } else { "[[robots]]" };
    ROBOT_XS[robots - 1]
        .iter()
        .map(|x| {
            format!(
                "{table}\nurdf = \"robots/ur5/ur_description/urdf/ur5_robot.urdf\"\n\
                 base = [{x}, 0.42, 0.0]\nbase_yaw = -1.5708\nend_effector = \"tool0\"\n\
                 tool_offset = [0.0, 0.0, 0.04]\nhome = [0.0, -1.2, 1.6, -1.97, -1.5708, 0.0]\n\
                 speed_scale = 1.0\nmax_acceleration = 6.0\n\n"
            )
        })
        .collect()
}

/// A subtree over `names`: one action, or a node of a random kind over two or three parts.
fn tree(
    names: &[String],
    nodes: &mut Vec<(String, &'static str, Vec<String>)>,
    rng: &mut ChaCha8Rng,
) -> String {
    if names.len() == 1 {
        return names[0].clone();
    }
    let parts = rng.random_range(2..=3usize.min(names.len()));
    // Cut points, sorted and distinct, so that every part holds at least one action.
    let mut cuts: Vec<usize> = shuffled((1..names.len()).collect(), rng)[..parts - 1].to_vec();
    cuts.sort_unstable();
    let mut children = Vec::with_capacity(parts);
    let mut from = 0;
    for to in cuts.into_iter().chain([names.len()]) {
        children.push(tree(&names[from..to], nodes, rng));
        from = to;
    }
    let kind = ["sequential", "parallel", "independent"][rng.random_range(0..3)];
    let name = format!("n{:02}", nodes.len());
    nodes.push((name.clone(), kind, children));
    name
}

fn shuffled<T>(mut v: Vec<T>, rng: &mut ChaCha8Rng) -> Vec<T> {
    for i in (1..v.len()).rev() {
        v.swap(i, rng.random_range(0..=i));
    }
    v
}

/// The actions no robot can plan from its home pose (by index).
fn unreachable_actions(scene: &Path, line: &Line) -> Result<Vec<usize>, LabError> {
    let physical =
        tandem_sim::scene::Scene::load(scene).map_err(|e| LabError::Scene(e.to_string()))?;
    let world =
        tandem_sim::world::World::new(&physical).map_err(|e| LabError::Scene(e.to_string()))?;
    let seen = tandem_sim::pick::true_positions(&world);
    let plans = |arm: usize, i: usize, a: &tandem_sim::scene::AreaSpec| {
        tandem_sim::pick::PickPlace::plan(&world, arm, i, a, &seen).is_ok()
    };
    Ok((0..line.parts.len())
        .filter(|&i| {
            let area = physical.area(&format!("area{i:02}"));
            area.is_none_or(|a| !(0..line.robots).any(|arm| plans(arm, i, a)))
        })
        .collect())
}

/// The UR5's description (and the robots' sources and licences), built into the binary so that
/// a generated scene needs nothing outside its folder.
const UR5_FILES: [(&str, &[u8]); 10] = [
    ("README.md", include_bytes!("../../../robots/README.md")),
    (
        "ur5/ur_description/package.xml",
        include_bytes!("../../../robots/ur5/ur_description/package.xml"),
    ),
    (
        "ur5/ur_description/urdf/ur5_robot.urdf",
        include_bytes!("../../../robots/ur5/ur_description/urdf/ur5_robot.urdf"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/base.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/base.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/forearm.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/forearm.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/shoulder.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/shoulder.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/upper_arm.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/upper_arm.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/wrist_1.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/wrist_1.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/wrist_2.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/wrist_2.stl"),
    ),
    (
        "ur5/ur_description/meshes/ur5/collision/wrist_3.stl",
        include_bytes!("../../../robots/ur5/ur_description/meshes/ur5/collision/wrist_3.stl"),
    ),
];

/// Writes the UR5's description into `to`.
fn copy_robot(to: &Path) -> Result<(), LabError> {
    for (name, bytes) in UR5_FILES {
        let path = to.join(name);
        let err = |e: std::io::Error| LabError::file(&path, e);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        std::fs::write(&path, bytes).map_err(err)?;
    }
    Ok(())
}
