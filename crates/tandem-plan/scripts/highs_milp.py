#!/usr/bin/env python3
"""An independent check of tandem's planner: every `tandem plan` JSON problem in a folder,
solved as the paper's robust MILP (eq. 7, the z/w dual of the budget set) by HiGHS; a problem
with "model": "schedule" as the scheduling MILP below.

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

Schedules (`cargo bench -p tandem-plan --bench schedule -- --json /tmp/schedules` writes them):
x[j][a] in {0,1}; for every pair that may share an agent or conflicts, y[i][j] in {0,1}
(1: i ends before j starts); for every job and state k, start and end potentials S[j][k],
E[j][k] >= 0; the makespan C. A state counts the human's deviations used so far: c full ones
(0..floor(gamma)) and, when gamma has a fraction f, whether the fractional one is used; inside
the box (gamma >= L) and in baseline mode there is one state and sigma is folded into the
human's durations (robust) or dropped (baseline). Minimise C subject to
    sum_a x[j][a] = 1,
    E[j][k] >= S[j][k] + sum_a d[j][a] x[j][a]                       (no deviation at j),
    E[j][c,f] >= S[j][c-1,f] + sum_a d[j][a] x[j][a] + sigma_j x[j][h]  (a full one, c >= 1),
    E[j][c,1] >= S[j][c,0] + sum_a d[j][a] x[j][a] + f sigma_j x[j][h]  (the fractional one),
    S[j][k] >= E[p][k] for p that j must follow,
    S[j][k] >= E[i][k] - M (1 - y[i][j]) (and the other way round with y[i][j] = 0) for
    conflicting pairs, and the same minus M (2 - x[i][a] - x[j][a]) for pairs on one agent a,
    C >= E[j][top];
jobs under way start at 0 on their agent, before every other job of it. For a fixed order the
smallest potentials are the longest paths with the deviations placed where they hurt most:
the budget set's worst case, path by path.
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


class Model:
    """One HiGHS MILP on one thread at the planner's gap: columns, rows, a timed solve."""

    def __init__(self):
        self.h = highspy.Highs()
        self.h.setOptionValue("output_flag", False)
        self.h.setOptionValue("threads", 1)
        self.h.setOptionValue("mip_rel_gap", GAP)
        self.h.setOptionValue("time_limit", TIME_LIMIT)
        self.cols = 0

    def add(self, cost, lo, hi, integer=False):
        """A new column; its index."""
        self.h.addVar(lo, hi)
        self.h.changeColCost(self.cols, cost)
        if integer:
            self.h.changeColIntegrality(self.cols, highspy.HighsVarType.kInteger)
        self.cols += 1
        return self.cols - 1

    def row(self, lo, hi, coefs):
        """lo <= sum of coefficient * column <= hi; a column named twice adds up."""
        merged = {}
        for c, v in coefs:
            merged[c] = merged.get(c, 0.0) + v
        idx = np.array(list(merged), dtype=np.int32)
        val = np.array(list(merged.values()), dtype=np.float64)
        self.h.addRow(lo, hi, len(idx), idx, val)

    def run(self):
        """The optimum, the solve's wall time and HiGHS's status."""
        began = time.perf_counter()
        self.h.run()
        took = time.perf_counter() - began
        status = self.h.modelStatusToString(self.h.getModelStatus())
        return self.h.getInfo().objective_function_value, took, status


def solve(problem):
    actions = problem["actions"]
    robots = len(actions[0]["robot_s"]) if actions else 0
    cur = problem.get("human_current") or {"remaining_s": 0.0, "sigma_s": 0.0}
    human_ok = [a["human_s"] is not None for a in actions]
    terms = (1 if problem.get("human_current") else 0) + sum(human_ok)
    gamma = math.sqrt(2.0 * math.log(1.0 / problem["epsilon"]) * terms)

    model = Model()
    add, row, inf = model.add, model.row, highspy.kHighsInf

    t = add(1.0, 0.0, inf)
    z = add(0.0, 0.0, inf)
    w0 = add(0.0, 0.0, inf)
    x = []
    for a in actions:
        options = {}
        if a["human_s"] is not None:
            options["h"] = add(0.0, 0.0, 1.0, True)
        for r, d in enumerate(a["robot_s"]):
            if d is not None:
                options[r] = add(0.0, 0.0, 1.0, True)
        x.append(options)
    w = [add(0.0, 0.0, inf) if ok else None for ok in human_ok]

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

    return model.run()


def solve_schedule(problem):
    actions = problem["actions"]
    n = len(actions)
    robots = len(actions[0]["robot_s"]) if actions else 0
    robust = problem["mode"] == "robust"
    names = [a["name"] for a in actions]
    terms = sum(a["human_s"] is not None for a in actions)
    gamma = math.sqrt(2.0 * math.log(1.0 / problem["epsilon"]) * terms)
    folded = not robust or gamma >= terms
    full, frac = (0, 0.0) if folded else (int(math.floor(gamma)), gamma - math.floor(gamma))
    flags = 2 if frac > 0 else 1
    states = (full + 1) * flags
    agents = ["h"] + list(range(robots))

    def durations(a):
        d = {}
        if a["human_s"] is not None:
            sigma = a.get("human_sigma_s", 0.0) if robust else 0.0
            d["h"] = (a["human_s"] + (sigma if folded else 0.0), 0.0 if folded else sigma)
        for r, v in enumerate(a["robot_s"]):
            if v is not None:
                d[r] = (v, 0.0)
        return d

    dur = [durations(a) for a in actions]
    under = [a.get("under_way") for a in actions]
    under = [None if u is None else ("h" if u == "human" else int(u[5:])) for u in under]
    after = [[names.index(p) for p in a.get("after", [])] for a in actions]
    conflict = set()
    for a, b in problem.get("conflicts", []):
        i, j = names.index(a), names.index(b)
        if i != j:
            conflict.add((min(i, j), max(i, j)))
    big = sum(max(m + s for m, s in d.values()) for d in dur) + 1.0

    model = Model()
    add, row, inf = model.add, model.row, highspy.kHighsInf

    c_max = add(1.0, 0.0, inf)
    x = []
    for j in range(n):
        options = {}
        for a in dur[j]:
            if under[j] is not None and a != under[j]:
                continue
            options[a] = add(0.0, 0.0, 1.0, True)
        x.append(options)
        row(1.0, 1.0, [(v, 1.0) for v in options.values()])
    start = [[add(0.0, 0.0, 0.0 if under[j] is not None else inf) for _ in range(states)] for j in range(n)]
    end = [[add(0.0, 0.0, inf) for _ in range(states)] for j in range(n)]
    for j in range(n):
        work = [(x[j][a], dur[j][a][0]) for a in x[j]]
        sigma = dur[j]["h"][1] if "h" in x[j] else 0.0
        for c in range(full + 1):
            for f in range(flags):
                k = c * flags + f
                row(0.0, inf, [(end[j][k], 1.0), (start[j][k], -1.0)] + [(v, -d) for v, d in work])
                if sigma > 0 and c >= 1:
                    row(0.0, inf, [(end[j][k], 1.0), (start[j][k - flags], -1.0)]
                        + [(v, -d) for v, d in work] + [(x[j]["h"], -sigma)])
                if sigma > 0 and f == 1:
                    row(0.0, inf, [(end[j][k], 1.0), (start[j][k - 1], -1.0)]
                        + [(v, -d) for v, d in work] + [(x[j]["h"], -frac * sigma)])
        row(0.0, inf, [(c_max, 1.0), (end[j][states - 1], -1.0)])
        for p in after[j]:
            for k in range(states):
                row(0.0, inf, [(start[j][k], 1.0), (end[p][k], -1.0)])
    for i in range(n):
        for j in range(i + 1, n):
            shared = [a for a in x[i] if a in x[j]]
            conflicting = (i, j) in conflict
            if not shared and not conflicting:
                continue
            if under[i] is not None and under[j] is not None:
                continue  # both started already
            if under[i] is not None:
                y = add(0.0, 1.0, 1.0, True)
            elif under[j] is not None:
                y = add(0.0, 0.0, 0.0, True)
            else:
                y = add(0.0, 0.0, 1.0, True)
            # i before j when y = 1, j before i when y = 0.
            for k in range(states):
                if conflicting:
                    row(-big, inf, [(start[j][k], 1.0), (end[i][k], -1.0), (y, -big)])
                    row(0.0, inf, [(start[i][k], 1.0), (end[j][k], -1.0), (y, big)])
                for a in shared:
                    row(-3.0 * big, inf, [(start[j][k], 1.0), (end[i][k], -1.0), (y, -big),
                                          (x[i][a], -big), (x[j][a], -big)])
                    row(-2.0 * big, inf, [(start[i][k], 1.0), (end[j][k], -1.0), (y, big),
                                          (x[i][a], -big), (x[j][a], -big)])
    return model.run()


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
        if problem.get("model") == "schedule":
            value, took, status = solve_schedule(problem)
        else:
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
