#!/usr/bin/env python3
"""What SELFI's critic learned, by hazard: the advantage of `qbar_map.csv`
(`Qbar(s, pi(s))` minus the run's mean) grouped by what the state was near.

Usage: qbar_by_hazard.py [--radius 0.8] RUN_DIR [RUN_DIR ...]

For each training run directory of `selfi train --method selfi` it reads
`qbar_map.csv` and the scenario and placed objects from the header of
`trajectory.jsonl`, and puts every state in one group: `uneven_floor` when
the robot centre is on an uneven floor region, else the kind of the nearest
static element (`glass`, `wall`, `furniture`, `thin_legged`,
`small_object`) when its surface is within `--radius` metres, else `open`.
It prints, per group, the number of states and the mean advantage; a critic
that has learned what J cannot see puts glass, small objects and the mat
below the open floor. Standard library only (Python >= 3.11).
"""

import csv
import json
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import autonomy  # noqa: E402  (same folder)

GROUPS = ["uneven_floor", "glass", "small_object", "thin_legged", "furniture", "wall", "open"]


def inside(polygon, x, y):
    """Even-odd point-in-polygon test."""
    result = False
    n = len(polygon)
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            result = not result
    return result


def group_of(x, y, elements, mats, radius):
    if any(inside(m, x, y) for m in mats):
        return "uneven_floor"
    if not elements:
        return "open"
    kind, distance = min(((k, d((x, y))) for k, d in elements), key=lambda e: e[1])
    return kind if distance < radius else "open"


def analyse(run_dir, radius):
    run_dir = Path(run_dir)
    header = json.loads((run_dir / "trajectory.jsonl").open().readline())
    scenario = autonomy.load_scenario(header["scenario_source"])
    elements = autonomy.static_elements(
        scenario, header.get("obstacle_set", "none"), header.get("placed_objects")
    )
    mats = [f["polygon"] for f in scenario.get("floors", []) if f.get("uneven")]
    groups = {g: [] for g in GROUPS}
    with open(run_dir / "qbar_map.csv", newline="") as f:
        for row in csv.DictReader(f):
            x, y = float(row["x"]), float(row["y"])
            groups[group_of(x, y, elements, mats, radius)].append(float(row["advantage"]))
    return {g: (len(v), statistics.fmean(v) if v else None) for g, v in groups.items()}


def main(argv):
    radius = 0.8
    if "--radius" in argv:
        i = argv.index("--radius")
        radius = float(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    if not argv:
        raise SystemExit(__doc__)
    print("| run | " + " | ".join(GROUPS) + " |")
    print("|---|" + "---|" * len(GROUPS))
    for run in argv:
        result = analyse(run, radius)
        cells = [
            "–" if m is None else f"{m:+.2f} ({n})" for n, m in (result[g] for g in GROUPS)
        ]
        print(f"| {run} | " + " | ".join(cells) + " |")
    print(f"\nMean advantage Qbar - run mean (states); hazard = surface within {radius} m.")


if __name__ == "__main__":
    main(sys.argv[1:])
