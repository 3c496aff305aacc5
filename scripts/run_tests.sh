#!/bin/bash
# The README's test command (`make test`): installs the Debian packages, builds the
# workspace, runs every gtest and rostest, and ends with `N passed, N failed`.
# Exits non-zero on a build failure, any test failure, or when no test ran.
set -eo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
source scripts/env.sh
# What git says of the tree now: the build and the tests must not change it.
mkdir -p logs
/usr/bin/python3 scripts/check_tree_unchanged.py --save logs/tree_before.txt
bash scripts/build.sh

# Old results survive between runs: remove them so only this run is counted.
rm -rf build/*/test_results
# The Markdown's relative links (README.md, docs/, bench/, src/): one test case in
# the count below; a broken link is printed here and fails the run at the end.
/usr/bin/python3 scripts/check_links.py --junit build/docs_links/test_results/docs_links/docs_links.xml \
  || echo "check_links.py: broken links in the Markdown (listed above); counted as a failure below"
set +e
catkin test --no-status -j1 > logs/catkin_test.log 2>&1
test_rc=$?
set -e
# Show the failing parts of the log (if any) without flooding the terminal.
if [ $test_rc -ne 0 ]; then
  echo "catkin test exited with $test_rc; the end of logs/catkin_test.log:"
  tail -n 60 logs/catkin_test.log
fi
/usr/bin/python3 scripts/check_tree_unchanged.py --compare logs/tree_before.txt \
  --junit build/tree_unchanged/test_results/tree_unchanged/tree_unchanged.xml \
  || echo "check_tree_unchanged.py: the build or the tests changed the source tree; counted as a failure below"
set +e
/usr/bin/python3 scripts/summarize_tests.py build
sum_rc=$?
set -e
if [ $sum_rc -ne 0 ]; then exit $sum_rc; fi
if [ $test_rc -ne 0 ]; then
  echo "catkin test failed although every result file passed (see logs/catkin_test.log)"
  exit $test_rc
fi
