#!/bin/bash
# SLAM nodelet against the live simulator in real time (issue 6): frames in,
# processed and dropped, latency from the image stamp to the published pose,
# and the processing time per frame (median / 90th percentile), 2 cores.
#
#   bench/slam/run_latency.sh [OUT_DIR]     (default: bench/results)
#
# Runs scripts/demo.sh with the simulator asked for real time (GF_DEMO_RTF=1.0,
# office_loop, adaptive fusion), without the install/build step (make bench has
# built), in a scratch folder; writes OUT_DIR/slam_latency.md and .json.
# Environment: GF_BENCH_WORK (scratch, default /tmp/groundfusion_bench_slam).
set -eo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="${1:-$REPO/bench/results}"
WORK="${GF_BENCH_WORK:-${TMPDIR:-/tmp}/groundfusion_bench_slam}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
GF_DEMO_RTF=1.0 GF_DEMO_SKIP_BUILD=1 bash "$REPO/scripts/demo.sh" "$WORK/demo" > "$WORK.log" 2>&1 || {
  echo "slam latency bench: the demo failed; the end of $WORK.log:" >&2
  tail -n 30 "$WORK.log" >&2
  exit 1
}
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$WORK/demo" "$OUT" "$load_before" "$load_after" <<'PY'
import json, os, sys, time
demo, out, lb, la = sys.argv[1:5]
s = json.load(open(os.path.join(demo, "summary.json")))
r = json.load(open(os.path.join(demo, "results.json"))) if os.path.exists(
    os.path.join(demo, "results.json")) else {}
row = {k: s.get(k) for k in ("frames_in", "frames_processed", "frames_track_only",
                             "frames_dropped", "frames_rejected", "failures", "latency_median_s",
                             "latency_p90_s", "processing_median_s", "processing_p90_s",
                             "processing_fused_median_s", "processing_track_only_median_s",
                             "arrival_delay_median_s", "arrival_delay_p90_s", "queue_wait_median_s",
                             "queue_wait_p90_s", "realtime_factor_achieved")}
def ms_pair(row, key):
    m, p = row.get(key + "_median_s"), row.get(key + "_p90_s")
    return "-" if m is None or p is None else "%.0f / %.0f" % (1e3 * m, 1e3 * p)
ate_cm = r.get("ate_rmse_cm")
row.update({"ate_rmse_m": None if ate_cm is None else ate_cm / 100.0,
            "octomap_precision": r.get("octomap_precision"),
            "octomap_recall": r.get("octomap_recall"), "load_before": lb, "load_after": la,
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
md = ["# SLAM nodelet with the live simulator (real time requested, 30 Hz, 2 cores)", "",
      f"`bench/slam/run_latency.sh` on {row['date']}, load average {lb} before, {la} after. "
      "The simulator and the SLAM share the two cores. Latency is in simulated time "
      "(image stamp to pose published); processing is wall time per processed frame.", "",
      "| frames synchronised | processed (tracked) | of them fused | dropped (busy) | rejected | "
      "tracking failures | latency median / p90 ms | processing median / p90 ms | ATE cm |",
      "|---|---|---|---|---|---|---|---|---|",
      "| {} | {} | {} | {} | {} | {} | {:.0f} / {:.0f} | {:.0f} / {:.0f} | {} |".format(
          row["frames_in"] + row["frames_dropped"],
          row["frames_processed"], row["frames_processed"] - (row["frames_track_only"] or 0),
          row["frames_dropped"], row["frames_rejected"],
          row["failures"], 1e3 * row["latency_median_s"], 1e3 * row["latency_p90_s"],
          1e3 * row["processing_median_s"], 1e3 * row["processing_p90_s"],
          "-" if row["ate_rmse_m"] is None else f"{100 * row['ate_rmse_m']:.2f}"), "",
      "Keeping up with 30 Hz means dropped = 0; a frame is dropped when it arrives at a "
      "full queue (max_queued_frames waiting). A frame that starts more than "
      "track_only_backlog_s after it arrived is tracked but not fused (config/slam.yaml), "
      "so that tracking keeps up; the map is fused from the other frames.",
      "",
      "Processing median: fused frames {} ms, tracked-only frames {} ms.".format(
          "-" if row["processing_fused_median_s"] is None else
          "%.0f" % (1e3 * row["processing_fused_median_s"]),
          "-" if row["processing_track_only_median_s"] is None else
          "%.0f" % (1e3 * row["processing_track_only_median_s"])),
      "",
      "Where the latency goes (median / p90): image stamp to the synchronised frame reaching "
      "the nodelet {} ms (simulated time; approximate sync waits for the next message), "
      "waiting in the queue behind earlier frames {} ms (wall time), then processing.".format(
          ms_pair(row, "arrival_delay"), ms_pair(row, "queue_wait")),
      "",
      "Real-time factor achieved (simulated / wall seconds, first to last frame): {}. The "
      "simulator does not catch up with a burst of frames when it falls behind (rendering "
      "short of CPU); simulated time slows down instead (sim_node ~max_lag_s).".format(
          "-" if row["realtime_factor_achieved"] is None else
          "%.3f" % row["realtime_factor_achieved"])]
for name, text in (("slam_latency.md", "\n".join(md) + "\n"),
                   ("slam_latency.json", json.dumps(row, indent=1) + "\n")):
    tmp = os.path.join(out, name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, os.path.join(out, name))
print("\n".join(md))
PY
