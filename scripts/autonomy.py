#!/usr/bin/env python3
"""How much of each run the controller drove itself, from `trajectory.jsonl`.

Usage: autonomy.py [--json] RUN_DIR [RUN_DIR ...]

For each run directory written by `selfi eval` (or the `eval/` folder of a
`selfi train` run) it prints:

- the interventions by cause (`pedestrian_contact`, `stuck_in_contact`,
  `stuck`, `off_route`; `collision` under the older `every_contact` rule);
- the share of control steps the controller drove (not teleoperated);
- the share of the net progress along the route that the controller made:
  the route (from the logged scenario) is resampled every 5 cm, each step's
  pose is projected on it (searched near the previous projection, so the
  loop cannot jump), and the step's signed progress goes to whoever drove
  that step. A step that triggers an intervention counts as teleoperated;
- the net route progress (m) and the longest stretch of route progress
  made without help (m);
- the static contacts the controller made itself (the CO of the metrics:
  rising edges of the static-contact flag on steps that are not
  teleoperated), by what the robot's centre was nearest to: `wall`, `glass`,
  `furniture`, `thin_legged` (small objects on thin legs, e.g. chairs) or
  `small_object` (the rest, the small-obstacle set of the run included).
  Small objects are taken as placed from the header's `placed_objects`
  (format version 2); a version-1 log falls back to the scenario's
  un-jittered positions;
- the static contacts made while teleoperated (rising edges on
  teleoperated steps; the scripted teleoperator should make none).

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


def route_points(scenario):
    """The closed route resampled every SPACING metres."""
    waypoints = [tuple(map(float, p)) for p in scenario["route"]["waypoints"]]
    if waypoints[0] != waypoints[-1]:
        waypoints.append(waypoints[0])
    points = []
    for (ax, ay), (bx, by) in zip(waypoints[:-1], waypoints[1:]):
        n = max(2, int(math.hypot(bx - ax, by - ay) / SPACING))
        points.extend((ax + (bx - ax) * k / n, ay + (by - ay) * k / n) for k in range(n))
    return points


def segment_distance(p, a, b):
    (px, py), (ax, ay), (bx, by) = p, a, b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / length2))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


def shape_distance(p, shape):
    """Signed distance from p to a scenario shape (`box` or `circle`)."""
    cx, cy = shape["center"]
    if shape["type"] == "circle":
        return math.hypot(p[0] - cx, p[1] - cy) - shape["radius"]
    (w, h), a = shape["size"], shape.get("angle", 0.0)
    x, y = p[0] - cx, p[1] - cy
    x, y = math.cos(a) * x + math.sin(a) * y, -math.sin(a) * x + math.cos(a) * y
    qx, qy = abs(x) - w / 2, abs(y) - h / 2
    return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)


def static_elements(scenario, obstacle_set, placed=None):
    """(kind, distance function) for every static element present in the run.

    `placed` is the header's `placed_objects` (small objects after jitter);
    without it the scenario's small objects of the run's set are used."""
    elements = []
    for key, kind in (("walls", "wall"), ("glass", "glass")):
        for wall in scenario.get(key, []):
            pts = wall["points"]
            for a, b in zip(pts[:-1], pts[1:]):
                elements.append((kind, lambda p, a=a, b=b: segment_distance(p, a, b)))
    for item in scenario.get("furniture", []):
        elements.append(("furniture", lambda p, s=item["shape"]: shape_distance(p, s)))
    if placed is not None:
        for item in placed:
            elements.append((item["kind"], lambda p, s=item["shape"]: shape_distance(p, s)))
        return elements
    for item in scenario.get("small_objects", []):
        if item.get("set", "always") not in ("always", obstacle_set):
            continue
        kind = "thin_legged" if item.get("thin_legged") else "small_object"
        elements.append((kind, lambda p, s=item["shape"]: shape_distance(p, s)))
    return elements


def load_scenario(source):
    try:
        return json.loads(source)
    except json.JSONDecodeError:
        return tomllib.loads(source)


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
    scenario = load_scenario(header["scenario_source"])
    points = route_points(scenario)
    placed = header.get("placed_objects")  # None: version 1, or not listed
    elements = static_elements(scenario, header.get("obstacle_set", "none"), placed)
    teleop_contacts = 0
    contacts = {}
    in_contact = False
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
        touching = record["contacts"]["static"]
        if touching and not in_contact and not record["teleoperated"] and elements:
            kind = min(elements, key=lambda e: e[1]((x, y)))[0]
            contacts[kind] = contacts.get(kind, 0) + 1
        if touching and not in_contact and record["teleoperated"]:
            teleop_contacts += 1
        in_contact = touching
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
        "static_contacts": contacts,
        "teleoperated_static_contacts": teleop_contacts,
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
            f"{r['route_progress_m']:.0f} m route progress; longest unaided {r['longest_unaided_m']:.1f} m; "
            f"static contacts: {', '.join(f'{k} {v}' for k, v in sorted(r['static_contacts'].items())) or 'none'}; "
            f"while teleoperated: {r['teleoperated_static_contacts']}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
