#!/usr/bin/python3
"""The report of bench/slam/run_latency.sh: every demo run and the median over them.

    bench/slam/latency_report.py OUT_DIR LOAD_BEFORE LOAD_AFTER RUN_DIR [RUN_DIR ...]

Each RUN_DIR is a scripts/demo.sh output folder: its summary.json (the nodelet's
frame counts and timings) is required, its results.json (demo_evaluate.py: ATE,
OctoMap precision / recall) is optional ('-' in the table without it). Writes
OUT_DIR/slam_latency.md and slam_latency.json atomically and prints the table.
A folder without a readable summary.json stops the report with its name, before
anything is written.
"""
import json
import os
import statistics
import sys
import time

KEYS = ("frames_in", "frames_processed", "frames_track_only", "frames_dropped", "frames_rejected",
        "failures", "latency_median_s", "latency_p90_s", "processing_median_s", "processing_p90_s",
        "processing_fused_median_s", "processing_track_only_median_s", "arrival_delay_median_s",
        "arrival_delay_p90_s", "queue_wait_median_s", "queue_wait_p90_s", "realtime_factor_achieved")


def read_json(path, required):
    if not os.path.exists(path):
        if required:
            sys.exit(f"latency_report: {path} not found (is {os.path.dirname(path)} a demo run?)")
        return {}
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"latency_report: cannot read {path}: {e}")
    if not isinstance(data, dict):
        sys.exit(f"latency_report: {path}: expected a JSON object")
    return data


def load_run(demo):
    s = read_json(os.path.join(demo, "summary.json"), required=True)
    r = read_json(os.path.join(demo, "results.json"), required=False)
    row = {k: s.get(k) for k in KEYS}
    ate_cm = r.get("ate_rmse_cm")
    row.update({"ate_rmse_m": None if ate_cm is None else ate_cm / 100.0,
                "octomap_precision": r.get("octomap_precision"),
                "octomap_recall": r.get("octomap_recall")})
    return row


def median_row(runs):
    def median(key):
        v = [r[key] for r in runs if r.get(key) is not None]
        return statistics.median(v) if v else None
    return {k: median(k) for k in runs[0]}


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


def report(runs, load_before, load_after, date):
    """The markdown lines and the JSON object of the report."""
    med = median_row(runs)
    dropped_runs = sum(1 for r in runs if (r["frames_dropped"] or 0) > 0)
    rt_runs = sum(1 for r in runs if (r["realtime_factor_achieved"] or 0.0) >= 0.995)
    md = ["# SLAM nodelet with the live simulator (real time requested, 30 Hz, 2 cores)", "",
          f"`bench/slam/run_latency.sh` on {date}: {len(runs)} runs one after the other, load average "
          f"{load_before} before, {load_after} after. The simulator and the SLAM share the two cores. Latency is in "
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
    result = {"date": date, "load_before": load_before, "load_after": load_after, "runs": runs,
              "median": med}
    return md, result


def write_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def main(argv):
    if len(argv) < 4:
        sys.exit("usage: latency_report.py OUT_DIR LOAD_BEFORE LOAD_AFTER RUN_DIR [RUN_DIR ...]")
    out, load_before, load_after = argv[:3]
    if not os.path.isdir(out):
        sys.exit(f"latency_report: the output folder {out} does not exist")
    runs = [load_run(d) for d in argv[3:]]  # every run read before anything is written
    date = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    md, result = report(runs, load_before, load_after, date)
    write_atomic(os.path.join(out, "slam_latency.md"), "\n".join(md) + "\n")
    write_atomic(os.path.join(out, "slam_latency.json"), json.dumps(result, indent=1) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main(sys.argv[1:])
