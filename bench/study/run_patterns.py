#!/usr/bin/python3
"""The movement-patterns study (issue 34, paper Section 5): bench/results/patterns.md (+ .json, .png).

The paper's claim: Pattern 2 (overlapping closed loops) maps a large space with
a better accuracy and alignment and less redundant data than Pattern 1 (a full
circle at each spot).

Both patterns are planned by the movement-pattern planner over the same area of
long_office (plan_pattern_scenario: the free space of the world's obstacles in
the area rectangle, the Kobuki's radius and the safety margin), driven in the
simulator on several seeds (odometry and sensor noise; the plan is the same),
and mapped by run_dataset in the adaptive mode with loop closure off and on.

    bench/study/run_patterns.py [--seeds 1,2] [--work DIR] [--out DIR] [--reuse]
                                [--camera-rate HZ]

Metrics, per run:
  ATE            run_dataset's (camera positions, SE(3) alignment), cm
  map error      evaluate_map: mean distance of the map's surfels to the true
                 surfaces (the map aligned by the trajectory's alignment), mm
  self-misalign. the map's surfaces mapped at different times against each
                 other: for surfels (a random 200,000) the nearest surfel within
                 10 cm first seen more than 30 s earlier or later, median
                 point-to-plane distance along the latter's normal, mm
  coverage       share of the area's free floor cells (10 cm) holding a floor
                 surfel of the map (|z| < 5 cm, normal within 25 deg of up,
                 the map aligned to the world by the trajectory's alignment)
  driven         the true base path's length and duration
  frames / m2    frames per square metre of floor covered
  low-novelty    share of the frames whose new surfels are under 5 % of the
                 frame's fused + new surfels (frames.csv: created / (fused + created))
The claim per metric, by the fusion study's noise rule: Pattern 2 minus Pattern 1
per seed, mean beyond 2 standard errors of those differences (so at least two
seeds), in the claimed direction: holds; the other direction: contradicted;
otherwise a tie.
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

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "bench", "slam"))
import loop_closure as lc  # noqa: E402  (its run_dataset, evaluate, read_ply, read_tum, umeyama)

PLAN = os.path.join(lc.DEVEL, "groundfusion_sim", "plan_pattern_scenario")
BASE_SCENARIO = os.path.join(REPO, "config", "scenarios", "long_office.yaml")
# The area: the open-plan office's central aisle between the partitions, from
# the west end to before the third column (a rectangle, world frame, metres).
AREA = (1.0, 3.05, 14.5, 6.95)
START = (1.6, 4.0, 0.0)  # x, y, yaw [deg]
PLANS = {
    1: ["--spot-spacing", "2.0"],
    2: ["--loop-length", "3.0", "--loop-width", "2.4", "--overlap", "0.2"],
}
SPEEDS = ["--linear-speed", "0.3", "--angular-speed", "0.4"]
NOISE_SE = 2.0
# (key, label, better is lower?, format)
METRICS = [
    ("ate_cm", "ATE [cm]", True, "%.2f"),
    ("map_mean_mm", "map error [mm]", True, "%.2f"),
    ("self_mm", "self-misalignment [mm]", True, "%.2f"),
    ("coverage_pct", "floor coverage [%]", False, "%.1f"),
    ("frames_per_m2", "frames per m2 covered", True, "%.1f"),
    ("low_novelty_pct", "frames adding < 5 % [%]", True, "%.1f"),
]


def log(msg):
    print("[patterns] " + msg, flush=True)


# ---- metrics beyond loop_closure.evaluate --------------------------------------

def alignment(data, out):
    """R, t taking the estimate's map frame to the world (camera positions, Umeyama)."""
    gt_t, gt_T = lc.read_tum(os.path.join(data, "groundtruth.txt"))
    es_t, es_T = lc.read_tum(os.path.join(out, "trajectory.txt"))
    src, dst = [], []
    for t, T in zip(es_t, es_T):
        i = int(np.argmin(np.abs(gt_t - t)))
        if abs(gt_t[i] - t) < 0.02:
            src.append(T[:3, 3])
            dst.append(gt_T[i][:3, 3])
    return lc.umeyama(np.array(src), np.array(dst))


def map_metrics(data, out, plan):
    from scipy.spatial import cKDTree
    d = lc.read_ply(os.path.join(out, "map.ply"))
    R, t = alignment(data, out)
    p = (np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64)) @ R.T + t
    n = (np.stack([d["nx"], d["ny"], d["nz"]], 1).astype(np.float64)) @ R.T
    r = {"surfels": int(len(p))}
    # Floor coverage.
    floor = (np.abs(p[:, 2]) < 0.05) & (np.abs(n[:, 2]) > math.cos(math.radians(25)))
    free_cells = free_floor_cells(plan)
    origin = np.array(plan["grid_origin_m"])
    cells = set(map(tuple, np.floor((p[floor, :2] - origin) / (2 * plan["grid_resolution_m"])).astype(int)))
    covered = sum(1 for c in free_cells if c in cells)
    r["coverage_pct"] = 100.0 * covered / max(1, len(free_cells))
    r["covered_m2"] = covered * (2 * plan["grid_resolution_m"]) ** 2
    # Self-misalignment: surfaces first seen more than 30 s apart.
    if "first_seen_s" in d.dtype.names:
        ts = d["first_seen_s"].astype(np.float64)
        rng = np.random.default_rng(0)
        q = rng.choice(len(p), size=min(200000, len(p)), replace=False)
        tree = cKDTree(p)
        dist, idx = tree.query(p[q], k=32, distance_upper_bound=0.10)
        found = np.isfinite(dist)
        idx = np.where(found, idx, 0)
        apart = found & (np.abs(ts[idx] - ts[q][:, None]) > 30.0)
        has = apart.any(1)
        first = np.argmax(apart, 1)[has]
        j = idx[has, first]
        i = q[has]
        vals = np.abs(np.sum((p[i] - p[j]) * n[j], 1))
        r["self_mm"] = 1000.0 * float(np.median(vals)) if len(vals) >= 100 else float("nan")
        r["self_pairs"] = len(vals)
    return r


def free_floor_cells(plan):
    """The area's free 10 cm floor cells: blocks of 2 x 2 planning-grid cells, all free, as
    (I, J) from the grid's origin."""
    w, h = plan["grid_width"], plan["grid_height"]
    with open(plan["grid_pgm"], "rb") as f:
        f.readline(), f.readline(), f.readline()
        img = np.frombuffer(f.read(w * h), dtype=np.uint8).reshape(h, w)[::-1]  # row 0 = grid row 0
    return {(i // 2, j // 2) for j in range(0, h - 1, 2) for i in range(0, w - 1, 2)
            if (img[j:j + 2, i:i + 2] == 254).all()}


def drive_metrics(data):
    t, T = lc.read_tum(os.path.join(data, "groundtruth_base.txt"))
    xy = np.array([M[:3, 3] for M in T])
    return {"driven_m": float(np.sum(np.linalg.norm(np.diff(xy[:, :2], axis=0), axis=1))),
            "driven_s": float(t[-1] - t[0])}


def frame_metrics(out):
    rows = list(csv.DictReader(open(os.path.join(out, "frames.csv"))))
    novelty = []
    for x in rows:
        if x["status"] not in ("ok", "tracking_failed"):
            continue
        c, f = float(x["created"]), float(x["fused"])
        if c + f > 0:
            novelty.append(c / (c + f))
    low = sum(1 for v in novelty if v < 0.05)
    return {"low_novelty_pct": 100.0 * low / max(1, len(novelty)), "fused_frames": len(novelty)}


# ---- runs ---------------------------------------------------------------------------

def plan_and_render(work, pattern, seed, rate, reuse):
    name = f"pattern{pattern}_seed{seed}"
    scen = os.path.join(work, name + ".yaml")
    pj = os.path.join(work, name + ".plan.json")
    pgm = os.path.join(work, "grid.pgm")
    data = os.path.join(work, name + "_data")
    lc.run([PLAN, BASE_SCENARIO, scen, "--pattern", str(pattern), "--area", *map(str, AREA),
            "--start", *map(str, START), *PLANS[pattern], *SPEEDS, "--feedback", "ground_truth",
            "--camera-rate", str(rate), "--seed", str(seed), "--plan-json", pj, "--grid-pgm", pgm])
    if not (reuse and os.path.exists(os.path.join(data, "rgb.txt"))):
        # The world's truth (its surface points and occupancy, the same for every
        # run) is sampled once, from one frame of the scenario, and linked in.
        truth = os.path.join(work, "world_truth")
        if not os.path.exists(os.path.join(truth, "world_points.ply")):
            lc.run([lc.SIMULATE, scen, truth, "--frames", "1", "--no-progress", "--overwrite"], truth + ".log")
        lc.run([lc.SIMULATE, scen, data, "--no-progress", "--overwrite", "--no-world-truth"], data + ".log")
        for f in ("world_points.ply", "world_occupancy.bt"):
            os.symlink(os.path.join(truth, f), os.path.join(data, f))
    plan = json.load(open(pj))
    plan["grid_pgm"] = pgm
    return data, plan


def one(work, data, plan, pattern, seed, loop, reuse):
    out = os.path.join(work, "runs", f"pattern{pattern}_seed{seed}_{'on' if loop else 'off'}")
    lc.run_dataset(data, out, "adaptive", loop, reuse)
    r = lc.evaluate(data, out, truth_poses=True, laps=False)
    r.pop("series", None)
    r.pop("correction_ms", None)
    r.update(map_metrics(data, out, plan))
    r.update(drive_metrics(data))
    r.update(frame_metrics(out))
    r["frames_per_m2"] = r["frames"] / max(1e-9, r["covered_m2"])
    r["out"] = out
    return r


# ---- report ---------------------------------------------------------------------------

def verdict(diffs, lower_better):
    """P2 - P1 per seed against the noise rule."""
    d = [x for x in diffs if x is not None and math.isfinite(x)]
    if len(d) < 2:
        return "not measured (fewer than two seeds)", float("nan"), float("nan")
    m, se = statistics.mean(d), statistics.stdev(d) / math.sqrt(len(d))
    if abs(m) <= NOISE_SE * se or m == 0.0:
        return "tie", m, se
    better = (m < 0) == lower_better
    return ("**holds**" if better else "**contradicted**"), m, se


def plot(results, plans, seeds, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    seed = seeds[0]
    fig, ax = plt.subplots(2, 2, figsize=(13, 7))
    for col, p in enumerate((1, 2)):
        plan = plans[(p, seed)]
        res, (w, h), (ox, oy) = plan["grid_resolution_m"], (plan["grid_width"], plan["grid_height"]), plan["grid_origin_m"]
        with open(plan["grid_pgm"], "rb") as f:
            f.readline(), f.readline(), f.readline()
            img = np.frombuffer(f.read(w * h), dtype=np.uint8).reshape(h, w)
        a = ax[0][col]
        a.imshow(img, cmap="gray", vmin=0, vmax=255, extent=(ox, ox + w * res, oy, oy + h * res))
        wp = np.array(plan["waypoints_m"])
        a.plot(wp[:, 0], wp[:, 1], "c--", lw=1, label="plan")
        data = os.path.join(os.path.dirname(plan["grid_pgm"]), f"pattern{p}_seed{seed}_data")
        _, T = lc.read_tum(os.path.join(data, "groundtruth_base.txt"))
        xy = np.array([M[:2, 3] for M in T])
        a.plot(xy[:, 0], xy[:, 1], "k-", lw=1, label="true base path")
        for loop, style in ((False, "r-"), (True, "g-")):
            r = results.get((p, seed, loop))
            if not r:
                continue
            R, t = alignment(data, r["out"])
            _, E = lc.read_tum(os.path.join(r["out"], "trajectory.txt"))
            e = np.array([R @ M[:3, 3] + t for M in E])
            a.plot(e[:, 0], e[:, 1], style, lw=0.8,
                   label=f"SLAM camera, loop closure {'on' if loop else 'off'} (ATE {r['ate_cm']:.1f} cm)")
        a.set_title(f"Pattern {p}, seed {seed}: {plan['stops']} {'spots' if p == 1 else 'loops'}, "
                    f"{plan['path_length_m']:.1f} m planned")
        a.set_aspect("equal")
        a.legend(fontsize=7, loc="upper right")
        # The map, top view (loop closure on), coloured by height.
        r = results.get((p, seed, True))
        b = ax[1][col]
        if r:
            d = lc.read_ply(os.path.join(r["out"], "map.ply"))
            R, t = alignment(data, r["out"])
            q = np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64) @ R.T + t
            q = q[np.random.default_rng(0).choice(len(q), size=min(150000, len(q)), replace=False)]
            b.scatter(q[:, 0], q[:, 1], c=np.clip(q[:, 2], 0, 2.5), s=0.05, cmap="viridis")
            b.set_title(f"Pattern {p}: the map (loop closure on), top view, colour = height")
        b.set_aspect("equal")
        b.set_xlim(-0.5, 17.5)
        b.set_ylim(0, 10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--work", default="/tmp/gf_patterns_study")
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--camera-rate", type=float, default=10.0,
                    help="frames per second rendered (the Kinect's 30 Hz costs three times the time)")
    ap.add_argument("--reuse", action="store_true", help="keep datasets and runs whose output exists")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    os.makedirs(os.path.join(a.work, "runs"), exist_ok=True)
    t0 = time.time()
    results, plans = {}, {}
    for seed in seeds:
        for p in (1, 2):
            data, plan = plan_and_render(a.work, p, seed, a.camera_rate, a.reuse)
            plans[(p, seed)] = plan
            for loop in (False, True):
                results[(p, seed, loop)] = one(a.work, data, plan, p, seed, loop, a.reuse)
                r = results[(p, seed, loop)]
                log(f"pattern {p} seed {seed} loop {'on' if loop else 'off'}: ATE {r['ate_cm']:.2f} cm, "
                    f"map {r.get('map_mean_mm', float('nan')):.2f} mm, self {r.get('self_mm', float('nan')):.2f} mm, "
                    f"coverage {r['coverage_pct']:.1f} %")

    def agg(p, loop, k):
        v = [results[(p, s, loop)].get(k) for s in seeds if (p, s, loop) in results]
        v = [x for x in v if x is not None and math.isfinite(x)]
        if not v:
            return "-"
        return (("%.2f" % statistics.mean(v)) + (" ± %.2f" % statistics.stdev(v) if len(v) > 1 else ""))

    head = lc.git("rev-parse", "--short", "HEAD")
    dirty = " (uncommitted changes)" if lc.git("status", "--porcelain", "-uno") else ""
    p1, p2 = plans[(1, seeds[0])], plans[(2, seeds[0])]
    L = ["# Movement patterns: the study of the paper's third claim (issue 34)", ""]
    L.append(f"Command: `bench/study/run_patterns.py --seeds {a.seeds} --camera-rate {a.camera_rate:g}"
             f"{' --reuse' if a.reuse else ''}`; code {head}{dirty}; "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {(time.time() - t0) / 60:.0f} min.")
    L.append("")
    L.append(f"The space: long_office ({os.path.relpath(BASE_SCENARIO, REPO)}: its odometry noise, the colleague "
             f"walking in the north aisle), the area x {AREA[0]}-{AREA[2]} m, y {AREA[1]}-{AREA[3]} m "
             f"({(AREA[2] - AREA[0]) * (AREA[3] - AREA[1]):.1f} m², {p1['free_area_m2']:.1f} m² free of the "
             f"columns, {p1['eroded_area_m2']:.1f} m² reachable with the 0.30 m margin), planned by "
             f"`plan_pattern_scenario` from ({START[0]}, {START[1]}). Pattern 1: spots 2.0 m apart "
             f"({p1['stops']} spots, {p1['path_length_m']:.1f} m, about {p1['duration_s']:.0f} s); Pattern 2: "
             f"3.0 x 2.4 m loops overlapping by 20 % ({p2['stops']} loops, {p2['path_length_m']:.1f} m, about "
             f"{p2['duration_s']:.0f} s); 0.3 m/s, 0.4 rad/s. The base follows its true pose (the plan as "
             f"driven by an executor on a drift-free pose; on the raw odometry it would leave the aisle), "
             f"the camera at {a.camera_rate:g} Hz. Seeds {a.seeds}: the odometry's and the sensors' noise. "
             "run_dataset, adaptive fusion, config/tracking.yaml and config/fusion.yaml, loop closure off and on.")
    L.append("")
    L.append("Mean ± standard deviation over the seeds:")
    L.append("")
    cols = ["pattern", "loop closure", "frames", "driven [m]", "driven [s]"] + [m[1] for m in METRICS] + \
           ["loops (true / false)"]
    L.append("| " + " | ".join(cols) + " |")
    L.append("|" + "---|" * len(cols))
    for p in (1, 2):
        for loop in (False, True):
            lt = sum(results[(p, s, loop)].get("loops_true", 0) or 0 for s in seeds)
            lf = sum(results[(p, s, loop)].get("loops_false", 0) or 0 for s in seeds)
            row = [f"Pattern {p}", "on" if loop else "off", agg(p, loop, "frames"), agg(p, loop, "driven_m"),
                   agg(p, loop, "driven_s")] + [agg(p, loop, m[0]) for m in METRICS] + \
                  [f"{lt} / {lf}" if loop else "-"]
            L.append("| " + " | ".join(row) + " |")
    L.append("")
    L.append(f"The claim, Pattern 2 against Pattern 1 (paired by seed, P2 - P1 mean ± standard error; "
             f"beyond {NOISE_SE:g} standard errors in the claimed direction: holds, in the other: contradicted, "
             "else a tie):")
    L.append("")
    L.append("| metric | claimed | loop closure off | loop closure on |")
    L.append("|---|---|---|---|")
    verdicts = {}
    for key, label, lower, _ in METRICS:
        cells = []
        for loop in (False, True):
            d = [results[(2, s, loop)].get(key, float("nan")) - results[(1, s, loop)].get(key, float("nan"))
                 for s in seeds]
            v, m, se = verdict(d, lower)
            verdicts[(key, loop)] = v
            cells.append(f"{v} ({m:+.2f} ± {se:.2f})" if math.isfinite(m) else v)
        L.append(f"| {label} | {'lower' if lower else 'higher'} with Pattern 2 | {cells[0]} | {cells[1]} |")
    L.append("")
    L.append("What the loops are worth (loop closure on minus off, per pattern, mean over the seeds): " + "; ".join(
        f"Pattern {p}: ATE {statistics.mean([results[(p, s, True)]['ate_cm'] - results[(p, s, False)]['ate_cm'] for s in seeds]):+.2f} cm, "
        f"map error {statistics.mean([results[(p, s, True)].get('map_mean_mm', 0) - results[(p, s, False)].get('map_mean_mm', 0) for s in seeds]):+.2f} mm"
        for p in (1, 2)) + ".")
    png = os.path.join(a.out, "patterns.png")
    if plot(results, plans, seeds, png):
        L += ["", "![both patterns over the planning grid and their maps](patterns.png)"]
    md = "\n".join(L) + "\n"
    os.makedirs(a.out, exist_ok=True)
    tmp = os.path.join(a.out, "patterns.md.tmp")
    with open(tmp, "w") as f:
        f.write(md)
    os.replace(tmp, os.path.join(a.out, "patterns.md"))
    js = {f"pattern{k[0]}_seed{k[1]}_{'on' if k[2] else 'off'}": {kk: vv for kk, vv in v.items() if kk != "out"}
          for k, v in results.items()}
    js["plans"] = {f"pattern{k[0]}_seed{k[1]}": {kk: vv for kk, vv in v.items() if kk not in ("waypoints_m",)}
                   for k, v in plans.items()}
    tmp = os.path.join(a.out, "patterns.json.tmp")
    with open(tmp, "w") as f:
        json.dump(js, f, indent=1)
    os.replace(tmp, os.path.join(a.out, "patterns.json"))
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
