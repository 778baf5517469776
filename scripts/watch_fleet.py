#!/usr/bin/env python3
"""Watch a SELFI fleet over Zenoh: a live table of its robots and its learner.

Usage:
  watch_fleet.py --fleet NAME [--connect tcp/HOST:PORT ...] [--duration S]
                 [--once] [--until-finished] [--json] [--interval S]
  watch_fleet.py --self-test

A stock client of the fleet's Zenoh network (`pip install eclipse-zenoh==1.10.2`,
the version the Rust side is built with; nothing else is needed). It joins
as a Zenoh *client* of the learner's peer (or of the fleet's router), at
the learner's endpoint (default tcp/127.0.0.1:7447, multicast scouting off),
and subscribes to

  selfi/<fleet>/*/status          every robot's status (and the learner's)
  selfi/<fleet>/learner/status    the learner's status
  selfi/<fleet>/*/alive           liveliness tokens (robots and the learner)

and shows, per robot: steps, laps, interventions, actor version, robot time,
finished, alive; for the learner: updates, processed steps, latest version,
alive. It publishes nothing, declares no liveliness token and listens on no
port. Why a client: robots connect only to the learner and do not listen,
and a Zenoh peer does not forward between two other peers, so a peer here
would hear the learner alone; a peer routes for its clients, so a client
hears every robot through the learner.

Every message is decoded here, in pure Python (struct + json), by the rules
of docs/formats/messages.md: the size limits before anything is parsed, the
safetensors structure, `format`, `format_version`, the FNV-1a 64 checksum,
the metadata keys, `schema_version`, the kind, the canonical integers, the
tensor table of the kind (dtypes, shapes, finite floats, 0/1 flags), the
fleet and the key the message arrived on. A message that fails a check is
skipped, counted under the check's name (`wire_checksum`, `schema_version`,
...) and reported once per name on stderr; the counts are in the table and
in the `--json` summary.

Options:
  --fleet NAME        the fleet name (required; `selfi learner --fleet`)
  --connect EP        an endpoint to connect to (repeatable; default
                      tcp/127.0.0.1:7447, the learner's default --listen)
  --duration S        stop after S seconds (default: run until Ctrl-C)
  --once              print one table at the end instead of a live one
                      (with no --duration: listen for 3 s); exit status 1 if
                      no status arrived
  --until-finished    stop once every robot seen has reported `finished` and
                      the learner's liveliness token is gone
  --json              machine-readable output: one JSON object per line,
                      per event (`robot_status`, `learner_status`, `alive`,
                      `dropped`) and a final `summary`
  --interval S        seconds between two redraws of the live table (default 1)
  --self-test         run the decoder on valid and damaged status messages
                      (bit flips, truncations, wrong schema, NaN, ...), no network

It waits for the learner to come up (at most --duration), and reconnects if
the learner restarts.

Exit status: 0; 1 with --once when nothing was heard, or when the learner
cannot be reached within --duration; 2 for bad arguments or a missing
`zenoh` package.

Examples:
  scripts/watch_fleet.py --fleet lab
  scripts/watch_fleet.py --fleet lab --connect tcp/10.0.0.5:7447 --once
  scripts/watch_fleet.py --fleet lab --json --duration 60 --until-finished
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import re
import struct
import sys
import time
from dataclasses import asdict, dataclass, field

# ---- the wire format (docs/formats/messages.md) ----

WIRE_FORMAT = "selfi-message"
WIRE_FORMAT_VERSION = 1
SCHEMA_VERSION = 1

MAX_HEADER_BYTES = 16 * 1024
"""Longest JSON header, in bytes (the format's `max_header_bytes`: 16 KiB)."""

MAX_MESSAGE_BYTES = 8 + MAX_HEADER_BYTES + 64
"""Longest status message, in bytes: the largest header plus the status
tensors (21 bytes for a robot's, 16 for the learner's), rounded up. Checked
before the payload is copied or parsed."""

FNV_OFFSET, FNV_PRIME, MASK64 = 0xCBF29CE484222325, 0x100000001B3, (1 << 64) - 1

# Element size of every safetensors dtype (for the structure check); a
# message may use only F32, U64, U32 and U8.
DTYPE_BYTES = {
    "BOOL": 1, "U8": 1, "I8": 1, "F8_E5M2": 1, "F8_E4M3": 1, "I16": 2, "U16": 2,
    "F16": 2, "BF16": 2, "I32": 4, "U32": 4, "F32": 4, "I64": 8, "U64": 8, "F64": 8,
}
STRUCT_OF = {"F32": "<f", "U64": "<Q", "U32": "<I", "U8": "<B"}

METADATA_KEYS = {"format", "format_version", "schema_version", "kind", "fleet",
                 "robot_id", "sequence", "policy_version", "checksum"}
ROBOT_KINDS = {"transition", "robot_status"}
LEARNER_KINDS = {"actor_weights", "learner_status"}

# name -> (dtype, shape) of the two kinds this client reads.
STATUS_TENSORS = {
    "robot_status": {"steps": ("U64", []), "laps": ("U32", []),
                     "interventions": ("U32", []), "robot_time": ("F32", []),
                     "finished": ("U8", [])},
    "learner_status": {"processed_steps": ("U64", []), "updates": ("U64", [])},
}

CANONICAL = re.compile(r"0|[1-9][0-9]*\Z")
FLEET_NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}\Z")


class Refused(Exception):
    """A message that fails a check; `kind` is the check's stable name
    (the Rust `WireError::kind()` where there is one)."""

    def __init__(self, kind: str, detail: str):
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def fnv1a64(data: bytes, h: int) -> int:
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & MASK64
    return h


def checksum(tensors: dict, metadata: dict) -> str:
    """The message checksum: tensors by name, then metadata but `checksum`."""
    h = FNV_OFFSET
    for name in sorted(tensors, key=str.encode):
        dtype, shape, data = tensors[name]
        dims = ",".join(str(d) for d in shape)
        h = fnv1a64(b"\0".join([name.encode(), dtype.encode(), dims.encode(), data]), h)
    for key in sorted((k for k in metadata if k != "checksum"), key=str.encode):
        h = fnv1a64(key.encode() + b"\0" + metadata[key].encode() + b"\0", h)
    return f"{h:016x}"


def canonical_int(metadata: dict, key: str, bits: int) -> int:
    if key not in metadata:
        raise Refused("wire_metadata", f"`{key}` is missing")
    value = metadata[key]
    if not CANONICAL.match(value) or int(value) >= 1 << bits:
        raise Refused("wire_metadata", f"`{key}` = {value[:64]!r} is not a canonical u{bits}")
    return int(value)


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def _integers(value, out: list) -> None:
    if isinstance(value, bool):
        return
    if isinstance(value, int):
        out.append(value)
    elif isinstance(value, list):
        for v in value:
            _integers(v, out)
    elif isinstance(value, dict):
        for v in value.values():
            _integers(v, out)


def split_buffer(buf: bytes) -> tuple[dict, dict]:
    """Checks 4 to 8: (metadata, name -> (dtype, shape, bytes)) of a
    well-formed safetensors buffer."""
    if len(buf) < 8:
        raise Refused("wire_truncated", f"{len(buf)} bytes, shorter than the 8-byte prefix")
    (n,) = struct.unpack_from("<Q", buf)
    if n > MAX_HEADER_BYTES:
        raise Refused("wire_header_too_large", f"header of {n} bytes, at most {MAX_HEADER_BYTES}")
    if 8 + n > len(buf):
        raise Refused("wire_truncated", f"header of {n} bytes in a buffer of {len(buf)}")
    try:
        header = json.loads(buf[8:8 + n].decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as e:
        raise Refused("wire_safetensors", f"the header is not UTF-8 JSON: {e}") from None
    if not isinstance(header, dict):
        raise Refused("wire_safetensors", "the header is not a JSON object")
    integers: list = []
    _integers(header, integers)
    if any(i < 0 or i > len(buf) for i in integers):
        raise Refused("wire_safetensors", "an integer in the header exceeds the buffer length")
    metadata = header.pop("__metadata__", None)
    if metadata is None:
        metadata = {}
    if not isinstance(metadata, dict) or not all(isinstance(v, str) for v in metadata.values()):
        raise Refused("wire_safetensors", "`__metadata__` is not an object of strings")
    data = buf[8 + n:]
    spans, tensors = [], {}
    for name, t in header.items():
        if not isinstance(t, dict) or set(t) != {"dtype", "shape", "data_offsets"}:
            raise Refused("wire_safetensors", f"tensor `{name[:64]}` is not a tensor entry")
        dtype, shape, offsets = t["dtype"], t["shape"], t["data_offsets"]
        if dtype not in DTYPE_BYTES:
            raise Refused("wire_safetensors", f"tensor `{name[:64]}` has dtype {str(dtype)[:64]!r}")
        if not isinstance(shape, list) or not all(isinstance(d, int) for d in shape):
            raise Refused("wire_safetensors", f"tensor `{name[:64]}` has a bad shape")
        if (not isinstance(offsets, list) or len(offsets) != 2
                or not all(isinstance(o, int) for o in offsets) or offsets[0] > offsets[1]):
            raise Refused("wire_safetensors", f"tensor `{name[:64]}` has bad data offsets")
        if offsets[1] - offsets[0] != math.prod(shape) * DTYPE_BYTES[dtype]:
            raise Refused("wire_safetensors", f"tensor `{name[:64]}`: size does not match shape")
        spans.append((offsets[0], offsets[1]))
        tensors[name] = (dtype, shape, data[offsets[0]:offsets[1]])
    end = 0
    for start, stop in sorted(spans):
        if start != end:
            raise Refused("wire_safetensors", "the tensors do not fill the data back to back")
        end = stop
    if end != len(data):
        raise Refused("wire_safetensors", f"{len(data) - end} bytes after the last tensor")
    return metadata, tensors


def decode_status(buf: bytes, fleet: str) -> dict:
    """Checks 3 to 22 on a status message: the decoded message as a dict
    (`kind`, `robot_id` for a robot's, `sequence`, `policy_version` and the
    tensors' values), or `Refused`."""
    if len(buf) > MAX_MESSAGE_BYTES:
        raise Refused("wire_too_large", f"{len(buf)} bytes, at most {MAX_MESSAGE_BYTES}")
    metadata, tensors = split_buffer(buf)
    if "format" not in metadata:
        raise Refused("wire_metadata", "`format` is missing")
    if metadata["format"] != WIRE_FORMAT:
        raise Refused("wire_not_a_message", f"format {metadata['format'][:64]!r}")
    if canonical_int(metadata, "format_version", 32) != WIRE_FORMAT_VERSION:
        raise Refused("wire_format_version", f"format_version {metadata['format_version']}")
    if "checksum" not in metadata:
        raise Refused("wire_metadata", "`checksum` is missing")
    if checksum(tensors, metadata) != metadata["checksum"]:
        raise Refused("wire_checksum", "checksum mismatch: the message is damaged")
    extra = sorted((set(metadata) - METADATA_KEYS), key=str.encode)
    if extra:
        raise Refused("wire_metadata", f"unexpected metadata `{extra[0][:64]}`")
    if canonical_int(metadata, "schema_version", 32) != SCHEMA_VERSION:
        raise Refused("schema_version", f"schema_version {metadata['schema_version']}, "
                      f"this client reads {SCHEMA_VERSION}")
    kind = metadata.get("kind")
    if kind is None:
        raise Refused("wire_metadata", "`kind` is missing")
    if kind not in ROBOT_KINDS | LEARNER_KINDS:
        raise Refused("wire_kind", f"unknown kind {kind[:64]!r}")
    if kind not in STATUS_TENSORS:
        raise Refused("wire_kind", f"a `{kind}` message on a status key")
    message = {"kind": kind}
    if kind in ROBOT_KINDS:
        message["robot_id"] = canonical_int(metadata, "robot_id", 32)
    elif "robot_id" in metadata:
        raise Refused("wire_metadata", f"`robot_id` in a `{kind}` message")
    if "fleet" not in metadata:
        raise Refused("wire_metadata", "`fleet` is missing")
    if not FLEET_NAME.match(metadata["fleet"]):
        raise Refused("wire_metadata", f"fleet {metadata['fleet'][:64]!r} is not a fleet name")
    message["sequence"] = canonical_int(metadata, "sequence", 64)
    message["policy_version"] = canonical_int(metadata, "policy_version", 64)
    table = STATUS_TENSORS[kind]
    extra = sorted((set(tensors) - set(table)), key=str.encode)
    if extra:
        raise Refused("wire_layout", f"unexpected tensor `{extra[0][:64]}`")
    for name, (dtype, shape) in table.items():
        if name not in tensors:
            raise Refused("wire_layout", f"tensor `{name}` is missing")
        got_dtype, got_shape, data = tensors[name]
        if (got_dtype, got_shape) != (dtype, shape):
            raise Refused("wire_layout", f"tensor `{name}` is {got_dtype} {got_shape}, "
                          f"expected {dtype} {shape}")
        (value,) = struct.unpack(STRUCT_OF[dtype], data)
        if dtype == "F32" and not math.isfinite(value):
            raise Refused("non_finite", f"tensor `{name}` is {value}")
        message[name] = value
    if kind == "robot_status":
        if message["finished"] not in (0, 1):
            raise Refused("wire_flag", f"`finished` is {message['finished']}, not 0 or 1")
        message["finished"] = bool(message["finished"])
    if metadata["fleet"] != fleet:
        raise Refused("wire_fleet", f"fleet {metadata['fleet']!r}, this client watches {fleet!r}")
    return message


def check_key(key: str, fleet: str, message: dict) -> None:
    """Check 23: a robot's status only on its own key, the learner's on its."""
    if message["kind"] == "robot_status":
        expected = f"selfi/{fleet}/{message['robot_id']}/status"
    else:
        expected = f"selfi/{fleet}/learner/status"
    if key != expected:
        raise Refused("wire_key", f"a {message['kind']} for {expected} arrived on {key[:64]}")


def encode_status(kind: str, fleet: str, values: dict, robot_id: int | None = None,
                  sequence: int = 0, policy_version: int = 0, schema_version: int = 1,
                  fix_checksum: bool = True) -> bytes:
    """A status message as `selfi_transport` writes it (for `--self-test`)."""
    tensors = {}
    for name, (dtype, shape) in STATUS_TENSORS[kind].items():
        tensors[name] = (dtype, shape, struct.pack(STRUCT_OF[dtype], values[name]))
    metadata = {"format": WIRE_FORMAT, "format_version": str(WIRE_FORMAT_VERSION),
                "schema_version": str(schema_version), "kind": kind, "fleet": fleet,
                "sequence": str(sequence), "policy_version": str(policy_version)}
    if robot_id is not None:
        metadata["robot_id"] = str(robot_id)
    metadata["checksum"] = checksum(tensors, metadata) if fix_checksum else "0" * 16
    header, offset = {"__metadata__": dict(sorted(metadata.items()))}, 0
    order = sorted(tensors, key=lambda n: (-DTYPE_BYTES[tensors[n][0]], n))
    for name in order:
        dtype, shape, data = tensors[name]
        header[name] = {"dtype": dtype, "shape": shape,
                        "data_offsets": [offset, offset + len(data)]}
        offset += len(data)
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    return struct.pack("<Q", len(text)) + text + b"".join(tensors[n][2] for n in order)


def self_test() -> int:
    """Runs the decoder on valid and damaged status messages (no network)."""
    robot = {"steps": 42, "laps": 1, "interventions": 3, "robot_time": 14.0, "finished": 0}
    learner = {"processed_steps": 40, "updates": 7}
    good = encode_status("robot_status", "lab-1", robot, robot_id=3, sequence=5,
                         policy_version=2)
    decoded = decode_status(good, "lab-1")
    check_key("selfi/lab-1/3/status", "lab-1", decoded)
    assert decoded["steps"] == 42 and decoded["policy_version"] == 2, decoded
    lgood = encode_status("learner_status", "lab-1", learner, sequence=1, policy_version=4)
    assert decode_status(lgood, "lab-1")["updates"] == 7
    cases = []
    for bit in range(len(good) * 8):
        flipped = bytearray(good)
        flipped[bit // 8] ^= 1 << (bit % 8)
        cases.append(("bit flip", bytes(flipped), None))
    cases += [("truncated", good[:n], None) for n in range(len(good))]
    cases += [
        ("extended", good + b"\0", "wire_safetensors"),
        ("too large", good + b"\0" * MAX_MESSAGE_BYTES, "wire_too_large"),
        ("huge header", struct.pack("<Q", 1 << 40) + good[8:], "wire_header_too_large"),
        ("bad checksum", encode_status("robot_status", "lab-1", robot, robot_id=3,
                                       fix_checksum=False), "wire_checksum"),
        ("schema 2", encode_status("robot_status", "lab-1", robot, robot_id=3,
                                   schema_version=2), "schema_version"),
        ("NaN", encode_status("robot_status", "lab-1", {**robot, "robot_time": math.nan},
                              robot_id=3), "non_finite"),
        ("flag 2", encode_status("robot_status", "lab-1", {**robot, "finished": 2},
                                 robot_id=3), "wire_flag"),
        ("other fleet", encode_status("robot_status", "lab-2", robot, robot_id=3),
         "wire_fleet"),
    ]
    refused = 0
    for name, buf, expected in cases:
        try:
            decode_status(buf, "lab-1")
        except Refused as e:
            assert expected is None or e.kind == expected, (name, e.kind, expected)
            refused += 1
            continue
        raise AssertionError(f"{name}: accepted a damaged message")
    try:
        check_key("selfi/lab-1/4/status", "lab-1", decoded)
        raise AssertionError("a robot 3 status accepted on robot 4's key")
    except Refused as e:
        assert e.kind == "wire_key", e
    print(f"self-test: 2 valid messages accepted, {refused} damaged ones refused "
          f"({len(good) * 8} bit flips, {len(good)} truncations, 8 edits)")
    return 0


# ---- the fleet's state ----


@dataclass
class RobotRow:
    robot_id: int
    steps: int | None = None
    laps: int | None = None
    interventions: int | None = None
    actor_version: int | None = None
    robot_time: float | None = None
    finished: bool = False
    alive: bool = False
    messages: int = 0
    last_seen: float | None = None


@dataclass
class LearnerRow:
    updates: int | None = None
    processed_steps: int | None = None
    latest_version: int | None = None
    alive: bool = False
    messages: int = 0
    last_seen: float | None = None


@dataclass
class Fleet:
    name: str
    robots: dict = field(default_factory=dict)
    learner: LearnerRow = field(default_factory=LearnerRow)
    dropped: dict = field(default_factory=dict)
    received: int = 0

    def robot(self, robot_id: int) -> RobotRow:
        return self.robots.setdefault(robot_id, RobotRow(robot_id))

    def status(self, message: dict, now: float) -> dict:
        """Applies an accepted status; returns its `--json` event."""
        self.received += 1
        if message["kind"] == "robot_status":
            row = self.robot(message["robot_id"])
            row.steps, row.laps = message["steps"], message["laps"]
            row.interventions = message["interventions"]
            row.actor_version = message["policy_version"]
            row.robot_time, row.finished = message["robot_time"], message["finished"]
            row.messages += 1
            row.last_seen = now
            return {"event": "robot_status", "robot_id": row.robot_id,
                    "sequence": message["sequence"], "steps": row.steps, "laps": row.laps,
                    "interventions": row.interventions, "actor_version": row.actor_version,
                    "robot_time": row.robot_time, "finished": row.finished}
        row = self.learner
        row.updates, row.processed_steps = message["updates"], message["processed_steps"]
        row.latest_version = message["policy_version"]
        row.messages += 1
        row.last_seen = now
        return {"event": "learner_status", "sequence": message["sequence"],
                "updates": row.updates, "processed_steps": row.processed_steps,
                "latest_version": row.latest_version}

    def alive(self, key: str, present: bool) -> dict | None:
        """Applies a liveliness change; returns its `--json` event."""
        chunks = key.split("/")
        if len(chunks) != 4 or chunks[0] != "selfi" or chunks[1] != self.name:
            return None
        who = chunks[2]
        if who == "learner":
            self.learner.alive = present
            return {"event": "alive", "who": "learner", "alive": present}
        if not CANONICAL.match(who) or int(who) >= 1 << 32:
            return None
        self.robot(int(who)).alive = present
        return {"event": "alive", "who": "robot", "robot_id": int(who), "alive": present}

    def drop(self, key: str, refused: Refused) -> dict:
        count = self.dropped.get(refused.kind, 0) + 1
        self.dropped[refused.kind] = count
        if count == 1:
            print(f"watch_fleet: skipped a message on {key[:80]}: {refused} "
                  f"(further `{refused.kind}` drops are only counted)", file=sys.stderr)
        return {"event": "dropped", "key": key, "reason": refused.kind,
                "detail": refused.detail, "count": count}

    def summary(self) -> dict:
        return {"event": "summary", "fleet": self.name, "received": self.received,
                "dropped": dict(sorted(self.dropped.items())),
                "robots": [asdict(self.robots[r]) for r in sorted(self.robots)],
                "learner": asdict(self.learner)}

    def table(self, now: float) -> str:
        def cell(v) -> str:
            if v is None:
                return "-"
            if isinstance(v, bool):
                return "yes" if v else "no"
            if isinstance(v, float):
                return f"{v:.1f}"
            return str(v)

        def age(t) -> str:
            return "-" if t is None else f"{now - t:.1f}s"

        lines = [f"fleet {self.name}: {self.received} status messages, "
                 f"{sum(self.dropped.values())} dropped"
                 + (f" {dict(sorted(self.dropped.items()))}" if self.dropped else "")]
        head = ("robot", "steps", "laps", "interv.", "actor v", "time s", "finished", "alive",
                "seen")
        rows = [head] + [
            (str(r.robot_id), cell(r.steps), cell(r.laps), cell(r.interventions),
             cell(r.actor_version), cell(r.robot_time), cell(r.finished), cell(r.alive),
             age(r.last_seen))
            for r in (self.robots[i] for i in sorted(self.robots))]
        widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
        for row in rows:
            lines.append("  ".join(c.rjust(w) for c, w in zip(row, widths)))
        if not self.robots:
            lines.append("(no robot seen yet)")
        lr = self.learner
        lines.append(f"learner: updates {cell(lr.updates)}, processed steps "
                     f"{cell(lr.processed_steps)}, latest version {cell(lr.latest_version)}, "
                     f"alive {cell(lr.alive)}, seen {age(lr.last_seen)}")
        return "\n".join(lines)

    def done(self) -> bool:
        """Every robot seen has finished and the learner is gone (it stops
        once its robots have finished, so its last status has arrived)."""
        robots = bool(self.robots) and all(r.finished for r in self.robots.values())
        return robots and not self.learner.alive


# ---- Zenoh ----


def parse_args(argv: list) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="watch_fleet.py",
        description="A live table of a SELFI fleet's robots and learner over Zenoh.",
        epilog="See the module docstring (or docs/formats/messages.md) for details.")
    p.add_argument("--fleet", help="the fleet name (required)")
    p.add_argument("--connect", action="append", metavar="EP",
                   help="endpoint to connect to (repeatable; default tcp/127.0.0.1:7447)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--once", action="store_true", help="print one table at the end")
    p.add_argument("--until-finished", action="store_true",
                   help="stop once every robot seen has finished and the learner is gone")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--interval", type=float, default=1.0, metavar="S",
                   help="seconds between redraws of the live table (default 1)")
    p.add_argument("--self-test", action="store_true",
                   help="check the decoder on valid and damaged messages, then exit")
    args = p.parse_args(argv)
    if args.self_test:
        return args
    if args.fleet is None:
        p.error("--fleet NAME is required")
    if not FLEET_NAME.match(args.fleet):
        p.error(f"--fleet {args.fleet!r}: use 1 to 64 of a-z, 0-9, '-', '_', "
                "starting with a letter or digit")
    args.connect = args.connect or ["tcp/127.0.0.1:7447"]
    for ep in args.connect:
        if not re.match(r"tcp/(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.-]+):[0-9]{1,5}\Z", ep):
            p.error(f"endpoint {ep!r} is not tcp/<host>:<port>")
    if args.duration is not None and not args.duration > 0:
        p.error("--duration must be positive")
    if not args.interval > 0:
        p.error("--interval must be positive")
    if args.once and args.duration is None:
        args.duration = 3.0
    return args


def import_zenoh():
    try:
        import zenoh
    except ImportError as e:
        print(f"watch_fleet: cannot import the `zenoh` module ({e}).\n"
              "Install the Python API of the version the fleet runs:\n"
              "  pip install eclipse-zenoh==1.10.2", file=sys.stderr)
        sys.exit(2)
    return zenoh


def open_session(zenoh, args):
    config = zenoh.Config()
    # Wait for the learner at most --duration (forever without one).
    timeout_ms = -1 if args.duration is None else int(args.duration * 1000)
    for key, value in [
        ("mode", '"client"'),
        ("connect/endpoints", json.dumps(args.connect)),
        ("connect/timeout_ms", str(timeout_ms)),
        ("connect/retry", "{period_init_ms: 50, period_max_ms: 500, period_increase_factor: 2.0}"),
        ("scouting/multicast/enabled", "false"),
    ]:
        config.insert_json5(key, value)
    return zenoh.open(config)


def main(argv: list) -> int:
    args = parse_args(argv)
    if args.self_test:
        return self_test()
    zenoh = import_zenoh()
    if hasattr(zenoh, "init_log_from_env_or"):
        zenoh.init_log_from_env_or("error")
    inbox: queue.Queue = queue.Queue()
    fleet = Fleet(args.fleet)

    def on_status(sample) -> None:
        # The size limit before the payload is copied.
        size = len(sample.payload)
        payload = sample.payload.to_bytes() if size <= MAX_MESSAGE_BYTES else None
        inbox.put(("status", str(sample.key_expr), payload, size))

    def on_alive(sample) -> None:
        present = sample.kind == zenoh.SampleKind.PUT
        inbox.put(("alive", str(sample.key_expr), present, 0))

    start = time.monotonic()
    try:
        session = open_session(zenoh, args)
    except Exception as e:  # zenoh raises ZError (not a subclass we can name portably)
        print(f"watch_fleet: cannot reach the fleet at {', '.join(args.connect)} "
              f"(a Zenoh client of the learner or router): {e}", file=sys.stderr)
        return 1
    keys = [f"selfi/{args.fleet}/*/status"]  # it matches selfi/<fleet>/learner/status too
    subscribers = [session.declare_subscriber(k, on_status) for k in keys]
    alive_key = f"selfi/{args.fleet}/*/alive"
    subscribers.append(session.liveliness().declare_subscriber(alive_key, on_alive, history=True))

    def emit(event: dict | None) -> None:
        if event is not None and args.json:
            print(json.dumps(event), flush=True)

    if args.json:
        emit({"event": "start", "fleet": args.fleet, "connect": args.connect,
              "keys": keys + [alive_key]})
    elif not args.once:
        print(f"watching fleet {args.fleet} at {', '.join(args.connect)}; Ctrl-C to stop",
              file=sys.stderr)
    live = not args.json and not args.once
    tty = sys.stdout.isatty()
    deadline = None if args.duration is None else start + args.duration
    next_draw = start
    try:
        while True:
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                break
            if args.until_finished and fleet.done():
                break
            if live and now >= next_draw:
                text = fleet.table(now)
                print(("\x1b[H\x1b[2J" if tty else "\n") + text, flush=True)
                next_draw = now + args.interval
            wait = min(t for t in (deadline, next_draw if live else None, now + 0.2)
                       if t is not None) - now
            try:
                what, key, payload, size = inbox.get(timeout=max(wait, 0.0))
            except queue.Empty:
                continue
            now = time.monotonic()
            if what == "alive":
                emit(fleet.alive(key, payload))
                continue
            try:
                if payload is None:
                    raise Refused("wire_too_large", f"{size} bytes, at most {MAX_MESSAGE_BYTES}")
                message = decode_status(payload, args.fleet)
                check_key(key, args.fleet, message)
            except Refused as refused:
                emit(fleet.drop(key, refused))
                continue
            emit(fleet.status(message, now))
    except KeyboardInterrupt:
        pass
    finally:
        for s in subscribers:
            s.undeclare()
        session.close()
    if args.json:
        emit(fleet.summary())
    else:
        end = "\n" if live and not tty else ""
        print(end + fleet.table(time.monotonic()), flush=True)
    if args.once and fleet.received == 0:
        print(f"watch_fleet: no status from fleet {args.fleet} in {args.duration:g} s "
              f"(is the learner at {', '.join(args.connect)}?)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
