//! An episode as `tandem run --json` prints it.

use serde::Serialize;
use tandem_cosim::{Agent, Dispatched, EpisodeResult, SafetyReport, Setup};

#[derive(Serialize)]
struct Action<'a> {
    name: &'a str,
    agent: String,
    start_s: f64,
    end_s: f64,
    /// The duration the planner was given (robot actions; null for the human's), and the
    /// half-width of the interval the robust planner guarded against (its top is
    /// `estimated_s`; 0 for the other planners).
    estimated_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    half_width_s: Option<f64>,
    /// The robot's planned motion at full speed and its largest joint tracking error.
    #[serde(skip_serializing_if = "Option::is_none")]
    planned_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tracking_error_rad: Option<f64>,
}

#[derive(Serialize)]
struct Safety {
    mode: &'static str,
    min_separation_m: f64,
    /// Arm-seconds an arm moved with a body region closer than its protective distance.
    below_protective_s: f64,
    /// Protective stops (category 2) by cause.
    stops: Stops,
    ssm_slowdown_s: f64,
    /// Contacts the robot caused, and those the person caused (walking or reaching into the
    /// arm).
    contacts_while_moving: usize,
    contacts_by_person: usize,
    exceedances: usize,
    regions: Vec<RegionOut>,
    /// With several robots: the closest two arms came, and the starts held back because two
    /// arms' paths would meet.
    #[serde(skip_serializing_if = "Option::is_none")]
    min_arm_separation_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    arm_path_waits: Option<usize>,
}

#[derive(Serialize)]
struct Stops {
    category: u8,
    separation: usize,
    contact: usize,
}

#[derive(Serialize)]
struct RegionOut {
    region: &'static str,
    contacts: usize,
    max_force_n: f64,
    limit_n: f64,
    clamped: usize,
    exceedances: usize,
    person_contacts: usize,
    max_person_force_n: f64,
}

impl From<&SafetyReport> for Safety {
    fn from(s: &SafetyReport) -> Safety {
        Safety {
            mode: s.mode,
            min_separation_m: s.min_separation_m,
            below_protective_s: s.below_protective_s,
            stops: Stops {
                category: 2,
                separation: s.separation_stops,
                contact: s.contact_stops,
            },
            ssm_slowdown_s: s.slowdown_s,
            contacts_while_moving: s.contacts_while_moving(),
            contacts_by_person: s.contacts_by_person(),
            exceedances: s.exceedances(),
            regions: s
                .regions
                .iter()
                .map(|r| RegionOut {
                    region: r.region.name(),
                    contacts: r.contacts,
                    max_force_n: r.max_force_n,
                    limit_n: r.limit_n,
                    clamped: r.clamped,
                    exceedances: r.exceedances,
                    person_contacts: r.person_contacts,
                    max_person_force_n: r.max_person_force_n,
                })
                .collect(),
            min_arm_separation_m: s.min_arm_separation_m,
            arm_path_waits: s.min_arm_separation_m.map(|_| s.arm_path_waits),
        }
    }
}

/// A robot sent to an action: a decision of the episode.
#[derive(Serialize)]
pub struct DecisionOut<'a> {
    t: f64,
    robot: String,
    action: &'a str,
    /// What the safety layer was forecast to make of the motion: a factor on it.
    safety_factor: f64,
}

/// The decisions as `run --json` and `replay --json` print them.
pub fn decisions<'a>(setup: &'a Setup, dispatched: &[Dispatched]) -> Vec<DecisionOut<'a>> {
    dispatched
        .iter()
        .map(|d| DecisionOut {
            t: d.t,
            robot: Agent::Robot(d.robot).to_string(),
            action: &setup.tree.action(d.action).name,
            safety_factor: d.safety_factor,
        })
        .collect()
}

#[derive(Serialize)]
struct UnfinishedOut<'a> {
    action: &'a str,
    why: &'static str,
}

/// An episode as `tandem run --json` prints it (and the Python package's `to_dict()` gives).
#[derive(Serialize)]
pub struct EpisodeReport<'a> {
    completed: bool,
    completion_s: f64,
    actions: Vec<Action<'a>>,
    replans: usize,
    failed_actions: usize,
    conflicts: usize,
    revisions: usize,
    min_hand_arm_distance_m: f64,
    recognized: usize,
    recognized_correctly: usize,
    safety: Safety,
    /// Every robot the decision side sent to an action, in order (what `tandem replay`
    /// makes again from the percept log).
    decisions: Vec<DecisionOut<'a>>,
    /// An incomplete episode: each action not done, and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    unfinished: Vec<UnfinishedOut<'a>>,
    /// Wall-clock: only with `--timing` (it differs between runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    planner_time_s: Option<f64>,
}

impl<'a> EpisodeReport<'a> {
    /// The report of `r`, an episode of `setup`; with the planner's wall-clock time when
    /// `timing` (it differs between runs).
    pub fn new(r: &'a EpisodeResult, setup: &'a Setup, timing: bool) -> EpisodeReport<'a> {
        EpisodeReport {
            completed: r.completed,
            completion_s: r.completion_s,
            actions: r
                .actions
                .iter()
                .map(|a| Action {
                    name: &a.name,
                    agent: a.agent.to_string(),
                    start_s: a.start_s,
                    end_s: a.end_s,
                    estimated_s: a.estimated_s,
                    half_width_s: a.half_width_s,
                    planned_s: a.planned_s,
                    tracking_error_rad: a.tracking_error_rad,
                })
                .collect(),
            replans: r.replans,
            failed_actions: r.failures.failed_actions,
            conflicts: r.failures.conflicts,
            revisions: r.failures.revisions,
            min_hand_arm_distance_m: r.safety.min_separation_m,
            recognized: r.recognized,
            recognized_correctly: r.recognized_correctly,
            safety: Safety::from(&r.safety),
            decisions: decisions(setup, &r.dispatched),
            unfinished: r
                .unfinished
                .iter()
                .map(|u| UnfinishedOut {
                    action: &u.action,
                    why: u.why.name(),
                })
                .collect(),
            planner_time_s: timing.then_some(r.planner_time_s),
        }
    }
}
