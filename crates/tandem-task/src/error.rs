//! Errors raised while reading and validating a task description.

use std::fmt;

/// A 1-based line and column in the scene file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl Location {
    /// The line and column of byte `offset` in `source`.
    pub fn from_offset(source: &str, offset: usize) -> Self {
        let offset = offset.min(source.len());
        let before = &source[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Location { line, column }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}", self.line, self.column)
    }
}

/// What is wrong with a task description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskErrorKind {
    #[error("TOML syntax error: {0}")]
    Syntax(String),
    #[error("the task has no actions")]
    NoActions,
    #[error("duplicate {what} name `{name}`")]
    DuplicateName { what: &'static str, name: String },
    #[error("node `{node}` names `{child}`, which is neither an action nor a node")]
    UnknownChild { node: String, child: String },
    #[error("the root `{0}` is neither an action nor a node")]
    UnknownRoot(String),
    #[error("action `{action}` names object `{object}`, which is not declared under [[objects]]")]
    UnknownObject { action: String, object: String },
    #[error("node `{0}` has no children")]
    EmptyNode(String),
    #[error("`{0}` appears more than once in the tree (a tree node has one parent)")]
    SharedChild(String),
    #[error("the root `{root}` is itself a child of `{parent}`")]
    RootHasParent { root: String, parent: String },
    #[error("node `{0}` contains itself")]
    Cycle(String),
    #[error("`{0}` is declared but not reachable from the root")]
    Unreachable(String),
    #[error("action `{0}` lists no agent able to do it")]
    NoAgent(String),
    #[error("action `{0}`: human_s is no longer read; the human's durations come from the human model (`[human] demonstrations`)")]
    DurationGiven(String),
}

/// An invalid task description: what is wrong, and where in the file when that is known.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskError {
    pub kind: TaskErrorKind,
    pub at: Option<Location>,
}

impl TaskError {
    pub(crate) fn new(kind: TaskErrorKind, at: Option<Location>) -> Self {
        TaskError { kind, at }
    }
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.at {
            Some(at) => write!(f, "{at}: {}", self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for TaskError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_map_to_one_based_lines_and_columns() {
        let text = "ab\ncdé\nf";
        assert_eq!(
            Location::from_offset(text, 0),
            Location { line: 1, column: 1 }
        );
        assert_eq!(
            Location::from_offset(text, 4),
            Location { line: 2, column: 2 }
        );
        assert_eq!(
            Location::from_offset(text, text.len()),
            Location { line: 3, column: 2 }
        );
    }
}
