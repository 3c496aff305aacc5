#!/bin/bash
# Builds the workspace with the committed catkin profile (.catkin_tools/).
# Fails on any compiler warning in the project's own code.
set -eo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
mkdir -p logs
# PIPESTATUS right after the pipeline (a `|| true` would replace it with true's).
set +e
# -j2 as the committed profile has it: catkin writes the jobs of each command
# line back into .catkin_tools/profiles/default/build.yaml (none given: none).
catkin build --no-status --summarize -j2 "$@" 2>&1 | tee logs/catkin_build.log | \
  grep -E "^(Starting|Finished|Failed|Errors|Warnings)|error:|warning:"
rc=${PIPESTATUS[0]}
set -e
if [ "$rc" -ne 0 ]; then
  echo "catkin build failed (rc=$rc); see logs/catkin_build.log and logs/<package>/"
  exit "$rc"
fi
# catkin echoes every compiler warning of the packages it (re)built.
if grep -qE "warning:" logs/catkin_build.log; then
  echo "compiler warnings (see logs/catkin_build.log):"
  grep -E "warning:" logs/catkin_build.log | sort -u | head -n 20
  [ "${GF_ALLOW_WARNINGS:-0}" = 1 ] || exit 3
fi
