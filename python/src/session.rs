//! An episode stepped from Python, one decision point at a time (what the Gymnasium
//! environment is built on).
//!
//! The episode runs in a thread of its own with a [`Policy`] that hands each decision point to
//! Python and waits for the answer, so the loop stays the one every episode runs
//! (`tandem_cosim::run_with_policy`). The two sides take turns through rendezvous channels:
//! only one of them computes at a time, and the episode is the same for the same seed and
//! answers. Dropping the session (or a new `reset`) answers `Stop`, and the thread ends.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tandem_cosim::{Choice, DecisionPoint, EpisodeConfig, NoRecorder, Policy, Setup};
use tandem_task::{ActionId, ActionState, Agent};

use crate::{Episode, TandemError};

/// What the episode's thread tells Python.
enum Event {
    Point(DecisionPoint),
    Done(Result<Episode, String>),
}

/// The policy on the episode's side: each point goes to Python, the answer comes back.
struct Relay {
    events: SyncSender<Event>,
    answers: Receiver<Choice>,
}

impl Policy for Relay {
    fn choose(&mut self, point: &DecisionPoint) -> Choice {
        if self.events.send(Event::Point(point.clone())).is_err() {
            return Choice::Stop;
        }
        self.answers.recv().unwrap_or(Choice::Stop)
    }
}

struct Channels {
    events: Receiver<Event>,
    answers: SyncSender<Choice>,
    /// The point waiting for an answer; the episode once it has ended.
    point: Option<DecisionPoint>,
    done: Option<Episode>,
}

/// One episode stepped decision point by decision point: `point` is the one waiting for an
/// answer (None once the episode is over), `choose` answers it.
#[pyclass(frozen, module = "tandem")]
pub struct Session {
    channels: Mutex<Channels>,
}

impl Session {
    /// Starts the episode in its thread and waits for its first decision point.
    pub fn start(py: Python<'_>, setup: Arc<Setup>, cfg: EpisodeConfig) -> PyResult<Session> {
        let (event_tx, events) = sync_channel(0);
        let (answers, answer_rx) = sync_channel(0);
        std::thread::spawn(move || {
            let mut relay = Relay {
                events: event_tx.clone(),
                answers: answer_rx,
            };
            let r = tandem_cosim::run_with_policy(&setup, &cfg, &mut relay, &mut NoRecorder)
                .map_err(|e| e.to_string())
                .and_then(|r| Episode::of(&r, &setup).map_err(|e| e.to_string()));
            let _ = event_tx.send(Event::Done(r));
        });
        let mut channels = Channels {
            events,
            answers,
            point: None,
            done: None,
        };
        py.detach(|| next(&mut channels))?;
        Ok(Session {
            channels: Mutex::new(channels),
        })
    }
}

/// Waits for the episode's next event.
fn next(c: &mut Channels) -> PyResult<()> {
    match c.events.recv() {
        Ok(Event::Point(p)) => c.point = Some(p),
        Ok(Event::Done(Ok(e))) => {
            c.point = None;
            c.done = Some(e);
        }
        Ok(Event::Done(Err(e))) => return Err(TandemError::new_err(e)),
        Err(_) => {
            return Err(TandemError::new_err(
                "the episode's thread ended unexpectedly",
            ))
        }
    }
    Ok(())
}

#[pymethods]
impl Session {
    /// The decision point waiting for an answer, as a dict (None once the episode is over):
    /// `t`, `robot`, `options` and `planned` (action indices), and the belief's `state`:
    /// each action's `actions` state (`"pending"`, `"human"`, `"robot0"`…, `"done"`), whether
    /// it is `enabled`, the person's believed action and remaining seconds (`human`), and each
    /// robot's action under way and remaining seconds (`robots`).
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        c.point.as_ref().map(|p| point_dict(py, p)).transpose()
    }

    /// Answers the waiting point: start action `action` (an index; one of the options, else
    /// the robot waits), or wait (None), or end the episode (`stop=True`); then waits for the
    /// next point.
    #[pyo3(signature = (action, stop = false))]
    fn choose(&self, py: Python<'_>, action: Option<usize>, stop: bool) -> PyResult<()> {
        let mut c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        if c.point.is_none() {
            return Err(TandemError::new_err(
                "the episode is over: nothing to choose",
            ));
        }
        let choice = match (stop, action) {
            (true, _) => Choice::Stop,
            (false, Some(a)) => Choice::Start(ActionId(a)),
            (false, None) => Choice::Wait,
        };
        let c: &mut Channels = &mut c;
        py.detach(|| {
            c.answers
                .send(choice)
                .map_err(|_| TandemError::new_err("the episode's thread ended unexpectedly"))?;
            next(c)
        })
    }

    /// The episode, once it is over (None before).
    #[getter]
    fn episode(&self) -> Option<Episode> {
        let c = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        c.done.clone()
    }
}

fn state_name(s: ActionState) -> String {
    match s {
        ActionState::Pending => "pending".into(),
        ActionState::InProgress(Agent::Human) => "human".into(),
        ActionState::InProgress(robot) => robot.to_string(),
        ActionState::Done(_) => "done".into(),
    }
}

fn point_dict<'py>(py: Python<'py>, p: &DecisionPoint) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", p.t)?;
    d.set_item("robot", p.robot)?;
    d.set_item("options", p.options.iter().map(|a| a.0).collect::<Vec<_>>())?;
    d.set_item("planned", p.planned.map(|a| a.0))?;
    let s = &p.state;
    let state = PyDict::new(py);
    state.set_item(
        "actions",
        s.actions.iter().map(|a| state_name(*a)).collect::<Vec<_>>(),
    )?;
    state.set_item("enabled", s.enabled.clone())?;
    state.set_item("human", s.human.map(|(a, r)| (a.0, r)))?;
    state.set_item(
        "robots",
        s.robots
            .iter()
            .map(|b| b.map(|(a, r)| (a.0, r)))
            .collect::<Vec<_>>(),
    )?;
    d.set_item("state", state)?;
    Ok(d)
}
