#!/bin/bash
# Tracking benchmark (issue 4): groundfusion's dense frame-to-model pipeline
# against OpenCV's FastICPOdometry / RgbdICPOdometry and Open3D's
# t.pipelines.slam, on the same frames, 2 threads, 640x480.
#
#   bench/tracking/run.sh [OUT_DIR]        (default: bench/results)
#
# Datasets: ../shared/data/tum_fr1_xyz_first37 (GROUNDFUSION_DATA overrides
# the data folder) and the simulator's office_loop, generated once into
# $GF_BENCH_WORK/office_loop_data (default /tmp/groundfusion_bench_tracking;
# or taken from GF_OFFICE_LOOP_DIR).
# Environment:
#   GF_DEVEL                 devel space with run_dataset (default: <repo>/devel)
#   GF_OPEN3D_PYTHON         python with open3d (default: /usr/bin/python3; Open3D
#                            is skipped with a message when it cannot be imported)
#   GF_BENCH_OFFICE_FRAMES   limit the office_loop frames (default: all)
#   GF_BENCH_SKIP_OFFICE=1   TUM only
#   GF_BENCH_WORK            scratch folder (default /tmp/groundfusion_bench_tracking)
#   GF_BENCH_TUM_REPEATS     rounds over TUM fr1/xyz (default 3): every method once
#                            per round, the rounds one after the other, and the
#                            times of all rounds pooled (37 frames is a short
#                            sample on a shared machine); ATE from the first round
# Writes OUT_DIR/tracking.md, tracking.csv, tracking.json.
set -eo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="${1:-$REPO/bench/results}"
DEVEL="${GF_DEVEL:-$REPO/devel}"
DATA="${GROUNDFUSION_DATA:-$REPO/../shared/data}"
PY="${GF_OPEN3D_PYTHON:-/usr/bin/python3}"
export OMP_NUM_THREADS=2
# OpenMP threads spin briefly between the pipeline's parallel regions, then
# sleep: GOMP_SPINCOUNT=100000 (~0.1 ms). Fully passive waiting costs a
# futex wake-up per region (office 300 back to back on a quiet machine:
# 38.1 / 43.5 ms passive, 32.4 ms with the short spin); long spinning (the
# libgomp default, or active) steals the cores from other jobs on a shared
# machine (measured 735 -> 250 ms per frame under a load of 4 with passive).
# Override with OMP_WAIT_POLICY / GOMP_SPINCOUNT.
if [ -z "${OMP_WAIT_POLICY:-}" ]; then
  export GOMP_SPINCOUNT="${GOMP_SPINCOUNT:-100000}"
fi
export PATH="/usr/bin:$PATH" PYENV_VERSION=system

mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
# Scratch (trajectories, the simulated office_loop) stays outside the repository.
WORK="${GF_BENCH_WORK:-${TMPDIR:-/tmp}/groundfusion_bench_tracking}"
mkdir -p "$WORK"

RUN_DATASET="$DEVEL/lib/groundfusion_core/run_dataset"
if [ ! -x "$RUN_DATASET" ]; then
  echo "[bench/tracking] $RUN_DATASET not found: build groundfusion_core first (catkin build)" >&2
  exit 1
fi
LIBDIR="$DEVEL/lib"
[ -f "$LIBDIR/libgroundfusion_io.so" ] || LIBDIR="$DEVEL/.private/groundfusion_core/lib"

echo "[bench/tracking] building the OpenCV peers"
g++ -O2 -std=c++17 -I"$REPO/src/groundfusion_core/include" -I/usr/include/eigen3 \
  -I/usr/include/opencv4 "$REPO/bench/tracking/opencv_peers.cc" -o "$WORK/opencv_peers" \
  -L"$LIBDIR" -Wl,-rpath,"$LIBDIR" -lgroundfusion_io -lgroundfusion_camera \
  -lgroundfusion_geometry -lopencv_rgbd -lopencv_core -lopencv_imgproc -lopencv_imgcodecs

DATASETS=()
TUM="$DATA/tum_fr1_xyz_first37"
if [ -d "$TUM" ]; then
  DATASETS+=("tum_fr1_xyz_first37=$TUM")
else
  echo "[bench/tracking] $TUM not found: TUM part skipped" >&2
fi

if [ "${GF_BENCH_SKIP_OFFICE:-0}" != "1" ]; then
  OFFICE="${GF_OFFICE_LOOP_DIR:-$WORK/office_loop_data}"
  SIM="$DEVEL/lib/groundfusion_sim/simulate_dataset"
  [ -x "$SIM" ] || SIM="$DEVEL/.private/groundfusion_sim/lib/groundfusion_sim/simulate_dataset"
  if [ ! -f "$OFFICE/rgb.txt" ]; then
    if [ -x "$SIM" ]; then
      echo "[bench/tracking] simulating office_loop into $OFFICE (a few minutes)"
      "$SIM" "$REPO/config/scenarios/office_loop.yaml" "$OFFICE" --overwrite --no-progress
    else
      echo "[bench/tracking] simulate_dataset not built: office_loop skipped" >&2
    fi
  fi
  [ -f "$OFFICE/rgb.txt" ] && DATASETS+=("office_loop=$OFFICE")
fi

# Ours without the photometric term: config/tracking.yaml with w_rgb 0.
sed 's/^  w_rgb: .*/  w_rgb: 0.0/' "$REPO/config/tracking.yaml" > "$WORK/tracking_icp_only.yaml"
grep -q '^  w_rgb: 0.0$' "$WORK/tracking_icp_only.yaml" || { echo "[bench/tracking] no w_rgb key" >&2; exit 1; }

for entry in "${DATASETS[@]}"; do
  name="${entry%%=*}"
  dir="${entry#*=}"
  LIMIT=()
  if [ "$name" = office_loop ] && [ -n "${GF_BENCH_OFFICE_FRAMES:-}" ]; then
    LIMIT=(--max-frames "$GF_BENCH_OFFICE_FRAMES")
  fi
  rounds=1
  [ "$name" = tum_fr1_xyz_first37 ] && rounds="${GF_BENCH_TUM_REPEATS:-3}"
  rm -rf "$WORK/$name/round"*
  for round in $(seq 1 "$rounds"); do
    # Round 1 writes into the dataset's folder, later rounds into round<N>/.
    W="$WORK/$name"
    [ "$round" -gt 1 ] && W="$WORK/$name/round$round"
    mkdir -p "$W"
    tag="$name"
    [ "$rounds" -gt 1 ] && tag="$name (round $round of $rounds)"
    echo "[bench/tracking] $tag: groundfusion"
    "$RUN_DATASET" "$dir" "$W" --config "$REPO/config/tracking.yaml" --no-progress --no-ply \
      "${LIMIT[@]}" | tee "$W/groundfusion.log"
    echo "[bench/tracking] $tag: groundfusion, ICP only (w_rgb 0)"
    "$RUN_DATASET" "$dir" "$W/groundfusion_icp" --config "$WORK/tracking_icp_only.yaml" --no-progress --no-ply \
      --no-octomap --no-grid "${LIMIT[@]}" > "$W/groundfusion_icp.log"
    echo "[bench/tracking] $tag: OpenCV FastICPOdometry, RgbdICPOdometry"
    "$WORK/opencv_peers" "$dir" "$W" --threads 2 "${LIMIT[@]}"
    for variant in "" _colour; do
      echo "[bench/tracking] $tag: Open3D t.pipelines.slam${variant:+ with colour}"
      rc=0
      "$PY" "$REPO/bench/tracking/open3d_peer.py" "$dir" "$W" --threads 2 ${variant:+--colour} || rc=$?
      if [ $rc -ne 0 ]; then
        rm -f "$W/open3d_slam${variant}_trajectory.txt" "$W/open3d_slam${variant}_times.txt"
        [ $rc -eq 3 ] || echo "[bench/tracking] Open3D${variant:+ with colour} failed (exit $rc), skipped" >&2
      fi
    done
  done
done

/usr/bin/python3 "$REPO/bench/tracking/compare.py" "$OUT" "$WORK" "${DATASETS[@]}"
if [ -n "${GF_BENCH_OFFICE_FRAMES:-}" ]; then
  printf '\nNote: office_loop was limited to its first %s frames (GF_BENCH_OFFICE_FRAMES).\n' \
    "$GF_BENCH_OFFICE_FRAMES" >> "$OUT/tracking.md"
fi
echo "[bench/tracking] wrote $OUT/tracking.md, tracking.csv, tracking.json"
