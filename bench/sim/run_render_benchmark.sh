#!/bin/bash
# Simulator renderer benchmark: median / p90 ms per frame and fps at 640x480
# for the small office (office_loop's drive), colour + depth + all noise.
# Writes bench/results/sim_render.md (and .json). Run from the repository
# root after building (devel/ holds render_benchmark).
#   bench/sim/run_render_benchmark.sh [--frames N] [--threads N] [--scenario FILE]
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BIN="${RENDER_BENCHMARK:-$ROOT/devel/lib/groundfusion_sim/render_benchmark}"
if [[ ! -x "$BIN" ]]; then
  echo "run_render_benchmark: $BIN not found (build groundfusion_sim first)" >&2
  exit 1
fi
mkdir -p "$ROOT/bench/results"
FRAMES=300
THREADS=2
EXTRA=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --frames) FRAMES="$2"; shift 2 ;;
    --threads) THREADS="$2"; shift 2 ;;
    --scenario) EXTRA+=(--scenario "$2"); shift 2 ;;
    *) echo "run_render_benchmark: unknown option $1" >&2; exit 2 ;;
  esac
done
export GROUNDFUSION_CONFIG_DIR="${GROUNDFUSION_CONFIG_DIR:-$ROOT/config}"
# Sleeping (not spinning) OpenMP workers: on a machine whose two cores are
# shared with other jobs, spinning threads wait for a descheduled peer at every
# barrier. Override by setting OMP_WAIT_POLICY yourself.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-PASSIVE}"
"$BIN" --frames "$FRAMES" --threads "$THREADS" "${EXTRA[@]}" \
  --output "$ROOT/bench/results/sim_render.md" --output "$ROOT/bench/results/sim_render.json"
