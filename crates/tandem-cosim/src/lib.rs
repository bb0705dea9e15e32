//! The co-simulation of Tandem: a simulated worker and a robot arm share an assembly task in
//! one physics scene, and a planner decides who does what from what it observes.
//!
//! The loop is a diagram of systems joined by typed values (see [the design document](design),
//! §2):
//!
//! ```text
//!            plan shown to the worker                commands: go on, stop
//!        ┌───────────────────────────────┐   ┌──────────────────────────────────┐
//!        ▼                               │   ▼                                  │
//!  ┌─────────────── truth ───────────┐   │  each arm's executor (in the truth)  │
//!  │ worker (true hand path, β, its  │   │                                      │
//!  │ choices) · physics world · arms │   │                                      │
//!  └──────────────┬──────────────────┘   │                                      │
//!                 │ sensors: noisy hand samples, object sightings, skeleton      │
//!                 │ frames, each robot's vacuum sensor and executor status      │
//!                 ▼                      │                                      │
//!        robot controllers (verdicts from their sensors) ───────────────────────┘
//!                 │ RobotEvent
//!                 ▼                      │
//!  ┌──────────── decision side (Decider) ─────────────────────────────┐
//!  │ belief: filter · recognise · segment phases · adapt β ·         │
//!  │ estimate σ · task progress │ robot timing │ planner │ dispatch  │──▶ RobotIo
//!  └──────────────────────────────────────────────────────────────────┘
//!     the body as the tracker sees it ──▶ safety monitor (SSM / PFL) ──▶ override
//! ```
//!
//! The truth's state is private to the `truth` module (which this crate does not export):
//! the decision side is built only from [`Percepts`], the robots' [`RobotEvent`]s and their
//! answers through [`RobotIo`] — nothing in them says which action the hand is doing, when it
//! grasped, how fast this worker is, or where a part really is — and runs the same on a
//! percept log ([`replay`]). Recorders see the world to draw it, and decide nothing.

/// The design document of Tandem (`docs/DESIGN.md` in the repository), rendered here so that
/// every crate's documentation can link to it.
#[doc = include_str!("../../../docs/DESIGN.md")]
pub mod design {}

mod belief;
mod calibrate;
mod config;
mod contact;
mod controller;
mod decide;
mod episode;
pub mod forecast;
mod monitor;
mod paired;
mod perception;
mod plan;
mod plant;
pub mod policy;
mod record;
pub mod replay;
mod result;
mod robot_io;
mod safety;
mod seeds;
mod setup;
#[cfg(test)]
mod testing;
mod timing;
mod truth;

pub use belief::{Belief, Noticed, RELEASE_PRIOR_S};
pub use calibrate::{CalibrationSet, Situation};
pub use contact::{MOVING_MPS, STILL_MPS};
pub use controller::{RobotEvent, RobotOutcome};
pub use decide::Decider;
pub use episode::{
    run_episode, run_logged, run_recorded, run_with_policy, warm_up, EpisodeConfig, TIME_LIMIT_S,
    WARM_UP_SEEDS,
};
pub use monitor::{RobotState, SafetyDecision, StopCause, CLAMP_HEIGHT_M};
pub use paired::run_paired;
pub use perception::{
    BodyFrame, ExecutorStatus, HandSample, ObjectSighting, Percepts, RobotReading, SensorConfig,
};
pub use plan::{Busy, PlanEvent, PlanView, Planner, RobotNext, RobotStart};
pub use policy::{BeliefState, Choice, DecisionPoint, FollowThePlanner, Policy};
pub use record::{BeliefSample, NoRecorder, Recorder, Tee};
pub use result::{
    ActionRecord, AheadPrediction, Dispatched, EpisodeResult, Failures, HumanInterval, Prediction,
    RegionReport, SafetyReport, Stall, Unfinished,
};
pub use robot_io::{Refusal, RobotIo};
pub use safety::{robot_effective_mass, ContactKind, RegionLimits, SafetyMode, SafetySpec};
pub use seeds::DecisionSeed;
pub use setup::{ArmFigures, CosimError, Layout, Setup};
pub use tandem_task::Agent;
pub use timing::{RobotDuration, RobotTiming};
pub use truth::SafetySample;
