#!/bin/bash
# SLAM nodelet against the live simulator in real time (issue 6): frames in,
# processed and dropped, latency from the image stamp to the published pose,
# and the processing time per frame (median / 90th percentile), 2 cores.
#
#   bench/slam/run_latency.sh [OUT_DIR]     (default: bench/results)
#
# Runs scripts/demo.sh GF_LATENCY_RUNS times (default 3, one after the other)
# with the simulator asked for real time (GF_DEMO_RTF=1.0, office_loop,
# adaptive fusion), without the install/build step (make bench has built), in a
# scratch folder; writes OUT_DIR/slam_latency.md and .json: every run, and the
# median over the runs (the machine is shared: one run is not a measurement).
# Environment: GF_BENCH_WORK (scratch, default /tmp/groundfusion_bench_slam),
# GF_LATENCY_RUNS (>= 1).
set -eo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="${1:-$REPO/bench/results}"
WORK="${GF_BENCH_WORK:-${TMPDIR:-/tmp}/groundfusion_bench_slam}"
RUNS="${GF_LATENCY_RUNS:-3}"
if ! [[ "$RUNS" =~ ^[1-9][0-9]*$ ]]; then
  echo "slam latency bench: GF_LATENCY_RUNS must be a whole number >= 1, got '$RUNS'" >&2
  exit 2
fi
mkdir -p "$OUT" "$WORK"
OUT="$(cd "$OUT" && pwd)"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
dirs=()
for k in $(seq 1 "$RUNS"); do
  dir="$WORK/run$k"
  rm -rf "$dir"
  echo "slam latency bench: run $k of $RUNS ($dir)"
  GF_DEMO_RTF=1.0 GF_DEMO_SKIP_BUILD=1 bash "$REPO/scripts/demo.sh" "$dir" > "$dir.log" 2>&1 || {
    echo "slam latency bench: the demo failed; the end of $dir.log:" >&2
    tail -n 30 "$dir.log" >&2
    exit 1
  }
  dirs+=("$dir")
done
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 "$REPO/bench/slam/latency_report.py" "$OUT" "$load_before" "$load_after" "${dirs[@]}"
