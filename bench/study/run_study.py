#!/usr/bin/python3
"""The fusion study of issue 5: every fusion mode on every difficult scenario of
the simulator, plus office_loop, over several seeds.

For each scenario and seed the simulator renders a dataset (simulate_dataset);
for each mode run_dataset runs the SlamSystem on it; evaluate_map measures the
map against the simulator's true surfaces (world_points.ply) and the mapped
thickness of the world's table tops. The table goes to
bench/results/fusion_study.md (+ .json), plots (PNG) beside it, and the paper's
claims are checked against the numbers (they are reported, never tuned).

    bench/study/run_study.py [--scenarios a,b] [--modes visual,adaptive]
                             [--seeds 2] [--max-frames N] [--work DIR] [--out DIR]

Definitions (also written into the table's header):
  ATE           RMSE of the camera positions after SE(3) alignment (evaluate_trajectory).
  ATE %         ATE RMSE / ground-truth path length.
  drift         mean RPE translation over 1 m of path, in % (RPE at delta 1 m).
  failures      frames whose visual tracking failed (tracker health), in any mode.
  lost          frames the SlamSystem spent without a visual estimate (carried on
                odometry in the fused modes; held in visual mode).
  lost track    a run "loses tracking" when its largest position error exceeds
                10 cm, or (visual mode) any frame failed: the pose can no longer be
                trusted there.
  map mean/p90  distance of each stable map point to the true surface (along the
                normal of its nearest sample in world_points.ply, sampled every
                1 cm: evaluate_map --truth-spacing), the map placed in the world
                by the first estimated pose put on its true pose (drift
                included); points beyond 10 cm are counted separately (beyond %).
  table         95th minus 5th percentile of the mapped heights on the table top,
                5 cm inside its edges, within 10 cm of its height (paper Fig. 2);
                mean over the tops with at least 100 mapped points (a top the
                robot saw has thousands; a glimpsed one, a few dozen).
  truth_poses   a reference, not a fusion mode: run_dataset's odometry mode fed the
                ground-truth base path (groundtruth_base.txt) and the true extrinsic,
                so every frame is fused at its true camera pose. Its map error is
                what depth noise and surfel fusion leave: the floor the other
                modes' map errors sit above (the rest is pose error).
  claim 3       "lower" map error: adaptive minus the other mode, per seed, has a
                negative mean larger than 2 standard errors (so at least two seeds;
                a difference within the seed-to-seed noise is a tie).
"""
import argparse
import csv
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time

import yaml

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DIFFICULT = ["frame_drops", "pedestrians", "empty_hall", "low_texture",
             "corridor_out_of_range", "fast_turns"]
# Faults of the odometry (issue 30): the base held while its wheels turn, and
# slipping; the base lifted and carried with the camera covered.
BASE_FAULTS = ["wheel_slip", "kidnapped"]
ALL_SCENARIOS = DIFFICULT + ["office_loop"] + BASE_FAULTS
MODES = ["visual", "odometry", "fixed", "adaptive", "adaptive_paper", "tight", "truth_poses"]
# The paper's weight alone: run_dataset's adaptive mode with these fusion keys
# (no floor, no cap, no degenerate directions, no interval) and no source monitor.
PAPER_FUSION = {"weight_min": 0.0, "weight_max": 1.0, "weak_weight": 0.0, "interval_period_s": 0.0}
TRUTH = "truth_poses"  # the reference row (see the Definitions): not plotted, in no claim
LOST_ATE_MAX_M = 0.10
TABLE_MIN_POINTS = 100  # a table top is measured from at least this many map points
NOISE_SE = 2.0  # claim 3: "lower" means by more than this many standard errors of the seeds' differences


def log(msg):
    print(f"[study {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run(cmd, logfile):
    with open(logfile, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        with open(logfile) as f:
            tail = f.read()[-2000:]
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}); log {logfile}:\n{tail}")


def write_or_print(text, path):
    """text into path atomically (a temporary file, then renamed), or to stdout without one."""
    if not path:
        sys.stdout.write(text)
        return
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def code_version():
    """The commit of the repository (with '+changes' when the tree differs from it)."""
    try:
        head = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return head + ("+changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


def tool(devel, pkg, name):
    path = os.path.join(devel, "lib", pkg, name)
    if not os.access(path, os.X_OK):
        sys.exit(f"run_study: {path} not found: build the workspace first (make build)")
    return path


def tables_of(world_yaml):
    """Table tops of a simulator world (world.yaml copied into the dataset)."""
    with open(world_yaml) as f:
        world = yaml.safe_load(f)
    out = []
    for t in world.get("tables", []) or []:
        cx, cy = t["position_m"]
        sx, sy = t["size_m"]
        out.append((t["name"], cx, cy, sx, sy, t.get("yaw_deg", 0.0), t["height_m"]))
    return out


def read_frames(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def evaluate_run(devel, dataset, run_dir, tables):
    with open(os.path.join(run_dir, "summary.json")) as f:
        s = json.load(f)
    frames = read_frames(os.path.join(run_dir, "frames.csv"))
    failures = sum(1 for r in frames if r["status"] == "tracking_failed")
    cmd = [tool(devel, "groundfusion_core", "evaluate_trajectory"),
           os.path.join(dataset, "groundtruth.txt"), os.path.join(run_dir, "trajectory.txt"),
           "--rpe-delta", "1", "--rpe-unit", "meters",
           "--save-aligned", os.path.join(run_dir, "aligned.txt")]
    out = subprocess.run(cmd, capture_output=True, text=True)
    drift = float("nan")
    for line in out.stdout.splitlines():
        if line.startswith("RPE drift"):
            drift = float(line.split("mean")[1].split()[0])
    acc_json = os.path.join(run_dir, "map_accuracy.json")
    cmd = [tool(devel, "groundfusion_core", "evaluate_map"), os.path.join(run_dir, "map.ply"),
           os.path.join(dataset, "world_points.ply"),
           "--gt", os.path.join(dataset, "groundtruth.txt"),
           "--est", os.path.join(run_dir, "trajectory.txt"), "--json", acc_json]
    for t in tables:
        cmd += ["--table", ",".join(str(v) for v in t)]
    run(cmd, os.path.join(run_dir, "evaluate_map.log"))
    with open(acc_json) as f:
        acc = json.load(f)
    thick = [t["thickness_m"] for t in acc["tables"] if t["points"] >= TABLE_MIN_POINTS]
    return {
        "ate_m": s.get("ate_rmse_m", float("nan")),
        "ate_max_m": s.get("ate_max_m", float("nan")),
        "path_m": s.get("path_length_m", float("nan")),
        "drift_pct": drift,
        "failures": failures,
        "lost": s.get("frames_lost", 0),
        "recoveries": s.get("recoveries", 0),
        "frames": s.get("frames", len(frames)),
        "median_ms": s.get("median_ms", float("nan")),
        "map_mean_m": acc["mean_m"],
        "map_p90_m": acc["p90_m"],
        "map_beyond_frac": acc["beyond"] / max(1, acc["map_points"]),
        "table_m": statistics.mean(thick) if thick else float("nan"),
    }


def truth_odometry(groundtruth_base):
    """Rows (t, x, y, yaw) of odometry.txt from the true base poses T_W_B of
    groundtruth_base.txt (t tx ty tz qx qy qz qw): the base in the frame of its
    first pose, as the Kobuki's odometry frame starts. The base moves on the
    floor: a pose with height or tilt is refused (odometry.txt is planar)."""
    rows = []
    if not os.path.isfile(groundtruth_base):
        sys.exit(f"run_study: {groundtruth_base}: missing (truth_poses needs the simulator's true base path)")
    with open(groundtruth_base) as f:
        for n, line in enumerate(f, 1):
            v = line.split()
            if not v or v[0].startswith("#"):
                continue
            try:
                t, x, y, z, qx, qy, qz, qw = (float(a) for a in v[:8])
            except ValueError:
                sys.exit(f"run_study: {groundtruth_base}:{n}: expected 't tx ty tz qx qy qz qw'")
            if abs(z) > 1e-6 or abs(qx) > 1e-6 or abs(qy) > 1e-6:
                sys.exit(f"run_study: {groundtruth_base}:{n}: not a planar base pose "
                         "(height, roll or pitch); odometry.txt cannot hold it")
            rows.append((t, x, y, 2.0 * math.atan2(qz, qw)))
    if not rows:
        sys.exit(f"run_study: {groundtruth_base}: no poses")
    _, x0, y0, yaw0 = rows[0]
    c, s = math.cos(yaw0), math.sin(yaw0)
    out = []
    for t, x, y, yaw in rows:
        dx, dy = x - x0, y - y0
        dyaw = math.atan2(math.sin(yaw - yaw0), math.cos(yaw - yaw0))
        out.append((t, c * dx + s * dy, -s * dx + c * dy, dyaw))
    return out


def truth_dataset_path(dataset):
    return dataset.rstrip("/") + "_truth_poses"


def truth_dataset(dataset):
    """A sibling of the dataset (truth_dataset_path) whose odometry.txt is the
    true base path, every other entry a symbolic link to the dataset's, for
    truth_poses."""
    td = truth_dataset_path(dataset)
    if os.path.exists(td):
        shutil.rmtree(td)
    os.makedirs(td)
    for name in os.listdir(dataset):
        if name != "odometry.txt":
            os.symlink(os.path.join(os.path.abspath(dataset), name), os.path.join(td, name))
    rows = truth_odometry(os.path.join(dataset, "groundtruth_base.txt"))
    with open(os.path.join(td, "odometry.txt.tmp"), "w") as f:
        f.write("# the true base path (groundtruth_base.txt) as odometry, for truth_poses\n"
                "# timestamp x y yaw\n")
        for t, x, y, yaw in rows:
            f.write(f"{t:.6f} {x:.9f} {y:.9f} {yaw:.9f}\n")
    os.replace(os.path.join(td, "odometry.txt.tmp"), os.path.join(td, "odometry.txt"))
    return td


def first_lift_frame(dataset):
    """Frames before the first lift of the dataset's scenario (0: none)."""
    with open(os.path.join(dataset, "scenario.yaml")) as f:
        sc = yaml.safe_load(f)
    lifts = [f["start_s"] for f in sc.get("base_faults") or [] if f.get("type") == "lift"]
    return int(min(lifts) * sc["camera"]["rate_hz"]) if lifts else 0


def lift_named(frames_csv):
    return any("lifted" in r.get("faults", "") for r in read_frames(frames_csv))


def lost_track(r, mode):
    return r["ate_max_m"] > LOST_ATE_MAX_M or (mode == "visual" and r["failures"] > 0)


def mean(vals):
    vals = [v for v in vals if v == v]
    return statistics.mean(vals) if vals else float("nan")


def plots(out_dir, scenario, seed, dataset, runs, modes):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def load(path):
        rows = []
        with open(path) as f:
            for line in f:
                if line.startswith("#") or not line.strip():
                    continue
                v = [float(x) for x in line.split()]
                rows.append(v)
        return rows

    gt = load(os.path.join(dataset, "groundtruth.txt"))
    fig, ax = plt.subplots(1, 3, figsize=(18, 5.5))
    ax[0].plot([r[1] for r in gt], [r[2] for r in gt], "k-", lw=2, label="ground truth")
    gt_t = [r[0] for r in gt]
    for mode in modes:
        if mode == TRUTH:
            continue
        path = os.path.join(runs[mode], "aligned.txt")
        if not os.path.exists(path):
            continue
        est = load(path)
        ax[0].plot([r[1] for r in est], [r[2] for r in est], "-", lw=1, label=mode)
        # Position error over time (nearest ground-truth stamp).
        err_t, err = [], []
        j = 0
        for r in est:
            while j + 1 < len(gt_t) and abs(gt_t[j + 1] - r[0]) <= abs(gt_t[j] - r[0]):
                j += 1
            g = gt[j]
            err_t.append(r[0] - gt_t[0])
            err.append(100.0 * math.dist(r[1:4], g[1:4]))
        ax[1].plot(err_t, err, lw=1, label=mode)
    ax[0].set_title(f"{scenario} seed {seed}: trajectories (x-y, world)")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].axis("equal")
    ax[0].legend(fontsize=8)
    ax[1].set_title("position error after SE(3) alignment")
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("error [cm]")
    ax[1].legend(fontsize=8)
    fault_colours = {"wheel_slip": "tab:orange", "stuck": "tab:red", "lifted": "tab:purple",
                     "visual_degenerate": "tab:grey", "visual_lost": "black"}
    for mode in ("adaptive", "adaptive_paper", "tight"):
        if mode not in runs:
            continue
        fr = read_frames(os.path.join(runs[mode], "frames.csv"))
        t = [float(r["timestamp"]) for r in fr]
        ax[2].plot(t, [float(r["fusion_weight"]) for r in fr], lw=1, label=f"{mode}: weight a")
        ax[2].plot(t, [float(r["fusion_distance"]) for r in fr], lw=1, label=f"{mode}: d")
        if mode != "adaptive" or "faults" not in (fr[0] if fr else {}):
            continue
        # The fault states of the shipped mode, as bands under the curves.
        for k, (name, colour) in enumerate(fault_colours.items()):
            on = [name in r["faults"].split("+") for r in fr]
            if not any(on):
                continue
            ax[2].fill_between(t, 0, 1.0, where=on, color=colour, alpha=0.25, step="mid",
                               label=f"adaptive: {name}")
    ax[2].set_yscale("symlog", linthresh=1e-3)
    ax[2].set_title("fusion weight a, distance d, fault states")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(out_dir, f"fusion_study_{scenario}.png")
    fig.savefig(png + ".tmp.png", dpi=80)
    os.replace(png + ".tmp.png", png)
    plt.close(fig)
    return os.path.basename(png)


def fmt(v, scale=1.0, digits=1):
    return "-" if v != v else f"{v * scale:.{digits}f}"


def write_report(out_dir, results, scenarios, modes, seeds_of, pngs, args):
    md = []
    md.append("# Fusion study (issue 5)\n")
    md.append(f"Generated by `bench/study/run_study.py {' '.join(sys.argv[1:])}` on "
              f"{time.strftime('%Y-%m-%d %H:%M')} ({os.cpu_count()} cores"
              + (f", first {args.max_frames} frames of each run" if args.max_frames else "")
              + (f", the simulated colour stream's `{args.sensor}` preset" if getattr(args, "sensor", "scenario")
                 != "scenario" else "")
              + f"; code {args.code_version}). Values are means over the seeds listed; "
              "the map error of every seed is in the second table.\n")
    md.append(__doc__.split("Definitions")[1].replace("(also written into the table's header):",
                                                      "Definitions:\n```") + "```\n")
    md.append("| scenario | seeds | mode | ATE cm | ATE % | drift %/m | failures | lost | "
              "lost track | map mean mm | map p90 mm | beyond % | table mm | ms/frame |")
    md.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for sc in scenarios:
        for mode in modes:
            rs = [results[(sc, seed, mode)] for seed in seeds_of.get(sc, [])
                  if (sc, seed, mode) in results]
            if not rs:
                continue
            lt = sum(1 for r in rs if lost_track(r, mode))
            md.append(
                f"| {sc} | {len(rs)} | {mode} | {fmt(mean([r['ate_m'] for r in rs]), 100, 2)} | "
                f"{fmt(mean([r['ate_m'] / r['path_m'] for r in rs]), 100, 2)} | "
                f"{fmt(mean([r['drift_pct'] for r in rs]), 1, 2)} | "
                f"{sum(r['failures'] for r in rs)} | {sum(r['lost'] for r in rs)} | "
                f"{lt}/{len(rs)} | {fmt(mean([r['map_mean_m'] for r in rs]), 1e3, 1)} | "
                f"{fmt(mean([r['map_p90_m'] for r in rs]), 1e3, 1)} | "
                f"{fmt(mean([r['map_beyond_frac'] for r in rs]), 100, 1)} | "
                f"{fmt(mean([r['table_m'] for r in rs]), 1e3, 1)} | "
                f"{fmt(mean([r['median_ms'] for r in rs]), 1, 0)} |")
    md.append("")
    md.append("Map mean mm of each seed (" + " / ".join(modes) + "):\n")
    md.append("| scenario | seed | " + " | ".join(modes) + " |")
    md.append("|---|---|" + "---|" * len(modes))
    for sc in scenarios:
        for seed in seeds_of.get(sc, []):
            if not any((sc, seed, m) in results for m in modes):
                continue
            md.append(f"| {sc} | {seed} | " + " | ".join(
                fmt(results[(sc, seed, m)]["map_mean_m"], 1e3, 1) if (sc, seed, m) in results
                else "-" for m in modes) + " |")
    md.append("")
    md.append("## The paper's claims, checked\n")

    def agg(sc, mode, key):
        return mean([results[(sc, s, mode)][key] for s in seeds_of.get(sc, [])
                     if (sc, s, mode) in results])

    def any_lost(sc, mode):
        return any(lost_track(results[(sc, s, mode)], mode)
                   for s in seeds_of.get(sc, []) if (sc, s, mode) in results)

    # Only scenarios with results (a partial report is written after each dataset).
    done = {k[0] for k in results}
    diff = [s for s in scenarios if s in DIFFICULT and s in done]
    if "visual" in modes and diff:
        bad = [s for s in diff if any_lost(s, "visual") or agg(s, "visual", "ate_m") > 0.10]
        md.append(f"1. Visual-only loses tracking or ends with ATE > 10 cm in at least 3 "
                  f"difficult scenarios: **{'holds' if len(bad) >= 3 else 'does not hold'}** "
                  f"({len(bad)} of {len(diff)}: {', '.join(bad) or 'none'}).")
    for m in ("adaptive", "tight"):
        if m not in modes or not diff:
            continue
        lost = [s for s in diff if any_lost(s, m)]
        over = [s for s in diff if agg(s, m, "ate_m") / agg(s, m, "path_m") > 0.01]
        md.append(f"2. `{m}` loses tracking in no difficult scenario: "
                  f"**{'holds' if not lost else 'does not hold'}** "
                  f"(lost in: {', '.join(lost) or 'none'}); ATE under 1 % of the distance in "
                  f"each: **{'holds' if not over else 'does not hold'}** "
                  f"(over 1 %: " + (", ".join(
                      f"{s} {100 * agg(s, m, 'ate_m') / agg(s, m, 'path_m'):.2f} %"
                      for s in over) or "none") + ").")
    if all(m in modes for m in ("adaptive", "odometry", "fixed")):
        def paired(s, other):
            return [results[(s, seed, "adaptive")]["map_mean_m"] - results[(s, seed, other)]["map_mean_m"]
                    for seed in seeds_of.get(s, [])
                    if (s, seed, "adaptive") in results and (s, seed, other) in results]

        def lower(s, other):
            """adaptive's map is lower than other's by more than the seed-to-seed noise."""
            d = paired(s, other)
            if len(d) < 2:
                return False
            se = statistics.stdev(d) / math.sqrt(len(d))
            return mean(d) < 0 and -mean(d) > NOISE_SE * se

        def better(s):
            return lower(s, "odometry") and lower(s, "fixed")

        def better_by_means(s):
            a = agg(s, "adaptive", "map_mean_m")
            return a < agg(s, "odometry", "map_mean_m") and a < agg(s, "fixed", "map_mean_m")
        office_ok = "office_loop" in done and better("office_loop")
        wins = [s for s in diff if better(s)]
        mean_wins = [s for s in (["office_loop"] if "office_loop" in done else []) + diff
                     if better_by_means(s)]
        office_txt = (f"**{'holds' if office_ok else 'does not hold'}**" if "office_loop" in done
                      else "not measured (office_loop is not in this study)")
        diff_txt = (f"**{'holds' if 2 * len(wins) >= len(diff) else 'does not hold'}** "
                    f"({len(wins)} of {len(diff)}: {', '.join(wins) or 'none'})" if diff
                    else "not measured (no difficult scenario in this study)")
        md.append(f"3. `adaptive` has a lower map-to-surface error than `odometry` and `fixed` "
                  f"(by more than {NOISE_SE:g} standard errors of the per-seed differences) "
                  f"on office_loop: {office_txt}; on at least half of the difficult scenarios: "
                  f"{diff_txt}. By the means alone, ignoring the noise: {', '.join(mean_wins) or 'none'}.")
        md.append("   Map mean mm, adaptive / fixed / odometry (adaptive - fixed of each seed): " +
                  "; ".join(
                      f"{s} {1e3 * agg(s, 'adaptive', 'map_mean_m'):.2f} / "
                      f"{1e3 * agg(s, 'fixed', 'map_mean_m'):.2f} / "
                      f"{1e3 * agg(s, 'odometry', 'map_mean_m'):.2f} (" + ", ".join(
                          f"{1e3 * (results[(s, seed, 'adaptive')]['map_mean_m'] - results[(s, seed, 'fixed')]['map_mean_m']):+.2f}"
                          for seed in seeds_of.get(s, [])
                          if (s, seed, "adaptive") in results and (s, seed, "fixed") in results) + ")"
                      for s in (["office_loop"] if "office_loop" in done else []) + diff) + ".")
    # 4. One rule on every scenario: adaptive no worse than the better of fixed
    # and visual (odometry where vision loses track), beyond the noise, by ATE
    # and by the map's error.
    if all(m in modes for m in ("adaptive", "fixed", "visual")):
        def worse(s, key, floor):
            pool = ("fixed", "visual") if not any_lost(s, "visual") else ("fixed", "odometry")
            best = min((m for m in pool if m in modes), key=lambda m: agg(s, m, key))
            d = [results[(s, seed, "adaptive")][key] - results[(s, seed, best)][key]
                 for seed in seeds_of.get(s, []) if (s, seed, "adaptive") in results and (s, seed, best) in results]
            if not d:
                return False, best
            se = statistics.stdev(d) / math.sqrt(len(d)) if len(d) > 1 else 0.0
            return mean(d) > NOISE_SE * se and mean(d) > floor, best
        for key, what, floor in (("ate_m", "ATE", 0.0005), ("map_mean_m", "map error", 0.00005)):
            checked = [(s,) + worse(s, key, floor) for s in scenarios if s in done]
            bad = [f"{s} (vs {b})" for s, w, b in checked if w]
            unit = f"{100 * floor:g} cm" if key == "ate_m" else f"{1e3 * floor:g} mm"
            md.append(f"4{'a' if key == 'ate_m' else 'b'}. One rule, by {what}: `adaptive` is no worse than the "
                      f"better of `fixed` and `visual` (`odometry` where vision loses track) on any scenario, "
                      f"beyond {NOISE_SE:g} standard errors and {unit}: **{'holds' if not bad else 'does not hold'}** "
                      f"({len(checked) - len(bad)} of {len(checked)}; worse on: {', '.join(bad) or 'none'}).")
    if "wheel_slip" in done and all(m in modes for m in ("adaptive", "visual", "fixed")):
        a, v, f_ = (agg("wheel_slip", m, "ate_m") for m in ("adaptive", "visual", "fixed"))
        p_txt = (f", `adaptive_paper` {100 * agg('wheel_slip', 'adaptive_paper', 'ate_m'):.2f} cm"
                 if "adaptive_paper" in modes else "")
        md.append(f"5. wheel_slip: `adaptive` ATE within 1.5x of `visual` and below `fixed`: "
                  f"**{'holds' if a <= 1.5 * v and a < f_ else 'does not hold'}** "
                  f"(adaptive {100 * a:.2f} cm, visual {100 * v:.2f} cm, fixed {100 * f_:.2f} cm{p_txt}).")
    lifts = [(k, r) for k, r in results.items() if k[2] == "adaptive" and "map_mean_before_lift_m" in r]
    if lifts:
        ok = all(r["map_mean_m"] <= r["map_mean_before_lift_m"] * 1.05 and r["lift_named"] for _, r in lifts)
        md.append("6. After a lift (kidnapped): no duplicated map, the map-to-surface error of the whole run no "
                  "worse than that of the run up to the lift (5 % margin), and the state names the lift: "
                  f"**{'holds' if ok else 'does not hold'}** (" + "; ".join(
                      f"{k[0]} seed {k[1]}: {1e3 * r['map_mean_before_lift_m']:.2f} mm before, "
                      f"{1e3 * r['map_mean_m']:.2f} mm after, lift {'named' if r['lift_named'] else 'NOT named'}"
                      for k, r in lifts) + ").")
    md.append("")
    if pngs:
        md.append("## Plots (first seed of each scenario)\n")
        for sc, png in pngs.items():
            md.append(f"![{sc}]({png})\n")
    path = os.path.join(out_dir, "fusion_study.md")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(path + ".tmp", path)
    rows = [{"scenario": k[0], "seed": k[1], "mode": k[2], **v} for k, v in results.items()]
    with open(os.path.join(out_dir, "fusion_study.json.tmp"), "w") as f:
        json.dump(rows, f, indent=1)
    os.replace(os.path.join(out_dir, "fusion_study.json.tmp"),
               os.path.join(out_dir, "fusion_study.json"))
    return path


def merge_reports(args):
    """The report of several studies' fusion_study.json, in scenario order."""
    results, seeds_of, pngs, versions = {}, {}, {}, []
    for path in args.merge:
        try:
            with open(path) as f:
                rows = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"run_study: cannot read {path}: {e}")
        src = os.path.dirname(os.path.abspath(path))
        md = os.path.join(src, "fusion_study.md")
        if os.path.exists(md):
            with open(md) as f:
                head = f.read(2000)
            if "; code " in head:
                versions.append(head.split("; code ")[1].split("). Values")[0])
        for r in rows:
            key = (r["scenario"], r["seed"], r["mode"])
            if key in results:
                sys.exit(f"run_study: {key} is in two of the merged studies")
            results[key] = {k: v for k, v in r.items() if k not in ("scenario", "seed", "mode")}
            seeds_of.setdefault(r["scenario"], [])
            if r["seed"] not in seeds_of[r["scenario"]]:
                seeds_of[r["scenario"]].append(r["seed"])
        for sc in ALL_SCENARIOS:
            png = os.path.join(src, f"fusion_study_{sc}.png")
            if os.path.exists(png) and sc not in pngs:
                os.makedirs(args.out, exist_ok=True)
                if os.path.abspath(os.path.dirname(png)) != os.path.abspath(args.out):
                    shutil.copyfile(png, os.path.join(args.out, os.path.basename(png)))
                pngs[sc] = os.path.basename(png)
    for sc in seeds_of:
        seeds_of[sc].sort()
    # The code of the merged studies, as their reports say (not this checkout's).
    args.code_version = " / ".join(sorted(set(versions))) if versions else "unknown"
    scenarios = [s for s in ALL_SCENARIOS if s in seeds_of]
    modes = [m for m in MODES if any(k[2] == m for k in results)]
    os.makedirs(args.out, exist_ok=True)
    path = write_report(args.out, results, scenarios, modes, seeds_of, pngs, args)
    log(f"wrote {path} from {len(results)} runs of {len(args.merge)} studies")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default=",".join(ALL_SCENARIOS))
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--seeds", type=int, default=2,
                    help="seeds per scenario: the scenario's own, then +1, +2, ...")
    ap.add_argument("--seed-offset", type=int, default=0,
                    help="start at the scenario's own seed + this (to split a study into passes)")
    ap.add_argument("--max-frames", type=int, default=0, help="limit each run (0: all)")
    ap.add_argument("--sensor", choices=("scenario", "ideal", "realistic"), default="scenario",
                    help="the simulated Kinect's colour stream: the scenario's own, or its "
                         "colour_sensor preset replaced (realistic: misregistration, colour-depth "
                         "time offset, rolling shutter, auto exposure, motion blur)")
    ap.add_argument("--work", default=os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                   "groundfusion_study"))
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--devel", default=os.path.join(REPO, "devel"))
    ap.add_argument("--keep-datasets", action="store_true",
                    help="keep the rendered datasets (about 1.3 GB per minute of driving)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--merge", metavar="JSON", nargs="+",
                    help="no runs: write the report into --out from the fusion_study.json of "
                         "earlier studies (e.g. two run side by side on disjoint scenarios); the "
                         "plots already in their folders are copied")
    args = ap.parse_args()
    args.code_version = code_version()  # once: the tree may change during hours of runs
    if args.merge:
        return merge_reports(args)
    scenarios = [s for s in args.scenarios.split(",") if s]
    modes = [m for m in args.modes.split(",") if m]
    for s in scenarios:
        if not os.path.exists(os.path.join(REPO, "config", "scenarios", s + ".yaml")):
            sys.exit(f"run_study: unknown scenario '{s}' (no config/scenarios/{s}.yaml)")
    for m in modes:
        if m not in MODES:
            sys.exit(f"run_study: unknown mode '{m}' (one of {', '.join(MODES)})")
    if args.seeds < 1:
        sys.exit("run_study: --seeds must be >= 1")
    if args.seed_offset < 0:
        sys.exit("run_study: --seed-offset must be >= 0")
    os.makedirs(args.work, exist_ok=True)
    os.makedirs(args.out, exist_ok=True)
    # The parameter files are copied once: edits during a study of hours must
    # not mix configurations between its runs.
    cfg_dir = os.path.join(args.work, "config")
    os.makedirs(cfg_dir, exist_ok=True)
    for name in ("tracking.yaml", "fusion.yaml"):
        shutil.copyfile(os.path.join(REPO, "config", name), os.path.join(cfg_dir, name))
    with open(os.path.join(cfg_dir, "fusion.yaml")) as f:
        paper = yaml.safe_load(f)
    paper["fusion"].update(PAPER_FUSION)
    paper.setdefault("sources", {})["enabled"] = False
    with open(os.path.join(cfg_dir, "fusion_paper.yaml"), "w") as f:
        yaml.safe_dump(paper, f)
    simulate = tool(args.devel, "groundfusion_sim", "simulate_dataset")
    run_dataset = tool(args.devel, "groundfusion_core", "run_dataset")
    env_threads = os.environ.setdefault("OMP_NUM_THREADS", "2")
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")
    log(f"{len(scenarios)} scenarios x {len(modes)} modes x {args.seeds} seeds, "
        f"{env_threads} threads, work {args.work}")
    results, seeds_of, pngs = {}, {}, {}
    for sc in scenarios:
        scen_yaml = os.path.join(REPO, "config", "scenarios", sc + ".yaml")
        with open(scen_yaml) as f:
            scen_text = f.read()
        base_seed = int(yaml.safe_load(scen_text).get("seed", 1))
        if args.sensor != "scenario":
            if "colour_sensor" in yaml.safe_load(scen_text):
                sys.exit(f"run_study: {scen_yaml} has a colour_sensor block: --sensor would replace it")
            scen_yaml = os.path.join(cfg_dir, f"{sc}_{args.sensor}.yaml")
            with open(scen_yaml, "w") as f:
                f.write(scen_text.rstrip("\n") + f"\n\ncolour_sensor:\n  preset: {args.sensor}\n")
        seeds_of[sc] = [base_seed + args.seed_offset + k for k in range(args.seeds)]
        for seed in seeds_of[sc]:
            tag = f"{sc}_s{seed}" + (f"_f{args.max_frames}" if args.max_frames else "") + (
                f"_{args.sensor}" if args.sensor != "scenario" else "")
            ds = os.path.join(args.work, "datasets", tag)
            if not os.path.exists(os.path.join(ds, "rgb.txt")):
                log(f"rendering {sc} seed {seed}")
                if os.path.exists(ds):
                    shutil.rmtree(ds)
                os.makedirs(os.path.dirname(ds), exist_ok=True)
                cmd = [simulate, scen_yaml, ds, "--seed", str(seed), "--no-progress"]
                if args.max_frames:
                    cmd += ["--frames", str(args.max_frames)]
                run(cmd, ds + ".log")
            tables = tables_of(os.path.join(ds, "world.yaml"))
            runs = {}
            for mode in modes:
                rd = os.path.join(args.work, "runs", tag, mode)
                os.makedirs(rd, exist_ok=True)
                done_marker = os.path.join(rd, ".done")
                cmd = [run_dataset, ds, rd, "--mode", "adaptive" if mode == "adaptive_paper" else mode]
                if mode == TRUTH:
                    cmd = [run_dataset, truth_dataset_path(ds), rd, "--mode", "odometry",
                           "--extrinsic", os.path.join(ds, "extrinsics.yaml") + ":true_T_B_C"]
                fusion_yaml = "fusion_paper.yaml" if mode == "adaptive_paper" else "fusion.yaml"
                cmd += ["--config", os.path.join(cfg_dir, "tracking.yaml"),
                        "--fusion-config", os.path.join(cfg_dir, fusion_yaml),
                        "--no-octomap", "--no-grid", "--no-progress"]
                if args.max_frames:
                    cmd += ["--max-frames", str(args.max_frames)]
                if os.path.exists(done_marker):
                    log(f"{sc} seed {seed}: {mode} (done before, re-evaluated)")
                else:
                    log(f"{sc} seed {seed}: {mode}")
                    if mode == TRUTH:
                        truth_dataset(ds)  # only for a run: a re-evaluation needs no links
                    run(cmd, os.path.join(rd, "run.log"))
                    with open(done_marker, "w") as f:
                        f.write(" ".join(cmd) + "\n")
                results[(sc, seed, mode)] = evaluate_run(args.devel, ds, rd, tables)
                r = results[(sc, seed, mode)]
                lift = first_lift_frame(ds)
                if mode == "adaptive" and lift:
                    # The same run up to the lift: the map the lift must not spoil.
                    rb = rd + "_before_lift"
                    os.makedirs(rb, exist_ok=True)
                    if not os.path.exists(os.path.join(rb, ".done")):
                        before_cmd = [cmd[0], cmd[1], rb] + cmd[3:] + ["--max-frames", str(lift)]
                        run(before_cmd, os.path.join(rb, "run.log"))
                        with open(os.path.join(rb, ".done"), "w") as f:
                            f.write("\n")
                    before = evaluate_run(args.devel, ds, rb, tables)
                    r["map_mean_before_lift_m"] = before["map_mean_m"]
                    r["lift_named"] = lift_named(os.path.join(rd, "frames.csv"))
                log(f"  ATE {100 * r['ate_m']:.2f} cm, failures {r['failures']}, lost "
                    f"{r['lost']}, map mean {1e3 * r['map_mean_m']:.1f} mm")
                runs[mode] = rd
            if seed == seeds_of[sc][0] and not args.no_plots:
                pngs[sc] = plots(args.out, sc, seed, ds, runs, modes)
            if os.path.exists(truth_dataset_path(ds)):
                shutil.rmtree(truth_dataset_path(ds))  # links only
            if not args.keep_datasets:
                shutil.rmtree(ds)
            # Partial report after every dataset: a long study can be inspected early.
            write_report(args.out, results, scenarios, modes, seeds_of, pngs, args)
    path = write_report(args.out, results, scenarios, modes, seeds_of, pngs, args)
    log(f"wrote {path}")


if __name__ == "__main__":
    main()
