//! An outside policy in the planner's seat: at each plan with a robot idle, it is shown what
//! the decision side knows and the actions the robot could start now, and chooses one, or to
//! wait. A learning agent (the Python package's Gymnasium environment) sits here.
//!
//! What it is shown is belief, never truth: the progress the belief has seen, the action it
//! believes the person is doing with its last prediction of what remains, and the robots' jobs
//! as the decision side sent them.

use tandem_task::{ActionId, ActionState};

/// What the decision side knows at a decision point.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefState {
    /// Each action's state as the belief has seen it.
    pub actions: Vec<ActionState>,
    /// Whether each action may start now (its predecessors done, nothing it conflicts with
    /// under way).
    pub enabled: Vec<bool>,
    /// The action the person is believed to be doing, and what remains of it by the belief's
    /// last prediction (four a second), seconds.
    pub human: Option<(ActionId, f64)>,
    /// Per robot: its action under way and what remains of the duration it was given, s.
    pub robots: Vec<Option<(ActionId, f64)>>,
}

/// A decision point: robot `robot` is idle at time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct DecisionPoint {
    pub t: f64,
    pub robot: usize,
    /// The actions it could start now.
    pub options: Vec<ActionId>,
    /// What the planner would have it do (`None`: wait).
    pub planned: Option<ActionId>,
    pub state: BeliefState,
}

/// A policy's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choice {
    /// Start this action (one of the options; any other is taken as waiting).
    Start(ActionId),
    /// Start nothing now: the person is shown the actions the plan had given this robot.
    Wait,
    /// End the episode here (it counts as incomplete).
    Stop,
}

/// Decides, in the planner's place, what the idle robots start.
pub trait Policy {
    fn choose(&mut self, point: &DecisionPoint) -> Choice;

    /// The episode ended at `t` (every action done, the time limit, the simulated person
    /// stuck, or a stop), the decision side knowing `state` then.
    fn ended(&mut self, _t: f64, _state: &BeliefState) {}
}

/// The planner's own choice at every point: an episode with it is the episode without a
/// policy (a test checks).
#[derive(Debug, Clone, Copy, Default)]
pub struct FollowThePlanner;

impl Policy for FollowThePlanner {
    fn choose(&mut self, point: &DecisionPoint) -> Choice {
        point.planned.map_or(Choice::Wait, Choice::Start)
    }
}
