#!/usr/bin/env python3
"""A percept log as a real cell would record it, from one `tandem run --percepts` wrote.

Keeps what a cell's own sensors and robot controller give (the hand tracker's samples, the
camera's frames, the robots' verdicts), positions rounded to what they resolve (0.1 mm); drops the
robots' answers to the planner (a real log has none: `tandem replay` then plans with the
scene's own robot model), their raw readings and the skeleton frames (safety's, not the
planner's). Times keep 1 µs (the steps are 4.2 ms apart). Regenerate the shipped example with

    tandem run --worker efficient --seed 0 --percepts /tmp/full.jsonl
    python3 scripts/user_percepts.py /tmp/full.jsonl scenes/desktop_assembly.toml \
        > scenes/percepts/desk_efficient.jsonl
"""

import json
import sys


def rounded(x, digits):
    if isinstance(x, float):
        return round(x, digits)
    if isinstance(x, list):
        return [rounded(v, digits) for v in x]
    return x


def main(source, scene):
    with open(source) as f:
        lines = f.read().splitlines()
    header = json.loads(lines[0])
    header["answers"] = False
    # Relative to the log's folder (scenes/percepts/).
    header["scene"] = "../" + scene.split("/")[-1]
    print(json.dumps(header, separators=(",", ":")))
    for line in lines[1:]:
        step = json.loads(line)
        out = {"t": round(step["t"], 6), "hand": rounded(step["hand"], 4)}
        if "objects" in step:
            out["objects"] = [
                {"object": s["object"], "position": rounded(s["position"], 4)}
                for s in step["objects"]
            ]
        if "events" in step:
            out["events"] = [
                {k: rounded(v, 3) for k, v in e.items()} for e in step["events"]
            ]
        print(json.dumps(out, separators=(",", ":")))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: user_percepts.py RUN_LOG.jsonl SCENE.toml > USER_LOG.jsonl")
    main(sys.argv[1], sys.argv[2])
