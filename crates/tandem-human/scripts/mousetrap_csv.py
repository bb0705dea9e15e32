"""Converts the mousetrap R package's example mouse-tracking data into `tandem fit`'s CSV.

    git clone https://github.com/PascalKieslich/mousetrap   # GPL-3: the data stay outside Tandem
    pip install pyreadr pandas
    python crates/tandem-human/scripts/mousetrap_csv.py mousetrap/data/mt_example_raw.rda mouse.csv
    tandem fit mouse.csv --per-trial

38 trials (two participants of Dale et al. 2007's categorisation task, 19 trials each) logged
at about 100 Hz. Times go from milliseconds to seconds and positions from pixels to pixels/1000
(used as metres: the fit does not depend on the unit), y flipped to point up; a timestamp that
repeats the previous one (or goes back before it) is dropped, the first kept: `tandem fit` would
drop the repeats itself and refuse time going backwards.
"""

import sys

import pyreadr


def numbers(cell):
    return [float(v) for v in str(cell).strip("[]").split(",")]


def main(rda, out):
    frame = pyreadr.read_r(rda)["mt_example_raw"]
    rows = ["trial,t,x,y"]
    for trial, row in frame.iterrows():
        t = numbers(row["timestamps_get_response"])
        x = numbers(row["xpos_get_response"])
        y = numbers(row["ypos_get_response"])
        last = None
        for ti, xi, yi in zip(t, x, y):
            if last is not None and ti <= last:
                continue
            last = ti
            rows.append(f"{trial},{(ti - t[0]) / 1000:.3f},{xi / 1000:.4f},{-yi / 1000:.4f}")
    with open(out, "w") as f:
        f.write("\n".join(rows) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:3])
