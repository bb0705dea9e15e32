//! What every episode of a scene shares: the task, the physical scene, the robot, the nominal
//! human model (fitted to the scene's demonstrations), the safety settings and what they need
//! of the arm.

use std::path::Path;
use std::sync::Arc;

use tandem_human::nominal::NominalModel;
use tandem_sim::resolve::SearchPath;
use tandem_sim::robot::RobotModel;
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::stopping::{stopping_tests, StoppingModel, StoppingTest};
use tandem_sim::world::World;
use tandem_task::{ActionId, TaskTree};

use crate::forecast::Forecast;
use crate::monitor::SafetyMonitor;
use crate::safety::{SafetyMode, SafetySpec};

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

/// What safety needs of one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmFigures {
    /// The mass of its moving links, kg.
    pub moving_mass_kg: f64,
    /// Its stopping tests in the physics (ISO 10218-1 Annex B style), and the model of its
    /// stopping time and distance that bounds them.
    pub stopping_tests: Vec<StoppingTest>,
    pub stopping: StoppingModel,
}

/// A robot's planned motion for an action from its home pose, seconds, or why it cannot plan it.
pub type HomePlan = Result<f64, tandem_sim::pick::Outcome>;

/// What an episode needs that does not change between episodes.
#[derive(Clone)]
pub struct Setup {
    pub tree: TaskTree,
    pub scene: Scene,
    /// The robots' descriptions, in scene order.
    pub robots: Vec<RobotModel>,
    pub layout: Layout,
    /// The planner's nominal human model, fitted to the scene's demonstrations.
    pub nominal: NominalModel,
    /// The scene's `[safety]` settings.
    pub safety: SafetySpec,
    /// What safety needs of each arm, in scene order.
    pub arms: Vec<ArmFigures>,
    /// What the safety layer will cost each robot action beside the person, under
    /// `safety.mode`: made from the fields above, so after changing one of them (the mode
    /// through [`Setup::set_safety_mode`], which does it), call [`Setup::refresh_forecast`].
    pub forecast: Arc<Forecast>,
}

impl Setup {
    /// Every object's centre where the scene puts it at the start (resting on the table), by
    /// object index: what the camera is expected to see before its first frame.
    pub fn objects_at_start(&self) -> Vec<[f64; 3]> {
        self.scene
            .spec
            .objects
            .iter()
            .map(|o| [o.start[0], o.start[1], o.size[2] / 2.0])
            .collect()
    }

    /// Reads the scene file at `path`: its task, its physical scene, its robot, its human.
    pub fn load(path: &Path) -> Result<Setup, CosimError> {
        let at = |e: &dyn std::fmt::Display| CosimError::Scene(format!("{}: {e}", path.display()));
        let text = std::fs::read_to_string(path).map_err(|e| at(&e))?;
        let tree = TaskTree::from_toml(&text).map_err(|e| at(&e))?;
        let scene = Scene::load(path).map_err(|e| CosimError::Scene(e.to_string()))?;
        let search = SearchPath::from_env();
        let robots = scene
            .urdfs
            .iter()
            .map(|u| RobotModel::load(u, &search))
            .collect::<Result<Vec<_>, _>>()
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
        let safety = SafetySpec::from_scene(&text).map_err(|e| at(&e))?;
        let world =
            World::with_robots(&scene, &robots).map_err(|e| CosimError::Scene(e.to_string()))?;
        // The stopping tests carry the heaviest part a robot may pick.
        let payload = tree
            .actions()
            .iter()
            .filter(|a| a.capability.robot)
            .filter_map(|a| scene.object_index(&a.object))
            .max_by(|a, b| {
                scene.spec.objects[*a]
                    .mass
                    .total_cmp(&scene.spec.objects[*b].mass)
            });
        let arms = world
            .arms
            .iter()
            .enumerate()
            .map(|(i, arm)| {
                let tests = stopping_tests(&world, i, payload);
                ArmFigures {
                    moving_mass_kg: arm.moving_mass(&world.bodies, &world.multibody_joints) as f64,
                    stopping: StoppingModel::bounding(arm.braking_time() as f64, &tests),
                    stopping_tests: tests,
                }
            })
            .collect();
        let mut setup = Setup {
            tree,
            scene,
            robots,
            layout,
            nominal,
            safety,
            arms,
            forecast: Arc::new(Forecast::none()),
        };
        setup.forecast = Arc::new(Forecast::new(&setup)?);
        Ok(setup)
    }

    /// The same scene with a planner blind to what the safety layer will cost (every
    /// forecast factor 1, as before the forecasts): for ablations, and for tests of what
    /// happens once a robot is sent where the forecast would not send it.
    pub fn without_forecast(mut self) -> Setup {
        self.forecast = Arc::new(Forecast::none());
        self
    }

    /// Robot `r`'s safety monitor, stepped every `dt` seconds: the scene's settings, body and
    /// hand, the arm's stopping model and moving mass.
    pub(crate) fn monitor(&self, r: usize, dt: f64) -> SafetyMonitor {
        let arm = &self.arms[r];
        SafetyMonitor::new(
            self.safety.clone(),
            self.scene.spec.body,
            self.scene.spec.hand.radius,
            arm.stopping.clone(),
            arm.moving_mass_kg,
            dt,
        )
    }

    /// Runs the scene under another safety mode, its forecasts made again.
    pub fn set_safety_mode(&mut self, mode: SafetyMode) -> Result<(), CosimError> {
        if mode != self.safety.mode {
            self.safety.mode = mode;
            self.refresh_forecast()?;
        }
        Ok(())
    }

    /// Makes the safety forecasts again from the scene as it now is (after a change to the
    /// robots' speed, say).
    pub fn refresh_forecast(&mut self) -> Result<(), CosimError> {
        self.forecast = Arc::new(Forecast::new(self)?);
        Ok(())
    }

    /// The world at the start of every episode.
    pub fn world(&self) -> Result<World, CosimError> {
        World::with_robots(&self.scene, &self.robots).map_err(|e| CosimError::Scene(e.to_string()))
    }

    /// Robot `arm`'s planned motion for each action a robot can do, from its home pose with
    /// every object where the scene puts it (IK and the time law; nothing is stepped), or why
    /// it cannot plan it from there (a waypoint out of reach, or not found within reach).
    pub fn planned_from_home(&self, arm: usize) -> Result<Vec<(ActionId, HomePlan)>, CosimError> {
        let world = self.world()?;
        let seen = tandem_sim::pick::true_positions(&world);
        let l = &self.layout;
        Ok(self
            .tree
            .ids()
            .filter(|a| self.tree.action(*a).capability.robot)
            .map(|a| {
                let plan = tandem_sim::pick::PickPlace::plan(
                    &world,
                    arm,
                    l.object[a.0],
                    &l.area[a.0],
                    &seen,
                );
                (a, plan.map(|p| p.planned_s() as f64).map_err(|r| r.outcome))
            })
            .collect())
    }
}

/// A scene of the repository's `scenes/` folder, for the tests.
#[cfg(test)]
pub(crate) fn scene(file: &str) -> Setup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(file);
    match Setup::load(&path) {
        Ok(setup) => setup,
        Err(e) => panic!("{e}"),
    }
}
