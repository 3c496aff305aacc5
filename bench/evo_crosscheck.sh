#!/bin/bash
# Cross-checks groundfusion's evaluate_trajectory (ATE and RPE) against evo.
#
# Makes a deterministic test estimate from the TUM fr1/xyz ground truth
# (subsampled to ~33 Hz with drops, timestamp jitter, 1 cm / 0.5 deg noise,
# drift and a rigid transform; a second copy also scaled by 0.8), then runs
# evo_ape / evo_rpe and evaluate_trajectory with matching settings and
# requires agreement to 1e-6 (m, or deg for rotations). Prints both numbers
# and PASS/FAIL; exit 0 on PASS, 1 on FAIL, 2 if evo or our tool is missing.
#
# Usage: bench/evo_crosscheck.sh [GROUNDTRUTH.txt]
# Environment:
#   EVO_BIN_DIR          folder with evo_ape / evo_rpe (default: /tmp/evo_venv/bin,
#                        then PATH)
#   EVALUATE_TRAJECTORY  our binary (default: devel/lib/groundfusion_core/
#                        evaluate_trajectory of this workspace)
#   GROUNDFUSION_DATA    shared data folder (default: ../shared/data beside the repo)
#   KEEP=1               keep the temporary folder with the trajectories
# evo is not a test dependency; install it, e.g.:
#   python3 -m venv /tmp/evo_venv && /tmp/evo_venv/bin/pip install evo
set -eu

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
data="${GROUNDFUSION_DATA:-$(cd "$root/.." && pwd)/shared/data}"
gt="${1:-$data/tum_fr1_xyz_first37/groundtruth.txt}"

evo_dir="${EVO_BIN_DIR:-}"
if [ -z "$evo_dir" ]; then
  if [ -x /tmp/evo_venv/bin/evo_ape ]; then
    evo_dir=/tmp/evo_venv/bin
  elif command -v evo_ape >/dev/null 2>&1; then
    evo_dir="$(dirname "$(command -v evo_ape)")"
  fi
fi
if [ -z "$evo_dir" ] || [ ! -x "$evo_dir/evo_ape" ] || [ ! -x "$evo_dir/evo_rpe" ]; then
  echo "evo_crosscheck: evo is not installed (no evo_ape/evo_rpe in EVO_BIN_DIR," \
       "/tmp/evo_venv/bin or PATH)." >&2
  echo "  install: python3 -m venv /tmp/evo_venv && /tmp/evo_venv/bin/pip install evo" >&2
  exit 2
fi

ours="${EVALUATE_TRAJECTORY:-}"
if [ -z "$ours" ]; then
  for candidate in \
      "$root/devel/lib/groundfusion_core/evaluate_trajectory" \
      "$root/devel/.private/groundfusion_core/lib/groundfusion_core/evaluate_trajectory"; do
    if [ -x "$candidate" ]; then ours="$candidate"; break; fi
  done
fi
if [ -z "$ours" ] || [ ! -x "$ours" ]; then
  echo "evo_crosscheck: evaluate_trajectory not found; build groundfusion_core" \
       "(catkin build groundfusion_core) or set EVALUATE_TRAJECTORY." >&2
  exit 2
fi
if [ ! -f "$gt" ]; then
  echo "evo_crosscheck: ground truth $gt not found (set GROUNDFUSION_DATA or pass a file)." >&2
  exit 2
fi

work="$(mktemp -d /tmp/gf_evo_crosscheck.XXXXXX)"
if [ "${KEEP:-0}" = 1 ]; then
  echo "keeping $work"
else
  trap 'rm -rf "$work"' EXIT
fi

evo_version="unknown version"
if [ -x "$evo_dir/python" ]; then
  evo_version="$("$evo_dir/python" -c 'import evo; print(evo.__version__)' 2>/dev/null || true)"
fi
echo "evo:  $evo_version ($evo_dir)"
echo "ours: $ours"
echo "gt:   $gt"
/usr/bin/python3 "$here/make_perturbed_trajectory.py" "$gt" "$work/est.txt" --seed 1
/usr/bin/python3 "$here/make_perturbed_trajectory.py" "$gt" "$work/est_scaled.txt" \
  --seed 2 --scale 0.8
echo
/usr/bin/python3 "$here/evo_crosscheck.py" --evo-dir "$evo_dir" --ours "$ours" \
  --gt "$gt" --est "$work/est.txt" --est-scaled "$work/est_scaled.txt" --work "$work"
