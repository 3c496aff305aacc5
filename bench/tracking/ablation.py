#!/usr/bin/python3
"""The tracker's ablation: each photometric component (and the ICP noise model,
the pyramid iterations) switched on and off over the real sequences in
../shared/data and the simulator's office_loop with the ideal and the realistic
sensor, by ATE (and, on the simulator, the map's error against the true
surfaces) and the median time per frame. Writes bench/results/tracking_ablation.md
and .json.

usage: ablation.py [--out bench/results] [--work DIR] [--sim-frames N] [--only NAME,...] [--datasets NAME,...]

Every row is config/tracking.yaml with the row's keys of the `tracker:` block
replaced (run_dataset --config, vision only). The simulated sequences are made
once into --work by simulate_dataset (config/scenarios/office_loop.yaml,
office_loop_realistic.yaml, and empty_hall, low_texture and corridor_out_of_range
with the realistic sensor); office_loop and empty_hall are cut to their first
--sim-frames frames, low_texture and corridor are run whole.
"""
import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEVEL = os.environ.get("GF_DEVEL", os.path.join(REPO, "devel"))
DATA = os.environ.get("GROUNDFUSION_DATA", os.path.join(REPO, "..", "shared", "data"))

# (name, what it tests, tracker keys replaced in config/tracking.yaml). Every
# row states all the photometric keys, so that it means the same whatever the
# shipped file holds.
SHIPPED = {"rgb_weighting": "noise", "w_rgb": 1.0, "rgb_affine": True, "rgb_gradient_scale": 0.05,
           "rgb_edge_band_px": 4, "rgb_consistency_chi2": 1.0, "rgb_weak_direction_weight": 1.0,
           "icp_noise_weighting": True, "iterations_per_level": [4, 3, 8]}
OLD = dict(SHIPPED, rgb_weighting="fixed", w_rgb=0.1, rgb_affine=False, rgb_gradient_scale=0.0,
           rgb_edge_band_px=0, rgb_consistency_chi2=0.0, rgb_weak_direction_weight=0.0)
ROWS = [
    ("old_photometric", "the former default: w_rgb 0.1 fixed, no refinement", OLD),
    ("icp_only", "no photometric term (w_rgb 0)", dict(SHIPPED, w_rgb=0.0)),
    ("icp_only_no_noise_model", "ICP alone, all depths weighed alike", dict(SHIPPED, w_rgb=0.0,
                                                                             icp_noise_weighting=False)),
    ("noise_weight_only", "the old term with w_rgb from the measured noise of both terms",
     dict(OLD, rgb_weighting="noise", w_rgb=1.0)),
    ("shipped", "config/tracking.yaml: every component", dict(SHIPPED)),
    ("shipped_minus_affine", "without the affine brightness", dict(SHIPPED, rgb_affine=False)),
    ("shipped_minus_gradient", "without the gradient weights", dict(SHIPPED, rgb_gradient_scale=0.0)),
    ("shipped_minus_edges", "without the depth-edge band", dict(SHIPPED, rgb_edge_band_px=0)),
    ("shipped_minus_consistency", "without the colour-depth consistency check", dict(SHIPPED, rgb_consistency_chi2=0.0)),
    ("shipped_consistency_3", "the consistency threshold at chi^2 3 (1 shipped)", dict(SHIPPED, rgb_consistency_chi2=3.0)),
    ("shipped_minus_weak", "without the weak-direction weight", dict(SHIPPED, rgb_weak_direction_weight=0.0)),
    ("shipped_weak_0.1", "the weak-direction weight at 0.1 (1 shipped)", dict(SHIPPED, rgb_weak_direction_weight=0.1)),
    ("shipped_fixed_weight", "w_rgb 0.1 fixed instead of the noise ratio", dict(SHIPPED, rgb_weighting="fixed", w_rgb=0.1)),
    ("shipped_w0.3", "the noise ratio x 0.3", dict(SHIPPED, w_rgb=0.3)),
    ("shipped_w3", "the noise ratio x 3", dict(SHIPPED, w_rgb=3.0)),
    ("shipped_no_noise_model", "ICP without the depth noise model", dict(SHIPPED, icp_noise_weighting=False)),
    ("shipped_iters_3_3_6", "iterations [3, 3, 6] (finest first; [4, 3, 8] shipped)",
     dict(SHIPPED, iterations_per_level=[3, 3, 6])),
    ("shipped_iters_6_4_10", "iterations [6, 4, 10]", dict(SHIPPED, iterations_per_level=[6, 4, 10])),
]


def tool(pkg, name):
    for p in (os.path.join(DEVEL, "lib", pkg, name), os.path.join(DEVEL, ".private", pkg, "lib", pkg, name)):
        if os.path.exists(p):
            return p
    sys.exit("ablation: %s/%s not built (run scripts/build.sh)" % (pkg, name))


def yaml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(str(x) for x in v) + "]"
    return str(v)


def write_config(path, keys):
    """config/tracking.yaml with the tracker keys replaced (added if absent)."""
    with open(os.path.join(REPO, "config", "tracking.yaml")) as f:
        lines = f.read().splitlines()
    out, in_tracker, done = [], False, set()
    for line in lines:
        m = re.match(r"^(\w+):\s*$", line)
        if m:
            if in_tracker:
                out += ["  %s: %s" % (k, yaml_value(v)) for k, v in keys.items() if k not in done]
            in_tracker = m.group(1) == "tracker"
        km = re.match(r"^  (\w+):", line)
        if in_tracker and km and km.group(1) in keys:
            k = km.group(1)
            out.append("  %s: %s" % (k, yaml_value(keys[k])))
            done.add(k)
            continue
        out.append(line)
    if in_tracker:
        out += ["  %s: %s" % (k, yaml_value(v)) for k, v in keys.items() if k not in done]
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def read_frames(path):
    import csv
    with open(path) as f:
        return list(csv.DictReader(f))


def run_one(dataset, out_dir, cfg, max_frames, truth):
    if os.path.exists(out_dir):
        shutil.rmtree(out_dir)
    os.makedirs(os.path.dirname(out_dir), exist_ok=True)
    cmd = [tool("groundfusion_core", "run_dataset"), dataset, out_dir, "--config", cfg, "--no-progress",
           "--no-octomap", "--no-grid"]
    if max_frames:
        cmd += ["--max-frames", str(max_frames)]
    if not truth:
        cmd.append("--no-ply")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return {"error": (p.stderr.strip().splitlines() or ["exit %d" % p.returncode])[-1]}
    with open(os.path.join(out_dir, "summary.json")) as f:
        s = json.load(f)
    frames = read_frames(os.path.join(out_dir, "frames.csv"))
    times = [float(r["total_ms"]) for r in frames[1:] if r["status"] == "ok"]
    failed = sum(1 for r in frames if r["status"] == "tracking_failed")
    res = {"ate_m": s.get("ate_rmse_m", float("nan")), "median_ms": statistics.median(times) if times else
           float("nan"), "failed": failed, "frames": len(frames),
           "rgb_weight": statistics.median([float(r["rgb_weight"]) for r in frames[1:]] or [0.0]),
           "consistency_factor": statistics.median([float(r["rgb_consistency_factor"]) for r in frames[1:]] or
                                                   [1.0])}
    if truth:
        acc = os.path.join(out_dir, "map_accuracy.json")
        est = os.path.join(out_dir, "trajectory.txt")
        q = subprocess.run([tool("groundfusion_core", "evaluate_map"), os.path.join(out_dir, "map.ply"), truth,
                            "--gt", os.path.join(dataset, "groundtruth.txt"), "--est", est, "--json", acc],
                           capture_output=True, text=True)
        if q.returncode == 0:
            with open(acc) as f:
                res["map_mean_m"] = json.load(f)["mean_m"]
        os.remove(os.path.join(out_dir, "map.ply"))
    return res


# (name, scenario, frames): a scenario "X+realistic" is config/scenarios/X.yaml
# with the simulator's realistic colour_sensor preset; frames None: the first
# --sim-frames, 0: the whole run (the blank walls and the corridor come late).
SIM_DATASETS = [("office_loop", "office_loop.yaml", None), ("office_loop_realistic", "office_loop_realistic.yaml", None),
                ("empty_hall_realistic", "empty_hall.yaml+realistic", None),
                ("low_texture_realistic", "low_texture.yaml+realistic", 0),
                ("corridor_realistic", "corridor_out_of_range.yaml+realistic", 0)]


def simulate(scenario, out_dir, work):
    if os.path.exists(os.path.join(out_dir, "rgb.txt")):
        return True
    base, _, preset = scenario.partition("+")
    path = os.path.join(REPO, "config", "scenarios", base)
    if not os.path.exists(path):
        print("ablation: %s not found: skipped" % path, file=sys.stderr)
        return False
    if preset:
        with open(path) as f:
            text = f.read()
        path = os.path.join(work, base.replace(".yaml", "_%s.yaml" % preset))
        with open(path, "w") as f:
            f.write(text.rstrip("\n") + "\n\ncolour_sensor:\n  preset: %s\n" % preset)
    print("ablation: simulating %s into %s" % (scenario, out_dir), flush=True)
    subprocess.run([tool("groundfusion_sim", "simulate_dataset"), path, out_dir, "--overwrite", "--no-progress"],
                   check=True)
    return True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--work", default=os.path.join(os.environ.get("TMPDIR", "/tmp"), "groundfusion_ablation"))
    ap.add_argument("--sim-frames", type=int, default=600)
    ap.add_argument("--only", default="", help="comma-separated row names")
    ap.add_argument("--datasets", default="", help="comma-separated dataset names (default: all)")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    datasets = []  # (name, dir, max_frames, truth ply or None, real)
    for name in ("tum_fr1_xyz_first37", "icl_livingroom_5"):
        d = os.path.join(DATA, name)
        if os.path.isdir(d):
            datasets.append((name, d, 0, None, True))
        else:
            print("ablation: %s not found (no ../shared/data): skipped" % d, file=sys.stderr)
    for name, scen, frames in SIM_DATASETS:
        d = os.path.join(a.work, name + "_data")
        if a.datasets and name not in a.datasets.split(","):
            continue
        if simulate(scen, d, a.work):
            datasets.append((name, d, a.sim_frames if frames is None else frames, os.path.join(d, "world_points.ply"),
                             False))
    if a.datasets:
        datasets = [d for d in datasets if d[0] in a.datasets.split(",")]
    rows = [r for r in ROWS if not a.only or r[0] in a.only.split(",")]
    env = dict(os.environ, OMP_NUM_THREADS="2", GOMP_SPINCOUNT=os.environ.get("GOMP_SPINCOUNT", "100000"))
    os.environ.update(env)
    results = {}
    load_before = open("/proc/loadavg").read().split()[:3]
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    for name, what, keys in rows:
        cfg = os.path.join(a.work, name + ".yaml")
        write_config(cfg, keys)
        for dname, d, mf, truth, _ in datasets:
            out_dir = os.path.join(a.work, "runs", name, dname)
            r = run_one(d, out_dir, cfg, mf, truth)
            results.setdefault(name, {})[dname] = r
            print("%-24s %-24s %s" % (name, dname, json.dumps(r)), flush=True)
    load_after = open("/proc/loadavg").read().split()[:3]
    code = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", REPO, "diff", "--quiet", "HEAD", "--", "src", "config"]).returncode != 0
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")),
               platform.processor())
    meta = {"started": started, "code": code + (" + uncommitted changes" if dirty else ""), "cpu": cpu,
            "load_before": load_before, "load_after": load_after, "sim_frames": a.sim_frames,
            "frames_text": "; ".join("%s %s" % (d[0], "whole" if not d[2] else "first %d frames" % d[2])
                                     for d in datasets if not d[4]),
            "command": "/usr/bin/python3 bench/tracking/ablation.py" + (" --only " + a.only if a.only else "") +
            (" --datasets " + a.datasets if a.datasets else "")}
    write_md(os.path.join(a.out, "tracking_ablation.md"), rows, datasets, results, meta)
    tmp = os.path.join(a.out, "tracking_ablation.json.tmp")
    with open(tmp, "w") as f:
        json.dump({"meta": meta, "rows": {n: {"what": w, "keys": k, "results": results[n]} for n, w, k in rows}},
                  f, indent=1)
    os.replace(tmp, os.path.join(a.out, "tracking_ablation.json"))


def fmt(r, key, scale, digits):
    if "error" in r:
        return "error"
    v = r.get(key, float("nan"))
    return "-" if v != v else ("%.*f" % (digits, v * scale))


def write_md(path, rows, datasets, results, meta):
    lines = ["# Tracker ablation: the photometric term's components on real and simulated data", "",
             "Measured by `%s` started %s on %s (2 threads), code %s; load average %s before, %s after. "
             "Vision only (`run_dataset --config`, config/tracking.yaml with the row's `tracker:` keys); "
             "the simulated scenarios (office_loop with the ideal sensor; the others with the realistic Kinect "
             "preset of the simulator) %s; map error = mean distance of the stable surfels to "
             "the true surfaces (evaluate_map). Median time per frame over the frames after the first."
             % (meta["command"], meta["started"], meta["cpu"], meta["code"], " ".join(meta["load_before"]),
                " ".join(meta["load_after"]), meta["frames_text"]), ""]
    head = "| row | what |"
    sep = "|---|---|"
    for dname, _, _, truth, real in datasets:
        head += " %s ATE cm |" % dname
        sep += "---|"
        if truth:
            head += " %s map mm |" % dname
            sep += "---|"
        head += " %s ms |" % dname
        sep += "---|"
    lines += [head, sep]
    for name, what, _ in rows:
        line = "| %s | %s |" % (name, what)
        for dname, _, _, truth, _ in datasets:
            r = results[name][dname]
            fail = " (%d failed)" % r["failed"] if r.get("failed") else ""
            line += " %s%s |" % (fmt(r, "ate_m", 100.0, 3), fail)
            if truth:
                line += " %s |" % fmt(r, "map_mean_m", 1000.0, 2)
            line += " %s |" % fmt(r, "median_ms", 1.0, 1)
        lines.append(line)
    lines += ["", "Keys of each row (replacing config/tracking.yaml's):", ""]
    for name, _, keys in rows:
        lines.append("- `%s`: %s" % (name, ", ".join("`%s: %s`" % (k, yaml_value(v)) for k, v in keys.items())))
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
