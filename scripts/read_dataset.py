#!/usr/bin/env python3
"""Open a HuRoN-sim dataset (written by `selfi collect`) with numpy + safetensors.

Usage: read_dataset.py DATASET_DIR [CHUNK_INDEX]

Prints the manifest's totals and the shape and dtype of every tensor of one
chunk (default: chunk 0), after checking its size and CRC-32 against the
manifest. Needs `pip install numpy safetensors`. Format:
docs/formats/dataset.md.
"""

import json
import sys
import zlib
from pathlib import Path

from safetensors import safe_open
from safetensors.numpy import load_file


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    root = Path(sys.argv[1])
    index = int(sys.argv[2]) if len(sys.argv) == 3 else 0
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["format"] == "huron-sim" and manifest["version"] == 1, manifest["format"]
    entry = manifest["chunks"][index]
    path = root / entry["file"]
    data = path.read_bytes()
    if len(data) != entry["bytes"] or zlib.crc32(data) != entry["crc32"]:
        print(f"{entry['file']}: size or CRC-32 does not match the manifest", file=sys.stderr)
        return 1

    # The few lines a user needs: every tensor as a numpy array.
    chunk = load_file(path)
    with safe_open(path, framework="numpy") as f:
        meta = f.metadata()

    steps = sum(c["steps"] for c in manifest["chunks"])
    dt = manifest["dataset"]["dt"]
    print(f"dataset {root}: {steps} steps ({steps * dt / 3600:.2f} h), "
          f"{len(manifest['chunks'])} chunks, {len(manifest['episodes'])} episodes, "
          f"H = {manifest['dataset']['camera_size']}")
    print(f"{entry['file']}: {meta['steps']} steps, chunk {meta['chunk_index']}, "
          f"format {meta['format']} v{meta['version']}")
    for name, array in chunk.items():
        print(f"  {name:20s} {str(array.dtype):8s} {list(array.shape)}")

    # Example: the valid points of the live cloud of the first row, and the
    # transitions that may be bootstrapped (same episode, not truncated).
    n = int(chunk["cloud_count"][0])
    first_cloud = chunk["cloud"][0, :n]
    same_episode = chunk["episode"][1:] == chunk["episode"][:-1]
    bootstrap = same_episode & (chunk["truncated"][:-1] == 0)
    print(f"row 0: {n} cloud points, first {first_cloud[:1].tolist()}; "
          f"{int(bootstrap.sum())} of {len(bootstrap)} rows have a successor in this chunk")
    return 0


if __name__ == "__main__":
    sys.exit(main())
