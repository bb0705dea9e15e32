//! An outside policy in the planner's seat (`tandem_cosim::policy`).

use std::path::Path;

use tandem_cosim::{
    run_episode, run_with_policy, Agent, Choice, DecisionPoint, EpisodeConfig, FollowThePlanner,
    NoRecorder, Planner, Policy, Setup,
};
use tandem_human::worker::WorkerProfile;

fn setup() -> Setup {
    Setup::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"))
        .unwrap()
}

fn cfg(worker: &str, planner: Planner, seed: u64) -> EpisodeConfig {
    EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), planner, seed)
}

/// A policy that always answers `choice`, and keeps the points it was shown.
struct Always(Choice, Vec<DecisionPoint>);

impl Policy for Always {
    fn choose(&mut self, point: &DecisionPoint) -> Choice {
        self.1.push(point.clone());
        self.0
    }
}

/// Following the planner's choice is the planner's episode, to the decision and the bit.
#[test]
fn following_the_planner_is_the_planners_episode() {
    let setup = setup();
    for planner in Planner::ALL {
        for (worker, seed) in [("lazy", 1), ("slacking", 3), ("natural", 0)] {
            let c = cfg(worker, planner, seed);
            let alone = run_episode(&setup, &c).unwrap();
            let followed =
                run_with_policy(&setup, &c, &mut FollowThePlanner, &mut NoRecorder).unwrap();
            assert_eq!(
                followed.completion_s, alone.completion_s,
                "{planner:?} {worker}"
            );
            assert_eq!(
                followed.dispatched, alone.dispatched,
                "{planner:?} {worker}"
            );
            assert_eq!(followed.actions, alone.actions, "{planner:?} {worker}");
        }
    }
}

/// A policy that never starts the robot leaves every action to the person, who is shown what
/// the plan had given the robot and does it: the episode completes. It is shown the belief's
/// state: the progress as seen, and the person's action while they work.
#[test]
fn a_robot_that_always_waits_leaves_the_person_every_action() {
    let setup = setup();
    let mut wait = Always(Choice::Wait, Vec::new());
    let r = run_with_policy(
        &setup,
        &cfg("efficient", Planner::Robust, 2),
        &mut wait,
        &mut NoRecorder,
    )
    .unwrap();
    assert!(r.completed, "{r:?}");
    assert!(
        r.actions.iter().all(|a| a.agent == Agent::Human),
        "{:?}",
        r.actions
    );
    assert!(r.dispatched.is_empty());
    let points = &wait.1;
    // The planner would have sent the robot at the start: the label (README).
    assert!(points.iter().any(|p| p.planned.is_some()), "{points:?}");
    assert!(points
        .iter()
        .all(|p| p.options.iter().all(|a| p.state.enabled[a.0])));
    assert!(points.iter().any(|p| p.state.human.is_some()));
    assert!(points.windows(2).all(|w| w[0].t <= w[1].t));
}

/// Starting an action the planner would not have: the robot does what the policy said.
#[test]
fn the_robot_starts_what_the_policy_chooses() {
    let setup = setup();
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
    let r = run_with_policy(
        &setup,
        &cfg("lazy", Planner::Robust, 1),
        &mut other,
        &mut NoRecorder,
    )
    .unwrap();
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
}

/// Stop ends the episode where it is, incomplete.
#[test]
fn stop_ends_the_episode_incomplete() {
    let setup = setup();
    let mut stop = Always(Choice::Stop, Vec::new());
    let r = run_with_policy(
        &setup,
        &cfg("lazy", Planner::Robust, 1),
        &mut stop,
        &mut NoRecorder,
    )
    .unwrap();
    assert!(!r.completed);
    assert_eq!(stop.1.len(), 1);
    assert!(r.completion_s < 1.0, "{}", r.completion_s);
}
