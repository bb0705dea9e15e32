//! An outside policy in the planner's seat (`tandem_cosim::policy`).

use std::path::Path;

use tandem_cosim::{
    run_recorded, run_with_policy, Agent, BeliefState, Choice, DecisionPoint, EpisodeConfig,
    EpisodeResult, FollowThePlanner, NoRecorder, PlanEvent, Planner, Policy, Recorder, Setup,
};
use tandem_human::worker::WorkerProfile;

fn setup() -> Setup {
    Setup::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"))
        .unwrap()
}

fn cfg(worker: &str, planner: Planner, seed: u64) -> EpisodeConfig {
    EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), planner, seed)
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

/// Keeps the plans the recorders are shown.
#[derive(Default)]
struct Plans(Vec<PlanEvent>);

impl Recorder for Plans {
    fn plan(&mut self, event: &PlanEvent) {
        self.0.push(event.clone());
    }
}

/// The result without its wall-clock figures.
fn simulated(mut r: EpisodeResult) -> EpisodeResult {
    r.planner_time_s = 0.0;
    r.plan_times_s.clear();
    r
}

/// Following the planner's choice is the planner's episode: the same result and the same plans
/// shown, on one arm and on two.
#[test]
fn following_the_planner_is_the_planners_episode() {
    let desk = setup();
    let two = Setup::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_two_arms.toml"),
    )
    .unwrap();
    for (setup, planners) in [(&desk, &Planner::ALL[..]), (&two, &[Planner::Robust][..])] {
        for &planner in planners {
            for (worker, seed) in [("lazy", 1), ("slacking", 3), ("natural", 0)] {
                let c = cfg(worker, planner, seed);
                let (mut alone_plans, mut followed_plans) = (Plans::default(), Plans::default());
                let alone = run_recorded(setup, &c, &mut alone_plans).unwrap();
                let followed =
                    run_with_policy(setup, &c, &mut FollowThePlanner, &mut followed_plans).unwrap();
                assert_eq!(
                    simulated(followed),
                    simulated(alone),
                    "{planner:?} {worker}"
                );
                assert_eq!(followed_plans.0, alone_plans.0, "{planner:?} {worker}");
            }
        }
    }
}

/// A policy that never starts the robot leaves every action to the person, who is shown what
/// the plan had given the robot and does it: the episode completes. It is shown the belief's
/// state: the progress as seen, and the person's action while they work.
#[test]
fn a_robot_that_always_waits_leaves_the_person_every_action() {
    let setup = setup();
    let mut wait = Always(Choice::Wait, Vec::new(), None);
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
    // The planner would have sent the robot at the start; the person was shown that action
    // instead, and did it.
    let first = points[0]
        .planned
        .expect("the planner sends the robot at the start");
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
    let mut plans = Plans::default();
    let r = run_with_policy(
        &setup,
        &cfg("lazy", Planner::Robust, 1),
        &mut other,
        &mut plans,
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
    // What the recorders were shown is what the robot was sent to, and each plan shown gives
    // the robot the action it started.
    let recorded: Vec<&str> = plans
        .0
        .iter()
        .flat_map(|p| p.robot_starts.iter().map(|s| s.action.as_str()))
        .collect();
    let names: Vec<&str> = started
        .iter()
        .map(|a| setup.tree.action(*a).name.as_str())
        .collect();
    assert_eq!(recorded, names);
    for p in plans.0.iter().filter(|p| !p.robot_starts.is_empty()) {
        let start = &p.robot_starts[0].action;
        let given = |(a, _, who): &(String, usize, Agent)| a == start && *who == Agent::Robot(0);
        assert!(p.assignment.iter().any(given), "{p:?}");
    }
}

/// Stop ends the episode where it is, incomplete.
#[test]
fn stop_ends_the_episode_incomplete() {
    let setup = setup();
    let mut stop = Always(Choice::Stop, Vec::new(), None);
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
