//! What every episode of a scene shares: the task, the physical scene, the robot, the nominal
//! human model (fitted to the scene's demonstrations), and the robot's durations from the
//! scene's start.

use std::collections::HashMap;
use std::path::Path;

use tandem_human::nominal::NominalModel;
use tandem_sim::pick::estimate;
use tandem_sim::resolve::SearchPath;
use tandem_sim::robot::RobotModel;
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::world::World;
use tandem_task::{ActionId, TaskTree};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CosimError {
    #[error("{0}")]
    Scene(String),
}

/// Where each action's object and area are in the physical scene.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Per action (by `ActionId`): its object's index in the scene, and its area.
    pub object: Vec<usize>,
    pub area: Vec<AreaSpec>,
}

impl Layout {
    pub fn area_center(&self, a: ActionId) -> [f64; 2] {
        self.area[a.0].center
    }

    pub fn area_half(&self, a: ActionId) -> [f64; 2] {
        self.area[a.0].size.map(|s| s / 2.0)
    }
}

/// What an episode needs that does not change between episodes.
#[derive(Clone)]
pub struct Setup {
    pub tree: TaskTree,
    pub scene: Scene,
    pub robot: RobotModel,
    pub layout: Layout,
    /// The planner's nominal human model, fitted to the scene's demonstrations.
    pub nominal: NominalModel,
    /// The robot's dry-run duration of each action it can do from the scene's start (arm at
    /// home, every object where it starts): the same in every episode, so measured once.
    /// `None`: the robot cannot do it from there.
    pub home_estimates: HashMap<ActionId, Option<f64>>,
}

impl Setup {
    /// Reads the scene file at `path`: its task, its physical scene, its robot, its human.
    pub fn load(path: &Path) -> Result<Setup, CosimError> {
        let at = |e: &dyn std::fmt::Display| CosimError::Scene(format!("{}: {e}", path.display()));
        let text = std::fs::read_to_string(path).map_err(|e| at(&e))?;
        let tree = TaskTree::from_toml(&text).map_err(|e| at(&e))?;
        let scene = Scene::load(path).map_err(|e| CosimError::Scene(e.to_string()))?;
        let robot = RobotModel::load(&scene.urdf, &SearchPath::from_env())
            .map_err(|e| CosimError::Scene(e.to_string()))?;
        let nominal =
            NominalModel::from_scene(path, &text).map_err(|e| CosimError::Scene(e.to_string()))?;
        let mut layout = Layout {
            object: Vec::new(),
            area: Vec::new(),
        };
        for a in tree.actions() {
            match (scene.object_index(&a.object), scene.area(&a.area)) {
                (Some(o), Some(area)) => {
                    layout.object.push(o);
                    layout.area.push(area.clone());
                }
                _ => {
                    return Err(at(&format!(
                        "action `{}` needs object `{}` and area `{}` in the physical scene",
                        a.name, a.object, a.area
                    )))
                }
            }
        }
        let world =
            World::with_robot(&scene, &robot).map_err(|e| CosimError::Scene(e.to_string()))?;
        let home_estimates = tree
            .ids()
            .filter(|a| tree.action(*a).capability.robot)
            .map(|a| {
                let report = estimate(&world, layout.object[a.0], &layout.area[a.0]);
                (a, report.placed().then_some(report.duration_s))
            })
            .collect();
        Ok(Setup {
            tree,
            scene,
            robot,
            layout,
            nominal,
            home_estimates,
        })
    }
}
