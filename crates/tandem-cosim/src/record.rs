//! What sees an episode as it runs without deciding anything: a recording, a trace, a live
//! view ([`Recorder`]), and the belief samples they may ask for.

use tandem_sim::world::World;

use crate::plan::PlanEvent;
use crate::result::EpisodeResult;
use crate::setup::Setup;
use crate::truth::SafetySample;

/// Sees an episode as it runs (a recording, a live view). Every method has a default that
/// does nothing. It sees the truth (to draw it) but decides nothing.
pub trait Recorder {
    /// Before the first step.
    fn start(&mut self, _setup: &Setup, _world: &World) {}
    /// After every physics step.
    fn step(&mut self, _world: &World) {}
    /// After every physics step: the safety monitor's decision and what really happened.
    fn safety(&mut self, _sample: &SafetySample) {}
    /// After every plan.
    fn plan(&mut self, _event: &PlanEvent) {}
    /// How often the recorder wants [`Recorder::belief`] samples (none by default). They are
    /// drawn with a generator of their own: recording never changes an episode.
    fn belief_period_s(&self) -> Option<f64> {
        None
    }
    /// What the belief expects of the human's current action.
    fn belief(&mut self, _sample: &BeliefSample) {}
    /// The belief counts the action on object `object` as done.
    fn done(&mut self, _t: f64, _object: usize) {}
    /// A robot action ended: its name, the duration the planner was given, the executed one.
    fn robot_action(&mut self, _t: f64, _name: &str, _estimate_s: Option<f64>, _executed_s: f64) {}
    /// The episode is over (the result holds the truth the predictions are scored against).
    fn end(&mut self, _result: &EpisodeResult) {}
    /// A line of the episode's log.
    fn log(&mut self, _t: f64, _text: &str) {}
}

/// The belief about the human's current action at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefSample {
    pub t: f64,
    pub action: String,
    /// t̄_0 and one σ_0 of what remains of it.
    pub remaining_s: f64,
    pub sigma_s: f64,
    /// The adapted β, mean of the axes: time scale S_t, time shift s_t (s), amplitude S_D.
    pub beta: [f64; 3],
}

/// A recorder that records nothing.
pub struct NoRecorder;

impl Recorder for NoRecorder {}

/// Two recorders seeing the same episode (a recording and a trace, say).
pub struct Tee<'a>(pub &'a mut dyn Recorder, pub &'a mut dyn Recorder);

impl Recorder for Tee<'_> {
    fn start(&mut self, setup: &Setup, world: &World) {
        self.0.start(setup, world);
        self.1.start(setup, world);
    }
    fn step(&mut self, world: &World) {
        self.0.step(world);
        self.1.step(world);
    }
    fn safety(&mut self, sample: &SafetySample) {
        self.0.safety(sample);
        self.1.safety(sample);
    }
    fn plan(&mut self, event: &PlanEvent) {
        self.0.plan(event);
        self.1.plan(event);
    }
    fn belief_period_s(&self) -> Option<f64> {
        match (self.0.belief_period_s(), self.1.belief_period_s()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
    fn belief(&mut self, sample: &BeliefSample) {
        self.0.belief(sample);
        self.1.belief(sample);
    }
    fn done(&mut self, t: f64, object: usize) {
        self.0.done(t, object);
        self.1.done(t, object);
    }
    fn robot_action(&mut self, t: f64, name: &str, estimate_s: Option<f64>, executed_s: f64) {
        self.0.robot_action(t, name, estimate_s, executed_s);
        self.1.robot_action(t, name, estimate_s, executed_s);
    }
    fn end(&mut self, result: &EpisodeResult) {
        self.0.end(result);
        self.1.end(result);
    }
    fn log(&mut self, t: f64, text: &str) {
        self.0.log(t, text);
        self.1.log(t, text);
    }
}
