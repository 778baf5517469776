#!/usr/bin/env python3
"""Run and summarise a grid of online-training runs (methods x seeds).

Usage:
  online_grid.py run --out DIR --scenario env1 --seeds 0 1 2 \\
      --init POLICY --pednet PEDNET --data DATA [--laps 15] [--eval-laps 5] \\
      [--jobs 2] [--selfi target/release/selfi] CELL [CELL ...]
  online_grid.py report [DIR ...] [--saved SEEDS.csv ...] [--reference CELL]
      [--out TABLE_DIR]

A CELL is `NAME=METHOD[:CONFIG.toml]`: `selfi=selfi`, `ft=sacson-ft`,
`ft-matched=sacson-ft-matched`, `no-prev=selfi:grids/ablations/no_previous_action.toml`, `NAME=eval` for the
starting policy evaluated without training (`selfi eval --controller
checkpoint:POLICY`, the same evaluation laps and seed), or `NAME=sampling`
for the sampling-based motion planner with the true goal pose (`*`).

`run` starts each cell x seed as its own `selfi train` (or `selfi eval`)
process, at most `--jobs` at a time, in `DIR/NAME/sS`; a cell whose run
directory already holds its report (`report.json`, or `summary.json` for
`eval`) is skipped, so a killed grid resumes where it stopped (a half-done
cell is started afresh). Each run's stdout and stderr go to `DIR/NAME/sS.log`.

`report` reads the run directories alone and writes into `--out` (default:
the first DIR):
- `table.md` and `table.csv`: per cell, the evaluation metrics (mean over
  the 5 evaluation laps of each seed, then mean and Student 95 % CI over
  seeds), static contacts by kind from `scripts/autonomy.py`, and the
  interventions per training lap;
- `curves.svg`: interventions per training lap, mean and a band of one
  standard deviation over seeds, one line per cell (the paper's Fig. 5);
- `seeds.csv`: one row per cell and seed (the per-seed means and the
  training curve), small enough to commit: `--saved seeds.csv` reads it back
  in place of run directories, so a table survives the runs being deleted
  (a cell and seed found in both is taken from the run directory);
- with `--reference CELL`: each other cell minus CELL, paired by seed (only
  the seeds both have), mean and Student 95 % CI of the differences.

Standard library only (Python >= 3.11).
"""

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import autonomy  # noqa: E402  (same folder)

METRICS = ["IDV", "NCO", "UFS", "CP", "CO", "Int", "SPL", "STL", "driven_share"]
LOWER_IS_BETTER = {"IDV", "NCO", "UFS", "CP", "CO", "Int"}
KINDS = ["glass", "small_object", "thin_legged", "furniture", "wall"]
CAUSES = ["pedestrian_contact", "stuck_in_contact", "stuck", "off_route", "collision"]

# Student t quantiles t_{0.975, n-1} for n = 2..30.
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201,
        2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074,
        2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045]


def ci95(values):
    """(mean, half-width of Student's 95 % interval); half-width None for n < 2."""
    values = [v for v in values if v is not None and not math.isnan(v)]
    if not values:
        return None, None
    m = statistics.fmean(values)
    if len(values) < 2:
        return m, None
    t = T975[min(len(values), 30) - 2]
    return m, t * statistics.stdev(values) / math.sqrt(len(values))


def parse_cell(text):
    name, _, spec = text.partition("=")
    if not name or not spec:
        raise SystemExit(f"cell `{text}`: expected NAME=METHOD[:CONFIG.toml] or NAME=eval")
    method, _, config = spec.partition(":")
    if config and not Path(config).is_file():
        raise SystemExit(f"cell `{text}`: config file {config} does not exist")
    return name, method, config or None


def run_command(args, method, config, seed, run_dir):
    exe = args.selfi
    if method in ("eval", "sampling"):
        controller = "sampling" if method == "sampling" else f"checkpoint:{args.init}"
        cmd = [exe, "eval", "--scenario", args.scenario, "--controller", controller,
               "--laps", str(args.eval_laps), "--seed", str(seed), "--out", str(run_dir)]
    else:
        cmd = [exe, "train", "--scenario", args.scenario, "--method", method,
               "--init", args.init, "--pednet", args.pednet, "--laps", str(args.laps),
               "--eval-laps", str(args.eval_laps), "--seed", str(seed), "--out", str(run_dir)]
        if args.data:
            cmd += ["--data", args.data]
    if config:
        cmd += ["--config", config]
    return cmd


def finished(method, run_dir):
    evaluation = method in ("eval", "sampling")
    return (run_dir / ("summary.json" if evaluation else "report.json")).is_file()


def run_grid(args):
    out = Path(args.out)
    cells = [parse_cell(c) for c in args.cells]
    jobs = []
    # Seed-major order, so that a grid stopped early has every cell on the
    # same seeds.
    for seed in args.seeds:
        for name, method, config in cells:
            run_dir = out / name / f"s{seed}"
            if finished(method, run_dir):
                print(f"skip {name} s{seed} (done)")
                continue
            jobs.append((name, method, config, seed, run_dir))
    started = time.monotonic()
    done = 0

    def one(job):
        nonlocal done
        name, method, config, seed, run_dir = job
        if run_dir.exists():
            # A half-done cell: start afresh (the run refuses a used directory).
            for p in sorted(run_dir.rglob("*"), reverse=True):
                p.unlink() if p.is_file() else p.rmdir()
            run_dir.rmdir()
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        cmd = run_command(args, method, config, seed, run_dir)
        t0 = time.monotonic()
        with open(run_dir.parent / f"s{seed}.log", "w") as log:
            log.write(" ".join(cmd) + "\n")
            log.flush()
            rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT,
                                 env={**os.environ, "NO_COLOR": "1"})
        done += 1
        elapsed = time.monotonic() - started
        eta = elapsed / done * (len(jobs) - done)
        status = "ok" if rc == 0 else f"FAILED (exit {rc}, see {run_dir.parent}/s{seed}.log)"
        print(f"[{done}/{len(jobs)}] {name} s{seed}: {status} in {time.monotonic() - t0:.0f} s"
              f" (ETA {eta / 60:.0f} min)", flush=True)
        return rc

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        codes = list(pool.map(one, jobs))
    return 0 if all(c == 0 for c in codes) else 1


def eval_dir(run_dir):
    return run_dir / "eval" if (run_dir / "eval").is_dir() else run_dir


def lap_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    if text in ("", None):
        return None
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    return float(text)


def seed_means(run_dir):
    """Per-metric mean over the evaluation laps of one run, contacts by kind, curve."""
    rows = lap_rows(eval_dir(run_dir) / "laps.csv")
    means = {}
    for m in METRICS:
        values = [number(r.get(m)) for r in rows]
        values = [v for v in values if v is not None]
        means[m] = statistics.fmean(values) if values else None
    report = autonomy.analyse(eval_dir(run_dir))
    laps = max(1, len(rows))
    for kind in KINDS:
        means[f"CO_{kind}"] = report["static_contacts"].get(kind, 0) / laps
    for cause in CAUSES:
        means[f"Int_{cause}"] = report["interventions"].get(cause, 0) / laps
    curve = None
    train_laps = run_dir / "laps.csv"
    if (run_dir / "report.json").is_file() and train_laps.is_file():
        curve = [number(r["Int"]) for r in lap_rows(train_laps) if r.get("completed") == "true"]
    return means, curve


def collect(dirs, saved=()):
    """{cell: {"seeds": [...], "means": [dict], "curves": [list]}} over the grid dirs
    and saved `seeds.csv` files."""
    cells = {}
    for d in map(Path, dirs):
        for cell in sorted(p for p in d.iterdir() if p.is_dir()):
            for run in sorted(p for p in cell.iterdir() if p.is_dir()):
                if not (eval_dir(run) / "laps.csv").is_file():
                    continue
                means, curve = seed_means(run)
                entry = cells.setdefault(cell.name, {"seeds": [], "means": [], "curves": []})
                entry["seeds"].append(run.name)
                entry["means"].append(means)
                entry["curves"].append(curve)
    for path in saved:
        for row in lap_rows(path):
            entry = cells.setdefault(row["cell"], {"seeds": [], "means": [], "curves": []})
            if row["seed"] in entry["seeds"]:
                continue
            entry["seeds"].append(row["seed"])
            entry["means"].append({k: number(v) for k, v in row.items()
                                   if k not in ("cell", "seed", "curve")})
            curve = row.get("curve") or ""
            entry["curves"].append([float(v) for v in curve.split()] or None)
    for entry in cells.values():
        order = sorted(range(len(entry["seeds"])), key=lambda i: seed_number(entry["seeds"][i]))
        for key in ("seeds", "means", "curves"):
            entry[key] = [entry[key][i] for i in order]
    return cells


def seed_number(name):
    return int(name[1:]) if name[1:].isdigit() else name


def curves(entry):
    return [c for c in entry["curves"] if c]


def write_seeds_csv(cells, columns, path):
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["cell", "seed"] + columns + ["curve"])
        writer.writeheader()
        for name, entry in cells.items():
            for seed, means, curve in zip(entry["seeds"], entry["means"], entry["curves"]):
                row = {"cell": name, "seed": seed,
                       "curve": " ".join(f"{v:g}" for v in curve) if curve else ""}
                row.update({m: ("" if means.get(m) is None else f"{means[m]:.6g}")
                            for m in columns})
                writer.writerow(row)


def paired_lines(cells, reference, columns, digits):
    """Each cell minus `reference`, paired by seed."""
    if reference not in cells:
        raise SystemExit(f"--reference {reference}: no such cell (have {', '.join(cells)})")
    ref = dict(zip(cells[reference]["seeds"], cells[reference]["means"]))
    lines = ["", f"Paired by seed, each cell minus {reference} (mean ± Student 95 % CI of the "
             "per-seed differences; n = seeds both cells have):", "",
             "| cell | n | " + " | ".join(columns) + " |", "|---|---|" + "---|" * len(columns)]
    for name, entry in cells.items():
        if name == reference:
            continue
        pairs = [(m, ref[s]) for s, m in zip(entry["seeds"], entry["means"]) if s in ref]
        if not pairs:
            continue
        text = []
        for c in columns:
            diffs = [a[c] - b[c] for a, b in pairs if a.get(c) is not None and b.get(c) is not None]
            text.append(fmt(*ci95(diffs), digits[c]) if diffs else "–")
        lines.append(f"| {name} | {len(pairs)} | " + " | ".join(text) + " |")
    return lines


def fmt(mean, half, digits):
    if mean is None:
        return "–"
    return f"{mean:.{digits}f}" + ("" if half is None else f" ± {half:.{digits}f}")


def write_report(cells, out, reference=None):
    out.mkdir(parents=True, exist_ok=True)
    columns = METRICS + [f"CO_{k}" for k in KINDS] + [f"Int_{c}" for c in CAUSES]
    digits = {m: (2 if m in ("SPL", "STL", "driven_share") else 1) for m in columns}
    write_seeds_csv(cells, columns, out / "seeds.csv")
    lines = ["| cell | seeds | " + " | ".join(columns) + " |",
             "|---|---|" + "---|" * len(columns)]
    rows = []
    for name, entry in cells.items():
        stats = {m: ci95([s[m] for s in entry["means"]]) for m in columns}
        cells_text = [fmt(*stats[m], digits[m]) for m in columns]
        lines.append(f"| {name} | {len(entry['seeds'])} | " + " | ".join(cells_text) + " |")
        row = {"cell": name, "seeds": len(entry["seeds"])}
        for m in columns:
            row[f"{m}_mean"], row[f"{m}_ci95"] = stats[m]
        rows.append(row)
    lines.append("")
    lines.append("Mean over seeds ± half-width of Student's 95 % interval (each seed: the mean "
                 "of its evaluation laps). CO_kind: static contacts per lap by what was hit; "
                 "Int_cause: interventions per lap by trigger.")
    if reference:
        lines += paired_lines(cells, reference, columns, digits)
    lines.append("")
    lines.append("Interventions per training lap (mean over seeds):")
    lines.append("")
    for name, entry in cells.items():
        if curves(entry):
            n = min(len(c) for c in curves(entry))
            mean = [statistics.fmean(c[i] for c in curves(entry)) for i in range(n)]
            lines.append(f"- {name}: " + " ".join(f"{v:.1f}" for v in mean))
    (out / "table.md").write_text("\n".join(lines) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0].keys()) if rows else ["cell"])
        writer.writeheader()
        writer.writerows(rows)
    (out / "curves.svg").write_text(curves_svg(cells))
    print((out / "table.md").read_text())


def curves_svg(cells):
    """Interventions per training lap: mean line and a +-1 std band per cell."""
    series = []
    for name, entry in cells.items():
        runs = curves(entry)
        if not runs:
            continue
        n = min(len(c) for c in runs)
        mean = [statistics.fmean(c[i] for c in runs) for i in range(n)]
        std = [statistics.stdev([c[i] for c in runs]) if len(runs) > 1 else 0.0
               for i in range(n)]
        series.append((name, mean, std, len(runs)))
    w, h, left, bottom, top, right = 820, 420, 60, 50, 40, 230
    laps = max((len(s[1]) for s in series), default=1)
    ymax = max((m + s for _, mean, std, _ in series for m, s in zip(mean, std)), default=1.0)
    ymax = max(1.0, math.ceil(ymax))
    sx = lambda i: left + (w - left - right) * (i / max(1, laps - 1))  # noqa: E731
    sy = lambda v: h - bottom - (h - bottom - top) * (v / ymax)  # noqa: E731
    palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
               "#7f7f7f", "#bcbd22", "#17becf"]
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{left}" y="22" font-size="15">Interventions per training lap '
           f'(mean ± 1 std over seeds)</text>']
    for k in range(int(ymax) + 1):
        y = sy(k)
        out.append(f'<line x1="{left}" y1="{y:.1f}" x2="{w - right}" y2="{y:.1f}" '
                   f'stroke="#eee"/><text x="{left - 8}" y="{y + 4:.1f}" text-anchor="end">{k}</text>')
    for i in range(laps):
        out.append(f'<text x="{sx(i):.1f}" y="{h - bottom + 18}" text-anchor="middle">{i + 1}</text>')
    out.append(f'<text x="{(left + w - right) / 2}" y="{h - 12}" text-anchor="middle">training lap</text>')
    out.append(f'<line x1="{left}" y1="{sy(0):.1f}" x2="{w - right}" y2="{sy(0):.1f}" stroke="black"/>')
    out.append(f'<line x1="{left}" y1="{sy(0):.1f}" x2="{left}" y2="{sy(ymax):.1f}" stroke="black"/>')
    for k, (name, mean, std, n) in enumerate(series):
        c = palette[k % len(palette)]
        upper = [(sx(i), sy(m + s)) for i, (m, s) in enumerate(zip(mean, std))]
        lower = [(sx(i), sy(max(0.0, m - s))) for i, (m, s) in enumerate(zip(mean, std))]
        poly = " ".join(f"{x:.1f},{y:.1f}" for x, y in upper + lower[::-1])
        out.append(f'<polygon points="{poly}" fill="{c}" fill-opacity="0.15" stroke="none"/>')
        line = " ".join(f"{sx(i):.1f},{sy(m):.1f}" for i, m in enumerate(mean))
        out.append(f'<polyline points="{line}" fill="none" stroke="{c}" stroke-width="2"/>')
        y = top + 20 * k
        out.append(f'<line x1="{w - right + 12}" y1="{y}" x2="{w - right + 32}" y2="{y}" '
                   f'stroke="{c}" stroke-width="3"/><text x="{w - right + 38}" y="{y + 4}">'
                   f'{name} (n={n})</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run")
    run.add_argument("--out", required=True)
    run.add_argument("--scenario", default="env1")
    run.add_argument("--seeds", type=int, nargs="+", required=True)
    run.add_argument("--init", required=True)
    run.add_argument("--pednet", required=True)
    run.add_argument("--data")
    run.add_argument("--laps", type=int, default=15)
    run.add_argument("--eval-laps", type=int, default=5)
    run.add_argument("--jobs", type=int, default=2)
    run.add_argument("--selfi", default=str(HERE.parent / "target" / "release" / "selfi"))
    run.add_argument("cells", nargs="+")
    report = sub.add_parser("report")
    report.add_argument("dirs", nargs="*")
    report.add_argument("--saved", nargs="+", default=[], metavar="SEEDS_CSV")
    report.add_argument("--reference")
    report.add_argument("--out")
    args = parser.parse_args(argv)
    if args.command == "run":
        if not Path(args.selfi).is_file():
            raise SystemExit(f"--selfi {args.selfi}: no such binary (cargo build --release -p selfi)")
        return run_grid(args)
    if not args.dirs and not args.saved:
        raise SystemExit("report: give run directories, --saved seeds.csv files, or both")
    if not args.out and not args.dirs:
        raise SystemExit("report: --out is needed when only --saved files are given")
    cells = collect(args.dirs, args.saved)
    if not cells:
        raise SystemExit(f"no finished runs under {' '.join(args.dirs)}")
    write_report(cells, Path(args.out or args.dirs[0]), args.reference)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
