#!/bin/bash
# SLAM nodelet against the live simulator in real time (issue 6): frames in,
# processed and dropped, latency from the image stamp to the published pose,
# and the processing time per frame (median / 90th percentile), 2 cores.
#
#   bench/slam/run_latency.sh [OUT_DIR]     (default: bench/results)
#
# Runs scripts/demo.sh GF_LATENCY_RUNS times (default 3, one after the other)
# with the simulator asked for real time (GF_DEMO_RTF=1.0, office_loop,
# adaptive fusion), without the install/build step (make bench has built), in a
# scratch folder; writes OUT_DIR/slam_latency.md and .json: every run, and the
# median over the runs (the machine is shared: one run is not a measurement).
# Environment: GF_BENCH_WORK (scratch, default /tmp/groundfusion_bench_slam),
# GF_LATENCY_RUNS (>= 1).
set -eo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="${1:-$REPO/bench/results}"
WORK="${GF_BENCH_WORK:-${TMPDIR:-/tmp}/groundfusion_bench_slam}"
RUNS="${GF_LATENCY_RUNS:-3}"
if ! [[ "$RUNS" =~ ^[1-9][0-9]*$ ]]; then
  echo "slam latency bench: GF_LATENCY_RUNS must be a whole number >= 1, got '$RUNS'" >&2
  exit 2
fi
mkdir -p "$OUT" "$WORK"
OUT="$(cd "$OUT" && pwd)"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
dirs=()
for k in $(seq 1 "$RUNS"); do
  dir="$WORK/run$k"
  rm -rf "$dir"
  echo "slam latency bench: run $k of $RUNS ($dir)"
  GF_DEMO_RTF=1.0 GF_DEMO_SKIP_BUILD=1 bash "$REPO/scripts/demo.sh" "$dir" > "$dir.log" 2>&1 || {
    echo "slam latency bench: the demo failed; the end of $dir.log:" >&2
    tail -n 30 "$dir.log" >&2
    exit 1
  }
  dirs+=("$dir")
done
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$OUT" "$load_before" "$load_after" "${dirs[@]}" <<'PY'
import json, os, statistics, sys, time
out, lb, la = sys.argv[1:4]
demos = sys.argv[4:]
KEYS = ("frames_in", "frames_processed", "frames_track_only", "frames_dropped", "frames_rejected",
        "failures", "latency_median_s", "latency_p90_s", "processing_median_s", "processing_p90_s",
        "processing_fused_median_s", "processing_track_only_median_s", "arrival_delay_median_s",
        "arrival_delay_p90_s", "queue_wait_median_s", "queue_wait_p90_s", "realtime_factor_achieved")

def load_run(demo):
    s = json.load(open(os.path.join(demo, "summary.json")))
    rp = os.path.join(demo, "results.json")
    r = json.load(open(rp)) if os.path.exists(rp) else {}
    row = {k: s.get(k) for k in KEYS}
    ate_cm = r.get("ate_rmse_cm")
    row.update({"ate_rmse_m": None if ate_cm is None else ate_cm / 100.0,
                "octomap_precision": r.get("octomap_precision"),
                "octomap_recall": r.get("octomap_recall")})
    return row

runs = [load_run(d) for d in demos]

def median(key):
    v = [r[key] for r in runs if r.get(key) is not None]
    return statistics.median(v) if v else None

med = {k: median(k) for k in runs[0]}
date = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())

def f(v, fmt, scale=1.0):
    return "-" if v is None else fmt % (scale * v)

def table_row(name, r):
    fused = None if r["frames_processed"] is None else r["frames_processed"] - (r["frames_track_only"] or 0)
    synced = None if r["frames_in"] is None else r["frames_in"] + (r["frames_dropped"] or 0)
    return "| {} | {} | {} | {} | {} | {} | {} | {} / {} | {} / {} | {} | {} |".format(
        name, f(synced, "%d"), f(r["frames_processed"], "%d"), f(fused, "%d"), f(r["frames_dropped"], "%d"),
        f(r["frames_rejected"], "%d"), f(r["failures"], "%d"),
        f(r["latency_median_s"], "%.0f", 1e3), f(r["latency_p90_s"], "%.0f", 1e3),
        f(r["processing_median_s"], "%.0f", 1e3), f(r["processing_p90_s"], "%.0f", 1e3),
        f(r["ate_rmse_m"], "%.2f", 100.0), f(r["realtime_factor_achieved"], "%.3f"))

def ms_pair(row, key):
    m, p = row.get(key + "_median_s"), row.get(key + "_p90_s")
    return "-" if m is None or p is None else "%.0f / %.0f" % (1e3 * m, 1e3 * p)

dropped_runs = sum(1 for r in runs if (r["frames_dropped"] or 0) > 0)
rt_runs = sum(1 for r in runs if (r["realtime_factor_achieved"] or 0.0) >= 0.995)
md = ["# SLAM nodelet with the live simulator (real time requested, 30 Hz, 2 cores)", "",
      f"`bench/slam/run_latency.sh` on {date}: {len(runs)} runs one after the other, load average "
      f"{lb} before, {la} after. The simulator and the SLAM share the two cores. Latency is in "
      "simulated time (image stamp to pose published); processing is wall time per processed frame.",
      "",
      "| run | frames synchronised | processed (tracked) | of them fused | dropped (busy) | rejected | "
      "tracking failures | latency median / p90 ms | processing median / p90 ms | ATE cm | real-time factor |",
      "|---|---|---|---|---|---|---|---|---|---|---|"]
md += [table_row(str(i + 1), r) for i, r in enumerate(runs)]
md += [table_row("median", med), "",
       f"Runs that dropped a frame: {dropped_runs} of {len(runs)}. Runs in which the simulator held "
       f"real time (factor >= 0.995): {rt_runs} of {len(runs)}.", "",
       "Keeping up with 30 Hz means dropped = 0; a frame is dropped when it arrives at a full queue "
       "(max_queued_frames waiting). A frame that starts more than track_only_backlog_s after it "
       "arrived is tracked but not fused (config/slam.yaml), so that tracking keeps up; the map is "
       "fused from the other frames.", "",
       "Medians over the runs: processing of fused frames {} ms, of tracked-only frames {} ms; "
       "image stamp to the synchronised frame reaching the nodelet {} ms (simulated time; approximate "
       "sync waits for the next message), waiting in the queue behind earlier frames {} ms (wall "
       "time), then processing; OctoMap precision {} / recall {}.".format(
           f(med["processing_fused_median_s"], "%.0f", 1e3),
           f(med["processing_track_only_median_s"], "%.0f", 1e3), ms_pair(med, "arrival_delay"),
           ms_pair(med, "queue_wait"), f(med["octomap_precision"], "%.3f"),
           f(med["octomap_recall"], "%.3f")), "",
       "Real-time factor: simulated / wall seconds, first to last frame. The simulator does not "
       "catch up with a burst of frames when it falls behind (rendering short of CPU); simulated "
       "time slows down instead (sim_node ~max_lag_s)."]
result = {"date": date, "load_before": lb, "load_after": la, "runs": runs, "median": med}
for name, text in (("slam_latency.md", "\n".join(md) + "\n"),
                   ("slam_latency.json", json.dumps(result, indent=1) + "\n")):
    tmp = os.path.join(out, name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, os.path.join(out, name))
print("\n".join(md))
PY
