"""Two policies in the planner's seat on the desk, over 20 seeds: one that chooses at random
among what the robot may do (waiting included), and one that answers Tandem's own planner.

    python python/examples/policies.py [WORKER] [SEEDS]
"""

import statistics
import sys

import numpy as np

from tandem.gym import AssemblyEnv


def mean_interval(values):
    """The mean and the half-width of its 95 % Student-t interval."""
    from statistics import NormalDist

    n = len(values)
    m = statistics.fmean(values)
    # Student's t quantile for n − 1 degrees of freedom (Cornish–Fisher, close from n = 5).
    z = NormalDist().inv_cdf(0.975)
    df = n - 1
    t = z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
    return m, t * statistics.stdev(values) / n**0.5


def run(env, seeds, policy):
    completions = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(info))
            if terminated or truncated:
                completions.append(info["completion_s"])
                break
    return completions


def main():
    worker = sys.argv[1] if len(sys.argv) > 1 else "lazy"
    seeds = range(int(sys.argv[2]) if len(sys.argv) > 2 else 20)
    env = AssemblyEnv("scenes/desktop_assembly.toml", worker=worker)
    rng = np.random.default_rng(0)
    random = lambda info: rng.choice(np.flatnonzero(info["action_mask"]))  # noqa: E731
    planner = lambda info: info["planned"]  # noqa: E731
    results = {}
    for name, policy in [("random", random), ("planner", planner)]:
        results[name] = run(env, seeds, policy)
        m, half = mean_interval(results[name])
        n = len(seeds)
        print(f"{worker:<9} {name:<8} mean completion {m:6.2f} s ± {half:.2f} (95 %, {n} seeds)")
    # The same seeds: the same person, so the comparison is paired.
    diff = [r - p for r, p in zip(results["random"], results["planner"])]
    m, half = mean_interval(diff)
    wins = sum(d > 1e-3 for d in diff)
    losses = sum(d < -1e-3 for d in diff)
    print(
        f"{worker:<9} random − planner {m:+.2f} s ± {half:.2f}; "
        f"planner faster on {wins}, slower on {losses} of {len(diff)} seeds"
    )


if __name__ == "__main__":
    main()
