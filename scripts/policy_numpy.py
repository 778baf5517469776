#!/usr/bin/env python3
"""The SELFI-rs policy (encoder g_phi + actor pi_theta) in numpy.

A forward pass of a policy checkpoint (`*.safetensors`, f32 or f16) that
computes what `selfi_learn::Policy` computes in eval mode (batch norm on its
running statistics), read only from the file: the layer layout comes from the
checkpoint's `architecture` header. The format is documented in
docs/formats/checkpoint.md; crates/selfi-learn/tests/python_policy.rs checks
this script against the Rust actions (tiny preset, f32 and f16 files).

Run:

    python3 scripts/policy_numpy.py CHECKPOINT INPUT.npz [--no-verify]

INPUT.npz holds either

- `images`: the stacked encoder input, `[48, H, H]` or `[B, 48, H, H]`;
  `uint8` pixels (divided by 255 here, as the Rust code does) or floats in
  `[0, 1]`; or
- `frames` (`uint8 [N, 6, H, H]`, the episode's camera frames so far, oldest
  first, the last one current) and `goal` (`uint8 [6, H, H]`): stacked here
  as `selfi_learn::ObservationStack` does (history padded with the first
  frame, frames of another size resampled by area averaging);

and optionally `previous_action` (`[2]` or `[B, 2]`, `(v m/s, omega rad/s)`,
the command executed at the previous step; default `(0, 0)`, an episode start)
and `robot_radius` (scalar or `[B]`, m; default 0.5, what the controller
feeds). It prints JSON: `actions` `[B][T][2]` (`T` = 8 for a sequence actor)
and `executed` `[B][2]`, the first action clamped to the bounds, which is the
only one the robot executes.

From Python:

    from policy_numpy import load_policy, policy_forward
    policy = load_policy("assets/demo/sacson-cpu-f16.safetensors")
    actions = policy_forward(policy, images_u8, previous_action=(0.0, 0.0))

Needs only the standard library, numpy (>= 1.20) and safetensors.
"""

import argparse
import json
import sys

import numpy as np
from safetensors import safe_open
from safetensors.numpy import load_file

CHECKPOINT_FORMAT = "selfi-checkpoint"
"""Value of the `format` metadata key."""

CHECKPOINT_FORMAT_VERSION = 1
"""The newest `format_version` this script reads."""

ROBOT_RADIUS = 0.5
"""Robot-radius input `r_r` the controller feeds (m): `FOOTPRINT_RADIUS`."""

FRAME_CHANNELS = 6
"""Channels of one camera frame: front RGB (0-2), back RGB (3-5)."""

HISTORY_FRAMES = 7
"""Frames in the history: the current one and 6 past ones (2 s at 3 Hz)."""

STACKED_IMAGES = HISTORY_FRAMES + 1
"""Images in the encoder input: the history and the goal image."""

HORIZON = 8
"""Actions in a sequence actor's output."""


class CheckpointError(Exception):
    """The file is not a readable SELFI policy checkpoint."""


def fnv1a64(tensors):
    """The checkpoint `checksum`: FNV-1a 64 over `name, 0, data bytes` of each
    tensor in name order. `tensors` maps names to their bytes as stored."""
    h = 0xCBF29CE484222325
    prime = 0x100000001B3
    mask = 0xFFFFFFFFFFFFFFFF
    for name in sorted(tensors):
        for chunk in (name.encode(), b"\0", tensors[name]):
            for byte in chunk:
                h = ((h ^ byte) * prime) & mask
    return h


class Policy:
    """A policy read from a checkpoint: its architecture and `f32` weights."""

    def __init__(self, path, meta, architecture, weights):
        self.path = path
        """Where it was read from."""
        self.meta = meta
        """The metadata header (string to string)."""
        self.architecture = architecture
        """The policy config: `{"encoder": {...}, "actor": {...}}`."""
        self.weights = weights
        """Tensor name to `float32` array (f16 files widened, exactly)."""

    @property
    def input_size(self):
        """Image size `H` of the encoder input."""
        return self.architecture["encoder"]["input_size"]

    @property
    def horizon(self):
        """Actions in the output: 8 (`sequence`) or 1 (`single`)."""
        return HORIZON if self.architecture["actor"]["output"] == "sequence" else 1


def load_policy(path, verify=True):
    """Reads a policy checkpoint as `selfi_learn::Policy::load` does.

    Checks `format` and `format_version`, the checksum (unless `verify` is
    false; pure Python, about a second per 4 MB), that the header holds a
    policy and that every weight is finite. Raises `CheckpointError`.
    """
    try:
        stored = load_file(path)
        with safe_open(path, framework="np") as f:
            meta = f.metadata() or {}
    except Exception as e:  # safetensors raises several types
        raise CheckpointError(f"{path}: not a readable safetensors file: {e}") from e
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: metadata `format` is not `{CHECKPOINT_FORMAT}`")
    version = int(meta.get("format_version", "0"))
    if version > CHECKPOINT_FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: format version {version} is newer than this script reads "
            f"({CHECKPOINT_FORMAT_VERSION})"
        )
    if verify:
        raw = {n: np.ascontiguousarray(t, dtype=t.dtype.newbyteorder("<")).tobytes()
               for n, t in stored.items()}
        actual = f"{fnv1a64(raw):016x}"
        if meta.get("checksum") != actual:
            raise CheckpointError(
                f"{path}: checksum mismatch (header {meta.get('checksum')}, data {actual}): "
                "the file is damaged"
            )
    architecture = json.loads(meta.get("architecture", "null"))
    if not isinstance(architecture, dict):
        architecture = {}
    if meta.get("method") == "pednet" or "pednet" in architecture:
        raise CheckpointError(f"{path} is a PedNet checkpoint, not a policy")
    architecture = architecture.get("policy", architecture)
    if not ("encoder" in architecture and "actor" in architecture):
        raise CheckpointError(f"{path}: the `architecture` header is not a policy config")
    weights = {}
    for name, tensor in stored.items():
        if name.startswith(("encoder.", "actor.")):
            if tensor.dtype not in (np.float32, np.float16):
                raise CheckpointError(
                    f"{path}: tensor `{name}` is {tensor.dtype}, expected f32 or f16"
                )
            weights[name] = tensor.astype(np.float32)  # f16 -> f32 is exact
            if not np.all(np.isfinite(weights[name])):
                raise CheckpointError(f"{path}: non-finite weights in `{name}`")
    return Policy(path, meta, architecture, weights)


def resample(frame, size):
    """Resamples a `uint8 [6, n, n]` frame to `[6, size, size]` by area
    averaging, rounding half up (`ObservationStack`'s `resample`)."""
    frame = np.asarray(frame, dtype=np.uint8)
    n = frame.shape[-1]
    if n == size:
        return frame.copy()
    ranges = []
    for i in range(size):
        lo = i * n // size
        hi = min(max(-(-(i + 1) * n // size), lo + 1), n)
        ranges.append((lo, hi))
    out = np.empty((frame.shape[0], size, size), dtype=np.uint8)
    planes = frame.astype(np.uint32)
    for r, (r0, r1) in enumerate(ranges):
        for c, (c0, c1) in enumerate(ranges):
            count = (r1 - r0) * (c1 - c0)
            sums = planes[:, r0:r1, c0:c1].sum(axis=(1, 2))
            out[:, r, c] = (sums + count // 2) // count
    return out


def stack_frames(frames, goal, size=None):
    """The stacked `uint8 [48, H, H]` input of `ObservationStack`.

    `frames` are the episode's frames so far (`[6, n, n]` each, oldest first,
    the last one current); `goal` the goal image. Channels `0..6` hold the
    current frame, then the 6 past frames newest first, then the goal in
    `42..48`; at an episode start the missing past frames repeat the first
    frame. Frames are resampled to `size` (default: their own size).
    """
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("at least one frame (the current one) is needed")
    size = size or frames[-1].shape[-1]
    recent = frames[::-1][:HISTORY_FRAMES]
    history = recent + [frames[0]] * (HISTORY_FRAMES - len(recent))
    stacked = [resample(f, size) for f in history] + [resample(goal, size)]
    return np.concatenate(stacked, axis=0)


def images_to_input(images):
    """`uint8` pixels to the encoder's `float32` input in `[0, 1]` (`/ 255`);
    float images are taken as they are."""
    images = np.asarray(images)
    if images.dtype == np.uint8:
        return images.astype(np.float32) / np.float32(255.0)
    return images.astype(np.float32)


def conv2d(x, weight, bias, stride, padding):
    """Cross-correlation with symmetric zero padding, as burn's `Conv2d`.

    `x` `[B, C, H, W]`, `weight` `[out, C, k, k]`, `bias` `[out]`; returns
    `[B, out, H', W']` with `H' = (H + 2 padding - k) // stride + 1`.
    """
    out_channels, _, k, _ = weight.shape
    if padding:
        x = np.pad(x, ((0, 0), (0, 0), (padding, padding), (padding, padding)))
    windows = np.lib.stride_tricks.sliding_window_view(x, (k, k), axis=(2, 3))
    windows = windows[:, :, ::stride, ::stride]  # [B, C, H', W', k, k]
    b, c, oh, ow = windows.shape[:4]
    columns = windows.transpose(0, 2, 3, 1, 4, 5).reshape(b * oh * ow, c * k * k)
    y = columns @ weight.reshape(out_channels, c * k * k).T + bias
    return y.reshape(b, oh, ow, out_channels).transpose(0, 3, 1, 2)


def batch_norm(x, weights, prefix, epsilon):
    """Eval-mode batch norm over axis 1: `(x - mean) / sqrt(var + eps) *
    gamma + beta` with the running statistics (burn's formula and order)."""
    shape = (1, -1) + (1,) * (x.ndim - 2)
    mean = weights[f"{prefix}.running_mean"].reshape(shape)
    var = weights[f"{prefix}.running_var"].reshape(shape)
    gamma = weights[f"{prefix}.gamma"].reshape(shape)
    beta = weights[f"{prefix}.beta"].reshape(shape)
    std = np.sqrt(var + np.float32(epsilon))
    return (x - mean) / std * gamma + beta


def encoder_forward(policy, images):
    """The feature `[B, C]` of float images `[B, 48, H, H]`: eight
    `conv -> batch norm -> leaky ReLU` blocks down to `C x 1 x 1`."""
    config = policy.architecture["encoder"]
    w = policy.weights
    slope = np.float32(config["leaky_relu_slope"])
    x = images
    for i, layer in enumerate(config["layers"]):
        x = conv2d(x, w[f"encoder.conv{i}.weight"], w[f"encoder.conv{i}.bias"],
                   layer["stride"], layer["padding"])
        x = batch_norm(x, w, f"encoder.bn{i}", config["batch_norm_epsilon"])
        x = np.where(x >= 0, x, x * slope)
    if x.shape[2:] != (1, 1):
        raise ValueError(f"the encoder ends at {x.shape[2]}x{x.shape[3]}, not 1x1")
    return x.reshape(x.shape[0], -1)


def bounds_of(policy):
    """`(low, high)`: `[v_min, -omega_max]` and `[v_max, omega_max]`, f32."""
    b = policy.architecture["actor"]["bounds"]
    low = np.array([b["v_min"], -b["omega_max"]], dtype=np.float32)
    high = np.array([b["v_max"], b["omega_max"]], dtype=np.float32)
    return low, high


def actor_forward(policy, feature, previous_action, robot_radius):
    """Actions `[B, T, 2]` from `feature ‖ previous action ‖ robot radius`:
    `FC -> BN -> ReLU -> FC -> BN -> ReLU -> FC -> tanh`, scaled to the bounds
    as `low + (tanh + 1) * (high - low) / 2`. Linear weights are `[in, out]`."""
    config = policy.architecture["actor"]
    w = policy.weights
    eps = config["batch_norm_epsilon"]
    x = np.concatenate([feature, previous_action, robot_radius], axis=1)
    for i in range(2):
        x = x @ w[f"actor.fc{i}.weight"] + w[f"actor.fc{i}.bias"]
        x = np.maximum(batch_norm(x, w, f"actor.bn{i}", eps), np.float32(0))
    unit = np.tanh(x @ w["actor.fc2.weight"] + w["actor.fc2.bias"])
    unit = unit.reshape(x.shape[0], policy.horizon, 2)
    low, high = bounds_of(policy)
    span = np.float32(0.5) * (high - low)
    return (unit + np.float32(1)) * span + low


def policy_forward(policy, images, previous_action=None, robot_radius=ROBOT_RADIUS):
    """The action sequences `float32 [B, T, 2]` (`[.., 0] = v` m/s,
    `[.., 1] = omega` rad/s) for stacked images `[B, 48, H, H]` or
    `[48, H, H]` (`uint8`, or floats in `[0, 1]`).

    `previous_action`: `[2]` or `[B, 2]`, default `(0, 0)` (an episode start);
    `robot_radius`: scalar or `[B]` (m), default 0.5.
    """
    x = images_to_input(images)
    if x.ndim == 3:
        x = x[None]
    batch = x.shape[0]
    h = policy.input_size
    channels = policy.architecture["encoder"]["in_channels"]
    if x.shape[1:] != (channels, h, h):
        raise ValueError(f"images are {list(x.shape[1:])}, the policy takes [{channels}, {h}, {h}]")
    if previous_action is None:
        previous_action = np.zeros(2, dtype=np.float32)
    prev = np.broadcast_to(np.asarray(previous_action, dtype=np.float32).reshape(-1, 2), (batch, 2))
    radius = np.broadcast_to(np.asarray(robot_radius, dtype=np.float32).reshape(-1, 1), (batch, 1))
    feature = encoder_forward(policy, x)
    return actor_forward(policy, feature, prev, radius)


def executed_action(policy, actions):
    """What the controller executes: the first action of each sequence,
    clamped to the bounds (non-finite components become 0). `[B, 2]`."""
    first = np.where(np.isfinite(actions[:, 0]), actions[:, 0], np.float32(0))
    low, high = bounds_of(policy)
    return np.clip(first, low, high)


def read_input(path, policy):
    """`(images, previous_action, robot_radius)` from an input `.npz`."""
    with np.load(path) as data:
        if "images" in data:
            images = data["images"]
        elif "frames" in data and "goal" in data:
            images = stack_frames(list(data["frames"]), data["goal"], policy.input_size)
        else:
            raise ValueError(f"{path}: needs `images`, or `frames` and `goal`")
        prev = data["previous_action"] if "previous_action" in data else None
        radius = data["robot_radius"] if "robot_radius" in data else ROBOT_RADIUS
    return images, prev, radius


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="policy checkpoint (*.safetensors, f32 or f16)")
    parser.add_argument("input", help="input .npz (images, or frames + goal; see the module doc)")
    parser.add_argument("--no-verify", action="store_true", help="skip the checksum check")
    args = parser.parse_args(argv)
    try:
        policy = load_policy(args.checkpoint, verify=not args.no_verify)
        images, prev, radius = read_input(args.input, policy)
        actions = policy_forward(policy, images, prev, radius)
    except (CheckpointError, ValueError, OSError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps({
        "checkpoint": args.checkpoint,
        "preset": policy.meta.get("preset"),
        "actions": actions.astype(float).tolist(),
        "executed": executed_action(policy, actions).astype(float).tolist(),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
