#!/bin/bash
# Builds the whole workspace with g++-11 (`make build-gcc11`), beside the default
# build: catkin_make_isolated into build_gcc11/ and devel_gcc11/, so that the
# committed catkin profile (.catkin_tools/) and build/ devel/ are left as they
# are (a second catkin_tools workspace nested in this one would take its profile).
# Same settings as scripts/build.sh: the committed profile's CMake arguments
# (Release, Debian's Python, testing on), -j2, C++17 (each package's
# CMAKE_CXX_STANDARD; here ISO -std=c++17, without GNU extensions), and any
# compiler warning in the project's code fails it; the gtests are compiled too. Installs g++-11 with apt when it is missing.
# Not part of `make test` (it doubles the build time).
set -eo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
WS="${ROOT}/build_gcc11"
DEVEL="${ROOT}/devel_gcc11"

if ! command -v g++-11 >/dev/null || ! command -v gcc-11 >/dev/null; then
  echo "[build_gcc11] installing g++-11"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get install -y -q --no-install-recommends gcc-11 g++-11 || {
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends gcc-11 g++-11
  }
fi

# Debian's Python first (as scripts/env.sh), but not the default devel space:
# this build must find its own packages only, not those g++-12 built.
export PYENV_VERSION=system
export PATH="/usr/bin:/bin:${PATH}"
export ROS_PYTHON_VERSION=3
unset CMAKE_PREFIX_PATH ROS_PACKAGE_PATH LD_LIBRARY_PATH PKG_CONFIG_PATH PYTHONPATH ROSLISP_PACKAGE_DIRECTORIES
export CC=gcc-11 CXX=g++-11

mkdir -p "${WS}"
# The committed profile's CMake arguments, plus the compiler.
mapfile -t cmake_args < <(/usr/bin/python3 -c '
import sys, yaml
for a in yaml.safe_load(open(sys.argv[1]))["cmake_args"]:
    print(a)' "${ROOT}/.catkin_tools/profiles/default/config.yaml")
echo "[build_gcc11] $(g++-11 --version | head -n 1); ${cmake_args[*]}"
start=$(date +%s)
log="${WS}/build.log"
# Each package configured and built on its own, in dependency order, into one
# merged devel space; `all tests` compiles the gtests as well (the default
# build leaves them to `catkin test`).
set +e
catkin_make_isolated -C "${WS}" --source "${ROOT}/src" --build "${WS}" --devel "${DEVEL}" --merge \
  --cmake-args "${cmake_args[@]}" -DCMAKE_C_COMPILER=gcc-11 -DCMAKE_CXX_COMPILER=g++-11 -DCMAKE_CXX_EXTENSIONS=OFF \
  --make-args -j2 --catkin-make-args all tests "$@" > "${log}" 2>&1
rc=$?
set -e
grep -E "^==> Processing|error:|warning:" "${log}" || true
echo "[build_gcc11] $(( $(date +%s) - start )) s"
if [ "$rc" -ne 0 ]; then
  echo "g++-11 build failed (rc=$rc); the end of ${log}:"
  tail -n 30 "${log}"
  exit "$rc"
fi
if grep -qE "warning:" "${log}"; then
  echo "g++-11 compiler warnings (see ${log}):"
  grep -E "warning:" "${log}" | sort -u | head -n 20
  [ "${GF_ALLOW_WARNINGS:-0}" = 1 ] || exit 3
fi
echo "[build_gcc11] built with g++-11 into build_gcc11/ and devel_gcc11/"
