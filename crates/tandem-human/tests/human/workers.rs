//! Simulated workers: tempo, idling, determinism, the paths they play, custom profiles.

use crate::common::*;
use tandem_human::model::{Beta, DEFAULT_TOLERANCE_M};
use tandem_human::worker::{workers_from_toml, ActionGeometry, Performance, WorkerProfile};

/// Five actions in a row, each starting where the last ended.
fn shift(profile: WorkerProfile, seed: u64) -> Vec<Performance> {
    let mut worker = crate::common::worker(profile, seed).unwrap();
    let mut hand = [0.0, -0.1];
    let mut t = 0.0;
    (0..5)
        .map(|i| {
            let x = -0.3 + 0.15 * i as f64;
            let g = ActionGeometry {
                start: hand,
                object: [x, 0.3],
                area: [x + 0.05, 0.1],
            };
            let p = worker.perform(&g, t);
            hand = g.area;
            t = p.end_s + 0.2;
            p
        })
        .collect()
}

/// The nominal duration of the same action.
fn nominal(p: &Performance) -> f64 {
    let seg = p.path.segments();
    let (Some(first), Some(last)) = (seg.first(), seg.last()) else {
        panic!("empty path")
    };
    let from = first.state(first.start_s()).0;
    let at = seg[1].state(seg[1].start_s()).0;
    let to = last.state(last.end_s()).0;
    let m = tandem_human::model::ActionModel {
        reach: tandem_human::model::Stroke::toward(&timing(), &[at[0] - from[0], at[1] - from[1]]),
        dwell_s: action().dwell_s,
        carry: tandem_human::model::Stroke::toward(&timing(), &[to[0] - at[0], to[1] - at[1]]),
    };
    m.duration(&[Beta::NOMINAL; 2], DEFAULT_TOLERANCE_M)
}

fn ratios(ps: &[Performance]) -> Vec<f64> {
    ps.iter()
        .map(|p| (p.end_s - p.path.start_s()) / nominal(p))
        .collect()
}

#[test]
fn tempo_follows_the_profile() {
    for seed in 0..5 {
        for r in ratios(&shift(WorkerProfile::efficient(), seed)) {
            assert!((0.9..1.15).contains(&r), "efficient seed {seed}: {r}");
        }
        for r in ratios(&shift(WorkerProfile::lazy(), seed)) {
            assert!((1.95..3.1).contains(&r), "lazy seed {seed}: {r}");
        }
        // Efficient for two actions, then slower without warning.
        let tiring = ratios(&shift(WorkerProfile::tiring(), seed));
        assert!(
            tiring[..2].iter().all(|r| (0.9..1.15).contains(r)),
            "tiring seed {seed}: {tiring:?}"
        );
        assert!(
            tiring[2..].iter().all(|r| (1.95..2.7).contains(r)),
            "tiring seed {seed}: {tiring:?}"
        );
    }
}

#[test]
fn a_slacking_worker_idles_once_early_in_the_task() {
    for seed in 0..10 {
        let ps = shift(WorkerProfile::slacking(), seed);
        let long: Vec<usize> = ratios(&ps)
            .iter()
            .enumerate()
            .filter(|(_, r)| **r > 2.0)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(long.len(), 1, "seed {seed}: {:?}", ratios(&ps));
        assert!(
            (1..=2).contains(&long[0]),
            "seed {seed}: idled in action {}",
            long[0]
        );
        let p = &ps[long[0]];
        let idle = (p.end_s - p.path.start_s()) - nominal(p) * p.beta[0].time_scale;
        assert!((3.5..9.5).contains(&idle), "seed {seed}: idle {idle} s");
        // Mid-stroke: the hand stands still somewhere between its start and the object or area.
        let still = (0..2000)
            .map(|k| p.path.start_s() + k as f64 * 0.01)
            .filter(|t| *t < p.end_s)
            .filter(|t| {
                let v = p.path.state(*t).1;
                v[0] == 0.0 && v[1] == 0.0
            });
        assert!(
            still.count() as f64 * 0.01 > 3.5,
            "seed {seed}: the hand should stop for seconds"
        );
    }
}

#[test]
fn the_hand_reaches_the_object_and_the_area() {
    for p in shift(WorkerProfile::lazy(), 3) {
        let g_object = p.path.position(p.arrive_s);
        let seg = p.path.segments();
        let object = seg[1].state(seg[1].start_s()).0;
        assert!(dist(g_object, object) < 1e-12);
        let end = p.path.position(p.end_s + 1.0);
        let area = seg[2].state(seg[2].end_s()).0;
        assert!(dist(end, area) < 1e-12);
        // The path is continuous: no jumps between samples 1 ms apart.
        let mut last = p.path.position(p.path.start_s());
        let mut t = p.path.start_s();
        while t < p.end_s {
            t += 0.001;
            let now = p.path.position(t);
            assert!(dist(now, last) < 0.01, "jump at {t}");
            last = now;
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_worker() {
    assert_eq!(
        shift(WorkerProfile::slacking(), 9),
        shift(WorkerProfile::slacking(), 9)
    );
    assert_ne!(
        shift(WorkerProfile::slacking(), 9),
        shift(WorkerProfile::slacking(), 10)
    );
}

#[test]
fn custom_workers_come_from_the_scene_file() {
    let scene = r#"
        [task]
        root = "x"

        [workers.hesitant]
        tempo = [1.4, 1.6]
        delay_s = [0.1, 0.2]
        idle = { action = [0, 0], duration_s = [2.0, 2.0] }
    "#;
    let workers = workers_from_toml(scene).unwrap();
    let hesitant = workers["hesitant"].clone();
    assert_eq!(hesitant.noise_m, 0.001, "defaults apply");
    let ps = shift(hesitant, 1);
    assert!(
        ratios(&ps)[1..].iter().all(|r| (1.4..1.9).contains(r)),
        "{:?}",
        ratios(&ps)
    );

    let e = workers_from_toml("[workers.w]\ntempo = [2.0, 1.0]\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("workers.w: tempo must be [low, high]"),
        "{e}"
    );
    let e = workers_from_toml("[workers.w]\ntempo = [1.0, 2.0]\ntempi = 3\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("line 3, column 1: unknown field `tempi`"),
        "{e}"
    );
    assert!(workers_from_toml("[workers.w]\ntempo = [0.0, 1.0]\n").is_err());
    assert!(crate::common::worker(
        WorkerProfile {
            noise_m: f64::NAN,
            ..WorkerProfile::efficient()
        },
        0
    )
    .is_err());
}
