//! The hierarchical task model of Tandem.
//!
//! A task is a tree whose leaves are pick-and-place [`Action`]s and whose inner nodes say how
//! their children relate ([the design document](../tandem_cosim/design/index.html), §3):
//!
//! * **sequential** — children in order: every action of child j is done before any action of
//!   child j + 1 starts;
//! * **parallel** — children may run at the same time;
//! * **independent** — children in any order, but two actions under different children may not
//!   run at the same time when they work on the same object.
//!
//! [`TaskTree`] is built from the `[task]` table of a scene file and validated once; it then
//! answers the questions the planner asks through a [`Progress`]: which actions are enabled, and
//! which form the planning horizon alongside the human's current action.

mod error;
mod progress;
mod spec;
mod tree;

pub use error::{Location, TaskError, TaskErrorKind};
pub use progress::{ActionState, Agent, Progress, ProgressError};
pub use spec::{ActionSpec, AgentName, NodeKind, NodeSpec, ObjectSpec, TaskFile, TaskSpec};
pub use tree::{Action, ActionId, Capability, TaskTree};
