#!/usr/bin/python3
"""Where long_office_laps' first lap loses its accuracy (issue 33): bench/results/loop_closure_first_lap.md (+ .json).

Loop closure cannot remove an error that every lap repeats; this study looks at the
first lap alone (its first 3700 frames, no loop closure), in the adaptive mode, and
varies one setting a row against the shipped configuration:

    shipped            config/tracking.yaml and config/fusion.yaml as they are
    no_source_monitor  sources.enabled false (no wheel-slip / stuck verdicts)
    consistency_10/30  tracker.rgb_consistency_chi2 10 / 30 (1 shipped)
    consistency_off    tracker.rgb_consistency_chi2 0
    weak_ratio_1e-2    fusion.weak_eigenvalue_ratio 1e-2 (1e-3 shipped)
    weak_ratio_1e-2_consistency_off   both
    weak_ratio_1e-2_no_source_monitor, consistency_off_no_source_monitor
    weak_ratio_1e-2_observable_3e-2   the monitor's observable band scaled with it
    tight              the tight mode
    no_bilateral_800, fusion_level_0_800, prediction_level_0_800, normal_level_0_800
                       the pipeline's depth filter off, or a stage at full
                       resolution (the first 800 frames only)

and, in a second table, the simulated Kinect's depth noise (SENSOR_ROWS: the
first 800 frames rendered again with parts of the noise model off).

Per row: ATE (SE(3)- and Sim(3)-aligned, and the Sim(3) scale), the estimated path
length over the true one, the error of the position along the lane and of the
heading at a few frames (the estimate placed by its first pose on the true first
pose), the source monitor's verdicts (and the frames tracked without odometry),
and the photometric term's consistency factor (median over the frames).

    bench/slam/first_lap.py [--work DIR] [--data DIR] [--out DIR] [--rows a,b,...] [--sensor-rows a,b,...]
                            [--reuse] [--jobs 2]

Each run_dataset runs on one OpenMP thread, --jobs of them at a time.
"""
import argparse
import csv
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from loop_closure import read_tum  # noqa: E402  (the TUM trajectory reader of loop_closure.py)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEVEL = os.path.join(REPO, "devel", "lib")
RUN_DATASET = os.path.join(DEVEL, "groundfusion_core", "run_dataset")
SIMULATE = os.path.join(DEVEL, "groundfusion_sim", "simulate_dataset")
FRAMES = 3700  # long_office_laps' first lap and the start of the second

# name: (mode, {block.key or key: value in tracking.yaml}, {block.key: value in fusion.yaml}[, frames])
ROWS = {
    "shipped": ("adaptive", {}, {}),
    "no_source_monitor": ("adaptive", {}, {"sources.enabled": "false"}),
    "consistency_10": ("adaptive", {"rgb_consistency_chi2": "10.0"}, {}),
    "consistency_30": ("adaptive", {"rgb_consistency_chi2": "30.0"}, {}),
    "consistency_off": ("adaptive", {"rgb_consistency_chi2": "0.0"}, {}),
    "weak_ratio_1e-2": ("adaptive", {}, {"fusion.weak_eigenvalue_ratio": "1.0e-2"}),
    "weak_ratio_1e-2_consistency_off": ("adaptive", {"rgb_consistency_chi2": "0.0"},
                                        {"fusion.weak_eigenvalue_ratio": "1.0e-2"}),
    "weak_ratio_1e-2_no_source_monitor": ("adaptive", {}, {"fusion.weak_eigenvalue_ratio": "1.0e-2",
                                                            "sources.enabled": "false"}),
    "weak_ratio_1e-2_observable_3e-2": ("adaptive", {}, {"fusion.weak_eigenvalue_ratio": "1.0e-2",
                                                          "sources.observable_eigenvalue_ratio": "3.0e-2"}),
    "consistency_off_no_source_monitor": ("adaptive", {"rgb_consistency_chi2": "0.0"}, {"sources.enabled": "false"}),
    "tight": ("tight", {}, {}),
    # The pipeline's stages at full resolution, or the depth unfiltered (the first 800 frames).
    "no_bilateral_800": ("adaptive", {"bilateral_filter": "false"}, {}, 800),
    "fusion_level_0_800": ("adaptive", {"fusion_level": "0"}, {}, 800),
    "prediction_level_0_800": ("adaptive", {"prediction_level": "0"}, {}, 800),
    "normal_level_0_800": ("adaptive", {"normal_level": "0"}, {}, 800),
}
# The simulated Kinect's depth noise varied (the first SENSOR_FRAMES frames of
# the scenario rendered again with the `depth_noise:` keys given; the shipped
# configuration tracks them): which part of the noise makes vision slide.
SENSOR_FRAMES = 800
SENSOR_ROWS = {
    "sensor_as_shipped": {},
    "sensor_no_quantisation": {"quantization": "false"},
    "sensor_no_angle_term": {"angle_term": "false"},
    "sensor_no_dropouts": {"projector_shadow": "false", "edge_dropout_prob": "0.0", "random_dropout_prob": "0.0",
                           "grazing_start_deg": "89.0", "grazing_max_deg": "89.9"},
    "sensor_no_depth_noise": {"enabled": "false"},
}
SENSOR_PROBES = (240, 480, 720)
# Frames at which the error is reported: the south lane's far end, after the
# first turn, the north lane's far end (the start), the second lap.
PROBES = (600, 1200, 1300, 2400, 3000, 3600)


def log(msg):
    print("[first_lap] " + msg, flush=True)


def git(*args):
    try:
        return subprocess.run(["git", *args], cwd=REPO, check=True, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def override_yaml(src, dst, overrides):
    """Copies src to dst with `block.key: value` (or `key: value` in any block)
    replaced; every override must match exactly one line."""
    lines = open(src).read().split("\n")
    block = None
    hits = {k: 0 for k in overrides}
    for i, line in enumerate(lines):
        if line and not line.startswith(" ") and not line.startswith("#") and line.endswith(":"):
            block = line[:-1]
            continue
        stripped = line.lstrip()
        if not line.startswith("  ") or ":" not in stripped or stripped.startswith("#"):
            continue
        key = stripped.split(":", 1)[0]
        for k, v in overrides.items():
            b, _, name = k.rpartition(".")
            if name == key and (not b or b == block):
                comment = line[line.index("#"):] if "#" in line else ""
                lines[i] = f"  {key}: {v}" + (f"  {comment}" if comment else "")
                hits[k] += 1
    bad = [k for k, n in hits.items() if n != 1]
    if bad:
        raise SystemExit(f"first_lap: override {bad} matched {[hits[k] for k in bad]} lines of {src}")
    with open(dst, "w") as f:
        f.write("\n".join(lines))


def run_row(name, data, work, reuse):
    mode, tracker, fusion = ROWS[name][:3]
    frames = ROWS[name][3] if len(ROWS[name]) > 3 else FRAMES
    out = os.path.join(work, name)
    if reuse and os.path.exists(os.path.join(out, "summary.json")):
        return
    os.makedirs(work, exist_ok=True)
    tcfg, fcfg = os.path.join(work, name + ".tracking.yaml"), os.path.join(work, name + ".fusion.yaml")
    override_yaml(os.path.join(REPO, "config", "tracking.yaml"), tcfg, tracker)
    override_yaml(os.path.join(REPO, "config", "fusion.yaml"), fcfg, fusion)
    cmd = [RUN_DATASET, data, out, "--mode", mode, "--config", tcfg, "--fusion-config", fcfg, "--no-progress",
           "--no-loop-closure", "--max-frames", str(frames), "--no-ply", "--no-octomap", "--no-grid"]
    log(" ".join(cmd))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with open(out + ".log", "w") as f:
        subprocess.run(cmd, check=True, stdout=f, stderr=subprocess.STDOUT, env=env)


def run_sensor_row(name, data, work, reuse):
    out = os.path.join(work, name)
    if reuse and os.path.exists(os.path.join(out, "summary.json")):
        return
    os.makedirs(work, exist_ok=True)
    keys = SENSOR_ROWS[name]
    if keys:
        scen = os.path.join(work, name + ".scenario.yaml")
        text = open(os.path.join(REPO, "config", "scenarios", "long_office_laps.yaml")).read().rstrip("\n")
        text += "\ndepth_noise:\n" + "".join(f"  {k}: {v}\n" for k, v in keys.items())
        with open(scen, "w") as f:
            f.write(text)
        data = os.path.join(work, name + ".data")
        log(f"rendering {name} ({SENSOR_FRAMES} frames)")
        subprocess.run([SIMULATE, scen, data, "--frames", str(SENSOR_FRAMES), "--no-progress", "--overwrite",
                        "--no-world-truth"], check=True, stdout=subprocess.DEVNULL)
    cmd = [RUN_DATASET, data, out, "--mode", "adaptive", "--config", os.path.join(REPO, "config", "tracking.yaml"),
           "--fusion-config", os.path.join(REPO, "config", "fusion.yaml"), "--no-progress", "--no-loop-closure",
           "--max-frames", str(SENSOR_FRAMES), "--no-ply", "--no-octomap", "--no-grid"]
    log(" ".join(cmd))
    with open(out + ".log", "w") as f:
        subprocess.run(cmd, check=True, stdout=f, stderr=subprocess.STDOUT, env=dict(os.environ, OMP_NUM_THREADS="1"))


def read_poses(path):
    """{stamp rounded to 0.1 ms: T} of a TUM trajectory."""
    t, T = read_tum(path)
    return {round(float(a), 4): M for a, M in zip(t, T)}


def aligned_rmse(A, B, scale):
    """RMSE of A aligned onto B (Umeyama), and the scale."""
    ma, mb = A.mean(0), B.mean(0)
    a, b = A - ma, B - mb
    U, S, Vt = np.linalg.svd(b.T @ a / len(A))
    D = np.eye(3)
    if np.linalg.det(U @ Vt) < 0:
        D[2, 2] = -1
    R = U @ D @ Vt
    s = float((S * np.diag(D)).sum() / a.var(0).sum()) if scale else 1.0
    return float(np.sqrt((((s * (R @ a.T)).T - b) ** 2).sum(1).mean())), s


def yaw_deg(R):
    z = R[:, 2]  # the optical axis
    return math.degrees(math.atan2(z[1], z[0]))


def evaluate(name, data, work, probes_at=PROBES):
    out = os.path.join(work, name)
    if name in SENSOR_ROWS and SENSOR_ROWS[name]:
        data = os.path.join(work, name + ".data")
    est = read_poses(os.path.join(out, "trajectory.txt"))
    gt = read_poses(os.path.join(data, "groundtruth.txt"))
    ts = sorted(t for t in est if t in gt)
    A = np.array([est[t][:3, 3] for t in ts])
    B = np.array([gt[t][:3, 3] for t in ts])
    ate, _ = aligned_rmse(A, B, False)
    ate_sim3, scale = aligned_rmse(A, B, True)
    path_ratio = float(np.linalg.norm(np.diff(A, axis=0), axis=1).sum() / np.linalg.norm(np.diff(B, axis=0), axis=1).sum())
    M = gt[ts[0]] @ np.linalg.inv(est[ts[0]])  # the first pose on the true first pose
    probes = {}
    for i in probes_at:
        if i >= len(ts):
            continue
        Te, Tg = M @ est[ts[i]], gt[ts[i]]
        e = Te[:3, 3] - Tg[:3, 3]
        dyaw = (yaw_deg(Te[:3, :3]) - yaw_deg(Tg[:3, :3]) + 180.0) % 360.0 - 180.0
        probes[str(i)] = {"x_cm": 100 * e[0], "y_cm": 100 * e[1], "yaw_deg": dyaw}
    rows = list(csv.DictReader(open(os.path.join(out, "frames.csv"))))[1:]
    factor = [float(r["rgb_consistency_factor"]) for r in rows]
    chi2 = [float(r["rgb_consistency_chi2"]) for r in rows]
    distrusted = sum(1 for r in rows if r["odometry_distrusted"] == "1")
    verdicts = [l.strip().split(": ", 1)[1].split(":")[0] for l in open(out + ".log")
                if "fault wheel_slip started" in l or "fault stuck started" in l]
    return {"ate_cm": 100 * ate, "ate_sim3_cm": 100 * ate_sim3, "sim3_scale": scale, "path_ratio": path_ratio,
            "probes": probes, "consistency_factor_median": statistics.median(factor),
            "consistency_chi2_median": statistics.median(chi2), "frames_without_odometry": distrusted,
            "odometry_verdicts": verdicts, "frames": len(ts)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", default="/tmp/gf_first_lap")
    ap.add_argument("--data", default="/tmp/gf_loop_closure/long_office_laps",
                    help="the rendered long_office_laps (rendered there when missing)")
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--rows", default=",".join(ROWS))
    ap.add_argument("--sensor-rows", default=",".join(SENSOR_ROWS), help="'' for none")
    ap.add_argument("--reuse", action="store_true", help="keep runs whose output exists")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    rows = [r for r in a.rows.split(",") if r]
    sensor_rows = [r for r in a.sensor_rows.split(",") if r]
    for r in rows:
        if r not in ROWS:
            raise SystemExit(f"first_lap: unknown row '{r}' (rows: {', '.join(ROWS)})")
    for r in sensor_rows:
        if r not in SENSOR_ROWS:
            raise SystemExit(f"first_lap: unknown sensor row '{r}' (rows: {', '.join(SENSOR_ROWS)})")
    if not os.path.exists(os.path.join(a.data, "groundtruth.txt")):
        log("rendering long_office_laps into " + a.data)
        subprocess.run([SIMULATE, os.path.join(REPO, "config", "scenarios", "long_office_laps.yaml"), a.data,
                        "--no-progress", "--overwrite"], check=True)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        jobs = [pool.submit(run_row, r, a.data, a.work, a.reuse) for r in rows]
        jobs += [pool.submit(run_sensor_row, r, a.data, a.work, a.reuse) for r in sensor_rows]
        for f in jobs:
            f.result()
    res = {r: evaluate(r, a.data, a.work) for r in rows}
    sensor = {r: evaluate(r, a.data, a.work, SENSOR_PROBES) for r in sensor_rows}
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    L = ["# long_office_laps' first lap: where the error comes from (issue 33)", ""]
    L.append(f"Command: `bench/slam/first_lap.py --rows {','.join(rows)} --sensor-rows {','.join(sensor_rows)}"
             f"{' --reuse' if a.reuse else ''}`; "
             f"code {git('rev-parse', '--short', 'HEAD')}"
             f"{' (uncommitted changes)' if git('status', '--porcelain', '-uno') else ''}; {cpu}, "
             f"{os.cpu_count()} CPUs, {platform.machine()}; report written {started}. run_dataset on the first "
             f"{FRAMES} frames of long_office_laps (the south lane east, the first turn, the north lane back, "
             "the start of the second lap), no loop closure, one OpenMP thread a run, two runs at a time. Errors "
             "at a frame: the estimate placed by its first pose on the true first pose; x is along the lanes, "
             "y across; yaw of the optical axis. One seed (the scenario's, 1014).")
    L.append("")
    head = "| row | ATE cm | Sim(3) ATE cm | Sim(3) scale | path est / true |"
    sep = "|---|---|---|---|---|"
    for p in PROBES:
        head += f" frame {p} x / y cm, yaw deg |"
        sep += "---|"
    head += " frames without odometry (verdicts) | photometric consistency factor, median (chi^2) |"
    sep += "---|---|"
    L += [head, sep]
    for r in rows:
        v = res[r]
        line = f"| {r} | {v['ate_cm']:.1f} | {v['ate_sim3_cm']:.1f} | {v['sim3_scale']:.4f} | {v['path_ratio']:.4f} |"
        for p in PROBES:
            q = v["probes"].get(str(p))
            line += f" {q['x_cm']:.1f} / {q['y_cm']:.1f}, {q['yaw_deg']:.2f} |" if q else " - |"
        line += (f" {v['frames_without_odometry']} ({len(v['odometry_verdicts'])}) |"
                 f" {v['consistency_factor_median']:.4f} ({v['consistency_chi2_median']:.1f}) |")
        L.append(line)
    L.append("")
    if sensor:
        L.append(f"The simulated Kinect's depth noise varied: the first {SENSOR_FRAMES} frames rendered again with "
                 "the row's `depth_noise:` keys (the rest as the scenario's), tracked with the shipped "
                 "configuration (adaptive):")
        L.append("")
        head = "| row | depth_noise keys | ATE cm |" + "".join(f" frame {p} x / y cm, yaw deg |" for p in SENSOR_PROBES)
        head += " frames without odometry (verdicts) |"
        L += [head, "|---|---|---|" + "---|" * len(SENSOR_PROBES) + "---|"]
        for r in sensor_rows:
            v = sensor[r]
            keys = ", ".join(f"{k} {x}" for k, x in SENSOR_ROWS[r].items()) or "(the scenario's)"
            line = f"| {r} | {keys} | {v['ate_cm']:.1f} |"
            for p in SENSOR_PROBES:
                q = v["probes"].get(str(p))
                line += f" {q['x_cm']:.1f} / {q['y_cm']:.1f}, {q['yaw_deg']:.2f} |" if q else " - |"
            line += f" {v['frames_without_odometry']} ({len(v['odometry_verdicts'])}) |"
            L.append(line)
        L.append("")
    os.makedirs(a.out, exist_ok=True)
    md = os.path.join(a.out, "loop_closure_first_lap.md")
    # The reading of the table (written by hand) is kept from the file's last version.
    if os.path.exists(md):
        old = open(md).read()
        if "\n## What this shows" in old:
            L.append(old[old.index("\n## What this shows") + 1:].rstrip("\n"))
    tmp = md + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(L) + "\n")
    os.replace(tmp, md)
    js = os.path.join(a.out, "loop_closure_first_lap.json")
    with open(js + ".tmp", "w") as f:
        json.dump({"rows": res, "sensor_rows": sensor, "frames": FRAMES, "sensor_frames": SENSOR_FRAMES,
                   "started": started}, f, indent=1)
    os.replace(js + ".tmp", js)
    log("wrote " + md)


if __name__ == "__main__":
    main()
