//! What the crate's tests share: a recorder that keeps the plans, and an episode with its
//! plans and without its wall-clock figures.

use crate::decide::Decider;
use crate::episode::{run_loop, EpisodeConfig};
use crate::plan::PlanEvent;
use crate::policy::Policy;
use crate::record::Recorder;
use crate::result::EpisodeResult;
use crate::setup::Setup;
use crate::truth::Truth;

/// Every plan of an episode, as made.
pub(crate) struct Plans(pub(crate) Vec<PlanEvent>);

impl Recorder for Plans {
    fn plan(&mut self, e: &PlanEvent) {
        self.0.push(e.clone());
    }
}

/// An episode (with `policy` in the planner's seat when given, `meddle`ing with the truth and
/// the decision side before each step) and its plans, its wall-clock figures zeroed.
pub(crate) fn episode_and_plans(
    setup: &Setup,
    cfg: &EpisodeConfig,
    policy: Option<&mut dyn Policy>,
    meddle: &mut dyn FnMut(&mut Truth, &mut Decider),
) -> (EpisodeResult, Vec<PlanEvent>) {
    let mut plans = Plans(Vec::new());
    let mut r = run_loop(setup, cfg, &mut plans, None, policy, meddle).unwrap();
    r.planner_time_s = 0.0;
    r.plan_times_s.clear();
    (r, plans.0)
}
