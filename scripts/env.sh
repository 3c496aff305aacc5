# Runtime environment for groundfusion. Source it (do not execute it):
#   source scripts/env.sh
# It puts Debian's Python (where ROS lives) first, bypassing a pyenv python3,
# and sources the catkin devel space when it has been built.
# Safe under `set -u` (catkin's setup.bash is not, so nounset is lifted around it).
GF_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export GF_ROOT
export PYENV_VERSION=system
case ":${PATH}:" in
  /usr/bin:*) ;;
  *) export PATH="/usr/bin:/bin:${PATH}" ;;
esac
export ROS_PYTHON_VERSION=3
if [ -f "${GF_ROOT}/devel/setup.bash" ]; then
  _gf_nounset=0
  case $- in *u*) _gf_nounset=1; set +u ;; esac
  # shellcheck disable=SC1091
  source "${GF_ROOT}/devel/setup.bash"
  [ "${_gf_nounset}" = 1 ] && set -u
  unset _gf_nounset
fi
# The command-line tools (run_dataset, evaluate_trajectory, simulate_dataset, ...).
for _gf_pkg in groundfusion_core groundfusion_sim; do
  case ":${PATH}:" in
    *":${GF_ROOT}/devel/lib/${_gf_pkg}:"*) ;;
    *) export PATH="${PATH}:${GF_ROOT}/devel/lib/${_gf_pkg}" ;;
  esac
done
unset _gf_pkg
# Real data lives beside the clone; tests that need it skip when it is absent.
export GROUNDFUSION_DATA="${GROUNDFUSION_DATA:-${GF_ROOT}/../shared/data}"
