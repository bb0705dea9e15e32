#!/usr/bin/env python3
"""An independent check of tandem's planner: every `tandem plan` JSON problem in a folder,
solved as the paper's robust MILP (eq. 7, the z/w dual of the budget set) by HiGHS.

    pip install highspy==1.16.0
    cargo run --release -p tandem-plan --example sweep -- --json /tmp/instances
    python3 crates/tandem-plan/scripts/highs_milp.py /tmp/instances [GAP]

Variables: x[i][a] in {0,1} (agent a does action i), t, and for the budget set z >= 0 and
w_l >= 0. Minimise t subject to
    sum_a x[i][a] = 1                                 for every action i,
    sum_i d[i][r] x[i][r] <= t                        for every robot r,
    t0 + sum_i tbar_i x[i][h] + gamma z + sum_l w_l <= t,
    w_0 + z >= sigma_0,   w_i + z >= sigma_i x[i][h]  for the human's actions,
with gamma = sqrt(2 ln(1/eps) L), L = 1 + #actions the human can do. Prints, per instance, the
HiGHS optimum, its solve time, and the makespan tandem found (`tandem.csv`, which the sweep
writes beside the problems), and fails if they differ by more than the relative gap (default 1e-6,
the planner's; HiGHS is given the same gap).
"""
import json
import math
import pathlib
import sys
import time

import highspy
import numpy as np


GAP = 1e-6
TIME_LIMIT = 600.0


def solve(problem):
    actions = problem["actions"]
    robots = len(actions[0]["robot_s"]) if actions else 0
    cur = problem.get("human_current") or {"remaining_s": 0.0, "sigma_s": 0.0}
    human_ok = [a["human_s"] is not None for a in actions]
    terms = (1 if problem.get("human_current") else 0) + sum(human_ok)
    gamma = math.sqrt(2.0 * math.log(1.0 / problem["epsilon"]) * terms)

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_rel_gap", GAP)
    h.setOptionValue("time_limit", TIME_LIMIT)
    inf = highspy.kHighsInf
    col = 0

    def add(cost, lo, hi, integer=False):
        nonlocal col
        h.addVar(lo, hi)
        h.changeColCost(col, cost)
        if integer:
            h.changeColIntegrality(col, highspy.HighsVarType.kInteger)
        col += 1
        return col - 1

    t = add(1.0, 0.0, inf)
    z = add(0.0, 0.0, inf)
    w0 = add(0.0, 0.0, inf)
    x = []
    for a in actions:
        row = {}
        if a["human_s"] is not None:
            row["h"] = add(0.0, 0.0, 1.0, True)
        for r, d in enumerate(a["robot_s"]):
            if d is not None:
                row[r] = add(0.0, 0.0, 1.0, True)
        x.append(row)
    w = [add(0.0, 0.0, inf) if ok else None for ok in human_ok]

    def row(lo, hi, coefs):
        idx = np.array([c for c, _ in coefs], dtype=np.int32)
        val = np.array([v for _, v in coefs], dtype=np.float64)
        h.addRow(lo, hi, len(idx), idx, val)

    for row_vars in x:
        row(1.0, 1.0, [(c, 1.0) for c in row_vars.values()])
    for r in range(robots):
        coefs = [(x[i][r], a["robot_s"][r]) for i, a in enumerate(actions) if r in x[i]]
        row(-inf, 0.0, coefs + [(t, -1.0)])
    human = [(x[i]["h"], a["human_s"]) for i, a in enumerate(actions) if "h" in x[i]]
    human += [(z, gamma), (w0, 1.0)] + [(wi, 1.0) for wi in w if wi is not None]
    row(-inf, -cur["remaining_s"], human + [(t, -1.0)])
    row(cur["sigma_s"], inf, [(w0, 1.0), (z, 1.0)])
    for i, a in enumerate(actions):
        if w[i] is not None:
            row(0.0, inf, [(w[i], 1.0), (z, 1.0), (x[i]["h"], -a["human_sigma_s"])])

    start = time.perf_counter()
    h.run()
    took = time.perf_counter() - start
    status = h.modelStatusToString(h.getModelStatus())
    return h.getInfo().objective_function_value, took, status


def main():
    global GAP
    folder = pathlib.Path(sys.argv[1])
    if len(sys.argv) > 2:
        GAP = float(sys.argv[2])
    ours_of = {}
    for line in (folder / "tandem.csv").read_text().splitlines()[1:]:
        name, value = line.split(",")
        ours_of[name] = float(value)
    total, worst, bad = 0.0, 0.0, 0
    print("instance,highs_makespan_s,highs_s,tandem_makespan_s,agree")
    for path in sorted(folder.glob("*.json")):
        problem = json.loads(path.read_text())
        value, took, status = solve(problem)
        total += took
        worst = max(worst, took)
        ours = ours_of.get(path.stem)
        # HiGHS's own feasibility tolerance (1e-6 absolute) comes on top of the gap.
        agree = status == "Optimal" and ours is not None and abs(value - ours) <= GAP * value + 2e-6
        bad += 0 if agree else 1
        print(f"{path.stem},{value:.9f},{took:.4f},{ours:.9f},{agree}")
    print(f"HiGHS total {total:.3f} s, worst {worst:.3f} s, {bad} disagreements", file=sys.stderr)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
