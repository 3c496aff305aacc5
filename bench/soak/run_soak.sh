#!/bin/bash
# `make soak` (not part of `make test`): the SLAM nodelet beside the simulator
# for GF_SOAK_FRAMES frames (20000: office_loop's rectangle driven 14 times,
# bench/soak/soak_office.yaml, about 12 minutes at the simulator's pace), on a
# ROS master of its own. soak_logger.py records the nodelet manager's resident
# memory, the per-frame processing time and the ~path messages once a minute;
# soak_report.py writes bench/results/soak.md and soak.png from that log.
#   bash bench/soak/run_soak.sh
# Environment: GF_SOAK_FRAMES (20000), GF_SOAK_WORK (/tmp/groundfusion_soak: the
# launch log, the CSV, the maps folder), GF_SOAK_RTF (1.0), GF_SOAK_PERIOD_S (60:
# the logger's sampling period, wall clock), GF_SOAK_PREFIX (the nodelet
# manager's launch-prefix, scripts/run_idle.sh by default: a wrapper script that
# execs `heaptrack -o FILE scripts/run_idle.sh "$@"` profiles its heap).
set -eo pipefail
cd "$(dirname "$0")/../.."
source scripts/env.sh
frames="${GF_SOAK_FRAMES:-20000}"
work="${GF_SOAK_WORK:-/tmp/groundfusion_soak}"
rtf="${GF_SOAK_RTF:-1.0}"
rm -rf "$work"
mkdir -p "$work"
port="$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')"
export ROS_MASTER_URI="http://localhost:$port" ROS_LOG_DIR="$work/log"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
start="$(date -u +%FT%TZ)"
echo "[soak] $frames frames, master $ROS_MASTER_URI, log $work/launch.log"
setsid roslaunch -p "$port" --screen bench/soak/soak.launch map_dir:="$work/maps" realtime_factor:="$rtf" \
  ${GF_SOAK_PREFIX:+manager_prefix:="$GF_SOAK_PREFIX"} \
  >"$work/launch.log" 2>&1 &
launch_pid=$!
trap 'kill -INT -- -$launch_pid 2>/dev/null || true; wait $launch_pid 2>/dev/null || true' EXIT
# The logger reads simulated time: start it once the launch has set /use_sim_time.
for _ in $(seq 120); do
  rosparam get /use_sim_time >/dev/null 2>&1 && break
  sleep 0.5
done
/usr/bin/python3 bench/soak/soak_logger.py __name:=soak_logger _out:="$work/soak.csv" _frames:="$frames" \
  _period_s:="${GF_SOAK_PERIOD_S:-60}"
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
kill -INT -- -"$launch_pid" 2>/dev/null || true
wait "$launch_pid" 2>/dev/null || true
trap - EXIT
/usr/bin/python3 bench/soak/soak_report.py "$work/soak.csv" bench/results/soak.md bench/results/soak.png \
  --frames "$frames" --started "$start" --load "$load_before" --load-after "$load_after" \
  --code "$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src || echo ' + uncommitted changes')" \
  --cpu "$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)"
echo "[soak] wrote bench/results/soak.md, soak.png"
