//! The co-simulation of Tandem (`../shared/DESIGN.md` §1): every physics step the simulated
//! worker moves the hand proxy, the observer samples it with noise, the recogniser names the
//! human's action, the adapter updates β; on plan events the estimator gives σ_0 and σ_h, the
//! robot's durations come from dry runs in the physics world, the planner (robust or baseline)
//! assigns the horizon, and the robot starts its shortest assigned action.

mod episode;

pub use episode::{
    run_episode, run_recorded, ActionRecord, CosimError, EpisodeConfig, EpisodeResult, NoRecorder,
    PlanEvent, Planner, Recorder, Setup,
};
