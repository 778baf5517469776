#!/usr/bin/env python3
"""How much of each run the controller drove itself, from `trajectory.jsonl`.

Usage: autonomy.py [--json] RUN_DIR [RUN_DIR ...]

For each run directory written by `selfi eval` (or the `eval/` folder of a
`selfi train` run) it prints:

- the interventions by cause (`collision`, `off_route`, `stuck`);
- the share of control steps the controller drove (not teleoperated);
- the share of the net progress along the route that the controller made:
  the route (from the logged scenario) is resampled every 5 cm, each step's
  pose is projected on it (searched near the previous projection, so the
  loop cannot jump), and the step's signed progress goes to whoever drove
  that step. A step that triggers an intervention counts as teleoperated;
- the net route progress (m) and the longest stretch of route progress
  made without help (m).

The step share undersells a policy that needs slow recoveries; the progress
share says how much of the lap it drove. Standard library only (Python >=
3.11 for `tomllib`). Format of the log: docs/formats/trajectory-log.md.
"""

import json
import math
import sys
import tomllib
from pathlib import Path

SPACING = 0.05  # m between resampled route points
BACK, AHEAD = 40, 80  # search window around the previous projection (points)


def route_points(scenario_source):
    """The closed route resampled every SPACING metres."""
    try:
        scenario = json.loads(scenario_source)
    except json.JSONDecodeError:
        scenario = tomllib.loads(scenario_source)
    waypoints = [tuple(map(float, p)) for p in scenario["route"]["waypoints"]]
    if waypoints[0] != waypoints[-1]:
        waypoints.append(waypoints[0])
    points = []
    for (ax, ay), (bx, by) in zip(waypoints[:-1], waypoints[1:]):
        n = max(2, int(math.hypot(bx - ax, by - ay) / SPACING))
        points.extend((ax + (bx - ax) * k / n, ay + (by - ay) * k / n) for k in range(n))
    return points


def nearest(points, x, y, candidates):
    return min(candidates, key=lambda i: (points[i][0] - x) ** 2 + (points[i][1] - y) ** 2)


def analyse(run_dir):
    path = Path(run_dir) / "trajectory.jsonl"
    lines = path.read_text().splitlines()
    if not lines:
        raise SystemExit(f"{path}: empty trajectory log")
    header = json.loads(lines[0])
    if "scenario_source" not in header:
        raise SystemExit(f"{path}: line 1 is not a trajectory header (no scenario_source)")
    points = route_points(header["scenario_source"])
    count = len(points)
    causes = {}
    steps = driven_steps = 0
    total = driven = 0  # route progress, in points
    stretch = longest = 0
    index = None
    for number, line in enumerate(lines[1:], start=2):
        record = json.loads(line)
        if "step" not in record:
            continue
        steps += 1
        cause = record.get("intervention")
        if cause:
            causes[cause] = causes.get(cause, 0) + 1
        helped = record["teleoperated"] or bool(cause)
        driven_steps += not helped
        x, y = record["pose"]["x"], record["pose"]["y"]
        if index is None:
            index = nearest(points, x, y, range(count))
            continue
        window = [(index + k) % count for k in range(-BACK, AHEAD + 1)]
        new = nearest(points, x, y, window)
        delta = (new - index + count // 2) % count - count // 2
        index = new
        total += delta
        if helped:
            stretch = 0
        else:
            driven += delta
            stretch = max(0, stretch + delta)
            longest = max(longest, stretch)
    if steps == 0:
        raise SystemExit(f"{path}: no step records")
    return {
        "run": str(run_dir),
        "interventions": causes,
        "steps": steps,
        "driven_step_share": driven_steps / steps,
        "route_progress_m": total * SPACING,
        "driven_progress_share": driven / total if total > 0 else 0.0,
        "longest_unaided_m": longest * SPACING,
    }


def main(argv):
    as_json = "--json" in argv
    runs = [a for a in argv if a != "--json"]
    if not runs:
        raise SystemExit(__doc__)
    results = [analyse(r) for r in runs]
    if as_json:
        print(json.dumps(results, indent=1))
        return
    for r in results:
        causes = ", ".join(f"{k} {v}" for k, v in sorted(r["interventions"].items())) or "none"
        print(
            f"{r['run']}: interventions {causes}; driven {100 * r['driven_step_share']:.0f} % of "
            f"{r['steps']} steps and {100 * r['driven_progress_share']:.0f} % of "
            f"{r['route_progress_m']:.0f} m route progress; longest unaided {r['longest_unaided_m']:.1f} m"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
