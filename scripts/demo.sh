#!/bin/bash
# `make demo`: installs the Debian packages, builds, runs launch/demo.launch
# headless in simulated time (the simulated TurtleBot2 through office_loop), saves
# the map when the drive is over, and prints the ATE against the ground truth,
# the OctoMap's precision / recall against the simulated world, frames processed
# and dropped, and where the outputs are.
#   bash scripts/demo.sh [OUT_DIR]     (default /tmp/groundfusion_demo)
# Environment: GF_DEMO_SCENARIO (office_loop), GF_DEMO_RTF (simulator real-time
# factor, 1.0: real time; a SLAM that falls behind tracks frames without fusing
# them or drops them, see docs/nodes/slam_nodelet.md; < 1 slows the simulator so
# that more frames are fused), GF_DEMO_LOOP_CLOSURE (true | false; default: the
# demo's), GF_DEMO_SKIP_BUILD=1 to skip install + build.
set -eo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/groundfusion_demo}"
scenario="${GF_DEMO_SCENARIO:-office_loop}"
rtf="${GF_DEMO_RTF:-1.0}"
loop_closure="${GF_DEMO_LOOP_CLOSURE:-}"
if [ "${GF_DEMO_SKIP_BUILD:-0}" != 1 ]; then
  bash scripts/install_deps.sh
  bash scripts/build.sh
fi
source scripts/env.sh
case "$scenario" in
  */*|*.yaml) scenario_file="$scenario" ;;
  *) scenario_file="config/scenarios/${scenario}.yaml" ;;
esac
[ -f "$scenario_file" ] || { echo "demo: no scenario $scenario_file" >&2; exit 2; }
scenario_file="$(realpath "$scenario_file")"  # roslaunch runs nodes in ~/.ros
if [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
  # Only ever remove a previous demo output, never an unrelated folder.
  if [ -f "$out/summary.json" ] || [ -f "$out/.groundfusion_demo" ]; then
    rm -rf "$out"
  else
    echo "demo: $out exists and is not a previous demo output; choose another OUT_DIR" >&2
    exit 2
  fi
fi
mkdir -p "$out"
out="$(realpath "$out")"  # the SLAM saves into it from ~/.ros
touch "$out/.groundfusion_demo"
log="$out/demo_launch.log"

echo "[demo] ground-truth world occupancy of $scenario (simulate_dataset, 1 frame)"
simulate_dataset "$scenario_file" "$out/world_truth" --frames 1 --point-spacing 0.05 --no-progress \
  > "$out/world_truth.log" 2>&1 || { cat "$out/world_truth.log"; exit 1; }

echo "[demo] running launch/demo.launch (scenario $scenario, real-time factor $rtf, headless); log: $log"
start=$(date +%s)
set +e
roslaunch --screen launch/demo.launch scenario:="$scenario_file" realtime_factor:="$rtf" out_dir:="$out" \
  ${loop_closure:+loop_closure:="$loop_closure"} > "$log" 2>&1
rc=$?
set -e
echo "[demo] launch finished after $(( $(date +%s) - start )) s wall (rc $rc)"
if [ ! -f "$out/summary.json" ] || [ ! -f "$out/map.bt" ]; then
  echo "[demo] the run did not save a map; the end of $log:" >&2
  tail -n 40 "$log" >&2
  exit 1
fi
/usr/bin/python3 scripts/demo_evaluate.py "$out" "$out/world_truth/world_occupancy.bt" "$(basename "$scenario" .yaml)"
