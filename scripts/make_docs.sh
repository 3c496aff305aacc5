#!/bin/bash
# `make docs`: regenerates the images of README.md and docs/ from one run of the
# demo with the current code, and their caption file.
#   bash scripts/make_docs.sh
# It installs and builds if needed (as `make demo`), then runs scripts/demo.sh (the
# simulated TurtleBot2 through office_loop, headless, real time) into a temporary
# folder, on a ROS master of its own (a free port) and a virtual X server (Xvfb).
# While the drive runs, rviz is started twice for a few seconds, at idle CPU
# priority (scripts/run_idle.sh, like the SLAM: the simulated camera keeps real
# time): rviz/sim.rviz (the simulated world and the camera images) and
# rviz/slam.rviz (the SLAM's map, paths and health), each screenshotted with xwd.
# When the demo has saved and evaluated its map, it writes into docs/images/:
#   demo_trajectory_grid.png  the demo's trajectory over its occupancy grid
#                             (scripts/demo_evaluate.py's plot)
#   sim_rviz.png, slam_rviz.png  the two rviz screenshots
#   README.md                 which command and run made them, and what the run
#                             measured, next to bench/results/slam_latency.md's
# Nothing in docs/images/ changes unless every image was made.
# Environment: GF_DOCS_SKIP_BUILD=1 (no install / build), GF_DOCS_KEEP=1 (keep the
# temporary folder), GF_DOCS_SIM_SHOT_S (22) and GF_DOCS_SLAM_SHOT_S (50): seconds
# of simulated time after the simulator's start at which each view is grabbed
# (office_loop's drive ends at about 52 s); each rviz starts 14 s earlier.
set -eo pipefail
cd "$(dirname "$0")/.."
sim_shot_s="${GF_DOCS_SIM_SHOT_S:-22}"
slam_shot_s="${GF_DOCS_SLAM_SHOT_S:-50}"
rviz_lead_s=14
sim_start_s=100  # sim_node's ~start_time_s (the stamp of simulated t = 0)

if [ "${GF_DOCS_SKIP_BUILD:-0}" != 1 ]; then
  bash scripts/install_deps.sh
  bash scripts/build.sh
fi
source scripts/env.sh
for tool in Xvfb xwd /usr/bin/convert rviz roslaunch; do
  command -v "$tool" >/dev/null || { echo "make_docs: missing $tool: run scripts/install_deps.sh" >&2; exit 2; }
done

tmp="$(mktemp -d "${TMPDIR:-/tmp}/groundfusion_docs.XXXXXX")"
out="$tmp/demo"
mkdir -p "$tmp/images" "$tmp/log"
xvfb_pid=""; demo_pid=""; rviz_pid=""
cleanup() {
  if [ -n "$rviz_pid" ]; then kill -INT "$rviz_pid" 2>/dev/null && wait "$rviz_pid" 2>/dev/null || true; fi
  if [ -n "$demo_pid" ]; then kill -INT -- "-$demo_pid" 2>/dev/null && wait "$demo_pid" 2>/dev/null || true; fi
  [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null && wait "$xvfb_pid" 2>/dev/null || true
  if [ "${GF_DOCS_KEEP:-0}" = 1 ]; then
    echo "make_docs: kept $tmp"
  else
    rm -rf "$tmp"
  fi
}
trap cleanup EXIT

# A master of our own on a free port, logs in the temporary folder.
port="$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')"
export ROS_MASTER_URI="http://localhost:$port" ROS_LOG_DIR="$tmp/log"
Xvfb -displayfd 3 -screen 0 1280x800x24 -nolisten tcp 3>"$tmp/display" >"$tmp/xvfb.log" 2>&1 &
xvfb_pid=$!
for _ in $(seq 50); do [ -s "$tmp/display" ] && break; sleep 0.2; done
[ -s "$tmp/display" ] || { echo "make_docs: Xvfb did not start; $tmp/xvfb.log:" >&2; cat "$tmp/xvfb.log" >&2; exit 1; }
export DISPLAY=":$(tr -d '[:space:]' < "$tmp/display")" LIBGL_ALWAYS_SOFTWARE=1

cpu="$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
echo "[make_docs] the demo into $out (master $ROS_MASTER_URI, display $DISPLAY); log: $tmp/demo.log"
# In a process group of its own, so that an interrupted run stops roslaunch too.
GF_DEMO_SKIP_BUILD=1 setsid bash scripts/demo.sh "$out" >"$tmp/demo.log" 2>&1 &
demo_pid=$!

# Waits until the simulated clock reaches $1 s (absolute), while the demo runs;
# prints the SLAM's last health counters then. Exit 1 if the demo ends first.
wait_clock() {
  /usr/bin/python3 - "$1" "$demo_pid" "$sim_start_s" <<'EOF'
import os, sys, time
import rosgraph
target, pid, start = float(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
def alive():  # a finished demo not yet waited for is a zombie: not alive
    try:
        with open('/proc/%d/stat' % pid) as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except (OSError, IndexError):
        return False
deadline = time.time() + 900
while not rosgraph.Master('/docs_clock_wait').is_online():
    if not alive() or time.time() > deadline:
        sys.exit('make_docs: the demo ended (or no master) before simulated time %.0f s' % target)
    time.sleep(1.0)
import rospy
from rosgraph_msgs.msg import Clock
from groundfusion_msgs.msg import TrackingHealth
state = {'clock': 0.0, 'health': None}
rospy.init_node('docs_clock_wait', anonymous=True, disable_signals=True)
rospy.Subscriber('/clock', Clock, lambda m: state.__setitem__('clock', m.clock.to_sec()), queue_size=1)
rospy.Subscriber('/slam/health', TrackingHealth, lambda m: state.__setitem__('health', m), queue_size=1)
while state['clock'] < target:
    if not alive() or time.time() > deadline:
        sys.exit('make_docs: the demo ended at simulated time %.1f s, before %.0f s' % (state['clock'], target))
    time.sleep(0.2)
h = state['health']
if h is None:
    print('t = %.1f s: no health yet' % (state['clock'] - start))
else:
    print('t = %.1f s: %d frames in, %d processed (%d tracked only), %d dropped, %d rejected, %d failures'
          % (state['clock'] - start, h.frames_in, h.frames_processed, h.frames_track_only, h.frames_dropped,
             h.frames_rejected, h.failures))
EOF
}

# Starts rviz with config $1 at simulated time $2 - rviz_lead_s, grabs the screen at
# $2 into $3, stops rviz; appends "name: health counters" to $tmp/shots.txt.
shot() {
  local config="$1" at="$2" png="$3" name counters
  name="$(basename "$png" .png)"
  wait_clock $(( sim_start_s + at - rviz_lead_s )) >/dev/null
  echo "[make_docs] rviz $config (screenshot at simulated t = $at s)"
  scripts/run_idle.sh rviz -d "$config" __name:="docs_rviz_$name" >"$tmp/rviz_$name.log" 2>&1 &
  rviz_pid=$!
  counters="$(wait_clock $(( sim_start_s + at )))"
  kill -0 "$rviz_pid" 2>/dev/null || { echo "make_docs: rviz exited early; $tmp/rviz_$name.log:" >&2; tail -n 30 "$tmp/rviz_$name.log" >&2; exit 1; }
  xwd -root -display "$DISPLAY" | /usr/bin/convert xwd:- "$png"
  kill -INT "$rviz_pid" 2>/dev/null || true
  for _ in $(seq 20); do kill -0 "$rviz_pid" 2>/dev/null || break; sleep 0.5; done
  kill -KILL "$rviz_pid" 2>/dev/null || true
  wait "$rviz_pid" 2>/dev/null || true
  rviz_pid=""
  # An empty 3D view (rviz had drawn nothing yet) is one flat grey: no spread of grey
  # levels in the view's area (both configs dock their panels on the left).
  local spread
  spread="$(/usr/bin/convert "$png" -crop 880x680+370+70 -colorspace Gray -format '%[fx:standard_deviation]' info:)"
  if /usr/bin/python3 -c "import sys; sys.exit(0 if float('$spread') > 0.02 else 1)"; then :; else
    echo "make_docs: $png: the 3D view looks empty (grey-level spread $spread)" >&2
    exit 1
  fi
  echo "$name: $counters" >> "$tmp/shots.txt"
}

shot rviz/sim.rviz "$sim_shot_s" "$tmp/images/sim_rviz.png"
shot rviz/slam.rviz "$slam_shot_s" "$tmp/images/slam_rviz.png"

set +e
wait "$demo_pid"
demo_rc=$?
set -e
demo_pid=""
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
sed -n '/^groundfusion demo results/,$p' "$tmp/demo.log"
if [ "$demo_rc" -ne 0 ] || [ ! -f "$out/results.json" ] || [ ! -f "$out/trajectory_over_grid.png" ]; then
  echo "make_docs: the demo failed (rc $demo_rc); the end of its log:" >&2
  tail -n 40 "$tmp/demo.log" >&2
  exit 1
fi
cp "$out/trajectory_over_grid.png" "$tmp/images/demo_trajectory_grid.png"

/usr/bin/python3 - "$out/results.json" bench/results/slam_latency.json "$tmp/shots.txt" \
    "$cpu" "$(nproc)" "$load_before" "$load_after" "$sim_shot_s" "$slam_shot_s" "$rviz_lead_s" \
    > "$tmp/images/README.md" <<'EOF'
import json, sys
res = json.load(open(sys.argv[1]))
bench = json.load(open(sys.argv[2]))['median']
shots = dict(l.strip().split(': ', 1) for l in open(sys.argv[3]) if ': ' in l)
cpu, ncpu, load_before, load_after, sim_at, slam_at, lead = sys.argv[4:11]
r = lambda k: res.get(k)
print('# The images of the README and docs/')
print()
print('All three come from one run of `make docs` (`scripts/make_docs.sh`): `scripts/demo.sh` '
      '(the `make demo` run: office_loop, the simulator in real time, the SLAM nodelet in the adaptive mode, '
      'headless) on %s (%s cores), load average %s before and %s after. '
      'They are made together, and `git log docs/images` tells which commit they came with.'
      % (cpu, ncpu, load_before, load_after))
print()
print('| image | what it shows |')
print('|---|---|')
print('| [demo_trajectory_grid.png](demo_trajectory_grid.png) | `scripts/demo_evaluate.py`\'s plot of the run: '
      'the SLAM trajectory and the aligned ground truth over the saved `map.pgm` |')
print('| [sim_rviz.png](sim_rviz.png) | rviz with `rviz/sim.rviz` at simulated t = %s s: the simulated office, the robot, '
      'its true path, the colour and depth images |' % sim_at)
print('| [slam_rviz.png](slam_rviz.png) | rviz with `rviz/slam.rviz` at simulated t = %s s: the map cloud, '
      'the OctoMap markers coloured by height, `/map`, the estimated camera path (orange), the true base path (green), '
      'the health text and the camera image |' % slam_at)
print()
print('rviz ran only for the %s s of simulated time before each screenshot, at idle CPU priority beside the '
      'SLAM (`scripts/run_idle.sh`). The SLAM\'s counters when each was taken (the health text in '
      'slam_rviz.png is the last one rviz had drawn by then, a little earlier):' % lead)
print()
for name in ('sim_rviz', 'slam_rviz'):
    print('- %s: %s' % (name, shots.get(name, 'not recorded')))
print()
print('What the run measured (its `results.json`; the plot\'s title shows the first two):')
print()
rows = [
    ('ATE RMSE (SE(3)-aligned)', '%.2f cm' % r('ate_rmse_cm'), '%.2f cm' % (bench['ate_rmse_m'] * 100)),
    ('OctoMap precision / recall', '%.3f / %.3f' % (r('octomap_precision'), r('octomap_recall')),
     '%.3f / %.3f' % (bench['octomap_precision'], bench['octomap_recall'])),
    ('frames synchronised', '%d' % (r('frames_in') + r('frames_dropped')),
     '%d' % (bench['frames_in'] + bench['frames_dropped'])),
    ('frames processed (of them tracked only)', '%d (%d)' % (r('frames_processed'), r('frames_track_only')),
     '%d (%d)' % (bench['frames_processed'], bench['frames_track_only'])),
    ('frames dropped / rejected', '%d / %d' % (r('frames_dropped'), r('frames_rejected')),
     '%d / %d' % (bench['frames_dropped'], bench['frames_rejected'])),
    ('tracking failures', '%d' % r('failures'), '%d' % bench['failures']),
    ('processing per frame, median / p90', '%.0f / %.0f ms' % (r('processing_median_ms'), r('processing_p90_ms')),
     '%.0f / %.0f ms' % (bench['processing_median_s'] * 1e3, bench['processing_p90_s'] * 1e3)),
    ('image stamp to pose, median / p90', '%.0f / %.0f ms' % (r('latency_median_ms'), r('latency_p90_ms')),
     '%.0f / %.0f ms' % (bench['latency_median_s'] * 1e3, bench['latency_p90_s'] * 1e3)),
    ('simulated time per wall second', '%.3f' % (r('realtime_factor_achieved') or float('nan')),
     '%.3f' % bench['realtime_factor_achieved']),
]
print('| | this run | [slam_latency.md](../../bench/results/slam_latency.md), median of its runs (no rviz) |')
print('|---|---|---|')
for row in rows:
    print('| %s | %s | %s |' % row)
print()
rtf = r('realtime_factor_achieved') or 0.0
if rtf < 0.995 or r('frames_dropped'):
    print('In this run the simulator held %.3f of real time and the SLAM dropped %d frames (slam_latency.md\'s '
          'median: %.3f and %d); the load average was %s before and %s after (the machine is shared).'
          % (rtf, r('frames_dropped'), bench['realtime_factor_achieved'], bench['frames_dropped'], load_before,
             load_after))
    print()
print('Where the two columns differ, the images show this run, not the benchmark; the measured results are '
      'in bench/results/.')
EOF

mkdir -p docs/images
for f in demo_trajectory_grid.png sim_rviz.png slam_rviz.png README.md; do
  cp "$tmp/images/$f" "docs/images/$f.tmp"
  mv "docs/images/$f.tmp" "docs/images/$f"
done
echo "[make_docs] wrote docs/images/{demo_trajectory_grid.png,sim_rviz.png,slam_rviz.png,README.md}"
