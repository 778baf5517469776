#!/usr/bin/env python3
"""Fleet benchmark (issue 12): N simulated robots driving in wall-clock time
(3 Hz, like the paper's robot) against one learner, all over Zenoh on
loopback, for a fixed time. Prints and writes (DIR/bench.json):

- updates per robot step (the learner's updates / the fleet's steps, against
  the schedule's ratio);
- publish-to-swap latency of weights: for each robot and each version it
  drove with, the wall-clock time from the learner seeing it published
  (learner `versions.csv`) to the robot's first step with it (robot
  `swaps.csv`); a robot takes new weights at a step boundary, so this
  includes up to one control period;
- resident memory (VmRSS) and open file descriptors of every process at the
  start (after a warm-up) and near the end: they must not grow;
- transitions lost: the robots' transitions sent against the learner's
  online transitions.

Usage (release build; the demo's CPU-preset policy and PedNet):

  cargo build --release -p selfi
  python3 scripts/bench_fleet.py --out runs/bench-fleet --robots 8 --minutes 10 \\
      --init assets/demo/sacson-cpu-f16.safetensors \\
      --pednet assets/demo/pednet.safetensors --data data/default

With `--outage-s 60` the learner is killed (SIGKILL) `--outage-at` seconds
into the run (after its first checkpoint), left down for that long, and
started again with `--resume`; the report then also counts, from the
learner's replay file, transitions lost and duplicated across the outage
(by robot id, episode and step).

Only the standard library is used.
"""

import argparse
import csv
import json
import os
import socket
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sample(pid):
    """(RSS in MiB, open file descriptors) of process `pid`, or None if gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            rss_kb = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
        fds = len(os.listdir(f"/proc/{pid}/fd"))
        return rss_kb / 1024.0, fds
    except (FileNotFoundError, ProcessLookupError, StopIteration):
        return None


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def replay_keys(path):
    """(robot_id, episode, step) of every transition in a replay file."""
    data = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    body = data[8 + n:]

    def column(name, fmt, size):
        start, end = header[name]["data_offsets"]
        raw = body[start:end]
        return struct.unpack(f"<{len(raw) // size}{fmt}", raw)

    return list(zip(column("robot_id", "I", 4), column("episode", "Q", 8), column("step", "Q", 8)))


def percentile(values, q):
    if not values:
        return None
    values = sorted(values)
    k = min(len(values) - 1, max(0, round(q * (len(values) - 1))))
    return values[k]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--robots", type=int, default=8)
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--rate-hz", type=float, default=3.0)
    p.add_argument("--init", required=True)
    p.add_argument("--pednet")
    p.add_argument("--data")
    p.add_argument("--method", default="selfi")
    p.add_argument("--selfi", default=str(HERE.parent / "target" / "release" / "selfi"))
    p.add_argument("--warmup", type=float, default=60.0, help="seconds before the first sample")
    p.add_argument("--outage-s", type=float, help="kill the learner for this long, then --resume")
    p.add_argument("--outage-at", type=float, default=60.0, help="seconds into the run")
    p.add_argument("--checkpoint-every", type=int,
                   help="learner checkpoint every this many fleet steps (default: the config's 900)")
    args = p.parse_args()

    if not Path(args.selfi).is_file():
        raise SystemExit(f"--selfi {args.selfi}: no such binary (cargo build --release -p selfi)")
    if args.out.exists() and any(args.out.iterdir()):
        raise SystemExit(f"--out {args.out}: exists and is not empty")
    args.out.mkdir(parents=True, exist_ok=True)
    seconds = args.minutes * 60.0
    config = args.out / "fleet.toml"
    config.write_text(
        "# written by scripts/bench_fleet.py\n"
        "robot_timeout_s = 600.0\n"
        + (f"checkpoint_every_steps = {args.checkpoint_every}\n" if args.checkpoint_every else "")
        + "\n"
        "[episode]\n"
        f"laps = 1000\nmax_time = {seconds:.1f}\n"
    )
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    fleet = "bench"
    common = ["--fleet", fleet, "--init", args.init, "--config", str(config)]
    learner_cmd = [args.selfi, "learner", "--listen", endpoint, "--robots", str(args.robots),
                   "--method", args.method, "--out", str(args.out / "learner")] + common
    if args.pednet:
        learner_cmd += ["--pednet", args.pednet]
    if args.data:
        learner_cmd += ["--data", args.data]
    logs = []

    def spawn(name, cmd):
        log = open(args.out / f"{name}.log", "w")
        logs.append(log)
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

    started = time.time()
    procs = {"learner": spawn("learner", learner_cmd)}
    for i in range(args.robots):
        procs[f"robot-{i}"] = spawn(f"robot-{i}", [
            args.selfi, "robot", "--connect", endpoint, "--robot-id", str(i),
            "--seed", str(100 + i), "--scenario", ["env1", "env2", "env3"][i % 3],
            "--rate-hz", str(args.rate_hz), "--out", str(args.out / f"robot-{i}")] + common)

    first = last = None
    deadline = started + seconds + 900
    outage = None
    while any(pr.poll() is None for pr in procs.values()):
        now = time.time()
        checkpoint = args.out / "learner" / "checkpoint.safetensors"
        if (args.outage_s and outage is None and now - started >= args.outage_at
                and checkpoint.is_file()):
            procs["learner"].kill()
            procs["learner"].wait()
            killed = time.time()
            time.sleep(args.outage_s)
            procs["learner"] = spawn("learner-resumed", learner_cmd + ["--resume"])
            outage = {"killed_at_s": round(killed - started, 1),
                      "down_s": round(time.time() - killed, 1)}
            continue
        if first is None and now - started >= args.warmup:
            first = {n: sample(pr.pid) for n, pr in procs.items()}
        if now - started <= seconds - 15:
            s = {n: sample(pr.pid) for n, pr in procs.items()}
            if all(v is not None for v in s.values()):
                last = s
        if now > deadline:
            for pr in procs.values():
                pr.kill()
            raise SystemExit("the fleet did not finish in time; see the logs in --out")
        time.sleep(2.0)
    wall = time.time() - started
    for log in logs:
        log.close()
    failed = [n for n, pr in procs.items() if pr.returncode != 0]
    if failed:
        raise SystemExit(f"failed: {', '.join(failed)}; see {args.out}/*.log")

    learner = json.loads((args.out / "learner" / "learner.json").read_text())
    published = {int(r["version"]): float(r["published_unix_s"])
                 for r in read_csv(args.out / "learner" / "versions.csv")}
    latencies = []
    sent = 0
    for i in range(args.robots):
        rdir = args.out / f"robot-{i}"
        robot = json.loads((rdir / "robot.json").read_text())
        sent += robot["robot"]["transitions_sent"]
        for r in read_csv(rdir / "swaps.csv"):
            v = int(r["version"])
            if v in published:
                latencies.append(float(r["swapped_unix_s"]) - published[v])
    fleet_steps = learner["fleet_steps"]
    result = {
        "robots": args.robots,
        "rate_hz": args.rate_hz,
        "minutes": args.minutes,
        "wall_s": round(wall, 1),
        "fleet_steps": fleet_steps,
        "updates": learner["updates"],
        "updates_per_robot_step": learner["updates"] / fleet_steps if fleet_steps else None,
        "online_transitions": learner["online_transitions"],
        "transitions_sent": sent,
        "transitions_lost": sent - learner["online_transitions"],
        "messages_dropped": learner["link"]["dropped"],
        "swap_latency_s": {
            "n": len(latencies),
            "median": statistics.median(latencies) if latencies else None,
            "p95": percentile(latencies, 0.95),
            "max": max(latencies) if latencies else None,
        },
        "memory_mib_and_fds": {
            n: {"start": first.get(n) if first else None, "end": last.get(n) if last else None}
            for n in procs
        },
    }
    keys = replay_keys(args.out / "learner" / "replay.safetensors")
    result["replay_transitions"] = len(keys)
    result["replay_duplicated"] = len(keys) - len(set(keys))
    result["replay_lost"] = sent - len(set(keys))
    result["undelivered"] = sum(
        json.loads((args.out / f"robot-{i}" / "robot.json").read_text())["undelivered"]
        for i in range(args.robots))
    if outage:
        result["outage"] = outage
    (args.out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    sys.exit(main())
