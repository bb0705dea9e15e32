//! Planning: from the belief and the robot's timing to an allocation of the horizon, and the
//! robot's next action (the paper's dispatch rule).
//!
//! The three allocating planners differ only in the human durations they give the allocation:
//! - **baseline**: the nominal model (β = nominal), trusted (σ = 0) — eq. 2 of the paper;
//! - **adaptive**: the adapted β's durations, trusted (σ = 0) — eq. 2 on the adapted model;
//! - **robust**: the adapted β's durations with an interval calibrated from the belief's own
//!   past errors ([`crate::calibrate`]; the paper's 3σ until the first action is seen end) —
//!   eq. 7.
//!
//! A fourth, **human**, is the reference a line engineer asks for first: every action the
//! person can do goes to the person (the robot only does what only it can), so that a
//! comparison says whether the robot is worth having at all.
//!
//! Adaptive and robust schedule every action still to do (the task's order and conflicts
//! included, [`tandem_plan::schedule`]); the baseline allocates the horizon, as in the paper.
//! Comparing adaptive with baseline shows what adapting the means and looking past the
//! horizon buy together; robust with adaptive, what σ buys on top. All three take the robot's
//! durations from its timing model (planned motion × learned correction × the safety
//! forecast); robust takes them at the top of their interval: the forecast's lengthening when
//! the person works at either end of their own intervals, calibrated on the robot's record
//! ([`crate::timing`]).

use tandem_human::model::{Beta, DEFAULT_TOLERANCE_M};
use tandem_human::uncertainty::DurationEstimate;
use tandem_plan::{
    robot_next_action, schedule, solve, Agent as PlanAgent, Job, Mode, PlanAction, Problem,
    ScheduleProblem, UncertainDuration, DEFAULT_EPSILON,
};
use tandem_task::{ActionId, ActionState, Agent, Progress, TaskTree};

use crate::belief::{Belief, RELEASE_PRIOR_S};
use crate::calibrate::PlannedAction;
use crate::forecast::{ArmStart, Stretch};
use crate::setup::Setup;
use crate::timing::{RobotDuration, RobotEstimate};

/// Which planner assigns the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Planner {
    /// Eq. 2 with the nominal human durations, trusted as constants.
    Baseline,
    /// Eq. 2 with the adapted human durations, trusted as constants.
    Adaptive,
    /// Eq. 7 with the adapted durations and the estimated uncertainty.
    Robust,
    /// No allocation: every action the person can do is the person's.
    Human,
}

impl Planner {
    pub const ALL: [Planner; 4] = [
        Planner::Robust,
        Planner::Baseline,
        Planner::Adaptive,
        Planner::Human,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Planner::Baseline => "baseline",
            Planner::Adaptive => "adaptive",
            Planner::Robust => "robust",
            Planner::Human => "human",
        }
    }

    /// Whether the planner schedules every action still to do (the task's order and conflicts
    /// included), not only the horizon: adaptive and robust do; the baseline is the paper's
    /// eq. 2, and the human alone needs no schedule.
    pub fn looks_past_the_horizon(self) -> bool {
        matches!(self, Planner::Adaptive | Planner::Robust)
    }

    pub fn named(name: &str) -> Option<Planner> {
        Planner::ALL.into_iter().find(|p| p.name() == name)
    }
}

impl std::fmt::Display for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The plan as shown to the worker (and to recorders).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanView {
    /// Who the plan gives each action, in the order the plan would have them done.
    pub assignment: Vec<(ActionId, Agent)>,
}

impl PlanView {
    pub fn gives(&self, a: ActionId, who: Agent) -> bool {
        self.assignment.contains(&(a, who))
    }

    pub fn gives_robot(&self, a: ActionId) -> bool {
        self.assignment
            .iter()
            .any(|(b, who)| *b == a && matches!(who, Agent::Robot(_)))
    }
}

/// A plan the planner made, as a recorder sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanEvent {
    pub t: f64,
    /// Each planned action, its object's index in the scene, and who the plan gives it to.
    pub assignment: Vec<(String, usize, Agent)>,
    /// Each planned action's duration for that agent and its σ (the planner's), seconds.
    pub planned: Vec<(f64, f64)>,
    /// Each action's planned start, seconds from `t`, when the plan is a schedule of every
    /// action still to do (`None`: an allocation of the horizon, each agent's actions back to
    /// back after what it is doing).
    pub start_s: Option<Vec<f64>>,
    pub makespan_s: f64,
    /// t̄_0 and the planner's σ_0 (the calibrated half-width for the robust planner, 0 otherwise) of the human's
    /// current action.
    pub current: Option<(f64, f64)>,
    /// The mean σ_h over the horizon's human actions.
    pub sigma_h_mean_s: f64,
    /// The actions the idle robots start (a robot that starts nothing is not listed).
    pub robot_starts: Vec<RobotStart>,
}

/// A robot the plan starts on an action.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotStart {
    pub robot: usize,
    pub action: String,
    /// The half-width of the calibrated interval around its mean duration (0 but for the
    /// robust planner), seconds.
    pub half_width_s: f64,
    /// What the safety layer was forecast to make of its motion (a factor on it).
    pub safety_factor: f64,
}

impl RobotStart {
    /// A robot's next action as a recorder is shown it.
    pub fn of(tree: &TaskTree, n: &RobotNext) -> RobotStart {
        RobotStart {
            robot: n.robot,
            action: tree.action(n.action).name.clone(),
            half_width_s: n.duration.map_or(0.0, |d| d.half_width_s),
            safety_factor: n.safety_factor,
        }
    }
}

/// What a plan decided.
pub struct Decision {
    pub view: PlanView,
    pub event: PlanEvent,
    /// Each idle robot the plan gives an action now (by the dispatch rule).
    pub robot_next: Vec<RobotNext>,
    /// Every action each idle robot could start now, as the plan gives it (what an outside
    /// [`crate::Policy`] chooses from).
    pub options: Vec<RobotNext>,
    /// The person's duration of each action ahead the plan offered them: scored by the
    /// calibration when the belief sees it done, and against the truth after the episode.
    pub ahead: Vec<PlannedAction>,
}

/// An idle robot's next action, as the plan gave it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotNext {
    pub robot: usize,
    pub action: ActionId,
    /// The duration the plan gave it (mean, spread and half-width), s.
    pub duration: Option<RobotDuration>,
    /// The safety layer's forecast factor on its motion ([`crate::forecast`]).
    pub safety_factor: f64,
}

/// A robot's action under way, as the plan sees it: a load it cannot shed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Busy {
    pub action: ActionId,
    /// What remains of the duration it was given, seconds (0 once overdue).
    pub remaining_s: f64,
}

/// Plans the horizon now, for robots that are idle or `busy` (by robot). `None` when no
/// idle robot has anything it could do.
pub fn plan(
    planner: Planner,
    setup: &Setup,
    belief: &mut Belief,
    robot_estimate: &mut dyn FnMut(usize, ActionId) -> Option<RobotEstimate>,
    busy: &[Option<Busy>],
    t: f64,
) -> Option<Decision> {
    let tree = &setup.tree;
    let robots = busy.len();
    let current = belief.human_current(t);
    let horizon = belief.progress.horizon(tree, current.map(|c| c.0));
    let cannot = belief.robot_cannot.clone();
    let blocked = belief.robot_blocked.clone();
    let robot_can = |r: usize, a: &ActionId| {
        let capability = tree.action(*a).capability;
        let allowed = planner != Planner::Human || !capability.human;
        allowed && capability.robot && !cannot[r][a.0] && blocked[r][a.0].is_none()
    };
    let idle_can = |a: &ActionId| (0..robots).any(|r| busy[r].is_none() && robot_can(r, a));
    // The human alone still shows the person a plan (theirs is every action), so that it
    // differs from the others only in what it gives the robot.
    if planner != Planner::Human && !horizon.iter().any(idle_can) {
        return None;
    }
    let tempo = person_tempo(planner, belief);
    // What is planned: the horizon, or every action still to do.
    let farsighted = planner.looks_past_the_horizon();
    let planned_ids: Vec<ActionId> = if farsighted {
        let current_id = current.map(|c| c.0);
        tree.ids()
            .filter(|a| belief.progress.state(*a) == ActionState::Pending && Some(*a) != current_id)
            .collect()
    } else {
        horizon.clone()
    };
    let from = belief.human_next_start();
    let models: Vec<_> = planned_ids
        .iter()
        .map(|a| belief.model_from(from, *a))
        .collect();
    // The sampled estimate only where it is used: σ for robust, the adapted means for both.
    let (current_u, future): (Option<Guarded>, Vec<Guarded>) = match planner {
        Planner::Robust | Planner::Adaptive => {
            let est = belief.estimate(t, &models);
            // Robust: the calibrated intervals (of what remains of the current action, and of
            // whole actions ahead, each on its own record); adaptive trusts the means.
            let c = &belief.calibration;
            let now = belief.situation();
            let robust = planner == Planner::Robust;
            let guarded = |mean_s: f64, (below_s, above_s)| Guarded {
                mean_s,
                widths: if robust {
                    Widths { below_s, above_s }
                } else {
                    Widths::NONE
                },
            };
            let (m, s) = (est.remaining_s, est.remaining_sigma_s);
            let current_widths = (c.bottom_width(now, s), c.half_width(now, s));
            (
                current.map(|_| guarded(m, current_widths)),
                est.future
                    .iter()
                    .map(|&(m, s)| guarded(m, c.ahead_widths(now, s)))
                    .collect(),
            )
        }
        Planner::Baseline | Planner::Human => {
            // The nominal person: β nominal, and the release at its prior.
            let nominal = [Beta::NOMINAL; 2];
            let r = DEFAULT_TOLERANCE_M;
            let remaining = current.and_then(|(_, phase, clock)| {
                let m = belief.current_model()?;
                Some(m.remaining(&nominal, r, phase, clock.max(0.0)))
            });
            let strokes = DurationEstimate {
                remaining_s: remaining.unwrap_or(0.0),
                remaining_sigma_s: 0.0,
                future: models
                    .iter()
                    .map(|m| (m.duration(&nominal, r), 0.0))
                    .collect(),
            };
            let est = belief.with_release(t, strokes, RELEASE_PRIOR_S);
            (
                remaining.map(|_| Guarded::sure(est.remaining_s)),
                est.future.iter().map(|(m, _)| Guarded::sure(*m)).collect(),
            )
        }
    };

    let mut offer = Offer::default();
    let human_s: Vec<Option<f64>> = planned_ids
        .iter()
        .zip(&future)
        .map(|(a, d)| tree.action(*a).capability.human.then_some(d.mean_s))
        .collect();
    let human_widths: Vec<Widths> = future.iter().map(|d| d.widths).collect();
    // Where each arm will start: where its action under way ends, or where it stands.
    let robot_at = belief.robot_at.clone();
    let start = |r: usize| busy[r].map_or(robot_at[r], |b| ArmStart::After(b.action));
    let person = Person {
        current: current
            .zip(current_u)
            .map(|(c, u)| (c.0, u.mean_s, u.widths)),
        planned: &planned_ids,
        human_s: &human_s,
        widths_s: &human_widths,
        tempo,
    };
    for (k, a) in planned_ids.iter().enumerate() {
        let beside = person.timeline_beside(k, Pace::AsExpected);
        let spec = tree.action(*a);
        let mut robot_s = Vec::with_capacity(robots);
        let mut given = Vec::with_capacity(robots);
        let mut factor = Vec::with_capacity(robots);
        for r in 0..robots {
            let e = if robot_can(r, a) {
                robot_estimate(r, *a)
            } else {
                None
            };
            if robot_can(r, a) && e.is_none() {
                belief.robot_cannot_do(r, *a);
            }
            // What the safety layer will make of it beside the person now; an arm it would
            // hold until it gives up is not given the action (in this plan only) — unless
            // nobody else can do it, and then it is offered at its motion as planned.
            let f = match setup.forecast.factor(r, start(r), *a, &beside) {
                None if !spec.capability.human => Some(1.0),
                f => f,
            };
            factor.push(f.unwrap_or(1.0));
            let d = e.zip(f).and_then(|(e, f)| {
                robot_given(planner, setup, &person, (k, *a), (r, start(r)), e, f)
            });
            given.push(d);
            robot_s.push(d.map(|d| d.guarded_s()));
        }
        let human = spec.capability.human.then(|| future[k].uncertain());
        if human.is_none() && robot_s.iter().all(Option::is_none) {
            continue;
        }
        offer.ids.push(*a);
        offer.robot_given.push(given);
        offer.factors.push(factor);
        offer.actions.push(PlanAction {
            name: spec.name.clone(),
            human,
            robot_s,
        });
    }
    let mode = if planner == Planner::Robust {
        Mode::Robust
    } else {
        Mode::Baseline
    };
    // The robust planner's budget: how many tops the person was seen to use at once.
    let set = Uncertainty {
        mode,
        budget: belief
            .calibration
            .budget(belief.situation())
            .filter(|_| mode == Mode::Robust),
    };
    let current_u = current_u.map(|u| u.uncertain());
    let idle: Vec<bool> = busy.iter().map(Option::is_none).collect();
    let chosen = if farsighted {
        let current_id = current.map(|c| c.0);
        schedule_all(
            tree,
            &belief.progress,
            set,
            &offer,
            current_id.zip(current_u),
            busy,
            &horizon,
        )?
    } else {
        allocate_horizon(tree, set, &offer, current_u, busy)?
    };
    let robot_next: Vec<RobotNext> = chosen
        .robot_next
        .iter()
        .enumerate()
        .filter(|(r, _)| idle[*r])
        .filter_map(|(r, i)| {
            let i = (*i)?;
            Some(RobotNext {
                robot: r,
                action: offer.ids[i],
                duration: offer.robot_given[i][r],
                safety_factor: offer.factors[i][r],
            })
        })
        .collect();
    let options: Vec<RobotNext> = (0..robots)
        .filter(|r| idle[*r])
        .flat_map(|r| {
            let offer = &offer;
            (0..offer.ids.len())
                .filter(|i| horizon.contains(&offer.ids[*i]))
                .filter_map(move |i| {
                    Some(RobotNext {
                        robot: r,
                        action: offer.ids[i],
                        duration: Some(offer.robot_given[i][r]?),
                        safety_factor: offer.factors[i][r],
                    })
                })
        })
        .collect();
    let view = PlanView {
        assignment: chosen
            .shown
            .iter()
            .map(|&(i, who)| (offer.ids[i], task_agent(who)))
            .collect(),
    };
    // Each planned action's duration (and σ) for the agent it is given to.
    let planned: Vec<(f64, f64)> = chosen
        .shown
        .iter()
        .map(|&(i, who)| {
            let a = &offer.actions[i];
            match who {
                PlanAgent::Human => a.human.map_or((0.0, 0.0), |h| (h.mean_s, h.sigma_s)),
                PlanAgent::Robot(r) => (
                    a.robot_s.get(r).copied().flatten().unwrap_or(0.0),
                    offer.robot_given[i]
                        .get(r)
                        .copied()
                        .flatten()
                        .map_or(0.0, |d| d.half_width_s),
                ),
            }
        })
        .collect();
    let sigmas: Vec<f64> = offer
        .actions
        .iter()
        .filter_map(|a| a.human.map(|h| h.sigma_s))
        .collect();
    let event = PlanEvent {
        t,
        assignment: view
            .assignment
            .iter()
            .map(|(a, who)| (tree.action(*a).name.clone(), setup.layout.object[a.0], *who))
            .collect(),
        planned,
        start_s: chosen.start_s,
        makespan_s: chosen.makespan_s,
        current: current_u.map(|c| (c.mean_s, c.sigma_s)),
        sigma_h_mean_s: if sigmas.is_empty() {
            0.0
        } else {
            sigmas.iter().sum::<f64>() / sigmas.len() as f64
        },
        robot_starts: robot_next.iter().map(|n| RobotStart::of(tree, n)).collect(),
    };
    let ahead = planned_ids
        .iter()
        .zip(&future)
        .filter(|(a, _)| tree.action(**a).capability.human)
        .map(|(a, d)| PlannedAction {
            action: *a,
            mean_s: d.mean_s,
            above_s: d.widths.above_s,
        })
        .collect();
    Some(Decision {
        view,
        event,
        robot_next,
        options,
        ahead,
    })
}

/// The actions a plan offers its agents: each with the human's duration and σ and every
/// robot's (as given: mean, spread and half-width; and the safety forecast's factor).
#[derive(Default)]
struct Offer {
    ids: Vec<ActionId>,
    actions: Vec<PlanAction>,
    robot_given: Vec<Vec<Option<RobotDuration>>>,
    factors: Vec<Vec<f64>>,
}

/// What a solve chose, by index into the offer.
struct Chosen {
    /// The offered actions and who gets each, in the order shown to the person.
    shown: Vec<(usize, PlanAgent)>,
    /// Each shown action's planned start (schedules only), seconds from now.
    start_s: Option<Vec<f64>>,
    /// For each robot, the offered action it starts now, if any (busy robots included).
    robot_next: Vec<Option<usize>>,
    makespan_s: f64,
}

/// The paper's allocation of the horizon (eq. 2 or 7), and its dispatch rule.
fn allocate_horizon(
    tree: &TaskTree,
    set: Uncertainty,
    offer: &Offer,
    current: Option<UncertainDuration>,
    busy: &[Option<Busy>],
) -> Option<Chosen> {
    let robots = busy.len();
    let mut actions = offer.actions.clone();
    // Each busy robot's action under way: its remaining time, which only that robot can do.
    for (r, b) in busy.iter().enumerate() {
        let Some(b) = b else { continue };
        let mut robot_s = vec![None; robots];
        robot_s[r] = Some(b.remaining_s);
        actions.push(PlanAction {
            name: format!("{} (under way)", tree.action(b.action).name),
            human: None,
            robot_s,
        });
    }
    let problem = Problem::new(set.mode, DEFAULT_EPSILON, current, actions)
        .and_then(|p| p.with_budget(set.budget))
        .ok()?;
    let allocation = solve(&problem);
    let offered = offer.actions.len();
    Some(Chosen {
        shown: allocation
            .assignment
            .iter()
            .take(offered)
            .copied()
            .enumerate()
            .collect(),
        start_s: None,
        robot_next: (0..robots)
            .map(|r| robot_next_action(&problem, &allocation, r).filter(|i| *i < offered))
            .collect(),
        makespan_s: allocation.makespan_s,
    })
}

/// The uncertainty a plan guards against: none (baseline mode), or the budget set of the
/// person's intervals, its budget γ calibrated (`None`: ε's).
#[derive(Debug, Clone, Copy)]
struct Uncertainty {
    mode: Mode,
    budget: Option<f64>,
}

/// Every action still to do, scheduled with the task's order and conflicts (see
/// [`tandem_plan::schedule`]): what the person and each busy robot are doing comes first on
/// them. An idle robot starts its first job when that job may start now.
fn schedule_all(
    tree: &TaskTree,
    progress: &Progress,
    set: Uncertainty,
    offer: &Offer,
    current: Option<(ActionId, UncertainDuration)>,
    busy: &[Option<Busy>],
    horizon: &[ActionId],
) -> Option<Chosen> {
    let robots = busy.len();
    let under_way_ids = current
        .map(|c| c.0)
        .into_iter()
        .chain(busy.iter().flatten().map(|b| b.action));
    let planned: Vec<ActionId> = offer.ids.iter().copied().chain(under_way_ids).collect();
    // An action that must follow one this plan cannot place (nobody can do it now, or it is
    // in progress without being the person's current action or an arm's) waits beyond this
    // plan, and so does everything after it.
    let kept: Vec<usize> = (0..offer.ids.len())
        .filter(|&i| {
            tree.predecessors(offer.ids[i])
                .iter()
                .all(|p| progress.is_done(*p) || planned.contains(p))
        })
        .collect();
    let mut ids: Vec<ActionId> = kept.iter().map(|&i| offer.ids[i]).collect();
    let mut jobs: Vec<Job> = kept
        .iter()
        .map(|&i| Job {
            action: offer.actions[i].clone(),
            after: Vec::new(),
            under_way: None,
        })
        .collect();
    let under_way = |a: ActionId, human, robot_s, agent| Job {
        action: PlanAction {
            name: format!("{} (under way)", tree.action(a).name),
            human,
            robot_s,
        },
        after: Vec::new(),
        under_way: Some(agent),
    };
    if let Some((a, d)) = current {
        jobs.push(under_way(a, Some(d), vec![None; robots], PlanAgent::Human));
        ids.push(a);
    }
    for (r, b) in busy.iter().enumerate() {
        let Some(b) = b else { continue };
        let mut robot_s = vec![None; robots];
        robot_s[r] = Some(b.remaining_s);
        jobs.push(under_way(b.action, None, robot_s, PlanAgent::Robot(r)));
        ids.push(b.action);
    }
    let offered = kept.len();
    for (job, a) in jobs.iter_mut().zip(&ids).take(offered) {
        job.after = tree
            .predecessors(*a)
            .iter()
            .filter_map(|p| ids.iter().position(|b| b == p))
            .collect();
    }
    let mut conflicts = Vec::new();
    for i in 0..ids.len() {
        for j in i + 1..ids.len() {
            if tree.conflict(ids[i], ids[j]) {
                conflicts.push((i, j));
            }
        }
    }
    let problem = ScheduleProblem::new(set.mode, DEFAULT_EPSILON, jobs, &conflicts)
        .and_then(|p| p.with_budget(set.budget))
        .ok()?;
    let s = schedule(&problem);
    let mut shown: Vec<usize> = (0..offered).collect();
    let position = |i: usize| s.order.iter().position(|&k| k == i).unwrap_or(usize::MAX);
    shown.sort_by(|&i, &j| {
        s.start_s[i]
            .total_cmp(&s.start_s[j])
            .then(position(i).cmp(&position(j)))
    });
    let robot_next = (0..robots)
        .map(|r| {
            let first = s
                .order
                .iter()
                .copied()
                .find(|&i| s.assignment[i] == PlanAgent::Robot(r))?;
            let now = first < offered && horizon.contains(&ids[first]) && s.start_s[first] <= 1e-9;
            now.then(|| kept[first])
        })
        .collect();
    Some(Chosen {
        start_s: Some(shown.iter().map(|&i| s.start_s[i]).collect()),
        shown: shown.iter().map(|&i| (kept[i], s.assignment[i])).collect(),
        robot_next,
        makespan_s: s.makespan_s,
    })
}

/// The person's tempo (β's time scale) as the planner sees it: the adapted β's for the
/// adaptive and robust planners, nominal for the baseline.
fn person_tempo(planner: Planner, belief: &Belief) -> f64 {
    match planner {
        Planner::Robust | Planner::Adaptive => {
            let beta = belief.beta();
            beta.iter().map(|b| b.time_scale).sum::<f64>() / beta.len().max(1) as f64
        }
        Planner::Baseline | Planner::Human => 1.0,
    }
}

/// Robot `r`'s duration for planned action `k` (`a`) as the plan gives it, from its timing
/// model's estimate `e` and the safety forecast's factor `f` beside the person: the mean, and
/// for the robust planner the interval — how much the forecast lengthens it beside the person
/// working at either end of their intervals (the spread), plus the robot's calibrated margin
/// (both on its top, which is all the planner's worst case uses). `None`
/// (robust only) where at one of those ends the arm would be held until it gives up: the worst
/// case the planner guards against includes that end, so the action is not offered to this
/// robot in this plan, unless nobody else can do it.
fn robot_given(
    planner: Planner,
    setup: &Setup,
    person: &Person,
    (k, a): (usize, ActionId),
    (r, start): (usize, ArmStart),
    e: RobotEstimate,
    f: f64,
) -> Option<RobotDuration> {
    let mean_s = e.motion_s * f;
    if planner != Planner::Robust {
        return Some(RobotDuration {
            mean_s,
            sigma_s: 0.0,
            half_width_s: 0.0,
        });
    }
    let only_a_robot = !setup.tree.action(a).capability.human;
    let mut spread: f64 = 0.0;
    for pace in [Pace::Faster, Pace::Slower] {
        match setup
            .forecast
            .factor(r, start, a, &person.timeline_beside(k, pace))
        {
            Some(g) => spread = spread.max(g - f),
            None if only_a_robot => {}
            None => return None,
        }
    }
    Some(RobotDuration::interval(
        mean_s,
        e.motion_s * spread,
        e.margin_s,
    ))
}

/// How far below and above its mean a duration's interval reaches, seconds (0 for the
/// planners that trust the mean).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Widths {
    below_s: f64,
    above_s: f64,
}

impl Widths {
    const NONE: Widths = Widths {
        below_s: 0.0,
        above_s: 0.0,
    };
}

/// A person's duration as a plan gives it: the mean and its interval's widths.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Guarded {
    mean_s: f64,
    widths: Widths,
}

impl Guarded {
    /// The nominal person's duration: no spread, no interval.
    fn sure(mean_s: f64) -> Guarded {
        Guarded {
            mean_s,
            widths: Widths::NONE,
        }
    }

    /// As the allocation takes it: the mean and the top's width (its worst case never reads
    /// the bottom).
    fn uncertain(&self) -> UncertainDuration {
        UncertainDuration {
            mean_s: self.mean_s,
            sigma_s: self.widths.above_s,
        }
    }
}

/// The person as a plan sees them beside the robots: the current action (its id, t̄_0 and
/// how far below and above it its interval reaches), every other planned action with the
/// human's duration and the same two widths, and the tempo.
struct Person<'p> {
    current: Option<(ActionId, f64, Widths)>,
    planned: &'p [ActionId],
    human_s: &'p [Option<f64>],
    widths_s: &'p [Widths],
    tempo: f64,
}

/// Where in their intervals the person works.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pace {
    AsExpected,
    /// Every action at the bottom of its interval (calibrated like its top, on how much
    /// shorter than predicted the actions took).
    Faster,
    /// Every action at the top.
    Slower,
}

impl Person<'_> {
    /// The timeline beside planned action `k` at `pace`: the rest of the current action, then
    /// every other planned action the person can do, in order (see [`crate::forecast`]). Away
    /// from the expected pace each stretch lasts its duration less its bottom width (faster)
    /// or plus its top width (slower), and the tempo scales with it.
    fn timeline_beside(&self, k: usize, pace: Pace) -> Vec<Stretch> {
        let sign = match pace {
            Pace::AsExpected => 0.0,
            Pace::Faster => -1.0,
            Pace::Slower => 1.0,
        };
        let stretch = |action: ActionId, seconds: f64, w: Widths| {
            let half_s = if sign < 0.0 { w.below_s } else { w.above_s };
            let paced = (seconds + sign * half_s).max(0.0);
            let scale = if seconds > 0.0 { paced / seconds } else { 1.0 };
            Stretch {
                action: Some(action),
                tempo: self.tempo * scale,
                seconds: paced,
            }
        };
        let others = (0..self.planned.len())
            .filter(|i| *i != k)
            .filter_map(|i| self.human_s[i].map(|d| stretch(self.planned[i], d, self.widths_s[i])));
        self.current
            .map(|(a, remaining_s, widths_s)| stretch(a, remaining_s, widths_s))
            .into_iter()
            .chain(others)
            .collect()
    }
}

fn task_agent(a: PlanAgent) -> Agent {
    match a {
        PlanAgent::Human => Agent::Human,
        PlanAgent::Robot(i) => Agent::Robot(i),
    }
}

#[cfg(test)]
mod tests {
    //! With several robots: what a busy arm still has to do, and what an arm may not start,
    //! reach the plan.

    use super::*;

    /// Two arms, their durations as given (no forecast of the safety layer on top).
    fn two_arms() -> Setup {
        crate::setup::scene("desktop_two_arms.toml").without_forecast()
    }

    /// Every robot takes 3 s for every action it can do.
    fn three_seconds(_: usize, _: ActionId) -> Option<RobotEstimate> {
        Some(RobotEstimate {
            motion_s: 3.0,
            margin_s: 0.0,
        })
    }

    /// A plan at t = 0 with every robot taking 3 s.
    fn plan_at_start(
        planner: Planner,
        setup: &Setup,
        belief: &mut Belief,
        busy: &[Option<Busy>],
    ) -> Decision {
        plan(planner, setup, belief, &mut three_seconds, busy, 0.0).unwrap()
    }

    fn robot_share(d: &Decision, r: usize) -> usize {
        d.view
            .assignment
            .iter()
            .filter(|(_, who)| *who == Agent::Robot(r))
            .count()
    }

    /// For the horizon's allocation (baseline) and the schedule (adaptive) alike.
    #[test]
    fn a_busy_arm_is_planned_with_what_it_still_has_to_do() {
        for planner in [Planner::Baseline, Planner::Adaptive] {
            a_busy_arm_is_planned_under(planner);
        }
    }

    fn a_busy_arm_is_planned_under(planner: Planner) {
        let setup = two_arms();
        let hood = setup.tree.find("hood").unwrap();
        let plan_with = |remaining_s: f64| {
            let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
            let busy = [
                Some(Busy {
                    action: hood,
                    remaining_s,
                }),
                None,
            ];
            plan_at_start(planner, &setup, &mut belief, &busy)
        };
        // Almost done: it gets horizon actions for afterwards, though it starts none now.
        let soon = plan_with(0.1);
        assert!(robot_share(&soon, 0) > 0, "{planner}: {:?}", soon.view);
        assert!(soon.robot_next.iter().all(|n| n.robot == 1));
        // Busy for a minute: the plan gives it nothing and the makespan counts its load.
        let long = plan_with(60.0);
        assert_eq!(robot_share(&long, 0), 0, "{planner}: {:?}", long.view);
        assert!(long.event.makespan_s >= 60.0);
        assert!(long.robot_next.iter().any(|n| n.robot == 1));
    }

    /// What a plan makes of robot 0's `action` from home beside the person doing the other
    /// three of fan, memory, tape and label (1.7 s each, every one `widths_s` below and above): the
    /// forecast's factor at the expected pace and at either end, and the duration
    /// `robot_given` gives for estimate `e` (`None` where the arm would give up at the
    /// expected pace).
    struct BesideWork {
        f: f64,
        faster: Option<f64>,
        slower: Option<f64>,
        given: Option<RobotDuration>,
    }

    fn beside_work(
        setup: &Setup,
        action: &str,
        planner: Planner,
        e: RobotEstimate,
        widths_s: (f64, f64),
    ) -> Option<BesideWork> {
        let id = |name: &str| setup.tree.find(name).unwrap();
        let label = id(action);
        let mut planned: Vec<ActionId> = ["fan", "memory", "tape", "label"]
            .into_iter()
            .map(id)
            .filter(|a| *a != label)
            .collect();
        planned.push(label);
        let person = Person {
            current: None,
            planned: &planned,
            human_s: &[Some(1.7); 4],
            widths_s: &[Widths {
                below_s: widths_s.0,
                above_s: widths_s.1,
            }; 4],
            tempo: 1.0,
        };
        let factor = |pace| {
            let timeline = person.timeline_beside(3, pace);
            setup.forecast.factor(0, ArmStart::Home, label, &timeline)
        };
        let f = factor(Pace::AsExpected)?;
        Some(BesideWork {
            f,
            faster: factor(Pace::Faster),
            slower: factor(Pace::Slower),
            given: robot_given(
                planner,
                setup,
                &person,
                (3, label),
                (0, ArmStart::Home),
                e,
                f,
            ),
        })
    }

    /// Under PFL the person's pace moves the robot's duration beside them: the robust
    /// planner's robot interval reaches as far as the forecast lengthens it beside the person
    /// at either end of their intervals, plus the robot's margin; the adaptive planner trusts
    /// the mean.
    #[test]
    fn the_robots_interval_follows_the_persons() {
        let setup = crate::setup::scene("desktop_assembly.toml");
        let e = RobotEstimate {
            motion_s: 3.3,
            margin_s: 0.3,
        };
        let at =
            |planner, half_s| beside_work(&setup, "memory", planner, e, (half_s, half_s)).unwrap();
        // The person working beside slows the arm (PFL), so their pace moves its duration.
        let sure = at(Planner::Robust, 0.0);
        let (f, given) = (sure.f, sure.given.unwrap());
        assert!(f > 1.2, "{f}");
        assert_eq!(given.sigma_s, 0.0);
        assert!((given.half_width_s - 0.3).abs() < 1e-12, "{given:?}");
        // The spread is the larger lengthening the forecast makes at either end of the
        // person's interval, on the motion; a pace that shortens the action spreads nothing
        // (the interval is calibrated on its top). For the memory a slower person lengthens
        // it (2.56 → 2.71 at ±0.5 s) and a faster one shortens it (2.34).
        let mut lengthened = 0;
        for half_s in [0.1, 0.5, 1.0] {
            let unsure = at(Planner::Robust, half_s);
            let (f, given) = (unsure.f, unsure.given.unwrap());
            let (fast, slow) = (unsure.faster.unwrap(), unsure.slower.unwrap());
            // The faster end shortens the memory: it spreads nothing.
            assert!(fast < f, "{fast} {f}");
            let spread = 3.3 * (fast - f).max(slow - f).max(0.0);
            assert_eq!(given, RobotDuration::interval(3.3 * f, spread, 0.3));
            // The top is no earlier than the forecast at either end.
            assert!(
                given.guarded_s() >= 3.3 * fast.max(slow) - 1e-9,
                "{given:?}"
            );
            lengthened += usize::from(spread > 0.1);
        }
        assert!(
            lengthened >= 2,
            "{lengthened}: the slower pace did not lengthen the memory"
        );
        // The two ends are read apart: with no room below, the faster pace is the expected
        // one, and the slower still lengthens the memory.
        let lopsided = beside_work(&setup, "memory", Planner::Robust, e, (0.0, 0.5)).unwrap();
        assert_eq!(lopsided.faster, Some(lopsided.f));
        assert!(
            lopsided.slower.unwrap() > lopsided.f + 0.05,
            "{:?}",
            lopsided.slower
        );
        // The other planners trust the mean.
        let adaptive = at(Planner::Adaptive, 0.5).given.unwrap();
        assert_eq!((adaptive.mean_s, adaptive.half_width_s), (3.3 * f, 0.0));
    }

    /// At the slow end of the person's interval the arm would be held until it gives up: the
    /// robust planner, which guards against that end, does not offer the action to the robot;
    /// the adaptive planner, which trusts the mean, does.
    #[test]
    fn an_action_the_arm_would_give_up_at_an_end_of_the_interval_is_not_offered() {
        let mut setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        let (label, n) = (setup.tree.find("label").unwrap(), setup.tree.len());
        // Beside a person at work the arm advances at half speed at tempo 1, and not at all
        // from tempo 2 on.
        let mut actions = vec![None; n];
        actions[label.0] = Some((3.0, Some(3.0), vec![[0.5, 0.0, 0.0]; n]));
        setup.forecast = std::sync::Arc::new(crate::forecast::Forecast::from_home(actions));
        let e = RobotEstimate {
            motion_s: 3.0,
            margin_s: 0.3,
        };
        let at =
            |planner, half_s| beside_work(&setup, "label", planner, e, (half_s, half_s)).unwrap();
        // Sure of the person: offered, slowed beside them.
        let sure = at(Planner::Robust, 0.0).given.unwrap();
        assert!(sure.mean_s > 3.0, "{sure:?}");
        // Each of the person's three actions up to 5 s longer, at a tempo up to 3.9: held at 0
        // for more than 10 s.
        let unsure = at(Planner::Robust, 5.0);
        assert_eq!(unsure.slower, None);
        assert_eq!(unsure.given, None);
        assert!(at(Planner::Adaptive, 5.0).given.is_some());
    }

    /// The robust planner guards against the calibrated interval: once earlier cycles saw a
    /// person take 2 s longer than a plan gave them for an action ahead, every human duration
    /// ahead carries an interval that wide (one score: its largest); scores of what remained
    /// of a current action do not widen the actions ahead; the adaptive planner carries no
    /// interval.
    #[test]
    fn the_robust_planner_reads_the_calibration() {
        use crate::calibrate::{CalibrationSet, Calibrator};
        let setup = two_arms();
        let sigma_h = |planner: Planner, belief: &mut Belief| {
            plan_at_start(planner, &setup, belief, &[None, None])
                .event
                .sigma_h_mean_s
        };
        let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
        let prior = sigma_h(Planner::Robust, &mut belief);
        assert!(prior > 0.0 && prior < 2.0, "{prior}");
        // Scores in tenths of a second: 20 is 2 s longer than predicted.
        let now = belief.situation();
        belief.calibration = Calibrator::with_prior(&CalibrationSet {
            person: vec![(now, 20.0)],
            ..CalibrationSet::default()
        });
        assert_eq!(sigma_h(Planner::Robust, &mut belief), prior);
        belief.calibration = Calibrator::with_prior(&CalibrationSet {
            ahead: vec![(now, 20.0)],
            ..CalibrationSet::default()
        });
        let calibrated = sigma_h(Planner::Robust, &mut belief);
        assert!((calibrated - 2.0).abs() < 1e-9, "{calibrated}");
        assert!(calibrated > 3.0 * prior, "{calibrated} vs {prior}");
        assert_eq!(sigma_h(Planner::Adaptive, &mut belief), 0.0);
    }

    /// The robust plan's worst case is over the calibrated budget: with every action ahead's top
    /// 2 s, a budget of one top (earlier plans saw the person use at most one at once) makes the
    /// worst case 2 s above the means' plan, where ε's budget (the box) had every top at once;
    /// a budget of none leaves the means.
    #[test]
    fn the_robust_planner_guards_against_the_calibrated_budget() {
        use crate::calibrate::{CalibrationSet, Calibrator};
        let setup = two_arms();
        let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
        let now = belief.situation();
        let makespan = |budgets: Vec<(crate::Situation, f64)>, belief: &mut Belief| {
            belief.calibration = Calibrator::with_prior(&CalibrationSet {
                ahead: vec![(now, 20.0)],
                budgets,
                ..CalibrationSet::default()
            });
            plan_at_start(Planner::Robust, &setup, belief, &[None, None])
                .event
                .makespan_s
        };
        let none = makespan(vec![(now, 0.0)], &mut belief);
        let one = makespan(vec![(now, 1.0)], &mut belief);
        let the_box = makespan(Vec::new(), &mut belief);
        let means = plan_at_start(Planner::Adaptive, &setup, &mut belief, &[None, None])
            .event
            .makespan_s;
        assert!((none - means).abs() < 1e-9, "{none} vs {means}");
        assert!((one - none - 2.0).abs() < 1e-9, "{one} vs {none}");
        assert!(the_box > one + 1.0, "{the_box} vs {one}");
    }

    /// Adaptive and robust schedule every action still to do: the hood, not enabled before
    /// the motherboard is done, is in their plan, after the motherboard's actions and never
    /// beside the label; the baseline plans the horizon alone.
    #[test]
    fn the_farsighted_planners_schedule_what_is_not_enabled_yet() {
        let setup = two_arms();
        let tree = &setup.tree;
        let id = |name: &str| tree.find(name).unwrap();
        let hood = id("hood");
        for planner in [Planner::Adaptive, Planner::Robust] {
            let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
            let d = plan_at_start(planner, &setup, &mut belief, &[None, None]);
            assert_eq!(d.view.assignment.len(), tree.len(), "{:?}", d.view);
            assert!(d.view.gives(hood, Agent::Human));
            let start = d.event.start_s.clone().unwrap();
            let at = |a: ActionId| d.view.assignment.iter().position(|x| x.0 == a).unwrap();
            let end = |a: ActionId| start[at(a)] + d.event.planned[at(a)].0;
            for a in ["fan", "memory", "tape"] {
                assert!(
                    start[at(hood)] >= end(id(a)) - 1e-9,
                    "{planner}: {a} {:?}",
                    d.event
                );
            }
            let label = id("label");
            let apart =
                start[at(hood)] >= end(label) - 1e-9 || start[at(label)] >= end(hood) - 1e-9;
            assert!(apart, "{planner}: {:?}", d.event);
            // What the robots start now may start now.
            for n in &d.robot_next {
                assert!(belief.progress.is_enabled(tree, n.action));
            }
        }
        let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
        let d = plan_at_start(Planner::Baseline, &setup, &mut belief, &[None, None]);
        assert!(!d.view.assignment.iter().any(|(a, _)| *a == hood));
        assert!(d.event.start_s.is_none());
    }

    #[test]
    fn an_action_blocked_for_an_arm_goes_elsewhere() {
        let setup = two_arms();
        let plan_now =
            |belief: &mut Belief| plan_at_start(Planner::Baseline, &setup, belief, &[None, None]);
        let mut belief = Belief::new(&setup, crate::seeds::DecisionSeed::from_log(0));
        let free = plan_now(&mut belief);
        let (r, a) = (free.robot_next[0].robot, free.robot_next[0].action);
        belief.robot_blocked_by(r, a, 1 - r);
        let blocked = plan_now(&mut belief);
        assert!(
            !blocked.view.gives(a, Agent::Robot(r)),
            "{:?}",
            blocked.view
        );
        assert!(!blocked
            .robot_next
            .iter()
            .any(|n| n.robot == r && n.action == a));
    }
}
