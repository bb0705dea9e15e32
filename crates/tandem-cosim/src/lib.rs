//! The co-simulation of Tandem: a simulated worker and a robot arm share an assembly task in
//! one physics scene, and a planner decides who does what from what it observes.
//!
//! The loop is a diagram of systems joined by typed values (see [the design document](design),
//! §2):
//!
//! ```text
//!            plan shown to the worker            robot's next action
//!        ┌───────────────────────────────┐   ┌──────────────────────────┐
//!        ▼                               │   ▼                          │
//!  ┌─────────────── truth ───────────┐   │  ┌──────────┐                │
//!  │ worker (true hand path, β, its  │   │  │ dispatch │                │
//!  │ choices) · physics world · arm  │   │  └──────────┘                │
//!  └──────────────┬──────────────────┘   │       ▲                      │
//!                 │ perception: noisy hand samples, object sightings,   │
//!                 │ the robot's own events                              │
//!                 ▼                      │       │                      │
//!  ┌─────────────── belief ──────────┐   │  ┌─────────┐  ┌────────────┐ │
//!  │ filter · recognise · segment    │───┴─▶│ planner │◀─│ robot      │ │
//!  │ phases · adapt β · estimate σ · │      │ baseline│  │ timing     │ │
//!  │ task progress                   │      │ adaptive│  │ (planned   │ │
//!  │                                 │      │ robust  │  │ + learned) │ │
//!  └─────────────────────────────────┘      └─────────┘  └────────────┘ │
//!     the body as the tracker sees it ──▶ safety monitor (SSM / PFL) ──▶ override ┘
//! ```
//!
//! The truth's state is private to the `truth` module (which this crate does not export):
//! the belief is built only from [`Percepts`], which carry no label — nothing in them says
//! which action the hand is doing, when it grasped, or how fast this worker is. Recorders see
//! the world to draw it, and decide nothing.

/// The design document of Tandem (`docs/DESIGN.md` in the repository), rendered here so that
/// every crate's documentation can link to it.
#[doc = include_str!("../../../docs/DESIGN.md")]
pub mod design {}

mod belief;
mod contact;
mod controller;
mod decide;
mod episode;
mod monitor;
mod perception;
mod plan;
pub mod replay;
mod result;
mod safety;
mod seeds;
mod setup;
mod timing;
mod truth;

pub use belief::{Belief, Noticed};
pub use contact::{MOVING_MPS, STILL_MPS};
pub use controller::{RobotEvent, RobotOutcome};
pub use decide::{Decider, Dispatched, Refusal, RobotIo};
pub use episode::{
    run_episode, run_logged, run_recorded, BeliefSample, EpisodeConfig, NoRecorder, Recorder, Tee,
};
pub use monitor::{RobotState, SafetyDecision, StopCause, CLAMP_HEIGHT_M};
pub use perception::{
    BodyFrame, ExecutorStatus, HandSample, ObjectSighting, Percepts, RobotReading, SensorConfig,
};
pub use plan::{Busy, PlanEvent, PlanView, Planner, RobotStart};
pub use result::{
    ActionRecord, EpisodeResult, Failures, HumanInterval, Prediction, RegionReport, SafetyReport,
    Stall, Unfinished,
};
pub use safety::{robot_effective_mass, ContactKind, RegionLimits, SafetyMode, SafetySpec};
pub use seeds::DecisionSeed;
pub use setup::{ArmFigures, CosimError, Layout, Setup};
pub use tandem_task::Agent;
pub use timing::{RobotDuration, RobotTiming};
pub use truth::SafetySample;
