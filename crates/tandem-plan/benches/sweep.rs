//! The planner over the sweep of random instances (see `benches/instances.rs`): for each
//! shape and seed, the solve time, nodes, and whether it was proven optimal. With `--json DIR`
//! it also writes each instance as `tandem plan` input (`DIR/NAME.json`) and the makespans found
//! (`DIR/tandem.csv`), for an independent MILP check (`scripts/highs_milp.py`).
//!
//! `cargo bench -p tandem-plan --bench sweep -- [--seeds N] [--time-limit S] [--gap G] [--only SHAPE] [--json DIR]`
//!
//! Prints one CSV row per instance, then for each shape the median and worst solve time.

mod instances;

use std::time::{Duration, Instant};

use tandem_plan::{solve_with, Mode, SolveOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seeds: u64 = value("--seeds").and_then(|s| s.parse().ok()).unwrap_or(3);
    let limit: f64 = value("--time-limit")
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let gap: f64 = value("--gap")
        .and_then(|s| s.parse().ok())
        .unwrap_or(tandem_plan::DEFAULT_GAP);
    let json_dir = value("--json");
    let only = value("--only");
    if let Some(dir) = &json_dir {
        std::fs::create_dir_all(dir).expect("creating the JSON folder");
    }
    let options = SolveOptions {
        time_limit: Some(Duration::from_secs_f64(limit)),
        max_nodes: usize::MAX,
        relative_gap: gap,
        ..SolveOptions::default()
    };
    let mut found = String::from("instance,makespan_s\n");
    let mut total = Duration::ZERO;
    let mut unproven = 0;
    let mut summary = Vec::new();
    println!("shape,seed,solve_ms,nodes,lagrangian_bounds,optimal,makespan_s,gap");
    for shape in instances::sweep_shapes() {
        if only
            .as_ref()
            .is_some_and(|o| !shape.label().contains(o.as_str()))
        {
            continue;
        }
        let mut times = Vec::new();
        for seed in 0..seeds {
            let problem = instances::instance(shape, seed, Mode::Robust);
            let start = Instant::now();
            let a = solve_with(&problem, options);
            let took = start.elapsed();
            total += took;
            times.push(took.as_secs_f64() * 1e3);
            unproven += usize::from(!a.optimal);
            println!(
                "{},{seed},{:.3},{},{},{},{:.9},{:.2e}",
                shape.label(),
                took.as_secs_f64() * 1e3,
                a.nodes,
                a.lagrangian_bounds,
                a.optimal,
                a.makespan_s,
                a.gap()
            );
            if let Some(dir) = &json_dir {
                let name = format!("{}_{seed}", shape.label().replace([' ', '='], "_"));
                std::fs::write(format!("{dir}/{name}.json"), to_json(&problem))
                    .expect("writing an instance");
                found.push_str(&format!("{name},{:.17e}\n", a.makespan_s));
            }
        }
        times.sort_by(f64::total_cmp);
        summary.push((
            shape.label(),
            times[times.len() / 2],
            times[times.len() - 1],
        ));
    }
    println!("\nshape,median_ms,worst_ms");
    for (label, median, worst) in summary {
        println!("{label},{median:.3},{worst:.3}");
    }
    if let Some(dir) = &json_dir {
        std::fs::write(format!("{dir}/tandem.csv"), found).expect("writing the makespans");
    }
    eprintln!(
        "total {:.3} s, {unproven} not proven optimal within {limit} s",
        total.as_secs_f64()
    );
}

/// The problem as `tandem plan` reads it.
fn to_json(p: &tandem_plan::Problem) -> String {
    let num = |x: f64| format!("{x:.17e}");
    let opt = |x: Option<f64>| x.map_or("null".to_string(), num);
    let actions: Vec<String> = p
        .actions()
        .iter()
        .map(|a| {
            let robots: Vec<String> = a.robot_s.iter().map(|d| opt(*d)).collect();
            format!(
                "{{\"name\":\"{}\",\"human_s\":{},\"human_sigma_s\":{},\"robot_s\":[{}]}}",
                a.name,
                opt(a.human.map(|h| h.mean_s)),
                num(a.human.map_or(0.0, |h| h.sigma_s)),
                robots.join(",")
            )
        })
        .collect();
    let current = p.human_current().map_or("null".to_string(), |c| {
        format!(
            "{{\"remaining_s\":{},\"sigma_s\":{}}}",
            num(c.mean_s),
            num(c.sigma_s)
        )
    });
    format!(
        "{{\"mode\":\"robust\",\"epsilon\":{},\"human_current\":{current},\"actions\":[{}]}}\n",
        num(p.epsilon()),
        actions.join(",")
    )
}
