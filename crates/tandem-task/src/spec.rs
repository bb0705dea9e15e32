//! The `[task]` part of a scene file, as written (serde types, no validation).
//!
//! ```toml
//! [[objects]]
//! name = "hood"
//!
//! [task]
//! root = "desktop"
//!
//! [[task.nodes]]
//! name = "desktop"
//! kind = "independent"
//! children = ["label", "main_body"]
//!
//! [[task.actions]]
//! name = "hood"
//! object = "hood"
//! area = "hood_area"
//! agents = ["human"]
//! ```

use serde::Deserialize;
use toml::Spanned;

/// The parts of a scene file the task model reads. Other top-level tables (the physical scene)
/// are left to their own readers; inside `[task]` unknown keys are errors, to catch typos.
#[derive(Debug, Clone, Deserialize)]
pub struct TaskFile {
    pub task: TaskSpec,
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
}

/// An object of the scene; the task model only needs its name.
#[derive(Debug, Clone, Deserialize)]
pub struct ObjectSpec {
    pub name: Spanned<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Name of the root: a node, or a single action.
    pub root: Spanned<String>,
    #[serde(default)]
    pub nodes: Vec<NodeSpec>,
    #[serde(default)]
    pub actions: Vec<ActionSpec>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeKind {
    Sequential,
    Parallel,
    Independent,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    pub name: Spanned<String>,
    pub kind: NodeKind,
    /// Names of actions or other nodes, in order (the order matters for sequential nodes).
    pub children: Spanned<Vec<Spanned<String>>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AgentName {
    Human,
    Robot,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    pub name: Spanned<String>,
    /// A human-readable description ("install CPU fan").
    #[serde(default)]
    pub title: Option<String>,
    /// The object the action moves.
    pub object: Spanned<String>,
    /// Other objects the action works upon without moving them (the label is applied to the
    /// hood). Under an independent node, actions sharing an object conflict.
    #[serde(default)]
    pub touches: Vec<Spanned<String>>,
    /// The designated area the object is placed in.
    pub area: String,
    /// Who can do it: `"human"`, `"robot"` (every robot), or both.
    pub agents: Spanned<Vec<AgentName>>,
    /// No longer read: the human's nominal durations follow from the human model (fitted to
    /// demonstrations) and the scene's geometry. Kept here only to say so clearly.
    #[serde(default)]
    pub human_s: Option<Spanned<f64>>,
}
