//! The allocation problem, validated on construction, and its result.

use std::fmt;

/// Which formulation to solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Eq. 2: the nominal human durations are trusted.
    Baseline,
    /// Eq. 7: the human's durations may deviate within the budget uncertainty set.
    Robust,
}

/// Who does an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Agent {
    Human,
    /// A robot, by index.
    Robot(usize),
}

impl fmt::Display for Agent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Agent::Human => write!(f, "human"),
            Agent::Robot(i) => write!(f, "robot{i}"),
        }
    }
}

/// A human duration: its nominal value and the half-width σ of its uncertainty interval
/// `[mean − σ, mean + σ]` (the calibrated interval the robust planner guards against), both in
/// seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertainDuration {
    pub mean_s: f64,
    pub sigma_s: f64,
}

/// One action of the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanAction {
    pub name: String,
    /// The human's duration, `None` when the human cannot do the action.
    pub human: Option<UncertainDuration>,
    /// One entry per robot: its duration in seconds, `None` where it cannot do the action.
    pub robot_s: Vec<Option<f64>>,
}

/// Input the planner cannot work with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("epsilon must lie in (0, 1), got {0}")]
    BadEpsilon(f64),
    #[error("{what} must be a finite number >= 0, got {value}")]
    BadNumber { what: String, value: f64 },
    #[error("duplicate action name `{0}`")]
    DuplicateName(String),
    #[error("action `{action}` has {got} robot durations, but the problem has {expected} robots")]
    RobotCount {
        action: String,
        expected: usize,
        got: usize,
    },
    #[error("infeasible: no agent can do action `{0}`")]
    NoAgent(String),
    #[error("action `{action}` must follow job {index}, but there are {jobs} jobs")]
    UnknownPredecessor {
        action: String,
        index: usize,
        jobs: usize,
    },
    #[error("a conflict names job {index}, but there are {jobs} jobs")]
    UnknownConflict { index: usize, jobs: usize },
    #[error("the actions that must follow one another run in a cycle through `{0}`")]
    Cycle(String),
    #[error("action `{action}` is under way by {agent}, but {reason}")]
    UnderWay {
        action: String,
        agent: Agent,
        reason: &'static str,
    },
}

/// The size of the uncertainty set a problem guards against: ε, and the budget γ given in
/// place of ε's, if one is (shared by the allocation and the schedule).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BudgetSet {
    epsilon: f64,
    budget: Option<f64>,
}

impl BudgetSet {
    pub(crate) fn new(epsilon: f64) -> Result<BudgetSet, PlanError> {
        if !(epsilon > 0.0 && epsilon < 1.0) {
            return Err(PlanError::BadEpsilon(epsilon));
        }
        Ok(BudgetSet {
            epsilon,
            budget: None,
        })
    }

    pub(crate) fn epsilon(&self) -> f64 {
        self.epsilon
    }

    pub(crate) fn with_budget(self, gamma: Option<f64>) -> Result<BudgetSet, PlanError> {
        if let Some(g) = gamma {
            check_number("budget".into(), g)?;
        }
        Ok(BudgetSet {
            budget: gamma,
            ..self
        })
    }

    /// γ for `terms` uncertain terms: the one given, or ε's.
    pub(crate) fn gamma(&self, terms: usize) -> f64 {
        self.budget
            .unwrap_or_else(|| crate::budget(self.epsilon, terms))
    }
}

/// A validated allocation problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    mode: Mode,
    set: BudgetSet,
    human_current: Option<UncertainDuration>,
    actions: Vec<PlanAction>,
    robots: usize,
}

/// The paper's chance-constraint level: the plan holds for 99.5 % of deviations.
pub const DEFAULT_EPSILON: f64 = 0.005;

impl Problem {
    /// Checks and builds a problem. The number of robots is the length of the first action's
    /// `robot_s` (every action must have as many); with no actions there is nothing to assign.
    pub fn new(
        mode: Mode,
        epsilon: f64,
        human_current: Option<UncertainDuration>,
        actions: Vec<PlanAction>,
    ) -> Result<Problem, PlanError> {
        let set = BudgetSet::new(epsilon)?;
        if let Some(c) = human_current {
            check_number("human_current.remaining_s".into(), c.mean_s)?;
            check_number("human_current.sigma_s".into(), c.sigma_s)?;
        }
        let robots = check_actions(&actions)?;
        Ok(Problem {
            mode,
            set,
            human_current,
            actions,
            robots,
        })
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn epsilon(&self) -> f64 {
        self.set.epsilon()
    }

    /// The same problem with the budget γ given (calibrated, say) instead of ε's; `None`
    /// keeps ε's. Only robust mode reads it.
    pub fn with_budget(self, gamma: Option<f64>) -> Result<Problem, PlanError> {
        let set = self.set.with_budget(gamma)?;
        Ok(Problem { set, ..self })
    }

    /// The budget γ of the uncertainty set: the one given, or ε's (see [`crate::budget`]).
    pub fn gamma(&self) -> f64 {
        self.set.gamma(self.uncertain_terms())
    }

    pub fn human_current(&self) -> Option<UncertainDuration> {
        self.human_current
    }

    pub fn actions(&self) -> &[PlanAction] {
        &self.actions
    }

    pub fn robots(&self) -> usize {
        self.robots
    }

    /// The agents able to do action `i`, each with its nominal duration (human first).
    pub fn options(&self, i: usize) -> impl Iterator<Item = (Agent, f64)> + '_ {
        let a = &self.actions[i];
        let human = a.human.map(|h| (Agent::Human, h.mean_s));
        let robots = a
            .robot_s
            .iter()
            .enumerate()
            .filter_map(|(r, d)| d.map(|d| (Agent::Robot(r), d)));
        human.into_iter().chain(robots)
    }

    /// The number of uncertain terms L of the robust constraint: the human's current action
    /// (when there is one) and every action of the horizon the human can do (`L = 1 + |C_h|`).
    pub fn uncertain_terms(&self) -> usize {
        usize::from(self.human_current.is_some())
            + self.actions.iter().filter(|a| a.human.is_some()).count()
    }
}

/// A duration the planner can work with: finite and not negative.
pub(crate) fn check_number(what: String, value: f64) -> Result<(), PlanError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(PlanError::BadNumber { what, value })
    }
}

/// Checks the actions (names unique, durations valid, as many robots each, someone able to
/// do each) and returns the number of robots: the length of the first action's `robot_s`.
pub(crate) fn check_actions(actions: &[PlanAction]) -> Result<usize, PlanError> {
    let robots = actions.first().map_or(0, |a| a.robot_s.len());
    for (i, a) in actions.iter().enumerate() {
        if actions[..i].iter().any(|b| b.name == a.name) {
            return Err(PlanError::DuplicateName(a.name.clone()));
        }
        if a.robot_s.len() != robots {
            return Err(PlanError::RobotCount {
                action: a.name.clone(),
                expected: robots,
                got: a.robot_s.len(),
            });
        }
        if let Some(h) = a.human {
            check_number(format!("action `{}`: human_s", a.name), h.mean_s)?;
            check_number(format!("action `{}`: human_sigma_s", a.name), h.sigma_s)?;
        }
        for (r, d) in a.robot_s.iter().enumerate() {
            if let Some(d) = d {
                check_number(format!("action `{}`: robot_s[{r}]", a.name), *d)?;
            }
        }
        if a.human.is_none() && a.robot_s.iter().all(Option::is_none) {
            return Err(PlanError::NoAgent(a.name.clone()));
        }
    }
    Ok(robots)
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    /// Who does each action, in the problem's order.
    pub assignment: Vec<Agent>,
    /// The horizon's makespan t of this assignment in seconds (robust value in robust mode).
    pub makespan_s: f64,
    /// Whether the search finished, proving no assignment is better by more than the
    /// relative gap of the options (`DEFAULT_GAP`, 1e-6, unless set).
    pub optimal: bool,
    /// A proven lower bound on the optimal makespan (the makespan itself when `optimal`).
    pub bound_s: f64,
    /// Branch-and-bound nodes explored (assignments enumerated for the exhaustive solver).
    pub nodes: usize,
    /// Lagrangian bounds climbed (searches with several robots; one robot's LP bound has a
    /// closed form and is not counted).
    pub lagrangian_bounds: usize,
}

impl Allocation {
    /// The relative gap between the makespan and the proven bound: 0 when optimal.
    pub fn gap(&self) -> f64 {
        if self.makespan_s > 0.0 {
            ((self.makespan_s - self.bound_s) / self.makespan_s).max(0.0)
        } else {
            0.0
        }
    }
}
