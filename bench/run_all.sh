#!/bin/bash
# `make bench`: every benchmark of the stack, results in bench/results/.
#   - sim_render.md/.json   simulator renderer fps (issue 3)
#   - octomap_build.md/.json the nodelet's periodic OctoMap / grid build (issue 6)
#   - tracking.md/.csv/.json dense pipeline vs OpenCV / Open3D peers (issue 4)
#   - map_scaling.md/.json/.png per-frame cost against the map's size, long_office and office_loop (issue 32)
#   - loop_closure.md/.json/.png loop closure and relocalisation, off and on (issue 33)
#   - slam_latency.md/.json the nodelet with the live simulator, 3 runs and their median: frames, latency (issue 6)
#   - evo_crosscheck.txt    evaluate_trajectory against evo (issue 2)
# The peers' Python packages (evo, open3d) go into a virtualenv under
# build/bench_venv (PyPI), created on first use; GF_BENCH_NO_VENV=1 skips it
# (then evo and Open3D are skipped with a message if not importable).
# The machine is shared and noisy: every figure is a median / p90 of one run,
# with the load average printed next to it.
set -eo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
mkdir -p bench/results
echo "bench: $(date -u +%FT%TZ), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

venv=build/bench_venv
if [ "${GF_BENCH_NO_VENV:-0}" != 1 ]; then
  if [ ! -x "$venv/bin/python" ]; then
    echo "bench: creating $venv with evo and open3d-cpu from PyPI"
    /usr/bin/python3 -m venv "$venv"
    "$venv/bin/pip" install -q --upgrade pip
    "$venv/bin/pip" install -q evo open3d-cpu || echo "bench: pip install failed; the peers are skipped"
  fi
  export EVO_BIN_DIR="$PWD/$venv/bin" GF_OPEN3D_PYTHON="$PWD/$venv/bin/python"
fi

status=0
echo "== simulator renderer (bench/sim/run_render_benchmark.sh)"
bash bench/sim/run_render_benchmark.sh || status=1

echo "== OctoMap build (octomap_benchmark, office_loop keyframes)"
devel/lib/groundfusion_sim/octomap_benchmark --output bench/results/octomap_build.md \
  --output bench/results/octomap_build.json || status=1

echo "== dense tracking vs peers (bench/tracking/run.sh)"
bash bench/tracking/run.sh bench/results || status=1

echo "== per-frame cost against the map's size (bench/tracking/scaling.py)"
/usr/bin/python3 bench/tracking/scaling.py --out bench/results || status=1

echo "== loop closure and relocalisation (bench/slam/loop_closure.py)"
/usr/bin/python3 bench/slam/loop_closure.py --out bench/results || status=1

echo "== SLAM nodelet with the live simulator in real time (bench/slam/run_latency.sh)"
bash bench/slam/run_latency.sh bench/results || status=1

echo "== evaluate_trajectory vs evo (bench/evo_crosscheck.sh)"
set +e
bash bench/evo_crosscheck.sh > bench/results/evo_crosscheck.txt 2>&1
rc=$?
set -e
tail -n 2 bench/results/evo_crosscheck.txt
[ $rc -eq 0 ] || [ $rc -eq 2 ] || status=1

echo "bench: results in bench/results/ (load average now $(cut -d' ' -f1-3 /proc/loadavg))"
exit $status
