#!/usr/bin/python3
"""Is the disagreement d informative? (issue 5, claim 3)

For each scenario of a fusion study (its --work folder, run with --keep-datasets
and the visual mode), compares frame by frame three camera motions between
consecutive frames: the visual-only estimate (the visual run's trajectory), the
base odometry turned into a camera motion through the nominal extrinsic (what
the SLAM uses: T_B_C^-1 * T_O_B0^-1 * T_O_B1 * T_B_C, odometry interpolated at the
frame times), and the truth. Per bin of d = ||M_vis - M_odo||_F it reports the
mean errors e_vis = ||M_vis - M_true||_F and e_odo = ||M_odo - M_true||_F and the
per-frame optimal blend weight a* = sum e_vis^2 / (sum e_vis^2 + sum e_odo^2)
(the weight on odometry that minimises the squared error of a blend of two
independent errors), next to the shipped adaptive weight at those d.

Where a* does not change with d, no function of d can blend better than a
constant weight, and the adaptive mode can only match the fixed one. Over one
frame a* is a per-frame optimum; the same table over a longer horizon
(--horizons, default 1 and 30 frames) shows how the two errors accumulate: the
odometry's are systematic (wheel scale, gyro bias) and add up, the visual ones
are pulled back by the map, so over a second the better estimate can be the
other one. The map error depends on that drift (see bench/results/fusion_study.md).

usage: disagreement.py WORK [WORK ...] [--out FILE.md] [--horizons 1,30]
                       [--fusion-config config/fusion.yaml]
"""

import argparse
import math
import os
import sys

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_study import write_or_print  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BINS_MM = [0.0, 0.5, 1.0, 2.0, 5.0, math.inf]


def read_rows(path, ncols, prog="disagreement"):
    """The first ncols numbers of each row of a whitespace table ('#' comments);
    a bad row ends the program with a message naming prog, the file and the line."""
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            v = s.split()
            if len(v) < ncols:
                sys.exit(f"{prog}: {path}:{n}: expected {ncols} columns, got {len(v)}")
            try:
                rows.append([float(x) for x in v[:ncols]])
            except ValueError:
                sys.exit(f"{prog}: {path}:{n}: not a number in '{s}'")
    if not rows:
        sys.exit(f"{prog}: {path}: no rows")
    return np.array(rows)


def quat_matrix(qx, qy, qz, qw):
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def tum_poses(path, prog="disagreement"):
    """{timestamp in microseconds: 4x4} of a TUM trajectory (t tx ty tz qx qy qz qw)."""
    poses = {}
    for r in read_rows(path, 8, prog):
        if not np.dot(r[4:8], r[4:8]) > 0.0:
            sys.exit(f"{prog}: {path}: zero quaternion at t = {r[0]:.6f}")
        T = np.eye(4)
        T[:3, :3] = quat_matrix(*r[4:8])
        T[:3, 3] = r[1:4]
        poses[int(round(r[0] * 1e6))] = T
    return poses


def planar(x, y, yaw):
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = [x, y]
    return T


class Odometry:
    """odometry.txt (t x y yaw), linearly interpolated (yaw unwrapped)."""

    def __init__(self, path):
        a = read_rows(path, 4)
        a = a[np.argsort(a[:, 0], kind="stable")]
        a[:, 3] = np.unwrap(a[:, 3])
        self.a = a

    def at(self, t):
        a = self.a
        if t < a[0, 0] or t > a[-1, 0]:
            return None
        i = min(max(int(np.searchsorted(a[:, 0], t)), 1), len(a) - 1)
        t0, t1 = a[i - 1, 0], a[i, 0]
        f = (t - t0) / (t1 - t0) if t1 > t0 else 0.0
        x, y, yaw = a[i - 1, 1:4] + f * (a[i, 1:4] - a[i - 1, 1:4])
        return planar(x, y, yaw)


def extrinsic(path):
    with open(path) as f:
        ex = yaml.safe_load(f)
    try:
        return np.array(ex["nominal_T_B_C"]["matrix_row_major"], dtype=float).reshape(4, 4)
    except (KeyError, TypeError, ValueError) as e:
        sys.exit(f"disagreement: {path}: no 4x4 nominal_T_B_C.matrix_row_major ({e})")


def load_run(dataset, visual_run):
    """(truth, visual estimate, odometry, T_B_C) of one visual run, read once."""
    return (tum_poses(os.path.join(dataset, "groundtruth.txt")),
            tum_poses(os.path.join(visual_run, "trajectory.txt")),
            Odometry(os.path.join(dataset, "odometry.txt")),
            extrinsic(os.path.join(dataset, "extrinsics.yaml")))


def motions(run, horizon, what):
    """Arrays (d, e_vis, e_odo) over frames `horizon` apart in a load_run() run."""
    gt, est, odo, T_B_C = run
    T_C_B = np.linalg.inv(T_B_C)
    stamps = sorted(est)
    d, ev, eo = [], [], []
    for k0, k1 in zip(stamps[:-horizon], stamps[horizon:]):
        if k0 not in gt or k1 not in gt:
            continue
        B0, B1 = odo.at(k0 * 1e-6), odo.at(k1 * 1e-6)
        if B0 is None or B1 is None:
            continue
        M_vis = np.linalg.inv(est[k0]) @ est[k1]
        M_true = np.linalg.inv(gt[k0]) @ gt[k1]
        M_odo = T_C_B @ np.linalg.inv(B0) @ B1 @ T_B_C
        d.append(np.linalg.norm(M_vis - M_odo))
        ev.append(np.linalg.norm(M_vis - M_true))
        eo.append(np.linalg.norm(M_odo - M_true))
    if not d:
        sys.exit(f"disagreement: {what}: no frame pair {horizon} apart matches the ground truth")
    return np.array(d), np.array(ev), np.array(eo)


def shipped_weight(cfg, d):
    """The adaptive weight for d without the degenerate-system override."""
    x = cfg["balance_scale"] * d
    a = x if cfg.get("weight_function", "linear") == "linear" else 1.0 - math.exp(-x)
    return min(max(a, cfg["weight_min"]), cfg["weight_max"])


def table(d, ev, eo, cfg, scale=1.0, shipped=True):
    lines = ["| d mm | frames | share | e_vis mm | e_odo mm | a* | shipped a |",
             "|---|---|---|---|---|---|---|"]
    bins = [b * scale for b in BINS_MM]
    for lo, hi in zip(bins[:-1], bins[1:]):
        m = (d >= lo * 1e-3) & (d < hi * 1e-3)
        n = int(m.sum())
        if n == 0:
            continue
        sv, so = float((ev[m] ** 2).sum()), float((eo[m] ** 2).sum())
        a_star = sv / (sv + so) if sv + so > 0 else float("nan")
        dmed = float(np.median(d[m]))
        rng = f"{lo:.3g}-{hi:.3g}" if hi != math.inf else f">= {lo:.3g}"
        lines.append(f"| {rng} | {n} | {100.0 * n / len(d):.1f} % | {1e3 * ev[m].mean():.3f} | "
                     f"{1e3 * eo[m].mean():.3f} | {a_star:.2f} | "
                     + (f"{shipped_weight(cfg, dmed):.2f} |" if shipped else "- |"))
    sv, so = float((ev ** 2).sum()), float((eo ** 2).sum())
    lines.append(f"| all | {len(d)} | 100 % | {1e3 * ev.mean():.3f} | {1e3 * eo.mean():.3f} | "
                 f"{sv / (sv + so):.2f} | |")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("work", nargs="+", help="a fusion study's --work folder (datasets kept)")
    ap.add_argument("--out", help="markdown file (default: stdout)")
    ap.add_argument("--fusion-config", default=os.path.join(REPO, "config", "fusion.yaml"))
    ap.add_argument("--horizons", default="1,30",
                    help="compare the motions over these numbers of frames (1: frame to frame; "
                         "30: one second at 30 Hz); the d bins scale with their square root")
    args = ap.parse_args()
    try:
        horizons = [int(h) for h in args.horizons.split(",")]
    except ValueError:
        sys.exit(f"disagreement: --horizons '{args.horizons}' is not a list of integers")
    if not horizons or min(horizons) < 1:
        sys.exit("disagreement: --horizons must be integers >= 1")
    with open(args.fusion_config) as f:
        cfg = yaml.safe_load(f)["fusion"]
    for k in ("balance_scale", "weight_min", "weight_max"):
        if not isinstance(cfg.get(k), (int, float)):
            sys.exit(f"disagreement: {args.fusion_config}: fusion.{k} missing or not a number")
    out = ["# Is the disagreement d informative?", "",
           f"Generated by `bench/study/disagreement.py {' '.join(sys.argv[1:])}`: per scenario, "
           "the first seed's visual-only run against the base odometry and the truth, over "
           "consecutive frames and over the longer horizons listed (see the script's header). "
           "`a*`: the odometry weight that minimises the squared motion error in that bin; "
           "`shipped a`: the adaptive weight "
           f"(s = {cfg['balance_scale']:g}, a_min = {cfg['weight_min']:g}, "
           f"a_max = {cfg['weight_max']:g}) at the bin's median d (over one frame, where the SLAM "
           "applies it).", ""]
    found = 0
    for work in args.work:
        runs = os.path.join(work, "runs")
        if not os.path.isdir(runs):
            sys.exit(f"disagreement: {work}: no runs/ folder (not a study's --work)")
        seen = set()
        for tag in sorted(os.listdir(runs)):
            scenario = tag.rsplit("_s", 1)[0]
            dataset = os.path.join(work, "datasets", tag)
            vis = os.path.join(runs, tag, "visual")
            if scenario in seen or not os.path.exists(os.path.join(vis, "trajectory.txt")):
                continue
            if not os.path.exists(os.path.join(dataset, "groundtruth.txt")):
                print(f"disagreement: {tag}: dataset not kept ({dataset}); skipped", file=sys.stderr)
                continue
            seen.add(scenario)
            out += [f"## {tag}", ""]
            run = load_run(dataset, vis)
            for h in horizons:
                d, ev, eo = motions(run, h, vis)
                out += [f"Motions over {h} frame{'s' if h > 1 else ''}:", ""]
                out += table(d, ev, eo, cfg, math.sqrt(h), shipped=h == 1) + [""]
            found += 1
    if not found:
        sys.exit("disagreement: no scenario with a visual run and its dataset")
    text = "\n".join(out) + "\n"
    write_or_print(text, args.out)


if __name__ == "__main__":
    main()
