//! The human side of Tandem: a sigma-lognormal model of the hand (the maths is in
//! [the design document](../tandem_cosim/design/index.html), §4 and §5).
//!
//! * [`lognormal`]: one lognormal velocity profile and its closed forms;
//! * [`model`]: strokes (one profile per axis), actions (reach, dwell, carry), the worker
//!   parameters β;
//! * [`planar`] and [`extract`]: the kinematic theory's planar strokes (several per
//!   movement, each turning from θs to θe) and their extraction from a recorded trajectory
//!   (refined by `normal_lm`, Levenberg–Marquardt on the normal equations);
//! * [`fit`]: Levenberg–Marquardt fitting of a stroke to recorded trajectories (eq. 2);
//! * [`nominal`]: the nominal model, fitted to a scene's demonstrations;
//! * [`segment`]: the phases of an action (onset, grasp, carry, release) from the observed
//!   hand;
//! * [`adapt`]: online adaptation of β (eq. 4, eq. 5);
//! * [`uncertainty`]: the sampling estimate of the durations' spread;
//! * [`worker`] and [`path`]: simulated workers and the hand paths they play;
//! * [`observe`]: noisy observation of a hand path and velocity estimation;
//! * [`recognize`]: which action the human has started.
//!
//! Pure computation: no physics, no printing; every random draw comes from a seeded generator.

pub mod adapt;
pub mod extract;
pub mod fit;
pub mod lognormal;
pub mod model;
pub mod nominal;
mod normal_lm;
pub mod observe;
pub mod path;
pub mod planar;
pub mod recognize;
pub mod rng;
pub mod segment;
pub mod trajectory;
pub mod uncertainty;
pub mod worker;
