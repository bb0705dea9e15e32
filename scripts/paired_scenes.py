#!/usr/bin/env python3
"""Paired comparison of two scenes' `tandem compare --csv` files, episode by episode.

    python3 scripts/paired_scenes.py A.csv B.csv

Rows are matched on (worker, planner, seed): the same seeded worker on two scenes (one arm and
two, say, of one generated line). For each worker and planner it prints the mean of B - A
completion time with its 95% interval (Student's t), and B's wins, ties and losses (a win: B
faster by more than 1 ms). Only pairs where both episodes completed count; the pairs left out
are reported. Standard library only.
"""

import csv
import math
import statistics
import sys

# Two-sided 95% Student t quantiles by degrees of freedom (beyond 30: the normal's 1.96).
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
       2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
       2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def rows(path):
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    return {(r["worker"], r["planner"], r["seed"]): r for r in csv.DictReader(lines)}


def main(a_path, b_path):
    a, b = rows(a_path), rows(b_path)
    cells = sorted({(w, p) for (w, p, _) in a} & {(w, p) for (w, p, _) in b},
                   key=lambda c: (c[0], c[1]))
    print(f"B - A completion time, s (A = {a_path}, B = {b_path}):")
    for worker, planner in cells:
        diffs, left_out = [], 0
        for key, ra in a.items():
            rb = b.get(key)
            if key[:2] != (worker, planner) or rb is None:
                continue
            if ra["completed"] != "true" or rb["completed"] != "true":
                left_out += 1
                continue
            diffs.append(float(rb["completion_s"]) - float(ra["completion_s"]))
        n = len(diffs)
        if n < 2:
            print(f"  {worker:<10} {planner:<9} too few pairs ({n})")
            continue
        mean = statistics.fmean(diffs)
        half = (T95[n - 2] if n - 1 <= len(T95) else 1.96) * statistics.stdev(diffs) / math.sqrt(n)
        wins = sum(d < -1e-3 for d in diffs)
        losses = sum(d > 1e-3 for d in diffs)
        print(f"  {worker:<10} {planner:<9} {mean:+7.2f}  95% CI [{mean - half:+6.2f}, "
              f"{mean + half:+6.2f}]  B wins {wins:>3}  ties {n - wins - losses:>3}  "
              f"losses {losses:>3}  (n = {n}, {left_out} pairs left out: incomplete)")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: paired_scenes.py A.csv B.csv")
    main(sys.argv[1], sys.argv[2])
