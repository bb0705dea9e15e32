//! How far a task has got: which actions are pending, in progress (and by whom) or done, and
//! the sets the planner works on.

use crate::tree::{ActionId, TaskTree};

/// Who is doing an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Agent {
    Human,
    /// A robot, by index in the scene.
    Robot(usize),
}

impl std::fmt::Display for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Agent::Human => write!(f, "human"),
            Agent::Robot(i) => write!(f, "robot{i}"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionState {
    Pending,
    InProgress(Agent),
    Done(Agent),
}

/// A progress update that the task does not allow.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProgressError {
    #[error("action `{action}` cannot start: {reason}")]
    NotEnabled { action: String, reason: String },
    #[error("action `{action}` cannot be done by {agent}")]
    NotCapable { action: String, agent: Agent },
    #[error("action `{0}` is not in progress")]
    NotInProgress(String),
}

/// The state of every action of one task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Progress {
    states: Vec<ActionState>,
}

impl Progress {
    /// Every action pending.
    pub fn new(tree: &TaskTree) -> Self {
        Progress {
            states: vec![ActionState::Pending; tree.len()],
        }
    }

    pub fn state(&self, action: ActionId) -> ActionState {
        self.states[action.0]
    }

    pub fn is_done(&self, action: ActionId) -> bool {
        matches!(self.states[action.0], ActionState::Done(_))
    }

    pub fn all_done(&self) -> bool {
        self.states
            .iter()
            .all(|s| matches!(s, ActionState::Done(_)))
    }

    /// The actions in progress and who is doing them.
    pub fn in_progress(&self) -> impl Iterator<Item = (ActionId, Agent)> + '_ {
        self.states.iter().enumerate().filter_map(|(i, s)| match s {
            ActionState::InProgress(agent) => Some((ActionId(i), *agent)),
            _ => None,
        })
    }

    /// Why `action` may not start now, or `None` when it is enabled: pending, every
    /// predecessor done and no conflicting action in progress.
    fn blocker(&self, tree: &TaskTree, action: ActionId) -> Option<String> {
        if self.states[action.0] != ActionState::Pending {
            return Some("it is not pending".into());
        }
        if let Some(p) = tree
            .predecessors(action)
            .iter()
            .find(|p| !self.is_done(**p))
        {
            return Some(format!("`{}` must be done first", tree.action(*p).name));
        }
        if let Some((c, _)) = self.in_progress().find(|(c, _)| tree.conflict(action, *c)) {
            return Some(format!(
                "it conflicts with `{}`, in progress",
                tree.action(c).name
            ));
        }
        None
    }

    pub fn is_enabled(&self, tree: &TaskTree, action: ActionId) -> bool {
        self.blocker(tree, action).is_none()
    }

    /// The actions that may start now.
    pub fn enabled(&self, tree: &TaskTree) -> Vec<ActionId> {
        tree.ids().filter(|a| self.is_enabled(tree, *a)).collect()
    }

    /// The planning horizon C: the enabled actions that can run alongside the human's current
    /// action (`None` when the human is idle, then C is the enabled set). The current action
    /// counts as in progress by the human whether or not it has been marked so.
    pub fn horizon(&self, tree: &TaskTree, human_current: Option<ActionId>) -> Vec<ActionId> {
        tree.ids()
            .filter(|&a| Some(a) != human_current && self.is_enabled(tree, a))
            .filter(|&a| human_current.is_none_or(|c| !tree.conflict(a, c)))
            .collect()
    }

    /// `C_h`: the actions of the horizon the human can do.
    pub fn horizon_human(&self, tree: &TaskTree, human_current: Option<ActionId>) -> Vec<ActionId> {
        let mut c = self.horizon(tree, human_current);
        c.retain(|a| tree.action(*a).capability.human);
        c
    }

    /// `C_r`: the actions of the horizon a robot can do.
    pub fn horizon_robot(&self, tree: &TaskTree, human_current: Option<ActionId>) -> Vec<ActionId> {
        let mut c = self.horizon(tree, human_current);
        c.retain(|a| tree.action(*a).capability.robot);
        c
    }

    /// Marks `action` as started by `agent`.
    pub fn start(
        &mut self,
        tree: &TaskTree,
        action: ActionId,
        agent: Agent,
    ) -> Result<(), ProgressError> {
        let a = tree.action(action);
        let capable = match agent {
            Agent::Human => a.capability.human,
            Agent::Robot(_) => a.capability.robot,
        };
        if !capable {
            return Err(ProgressError::NotCapable {
                action: a.name.clone(),
                agent,
            });
        }
        if let Some(reason) = self.blocker(tree, action) {
            return Err(ProgressError::NotEnabled {
                action: a.name.clone(),
                reason,
            });
        }
        self.states[action.0] = ActionState::InProgress(agent);
        Ok(())
    }

    /// Puts an action in progress back to pending: its agent gave up on it (a conflict, a
    /// failed attempt, a recognition that was revised). Someone may start it again.
    pub fn abandon(&mut self, tree: &TaskTree, action: ActionId) -> Result<(), ProgressError> {
        match self.states[action.0] {
            ActionState::InProgress(_) => {
                self.states[action.0] = ActionState::Pending;
                Ok(())
            }
            _ => Err(ProgressError::NotInProgress(
                tree.action(action).name.clone(),
            )),
        }
    }

    /// Marks an action in progress as done.
    pub fn finish(&mut self, tree: &TaskTree, action: ActionId) -> Result<(), ProgressError> {
        match self.states[action.0] {
            ActionState::InProgress(agent) => {
                self.states[action.0] = ActionState::Done(agent);
                Ok(())
            }
            _ => Err(ProgressError::NotInProgress(
                tree.action(action).name.clone(),
            )),
        }
    }
}
