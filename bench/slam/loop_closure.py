#!/usr/bin/python3
"""Loop closure and relocalisation (issue 33): bench/results/loop_closure.md (+ .json, .png).

Runs run_dataset with loop closure off and on:
  - long_office_laps (long_office's 28 m loop driven three times, odometry
    drifting), in the adaptive and the visual mode: ATE, the map's error
    against the true surfaces (evaluate_map), the map's self-misalignment (the
    surfels first seen on the third lap against those of the first: median
    point-to-plane distance to the nearest one within 10 cm), the loops
    accepted, each counted true or false against the ground truth (relative
    pose within 10 cm and 5 deg), and loop closure's time on the tracking
    thread per frame (the correction applied between two frames, the keyframe
    handed to the worker);
  - kidnapped (the base lifted, carried 0.5 m back and turned 20 deg with the
    camera covered): how long after the camera sees again the pose is
    relocalised, and how far from the truth (the estimate aligned to the truth
    on the frames before the lift);
  - TUM fr1/xyz (nothing loops), when ../shared/data has it: ATE off and on.

    bench/slam/loop_closure.py [--work DIR] [--out DIR] [--skip-laps] [--reuse]

Loop closure runs as the live system runs it (the worker on a thread).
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

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEVEL = os.path.join(REPO, "devel", "lib")
RUN_DATASET = os.path.join(DEVEL, "groundfusion_core", "run_dataset")
EVALUATE_MAP = os.path.join(DEVEL, "groundfusion_core", "evaluate_map")
SIMULATE = os.path.join(DEVEL, "groundfusion_sim", "simulate_dataset")
TUM = os.path.join(os.path.dirname(REPO), "shared", "data", "tum_fr1_xyz_first37")
PERIOD_MS = 1000.0 / 30.0


def log(msg):
    print("[loop_closure] " + msg, flush=True)


def run(cmd, out_log=None):
    log(" ".join(cmd))
    if out_log:
        with open(out_log, "w") as f:
            return subprocess.run(cmd, check=True, stdout=f, stderr=subprocess.STDOUT)
    return subprocess.run(cmd, check=True)


def git(*args):
    try:
        return subprocess.run(["git", *args], cwd=REPO, check=True, capture_output=True, text=True).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError):
        return "unknown"


def steal():
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return v[0] + v[1] + v[2], v[7]


# ---- trajectories and poses -------------------------------------------------

def quat_to_R(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_tum(path):
    t, T = [], []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        v = [float(x) for x in line.split()]
        M = np.eye(4)
        M[:3, :3] = quat_to_R(v[4:8])
        M[:3, 3] = v[1:4]
        t.append(v[0])
        T.append(M)
    return np.array(t), np.array(T)


def pose_at(ts, Ts, t):
    """Nearest-stamp pose (the simulator's ground truth is at every frame)."""
    i = int(np.argmin(np.abs(ts - t)))
    return Ts[i]


def umeyama(src, dst):
    """Rigid R, t minimising |dst - (R src + t)|."""
    ms, md = src.mean(0), dst.mean(0)
    H = (src - ms).T @ (dst - md)
    U, _, Vt = np.linalg.svd(H)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    return R, md - R @ ms


def rot_deg(R):
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2))))


# ---- the map ------------------------------------------------------------------

def read_ply(path):
    with open(path, "rb") as f:
        header, props, n = [], [], 0
        while True:
            line = f.readline().decode().strip()
            header.append(line)
            if line.startswith("element vertex"):
                n = int(line.split()[2])
            elif line.startswith("property"):
                props.append((line.split()[1], line.split()[2]))
            elif line == "end_header":
                break
        fmt = header[1]
        types = {"float": "<f4", "uchar": "u1"}
        dt = np.dtype([(name, types[t]) for t, name in props])
        if "binary_little_endian" in fmt:
            data = np.frombuffer(f.read(n * dt.itemsize), dtype=dt, count=n)
        else:
            data = np.loadtxt(f, max_rows=n)
            data = np.core.records.fromarrays(data.T, dtype=dt)
    return data


def self_misalignment(ply, t_end):
    """Median point-to-plane distance (mm) of the third lap's new surfels to
    the nearest first-lap surfel within 10 cm, and how many were compared."""
    from scipy.spatial import cKDTree
    d = read_ply(ply)
    if "first_seen_s" not in d.dtype.names:
        return None, 0
    p = np.stack([d["x"], d["y"], d["z"]], 1).astype(np.float64)
    n = np.stack([d["nx"], d["ny"], d["nz"]], 1).astype(np.float64)
    t = d["first_seen_s"]
    a, b = t < t_end / 3.0, t > 2.0 * t_end / 3.0
    if a.sum() < 100 or b.sum() < 100:
        return None, int(b.sum())
    tree = cKDTree(p[a])
    dist, idx = tree.query(p[b], distance_upper_bound=0.10)
    ok = np.isfinite(dist)
    pa, na = p[a][idx[ok]], n[a][idx[ok]]
    pp = np.abs(np.sum((p[b][ok] - pa) * na, 1))
    return float(np.median(pp) * 1000.0), int(ok.sum())


# ---- one run ----------------------------------------------------------------------

def run_dataset(data, out, mode, loop, reuse, extra=()):
    if reuse and os.path.exists(os.path.join(out, "summary.json")):
        return
    cmd = [RUN_DATASET, data, out, "--mode", mode, "--config", os.path.join(REPO, "config", "tracking.yaml"),
           "--fusion-config", os.path.join(REPO, "config", "fusion.yaml"), "--no-progress",
           "--loop-closure" if loop else "--no-loop-closure", *extra]
    os.makedirs(os.path.dirname(out), exist_ok=True)
    j0 = steal()
    t0 = time.time()
    run(cmd, out + ".log")
    j1 = steal()
    busy, st = j1[0] - j0[0], j1[1] - j0[1]
    with open(out + ".meta.json", "w") as f:
        json.dump({"wall_s": time.time() - t0, "steal_percent": 100.0 * st / max(1, busy + st)}, f)


def evaluate(data, out, truth_poses=True, laps=False):
    s = json.load(open(os.path.join(out, "summary.json")))
    meta = json.load(open(out + ".meta.json")) if os.path.exists(out + ".meta.json") else {}
    r = {"ate_cm": 100.0 * s.get("ate_rmse_m", float("nan")), "frames": s.get("frames"),
         "loops": s.get("loops_accepted"), "corrections": s.get("loop_corrections"),
         "relocalisations": s.get("relocalisations"), "max_correction_ms": s.get("max_correction_ms"),
         "steal_percent": meta.get("steal_percent")}
    ply = os.path.join(out, "map.ply")
    world = os.path.join(data, "world_points.ply")
    if truth_poses and os.path.exists(ply) and os.path.exists(world):
        mj = out + ".map.json"
        subprocess.run([EVALUATE_MAP, ply, world, "--gt", os.path.join(data, "groundtruth.txt"), "--est",
                        os.path.join(out, "trajectory.txt"), "--align", "se3", "--json", mj],
                       check=True, capture_output=True)
        m = json.load(open(mj))
        r["map_mean_mm"] = 1000.0 * m.get("mean_m", float("nan"))
        r["map_beyond_percent"] = 100.0 * m.get("beyond", 0) / max(1, m.get("map_points", 1))
        if laps:
            t_end = s.get("frames", 0) / 30.0
            r["self_misalignment_mm"], r["self_pairs"] = self_misalignment(ply, t_end)
    # Loop closure's time on the tracking thread.
    rows = list(csv.DictReader(open(os.path.join(out, "frames.csv"))))
    if rows and "loop_ms" in rows[0]:
        ok = [x for x in rows if x["status"] in ("ok", "tracking_failed")]
        loop = [float(x["loop_ms"]) for x in ok]
        total = [float(x["total_ms"]) for x in ok]
        corr = [float(x["correction_ms"]) for x in ok if x["loop_corrected"] == "1"]
        r["loop_ms_median"] = statistics.median(loop) if loop else 0.0
        r["loop_ms_max"] = max(loop) if loop else 0.0
        r["correction_ms"] = corr
        r["frames_over_period_with_loop"] = sum(1 for a, b in zip(total, loop) if a + b > PERIOD_MS and a <= PERIOD_MS)
        r["series"] = {"frame": [int(x["frame"]) for x in ok], "loop_ms": loop}
    # Loops against the ground truth.
    lc = os.path.join(out, "loops.csv")
    if os.path.exists(lc) and os.path.exists(os.path.join(data, "groundtruth.txt")):
        gt_t, gt_T = read_tum(os.path.join(data, "groundtruth.txt"))
        true_n = false_n = 0
        errs = []
        for d in csv.DictReader(open(lc)):
            if d["accepted"] != "1" or d["query_node"] == "-1":
                continue
            Tm, Tq = pose_at(gt_t, gt_T, float(d["match_time"])), pose_at(gt_t, gt_T, float(d["query_time"]))
            rel = np.linalg.inv(Tm) @ Tq
            M = np.eye(4)
            M[:3, :3] = quat_to_R([float(d[k]) for k in ("qx", "qy", "qz", "qw")])
            M[:3, 3] = [float(d[k]) for k in ("tx", "ty", "tz")]
            E = np.linalg.inv(rel) @ M
            et, er = float(np.linalg.norm(E[:3, 3])), rot_deg(E[:3, :3])
            errs.append((et, er))
            if et < 0.10 and er < 5.0:
                true_n += 1
            else:
                false_n += 1
        r["loops_true"], r["loops_false"] = true_n, false_n
        r["loop_error_cm_max"] = 100.0 * max((e[0] for e in errs), default=0.0)
    return r


def relocalisation(data, out):
    """Seconds from the camera seeing again to the relocalised frame, and its error."""
    import yaml  # python3-yaml is a dependency of the ROS tools
    scen = yaml.safe_load(open(os.path.join(data, "scenario.yaml")))
    lift = [f for f in scen.get("base_faults", []) if f.get("type") == "lift"][0]
    t_lift, t_seen = float(lift["start_s"]), float(lift["start_s"]) + float(lift["duration_s"])
    rows = list(csv.DictReader(open(os.path.join(out, "frames.csv"))))
    reloc = [float(x["timestamp"]) for x in rows if x.get("relocalised") == "1"]
    gt_t, gt_T = read_tum(os.path.join(data, "groundtruth.txt"))
    es_t, es_T = read_tum(os.path.join(out, "trajectory.txt"))
    before = es_t < t_lift - 0.1
    src = es_T[before][:, :3, 3]
    dst = np.array([pose_at(gt_t, gt_T, t)[:3, 3] for t in es_t[before]])
    R, t = umeyama(src, dst)
    res = {"lift_s": t_lift, "camera_sees_s": t_seen, "relocalised_at_s": reloc[0] if reloc else None}
    if reloc:
        i = int(np.argmin(np.abs(es_t - reloc[0])))
        p = R @ es_T[i][:3, 3] + t
        res["delay_s"] = reloc[0] - t_seen
        res["error_cm"] = 100.0 * float(np.linalg.norm(p - pose_at(gt_t, gt_T, es_t[i])[:3, 3]))
        after = es_t > reloc[0]
        ea = [np.linalg.norm(R @ es_T[k][:3, 3] + t - pose_at(gt_t, gt_T, es_t[k])[:3, 3])
              for k in np.nonzero(after)[0]]
        res["error_after_cm_median"] = 100.0 * float(np.median(ea)) if ea else None
    return res


def plot(runs, data_dirs, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("matplotlib missing: no plot")
        return False
    keys = [k for k in runs if k[0] == "laps"]
    modes = sorted({k[1] for k in keys})
    fig, axes = plt.subplots(2, len(modes), figsize=(7 * len(modes), 9), squeeze=False)
    for c, mode in enumerate(modes):
        ax = axes[0][c]
        gt_t, gt_T = read_tum(os.path.join(data_dirs["laps"], "groundtruth.txt"))
        for loop, style in ((False, "tab:red"), (True, "tab:green")):
            out = runs.get(("laps", mode, loop))
            if not out:
                continue
            es_t, es_T = read_tum(os.path.join(out, "trajectory.txt"))
            dst = np.array([pose_at(gt_t, gt_T, t)[:3, 3] for t in es_t])
            R, t = umeyama(es_T[:, :3, 3], dst)
            p = (R @ es_T[:, :3, 3].T).T + t
            ax.plot(p[:, 0], p[:, 1], color=style, lw=0.8, label="loop closure " + ("on" if loop else "off"))
            if loop and os.path.exists(os.path.join(out, "loops.csv")):
                first = True
                for d in csv.DictReader(open(os.path.join(out, "loops.csv"))):
                    if d["accepted"] != "1":
                        continue
                    a = pose_at(gt_t, gt_T, float(d["match_time"]))[:3, 3]
                    b = pose_at(gt_t, gt_T, float(d["query_time"]))[:3, 3]
                    ax.plot([a[0], b[0]], [a[1], b[1]], "b.-", ms=4, lw=0.8, label="loop (truth)" if first else None)
                    first = False
        ax.plot(gt_T[:, 0, 3], gt_T[:, 1, 3], "k--", lw=0.6, label="ground truth")
        ax.set_title(f"long_office_laps, {mode}: camera path (SE(3)-aligned)")
        ax.set_aspect("equal")
        ax.legend(fontsize=7)
        ax = axes[1][c]
        out = runs.get(("laps", mode, True))
        if out:
            rows = list(csv.DictReader(open(os.path.join(out, "frames.csv"))))
            f = [int(x["frame"]) for x in rows if x["status"] in ("ok", "tracking_failed")]
            tot = [float(x["total_ms"]) for x in rows if x["status"] in ("ok", "tracking_failed")]
            lm = [float(x["loop_ms"]) for x in rows if x["status"] in ("ok", "tracking_failed")]
            ax.plot(f, tot, ",", color="0.6", label="pipeline ms")
            ax.plot(f, lm, ".", ms=2, color="tab:blue", label="loop closure on the tracking thread, ms")
            ax.axhline(PERIOD_MS, color="r", lw=0.6, label="frame period")
            ax.set_xlabel("frame")
            ax.set_ylim(0, max(60, max(lm + [0]) * 1.1))
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", default="/tmp/gf_loop_closure")
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--skip-laps", action="store_true", help="only kidnapped and TUM (minutes, not half an hour)")
    ap.add_argument("--reuse", action="store_true", help="keep runs whose output exists")
    ap.add_argument("--modes", default="adaptive,visual", help="long_office_laps' fusion modes")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    data = {}
    scen = ["kidnapped"] + ([] if a.skip_laps else ["long_office_laps"])
    for s in scen:
        d = os.path.join(a.work, s + "_data")
        if not os.path.exists(os.path.join(d, "rgb.txt")):
            run([SIMULATE, os.path.join(REPO, "config", "scenarios", s + ".yaml"), d, "--no-progress", "--overwrite"])
        data["laps" if s == "long_office_laps" else s] = d
    runs = {}
    if not a.skip_laps:
        for mode in a.modes.split(","):
            for loop in (False, True):
                out = os.path.join(a.work, "runs", f"laps_{mode}_{'on' if loop else 'off'}")
                run_dataset(data["laps"], out, mode, loop, a.reuse)
                runs[("laps", mode, loop)] = out
    for loop in (False, True):
        out = os.path.join(a.work, "runs", f"kidnapped_adaptive_{'on' if loop else 'off'}")
        run_dataset(data["kidnapped"], out, "adaptive", loop, a.reuse)
        runs[("kidnapped", "adaptive", loop)] = out
    if os.path.exists(os.path.join(TUM, "rgb.txt")):
        data["tum"] = TUM
        for loop in (False, True):
            out = os.path.join(a.work, "runs", f"tum_visual_{'on' if loop else 'off'}")
            run_dataset(TUM, out, "visual", loop, a.reuse, ("--no-octomap", "--no-grid"))
            runs[("tum", "visual", loop)] = out
    else:
        log(f"no TUM fr1/xyz at {TUM}: its rows are skipped")

    res = {}
    for k, out in runs.items():
        res[k] = evaluate(data[k[0]], out, truth_poses=k[0] != "tum", laps=k[0] == "laps")
    reloc = relocalisation(data["kidnapped"], runs[("kidnapped", "adaptive", True)])
    png = os.path.join(a.out, "loop_closure.png")
    have_plot = (not a.skip_laps) and plot(runs, data, png)

    L = ["# Loop closure and relocalisation (issue 33)", ""]
    L.append(f"Command: `bench/slam/loop_closure.py --work {a.work} --modes {a.modes}{' --skip-laps' if a.skip_laps else ''}"
             f"{' --reuse' if a.reuse else ''}`; "
             f"code {git('rev-parse', '--short', 'HEAD')}{' (uncommitted changes)' if git('status', '--porcelain', '-uno') else ''}; "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.")
    L.append("run_dataset with `--loop-closure` (the worker on its own thread, as on the robot) or "
             "`--no-loop-closure`, config/tracking.yaml and config/fusion.yaml. A loop is counted true "
             "when its measured relative pose is within 10 cm and 5 deg of the ground truth's.")
    L.append("")
    L.append("| scenario | mode | loop closure | frames | ATE [cm] | map error [mm] | self-misalignment [mm] (pairs) "
             "| loops accepted (true / false) | corrections | longest correction [ms] | loop ms per frame, median / max | CPU stolen |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k in sorted(res, key=lambda k: (k[0] != "laps", k[0], k[1], k[2])):
        r = res[k]
        sm = r.get("self_misalignment_mm")
        L.append("| {} | {} | {} | {} | {:.2f} | {} | {} | {} | {} | {} | {} | {} |".format(
            {"laps": "long_office_laps"}.get(k[0], k[0]), k[1], "on" if k[2] else "off", r["frames"], r["ate_cm"],
            "%.2f" % r["map_mean_mm"] if "map_mean_mm" in r else "-",
            "%.2f (%d)" % (sm, r["self_pairs"]) if sm is not None else "-",
            "%d (%d / %d)" % (r["loops"], r.get("loops_true", 0), r.get("loops_false", 0)) if k[2] else "-",
            r["corrections"] if k[2] else "-",
            "%.1f" % r["max_correction_ms"] if k[2] and r["max_correction_ms"] else "-",
            "%.2f / %.1f" % (r["loop_ms_median"], r["loop_ms_max"]) if k[2] and "loop_ms_median" in r else "-",
            "%.0f %%" % r["steal_percent"] if r.get("steal_percent") is not None else "-"))
    L.append("")
    L.append("Relocalisation (kidnapped, adaptive, loop closure on): the base is lifted at "
             f"{reloc['lift_s']:.1f} s and the camera sees again at {reloc['camera_sees_s']:.1f} s; "
             + (f"relocalised at {reloc['relocalised_at_s']:.2f} s, {reloc['delay_s']:.2f} s later, "
                f"{reloc['error_cm']:.2f} cm from the truth (median {reloc['error_after_cm_median']:.2f} cm over "
                "the frames after it; the estimate aligned to the truth on the frames before the lift)."
                if reloc.get("relocalised_at_s") is not None else "**not relocalised**."))
    if have_plot:
        L += ["", "![trajectories and loop closure's time per frame](loop_closure.png)"]
    md = "\n".join(L) + "\n"
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "loop_closure.md.tmp"), "w") as f:
        f.write(md)
    os.replace(os.path.join(a.out, "loop_closure.md.tmp"), os.path.join(a.out, "loop_closure.md"))
    js = {"%s_%s_%s" % (k[0], k[1], "on" if k[2] else "off"): {kk: vv for kk, vv in v.items() if kk != "series"}
          for k, v in res.items()}
    js["relocalisation"] = reloc
    with open(os.path.join(a.out, "loop_closure.json.tmp"), "w") as f:
        json.dump(js, f, indent=1)
    os.replace(os.path.join(a.out, "loop_closure.json.tmp"), os.path.join(a.out, "loop_closure.json"))
    print(md)


if __name__ == "__main__":
    sys.exit(main())
