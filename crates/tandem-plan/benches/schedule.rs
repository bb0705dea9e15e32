//! The scheduling search (`tandem_plan::schedule`) over seeded random lines shaped like the
//! task trees Tandem plans: stages in sequence, each a few actions in parallel, some pairs in
//! conflict (a shared object), the person 0.5–2 s into an action of the first stage (and on odd
//! seeds robot 0 into another, when it can be). Human
//! durations 1.5–3 s with σ 0.1–0.8 s, robots 2–8 s (each able with probability 0.8), robust
//! mode at the paper's ε = 0.005 (the box up to 10 human terms, the budget set beyond).
//!
//! `cargo bench -p tandem-plan --bench schedule -- [--seeds N] [--json DIR]`
//!
//! Prints one CSV row per instance (search time, nodes, optimal), then per shape the median
//! and worst time. With `--json DIR` it writes each instance as `tandem plan` input and the
//! makespans found (`DIR/tandem.csv`) for `scripts/highs_milp.py`.

use std::time::Instant;

use tandem_plan::{
    schedule, Agent, Job, Mode, PlanAction, ScheduleProblem, UncertainDuration, DEFAULT_EPSILON,
};

/// A seeded LCG: reproducible, no dependency.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A line of `jobs` actions in stages of 1–3, for `robots` robots.
fn line(jobs: usize, robots: usize, seed: u64) -> (Vec<Job>, Vec<(usize, usize)>) {
    let mut rng = Lcg(seed
        .wrapping_mul(2654435761)
        .wrapping_add(jobs as u64 * 31 + robots as u64));
    let mut out: Vec<Job> = Vec::new();
    let mut stage: Vec<usize> = Vec::new();
    let mut previous: Vec<usize> = Vec::new();
    let mut conflicts = Vec::new();
    for j in 0..jobs {
        if stage.len() > (rng.next() * 3.0) as usize {
            previous = std::mem::take(&mut stage);
        }
        let human = (rng.next() < 0.9 || j == 0).then(|| UncertainDuration {
            mean_s: rng.range(1.5, 3.0),
            sigma_s: rng.range(0.1, 0.8),
        });
        let mut robot_s: Vec<Option<f64>> = (0..robots)
            .map(|_| (rng.next() < 0.8).then(|| rng.range(2.0, 8.0)))
            .collect();
        if human.is_none() && robot_s.iter().all(Option::is_none) {
            robot_s[0] = Some(rng.range(2.0, 8.0));
        }
        // A conflict now and then with an earlier action of another stage.
        if j > 2 && rng.next() < 0.25 {
            let k = (rng.next() * (j - 1) as f64) as usize;
            if !stage.contains(&k) {
                conflicts.push((k, j));
            }
        }
        out.push(Job {
            action: PlanAction {
                name: format!("a{j:02}"),
                human,
                robot_s,
            },
            after: if j == 0 { Vec::new() } else { previous.clone() },
            under_way: None,
        });
        stage.push(j);
    }
    // The person is into the first action; on odd seeds robot 0 into the second, when it
    // follows nothing and the robot can do it.
    if let Some(first) = out.first_mut() {
        if let Some(h) = first.action.human.as_mut() {
            h.mean_s = rng.range(0.5, 2.0);
            first.under_way = Some(Agent::Human);
        }
    }
    if let Some(second) = out.get_mut(1).filter(|_| seed % 2 == 1) {
        if second.after.is_empty() {
            if let Some(d) = second.action.robot_s[0].as_mut() {
                *d = rng.range(0.5, 3.0);
                second.under_way = Some(Agent::Robot(0));
            }
        }
    }
    (out, conflicts)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let seeds: u64 = value("--seeds").and_then(|s| s.parse().ok()).unwrap_or(20);
    let json_dir = value("--json");
    if let Some(dir) = &json_dir {
        std::fs::create_dir_all(dir).expect("creating the JSON folder");
    }
    let mut found = String::from("instance,makespan_s\n");
    let mut summary = Vec::new();
    let mut unproven = 0;
    println!("shape,seed,search_ms,nodes,optimal,makespan_s,gap");
    for (jobs, robots) in [(5, 1), (5, 2), (8, 1), (8, 2), (12, 1), (12, 2), (20, 2)] {
        let label = format!("n={jobs} R={robots}");
        let mut times = Vec::new();
        for seed in 0..seeds {
            let (list, conflicts) = line(jobs, robots, seed);
            let problem = ScheduleProblem::new(Mode::Robust, DEFAULT_EPSILON, list, &conflicts)
                .expect("a valid line");
            let start = Instant::now();
            let s = schedule(&problem);
            let took = start.elapsed().as_secs_f64() * 1e3;
            times.push(took);
            unproven += usize::from(!s.optimal);
            let gap = (s.makespan_s - s.bound_s) / s.makespan_s.max(1e-12);
            println!(
                "{label},{seed},{took:.3},{},{},{:.9},{gap:.2e}",
                s.nodes, s.optimal, s.makespan_s
            );
            if let Some(dir) = &json_dir {
                let name = format!("schedule_n{jobs}_r{robots}_{seed}");
                std::fs::write(format!("{dir}/{name}.json"), to_json(&problem, &conflicts))
                    .expect("writing an instance");
                found.push_str(&format!("{name},{:.17e}\n", s.makespan_s));
            }
        }
        times.sort_by(f64::total_cmp);
        summary.push((label, times[times.len() / 2], times[times.len() - 1]));
    }
    println!("\nshape,median_ms,worst_ms");
    for (label, median, worst) in summary {
        println!("{label},{median:.3},{worst:.3}");
    }
    if let Some(dir) = &json_dir {
        std::fs::write(format!("{dir}/tandem.csv"), found).expect("writing the makespans");
    }
    eprintln!("{unproven} not proven optimal within the node limit");
}

/// The problem as `tandem plan` reads it.
fn to_json(p: &ScheduleProblem, conflicts: &[(usize, usize)]) -> String {
    let num = |x: f64| format!("{x:.17e}");
    let opt = |x: Option<f64>| x.map_or("null".to_string(), num);
    let name = |i: usize| format!("\"{}\"", p.jobs()[i].action.name);
    let jobs: Vec<String> = p
        .jobs()
        .iter()
        .map(|j| {
            let a = &j.action;
            let robots: Vec<String> = a.robot_s.iter().map(|d| opt(*d)).collect();
            let after: Vec<String> = j.after.iter().map(|&k| name(k)).collect();
            let under_way = j
                .under_way
                .map_or(String::new(), |w| format!(",\"under_way\":\"{w}\""));
            format!(
                "{{\"name\":\"{}\",\"human_s\":{},\"human_sigma_s\":{},\"robot_s\":[{}],\"after\":[{}]{under_way}}}",
                a.name,
                opt(a.human.map(|h| h.mean_s)),
                num(a.human.map_or(0.0, |h| h.sigma_s)),
                robots.join(","),
                after.join(",")
            )
        })
        .collect();
    let pairs: Vec<String> = conflicts
        .iter()
        .map(|&(a, b)| format!("[{},{}]", name(a), name(b)))
        .collect();
    format!(
        "{{\"mode\":\"robust\",\"model\":\"schedule\",\"epsilon\":{},\"actions\":[{}],\"conflicts\":[{}]}}\n",
        num(p.epsilon()),
        jobs.join(","),
        pairs.join(",")
    )
}
