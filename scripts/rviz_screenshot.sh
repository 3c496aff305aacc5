#!/bin/bash
# Headless rviz screenshot: starts Xvfb, runs a launch file with rviz, waits,
# grabs the screen with xwd and converts it to PNG.
#   scripts/rviz_screenshot.sh OUT.png WAIT_S LAUNCH_FILE [roslaunch args...]
# Example:
#   scripts/rviz_screenshot.sh docs/images/sim_rviz.png 12 launch/sim.launch \
#       scenario:=office_loop drive_script:=true rviz:=true
set -eo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 3 ]; then
  echo "usage: $0 OUT.png WAIT_S LAUNCH_FILE [roslaunch args...]" >&2
  exit 2
fi
out="$1"; wait_s="$2"; launch="$3"; shift 3
source scripts/env.sh
for tool in Xvfb xwd /usr/bin/convert roslaunch; do
  command -v "$tool" >/dev/null || { echo "missing $tool: run scripts/install_deps.sh" >&2; exit 2; }
done
display=":$(( 90 + RANDOM % 9 ))"
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
xvfb_pid=$!
export DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1
log="$(mktemp /tmp/gf_screenshot.XXXXXX.log)"
cleanup() {
  [ -n "${launch_pid:-}" ] && kill -INT "$launch_pid" 2>/dev/null && wait "$launch_pid" 2>/dev/null || true
  kill "$xvfb_pid" 2>/dev/null || true
}
trap cleanup EXIT
sleep 1
roslaunch "$launch" "$@" >"$log" 2>&1 &
launch_pid=$!
sleep "$wait_s"
if ! kill -0 "$launch_pid" 2>/dev/null; then
  echo "roslaunch exited early; its log:" >&2
  tail -n 40 "$log" >&2
  exit 1
fi
mkdir -p "$(dirname "$out")"
tmp="${out%.png}.tmp.png"
xwd -root -display "$display" | /usr/bin/convert xwd:- "$tmp"
mv "$tmp" "$out"
echo "wrote $out (roslaunch log: $log)"
