//! Shared set-up for the tests: a nominal action, and a worker observed as the simulator will.

#![allow(dead_code)]

use tandem_human::adapt::{AdaptConfig, Adapter, Observation, UpdateReport};
use tandem_human::model::{ActionModel, Stroke};
use tandem_human::observe::Observer;
use tandem_human::path::Vec2;
use tandem_human::worker::{ActionGeometry, Performance, ProfileError, Worker, WorkerProfile};

/// Nominal timing of a reach or carry stroke of about a second. These tests check adaptation
/// to a worker's β, so their workers move with this same timing ([`worker`]); the closed loop
/// fits its nominal model to demonstrations instead.
pub fn timing() -> Stroke {
    Stroke::example()
}

pub const DWELL_S: f64 = 0.3;

pub fn action() -> ActionModel {
    ActionModel {
        reach: timing(),
        dwell_s: DWELL_S,
        carry: timing(),
    }
}

/// A simulated worker moving with [`timing`], rescaled by its β.
pub fn worker(profile: WorkerProfile, seed: u64) -> Result<Worker, ProfileError> {
    Worker::with_motor(profile, seed, timing(), DWELL_S)
}

pub fn geometry() -> ActionGeometry {
    ActionGeometry {
        start: [0.0, 0.0],
        object: [0.30, 0.20],
        area: [-0.10, 0.45],
    }
}

pub const RATE_HZ: f64 = 240.0;

/// Feeds the adapter the observed reach of `p` up to stroke time `until`, returning each
/// update's report and the observations.
pub fn adapt_reach(
    adapter: &mut Adapter,
    p: &Performance,
    g: &ActionGeometry,
    until: f64,
    seed: u64,
) -> (Vec<UpdateReport>, Vec<Observation>) {
    let start = p.path.start_s();
    let stroke = Stroke::toward(
        &timing(),
        &[g.object[0] - g.start[0], g.object[1] - g.start[1]],
    );
    let mut observer = Observer::new(0.001, 9, seed);
    let (mut ks, mut seen) = (Vec::new(), Vec::new());
    let mut k = 0;
    loop {
        let t = start + k as f64 / RATE_HZ;
        k += 1;
        if t - start > until || t > p.arrive_s {
            break;
        }
        if let Some(e) = observer.sample(t, p.path.position(t)) {
            let obs = Observation {
                t: e.t - start,
                to_go: vec![g.object[0] - e.position[0], g.object[1] - e.position[1]],
                velocity: e.velocity.to_vec(),
            };
            let r = adapter.observe_reporting(&stroke, &obs);
            ks.push(r);
            seen.push(obs);
        }
    }
    (ks, seen)
}

pub fn reach_stroke(g: &ActionGeometry) -> Stroke {
    Stroke::toward(
        &timing(),
        &[g.object[0] - g.start[0], g.object[1] - g.start[1]],
    )
}

pub fn adapter() -> Adapter {
    Adapter::new(2, AdaptConfig::default())
}

pub fn dist(a: Vec2, b: Vec2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
