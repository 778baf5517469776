#!/usr/bin/env bash
# SELFI update at batch 76 with cached features: Rust (burn, Flex CPU backend)
# vs the same update in PyTorch, on this machine, one thread each (SPEC S14).
#
#   bench/compare_selfi_update.sh            # both sides, then the ratio
#
# Environment:
#   THREADS=1          PyTorch intra-op threads (the Rust side is one thread
#                      unless selfi-learn is built with its `rayon` feature)
#   UPDATES=200        timed PyTorch updates (after WARMUP=20)
#   FEATURE_DIM=256    cached feature width (the `cpu` preset; 512 = `paper`)
#   RUST_BENCH_ROW=cpu        divan row to use (the bench's preset argument)
#   RUST_UPDATES_PER_ITER=2   updates in one divan iteration (the bench does a
#                             critic-only update and an actor update per iteration)
#   NICE=10            niceness of both runs (0 for a quiet machine)
#   PYTHON=python3     interpreter that creates bench/pytorch/.venv
#   SKIP_RUST=1 / SKIP_PYTORCH=1   run one side only
#
# Rust: `selfi bench-update` if the CLI has it, else
# `cargo bench -p selfi-learn --bench selfi_update` (divan; the mean time of one
# iteration = one critic-only + one actor update, halved, as in a run).
# PyTorch: bench/pytorch/selfi_update.py in bench/pytorch/.venv, created and
# filled from bench/pytorch/requirements.txt when missing.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
threads="${THREADS:-1}"
updates="${UPDATES:-200}"
warmup="${WARMUP:-20}"
feature_dim="${FEATURE_DIM:-256}"
nice_level="${NICE:-10}"
python="${PYTHON:-python3}"
venv="$root/bench/pytorch/.venv"
logs="$root/target/bench-compare"
mkdir -p "$logs"

die() { echo "compare_selfi_update: error: $*" >&2; exit 1; }

# ---------------------------------------------------------------- PyTorch
ensure_torch() {
  if [[ -x "$venv/bin/python" ]] && "$venv/bin/python" -c 'import torch' 2>/dev/null; then
    return
  fi
  command -v "$python" >/dev/null || die "no '$python' to create $venv (set PYTHON=...)"
  echo "== creating $venv and installing torch (CPU wheel index first, then PyPI)" >&2
  "$python" -m venv "$venv" || die "could not create a venv with $python (Debian: apt-get install python3-venv)"
  if ! "$venv/bin/pip" install --quiet --timeout 30 --retries 1 torch \
        --index-url https://download.pytorch.org/whl/cpu >&2 2>"$logs/pip-cpu-index.log"; then
    echo "== the PyTorch CPU index is unreachable ($logs/pip-cpu-index.log); trying PyPI (CUDA wheels, several GB)" >&2
    "$venv/bin/pip" install --quiet -r "$root/bench/pytorch/requirements.txt" >&2 2>"$logs/pip-pypi.log" \
      || die "torch could not be installed (see $logs/pip-pypi.log); install it by hand into $venv, see bench/pytorch/README.md"
  fi
  "$venv/bin/python" -c 'import torch' 2>"$logs/torch-import.log" \
    || die "torch is installed but does not import (see $logs/torch-import.log)"
}

run_pytorch() {
  ensure_torch
  echo "== PyTorch: bench/pytorch/selfi_update.py --threads $threads --updates $updates" >&2
  nice -n "$nice_level" "$venv/bin/python" bench/pytorch/selfi_update.py \
    --threads "$threads" --updates "$updates" --warmup "$warmup" --feature-dim "$feature_dim" \
    | tee "$logs/pytorch.log" >&2
  local line
  line="$(grep '^pytorch_selfi_update ' "$logs/pytorch.log" | tail -n 1)" \
    || die "the PyTorch script printed no result line (see $logs/pytorch.log)"
  local rate fastest_ms
  rate="$(sed -E 's/.* updates_per_s=([0-9.]+).*/\1/' <<<"$line")"
  fastest_ms="$(sed -E 's/.* fastest_ms_per_update=([0-9.]+).*/\1/' <<<"$line")"
  awk -v r="$rate" -v f="$fastest_ms" 'BEGIN { printf "%s %.1f\n", r, 1000 / f }'
}

# ---------------------------------------------------------------- Rust
# Prints "updates/s updates/s" from divan's table: from the mean and from the
# fastest iteration of the chosen row.
parse_divan() {
  "$python" - "$1" "${RUST_BENCH_ROW:-cpu}" "${RUST_UPDATES_PER_ITER:-2}" <<'EOF'
import re, sys
text = open(sys.argv[1], encoding="utf-8").read()
wanted, per_iter = sys.argv[2], float(sys.argv[3])
unit = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
rows = []  # (name, [fastest, slowest, median, mean] in s)
for line in text.splitlines():
    times = re.findall(r"([0-9.]+)\s*(ns|µs|us|ms|s)\b", line)
    if len(times) < 4:
        continue
    name = re.split(r"\s{2,}|│", line.strip("╰├─│ "))[0].strip()
    rows.append((name, [float(v) * unit[u] for v, u in times[:4]]))
if not rows:
    sys.exit("no divan rows with times in " + sys.argv[1])
for name, t in rows:
    print(f"   divan row {name!r}: median {t[2] * 1e3:.2f} ms, mean {t[3] * 1e3:.2f} ms", file=sys.stderr)
pick = [r for r in rows if r[0].lower() == wanted.lower()] or [
    r for r in rows if wanted.lower() in r[0].lower()
]
if not pick:
    sys.exit(f"no divan row named {wanted!r} in {sys.argv[1]} (set RUST_BENCH_ROW)")
name, t = pick[0]
print(f"   using {name!r}: mean per iteration / {per_iter:g} update(s) per iteration", file=sys.stderr)
print(f"{per_iter / t[3]:.1f} {per_iter / t[0]:.1f}")  # from the mean, from the fastest sample
EOF
}

rust_mode=""
detect_rust() {
  command -v cargo >/dev/null || die "cargo not found"
  if grep -q 'BenchUpdate' crates/selfi-cli/src/cli.rs 2>/dev/null; then
    rust_mode=cli
  elif [[ -f crates/selfi-learn/benches/selfi_update.rs ]]; then
    rust_mode=divan
  else
    die "no Rust bench yet: neither 'selfi bench-update' nor crates/selfi-learn/benches/selfi_update.rs (run with SKIP_RUST=1 for the PyTorch side alone)"
  fi
}

# The release build, apart from the timing (it takes minutes; the timing does not).
build_rust() {
  echo "== Rust: release build ($rust_mode)" >&2
  if [[ "$rust_mode" == cli ]]; then
    nice -n "$nice_level" cargo build --quiet --release -p selfi >&2 2>"$logs/rust-build.log" \
      || die "cargo build failed (see $logs/rust-build.log)"
  else
    nice -n "$nice_level" cargo bench --quiet -p selfi-learn --bench selfi_update --no-run \
      >&2 2>"$logs/rust-build.log" || die "cargo bench --no-run failed (see $logs/rust-build.log)"
  fi
}

run_rust() {
  if [[ "$rust_mode" == cli ]]; then
    echo "== Rust: selfi bench-update" >&2
    nice -n "$nice_level" cargo run --quiet --release -p selfi -- bench-update | tee "$logs/rust.log" >&2
    local value
    value="$(grep -oE 'updates_per_s=[0-9.]+' "$logs/rust.log" | tail -n 1 | cut -d= -f2 || true)"
    [[ -n "$value" ]] || value="$(grep -oE '[0-9.]+ updates/s' "$logs/rust.log" | tail -n 1 | cut -d' ' -f1 || true)"
    [[ -n "$value" ]] || die "selfi bench-update printed no 'updates_per_s=' or 'N updates/s' (see $logs/rust.log)"
    echo "$value"  # no fastest figure from the CLI
  else
    echo "== Rust: cargo bench -p selfi-learn --bench selfi_update" >&2
    nice -n "$nice_level" cargo bench --quiet -p selfi-learn --bench selfi_update 2>>"$logs/rust-build.log" \
      | tee "$logs/rust.log" >&2 \
      || die "cargo bench failed (see $logs/rust-build.log)"
    parse_divan "$logs/rust.log"
  fi
}

# ---------------------------------------------------------------- both
# On a shared machine the load drifts: with both sides on, PyTorch runs
# before and after the Rust timing and the ratio uses the mean of the two.
# Each side gives "updates/s from the mean time" and "updates/s from the
# fastest sample" (divan's fastest iteration; PyTorch's fastest pair of
# updates), the second being the less load-sensitive one.
skip_rust="${SKIP_RUST:-0}" skip_torch="${SKIP_PYTORCH:-0}"
rust=() torch_before=() torch_after=()
if [[ "$skip_rust" != 1 ]]; then detect_rust; build_rust; fi
# (Captured first: a failing side must stop the script under `set -e`.)
if [[ "$skip_torch" != 1 ]]; then out="$(run_pytorch)"; read -r -a torch_before <<<"$out"; fi
if [[ "$skip_rust" != 1 ]]; then out="$(run_rust)"; read -r -a rust <<<"$out"; fi
if [[ "$skip_torch" != 1 && "$skip_rust" != 1 ]]; then out="$(run_pytorch)"; read -r -a torch_after <<<"$out"; fi
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
torch=() runs=""
if ((${#torch_before[@]})); then
  runs="${torch_before[0]}"
  if ((${#torch_after[@]})); then runs+=", ${torch_after[0]}"; else torch_after=("${torch_before[@]}"); fi
  torch=(
    "$(awk -v a="${torch_before[0]}" -v b="${torch_after[0]}" 'BEGIN { printf "%.1f", (a + b) / 2 }')"
    "$(awk -v a="${torch_before[1]}" -v b="${torch_after[1]}" 'BEGIN { printf "%.1f", (a > b ? a : b) }')"
  )
fi
((${#rust[@]} == 0)) || echo "rust    selfi update: ${rust[0]} updates/s (1 thread)${rust[1]:+; fastest sample ${rust[1]} updates/s}"
((${#torch[@]} == 0)) || echo "pytorch selfi update: ${torch[0]} updates/s ($threads thread(s); runs: $runs); fastest sample ${torch[1]} updates/s"
if ((${#rust[@]} && ${#torch[@]})); then
  awk -v r="${rust[0]}" -v p="${torch[0]}" 'BEGIN { printf "ratio rust/pytorch = %.2f\n", r / p }'
  if [[ -n "${rust[1]:-}" ]]; then
    awk -v r="${rust[1]}" -v p="${torch[1]}" 'BEGIN { printf "ratio rust/pytorch (fastest samples) = %.2f\n", r / p }'
  fi
fi
