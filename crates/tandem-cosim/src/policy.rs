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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::EpisodeConfig;
    use crate::plan::Planner;
    use crate::result::EpisodeResult;
    use crate::setup::{scene, Setup};
    use crate::testing::episode_and_plans;
    use tandem_human::worker::WorkerProfile;
    use tandem_task::Agent;

    fn cfg(worker: &str, planner: Planner, seed: u64) -> EpisodeConfig {
        EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), planner, seed)
    }

    fn run_with_policy(setup: &Setup, cfg: &EpisodeConfig, p: &mut dyn Policy) -> EpisodeResult {
        episode_and_plans(setup, cfg, Some(p), &mut |_, _| {}).0
    }

    /// A policy that always answers `choice`, and keeps the points it was shown and the state at
    /// the end.
    struct Always(Choice, Vec<DecisionPoint>, Option<(f64, BeliefState)>);

    impl Policy for Always {
        fn choose(&mut self, point: &DecisionPoint) -> Choice {
            self.1.push(point.clone());
            self.0
        }

        fn ended(&mut self, t: f64, state: &BeliefState) {
            self.2 = Some((t, state.clone()));
        }
    }

    /// Following the planner's choice is the planner's episode: the same result and the same plans
    /// shown, on one arm and on two.
    #[test]
    fn following_the_planner_is_the_planners_episode() {
        let (desk, two) = (
            scene("desktop_assembly.toml"),
            scene("desktop_two_arms.toml"),
        );
        for (setup, planners) in [(&desk, &Planner::ALL[..]), (&two, &[Planner::Robust][..])] {
            for &planner in planners {
                for (worker, seed) in [("lazy", 1), ("slacking", 3), ("natural", 0)] {
                    let c = cfg(worker, planner, seed);
                    let alone = episode_and_plans(setup, &c, None, &mut |_, _| {});
                    let followed =
                        episode_and_plans(setup, &c, Some(&mut FollowThePlanner), &mut |_, _| {});
                    assert_eq!(followed, alone, "{planner:?} {worker}");
                }
            }
        }
    }

    /// A policy that never starts the robot leaves every action to the person, who is shown what
    /// the plan had given the robot and does it: the episode completes. It is shown the belief's
    /// state: the progress as seen, and the person's action while they work.
    #[test]
    fn a_robot_that_always_waits_leaves_the_person_every_action() {
        let setup = scene("desktop_assembly.toml");
        let mut wait = Always(Choice::Wait, Vec::new(), None);
        let r = run_with_policy(&setup, &cfg("efficient", Planner::Robust, 2), &mut wait);
        assert!(r.completed, "{r:?}");
        assert!(
            r.actions.iter().all(|a| a.agent == Agent::Human),
            "{:?}",
            r.actions
        );
        assert!(r.dispatched.is_empty());
        let points = &wait.1;
        // The planner would have sent the robot; the person was shown that action instead,
        // and did it.
        let first = points
            .iter()
            .find_map(|p| p.planned)
            .expect("the planner would send the robot");
        let name = &setup.tree.action(first).name;
        assert!(r
            .actions
            .iter()
            .any(|a| &a.name == name && a.agent == Agent::Human));
        assert!(points
            .iter()
            .all(|p| p.options.iter().all(|a| p.state.enabled[a.0])));
        assert!(points.iter().any(|p| p.state.human.is_some()));
        assert!(points.windows(2).all(|w| w[0].t <= w[1].t));
        // At the end the policy is told what the belief knows then: every action seen done.
        let (_, end) = wait.2.expect("told the episode ended");
        assert!(end
            .actions
            .iter()
            .all(|s| matches!(s, tandem_task::ActionState::Done(_))));
    }

    /// Starting an action the planner would not have: the robot does what the policy said.
    #[test]
    fn the_robot_starts_what_the_policy_chooses() {
        let setup = scene("desktop_assembly.toml");
        /// Starts an option other than the planner's whenever there is one.
        struct Other(Vec<(Option<tandem_task::ActionId>, tandem_task::ActionId)>);
        impl Policy for Other {
            fn choose(&mut self, p: &DecisionPoint) -> Choice {
                let other = p.options.iter().find(|a| Some(**a) != p.planned);
                match other.or(p.options.first()) {
                    Some(a) => {
                        self.0.push((p.planned, *a));
                        Choice::Start(*a)
                    }
                    None => Choice::Wait,
                }
            }
        }
        let mut other = Other(Vec::new());
        let c = cfg("lazy", Planner::Robust, 1);
        let (r, plans) = episode_and_plans(&setup, &c, Some(&mut other), &mut |_, _| {});
        assert!(other
            .0
            .iter()
            .any(|(planned, chosen)| *planned != Some(*chosen)));
        let started: Vec<_> = other.0.iter().map(|c| c.1).collect();
        assert_eq!(
            r.dispatched.iter().map(|d| d.action).collect::<Vec<_>>(),
            started
        );
        for d in &r.dispatched {
            let name = &setup.tree.action(d.action).name;
            let done = r.actions.iter().find(|a| &a.name == name).unwrap();
            assert_eq!(done.agent, Agent::Robot(0), "{name}");
        }
        // What the recorders were shown is what the robot was sent to, and each plan shown gives
        // the robot the action it started.
        let recorded: Vec<&str> = plans
            .iter()
            .flat_map(|p| p.robot_starts.iter().map(|s| s.action.as_str()))
            .collect();
        let names: Vec<&str> = started
            .iter()
            .map(|a| setup.tree.action(*a).name.as_str())
            .collect();
        assert_eq!(recorded, names);
        for p in plans.iter().filter(|p| !p.robot_starts.is_empty()) {
            let start = &p.robot_starts[0].action;
            let given =
                |(a, _, who): &(String, usize, Agent)| a == start && *who == Agent::Robot(0);
            assert!(p.assignment.iter().any(given), "{p:?}");
        }
    }

    /// Stop ends the episode where it is, incomplete.
    #[test]
    fn stop_ends_the_episode_incomplete() {
        let setup = scene("desktop_assembly.toml");
        let mut stop = Always(Choice::Stop, Vec::new(), None);
        let r = run_with_policy(&setup, &cfg("lazy", Planner::Robust, 1), &mut stop);
        assert!(!r.completed);
        assert_eq!(stop.1.len(), 1);
        assert!(r.completion_s < 1.0, "{}", r.completion_s);
    }
}
