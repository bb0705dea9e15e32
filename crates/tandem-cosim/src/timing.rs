//! The robot's timing model: how long each action would take it from its present state.
//!
//! Each duration is the robot's own dry run of the motion (a copy of the physics world: its
//! arm as it stands, the objects where the camera last saw them), kept until the arm next
//! moves; from the scene's start the setup's measurements serve. The hand plays no part.

use std::collections::HashMap;

use tandem_task::ActionId;

#[derive(Debug, Clone)]
pub struct RobotTiming {
    cache: HashMap<ActionId, Option<f64>>,
}

impl RobotTiming {
    /// Starts from the durations measured at the scene's start.
    pub fn new(home: &HashMap<ActionId, Option<f64>>) -> RobotTiming {
        RobotTiming {
            cache: home.clone(),
        }
    }

    /// The arm moved (an action ended): every duration must be measured again.
    pub fn arm_moved(&mut self) {
        self.cache.clear();
    }

    /// The duration of `a`, measured by `dry_run` if not known yet; `None` if it cannot.
    pub fn duration(&mut self, a: ActionId, dry_run: impl FnOnce() -> Option<f64>) -> Option<f64> {
        *self.cache.entry(a).or_insert_with(dry_run)
    }
}
