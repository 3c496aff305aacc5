#!/bin/sh
# Runs a command pinned to the first CPU this process may use (taskset), when
# there are two or more; otherwise runs it as it is. The demo's launch-prefix for
# the simulator: with the SLAM under SCHED_IDLE (run_idle.sh) beside it, a
# single-threaded renderer that keeps its CPU held real time in every run
# measured (bench/results/slam_realtime.md).
#   scripts/run_pinned.sh COMMAND [ARGS...]
if [ "$#" -eq 0 ]; then
  echo "run_pinned.sh: no command given" >&2
  exit 2
fi
cpus="$(sed -n 's/^Cpus_allowed_list:[[:space:]]*//p' /proc/self/status 2>/dev/null)"
first="$(printf '%s' "$cpus" | sed 's/[-,].*//')"
case "$cpus" in
  *[-,]*)
    if [ -n "$first" ] && taskset -c "$first" true 2>/dev/null; then
      exec taskset -c "$first" "$@"
    fi
    echo "run_pinned.sh: could not pin to CPU '$first' (allowed: $cpus); running unpinned" >&2 ;;
esac
exec "$@"
