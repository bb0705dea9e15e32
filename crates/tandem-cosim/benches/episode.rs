//! One whole `tandem run` of the desktop scene: setup (the robot loaded, the nominal model fitted
//! to the demonstrations, safety settings) and one episode, lazy worker, robust planner, seed 0,
//! safety as the scene says (PFL). Real-time factor = the episode's simulated seconds (printed
//! once) / the time measured. Also the episode alone under each safety mode, to price safety;
//! the safety forecast of the scene; and each plan's time (the robot's durations with their
//! forecasts, the human's estimate, the solve) over the robust planner's episodes of every
//! worker, printed as median and P95. And a compare sweep's unit, the four planners beside one
//! worker on one seed, run one after another and paired on one simulation.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use tandem_cosim::{run_episode, run_paired, warm_up, EpisodeConfig, Planner, SafetyMode, Setup};
use tandem_human::worker::WorkerProfile;

fn scene() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml")
}

fn bench(c: &mut Criterion) {
    let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 0);
    let setup = Setup::load(&scene()).expect("scene");
    let simulated = run_episode(&setup, &cfg).expect("episode").completion_s;
    eprintln!("the lazy/robust/seed 0 episode lasts {simulated:.2} simulated seconds");
    let mut group = c.benchmark_group("run");
    group.sample_size(20);
    group.bench_function("setup_and_episode", |b| {
        b.iter(|| {
            let setup = Setup::load(&scene()).expect("scene");
            run_episode(&setup, &cfg).expect("episode")
        })
    });
    group.bench_function("setup", |b| {
        b.iter(|| Setup::load(&scene()).expect("scene"))
    });
    for mode in SafetyMode::ALL {
        let mut s = setup.clone();
        s.set_safety_mode(mode).unwrap();
        let t = run_episode(&s, &cfg).expect("episode").completion_s;
        eprintln!("  with safety {}: {t:.2} simulated seconds", mode.name());
        group.bench_function(format!("episode_safety_{}", mode.name()), |b| {
            b.iter(|| run_episode(&s, &cfg).expect("episode"))
        });
    }
    group.bench_function("safety_forecast", |b| {
        b.iter(|| tandem_cosim::forecast::Forecast::new(&setup).expect("forecast"))
    });
    // A compare sweep's unit: the four planners beside one worker on one seed after the
    // worker's ten earlier cycles (as `compare` runs them), one after another and side by side
    // on one simulation (the same episodes).
    for worker in ["efficient", "slacking"] {
        let profile = WorkerProfile::named(worker).expect("preset");
        let first = EpisodeConfig::new(profile.clone(), Planner::Robust, 0);
        let earlier = warm_up(&setup, &first, 10).expect("earlier cycles");
        let cfgs: Vec<_> = Planner::ALL
            .iter()
            .map(|&p| EpisodeConfig::new(profile.clone(), p, 0).after(earlier.clone()))
            .collect();
        group.bench_function(format!("planners_{worker}_alone"), |b| {
            b.iter(|| {
                cfgs.iter()
                    .map(|c| run_episode(&setup, c).expect("episode"))
                    .collect::<Vec<_>>()
            })
        });
        group.bench_function(format!("planners_{worker}_paired"), |b| {
            b.iter(|| run_paired(&setup, &cfgs).expect("episodes"))
        });
    }
    group.finish();
    plan_times(&setup);
}

/// Every plan's wall time over 20 seeds of each worker with the robust planner, under PFL and
/// SSM: the median and P95 (criterion times closures; a plan is a step inside an episode).
fn plan_times(setup: &Setup) {
    for mode in [SafetyMode::Pfl, SafetyMode::Ssm] {
        let mut s = setup.clone();
        s.set_safety_mode(mode).unwrap();
        let mut times: Vec<f64> = Vec::new();
        for worker in WorkerProfile::PRESETS {
            for seed in 0..20 {
                let profile = WorkerProfile::named(worker).expect("preset");
                let cfg = EpisodeConfig::new(profile, Planner::Robust, seed);
                times.extend(run_episode(&s, &cfg).expect("episode").plan_times_s);
            }
        }
        times.sort_by(f64::total_cmp);
        let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize] * 1e3;
        eprintln!(
            "plan time under {}: {} plans, median {:.3} ms, P95 {:.3} ms, max {:.3} ms",
            mode.name(),
            times.len(),
            at(0.5),
            at(0.95),
            at(1.0)
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
