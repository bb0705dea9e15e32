//! One whole `tandem run` of the desktop scene: setup (the robot loaded, the nominal model fitted
//! to the demonstrations, safety settings) and one episode, lazy worker, robust planner, seed 0,
//! safety as the scene says (PFL). Real-time factor = the episode's simulated seconds (printed
//! once) / the time measured. Also the episode alone under each safety mode, to price safety.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use tandem_cosim::{run_episode, EpisodeConfig, Planner, SafetyMode, Setup};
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
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
