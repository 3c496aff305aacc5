#!/bin/sh
# Runs a command at idle CPU priority: SCHED_IDLE (it only gets CPU time no
# normal process wants), or nice 19 where SCHED_IDLE is refused. The demo's
# launch-prefix for the SLAM nodelet manager, so that the simulated Kinect,
# which on the robot is hardware, is not slowed down by the SLAM it feeds.
#   scripts/run_idle.sh COMMAND [ARGS...]
if [ "$#" -eq 0 ]; then
  echo "run_idle.sh: no command given" >&2
  exit 2
fi
if chrt --idle 0 true 2>/dev/null; then
  exec chrt --idle 0 "$@"
fi
echo "run_idle.sh: SCHED_IDLE refused (chrt --idle); running at nice 19" >&2
exec nice -n 19 "$@"
