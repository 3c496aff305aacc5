#!/usr/bin/python3
"""Per-frame cost against the size of the map (issue 32).

Runs run_dataset on a large simulated space (long_office by default: a 12 x 2 m
loop through a 20 x 10 m open-plan office) and, for comparison, on office_loop,
with one or more builds in the same sitting, and writes
bench/results/map_scaling.md (+ .json, .png): the median time per frame of the
whole pipeline and of each stage over the first and the last 10 % of the
frames, their ratio, the active surfels and blocks, the floor area mapped (the
occupancy grid's known cells), ATE, and a plot of the per-frame time against
the frame index and against the number of active surfels.

    bench/tracking/scaling.py [--build NAME=DEVEL[:CONFIG]]... [--scenarios a,b]
                              [--work DIR] [--out DIR] [--max-frames N]

A build without CONFIG uses the config/tracking.yaml beside its devel space.
Datasets are simulated once into --work (simulate_dataset of the first build).
"""
import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STAGES = ["preprocess_ms", "tracking_ms", "fusion_ms", "prediction_ms", "total_ms"]


def run(cmd, **kw):
    print("[scaling] " + " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=True, **kw)


def git(*args, cwd=REPO):
    try:
        return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                              text=True).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError):
        return "unknown"


def cpu_jiffies():
    """(user + nice + system, steal) of all CPUs from /proc/stat, or None."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return v[0] + v[1] + v[2], v[7]
    except (OSError, ValueError, IndexError):
        return None


def mapped_area_m2(out_dir):
    """Known cells (free or occupied) of the occupancy grid, in m^2."""
    pgm, yml = os.path.join(out_dir, "map.pgm"), os.path.join(out_dir, "map.yaml")
    if not (os.path.exists(pgm) and os.path.exists(yml)):
        return None
    res = None
    with open(yml) as f:
        for line in f:
            if line.startswith("resolution:"):
                res = float(line.split(":", 1)[1])
    with open(pgm, "rb") as f:
        data = f.read()
    # P5, comment lines, width height, maxval, then the pixels.
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    pixels = data[pos + 1:]
    unknown = 205
    known = sum(1 for b in pixels if b != unknown)
    return known * res * res


def summarise(frames_csv):
    rows = [r for r in csv.DictReader(open(frames_csv)) if r["status"] == "ok"]
    rows = rows[1:]  # the first frame only creates the map
    k = max(1, len(rows) // 10)
    med = lambda rs, c: statistics.median(float(r[c]) for r in rs)
    out = {"frames": len(rows)}
    for part, rs in (("all", rows), ("first", rows[:k]), ("last", rows[-k:])):
        out[part] = {c: med(rs, c) for c in STAGES}
        out[part]["surfels_active"] = statistics.median(int(r["surfels_active"]) for r in rs)
        if "active_blocks" in rs[0]:
            out[part]["active_blocks"] = statistics.median(int(r["active_blocks"]) for r in rs)
    out["ratio_last_first"] = out["last"]["total_ms"] / out["first"]["total_ms"]
    out["series"] = {
        "frame": [int(r["frame"]) for r in rows],
        "total_ms": [float(r["total_ms"]) for r in rows],
        "surfels_active": [int(r["surfels_active"]) for r in rows],
        "surfels_total": [int(r["surfels_active"]) + int(r["surfels_inactive"]) for r in rows],
    }
    return out


def plot(results, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("[scaling] matplotlib missing: no plot", file=sys.stderr)
        return False
    scen = sorted({s for (_, s) in results})
    fig, axes = plt.subplots(len(scen), 2, figsize=(12, 3.6 * len(scen)), squeeze=False)
    for row, s in enumerate(scen):
        for (b, s2), r in sorted(results.items()):
            if s2 != s:
                continue
            ser = r["series"]
            t = ser["total_ms"]
            w = 51
            smooth = [statistics.median(t[max(0, i - w // 2):i + w // 2 + 1]) for i in range(len(t))]
            axes[row][0].plot(ser["frame"], smooth, label=b)
            axes[row][1].plot(ser["surfels_total"], smooth, label=b)
        axes[row][0].set_title(f"{s}: time per frame (running median of 51)")
        axes[row][0].set_xlabel("frame")
        axes[row][0].set_ylabel("ms")
        axes[row][1].set_title(f"{s}: against the map's size")
        axes[row][1].set_xlabel("surfels in the map (active + inactive)")
        axes[row][1].set_ylabel("ms")
        for a in axes[row]:
            a.grid(True, alpha=0.3)
            a.legend()
            a.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", action="append", default=[],
                    help="NAME=DEVEL[:CONFIG] (default: this checkout's devel)")
    ap.add_argument("--scenarios", default="long_office,office_loop")
    ap.add_argument("--work", default=os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                   "groundfusion_scaling"))
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results"))
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--mode", default="adaptive",
                    help="run_dataset --mode (default adaptive, the nodelet's: odometry fused "
                         "with vision; config/fusion.yaml beside each build's tracking.yaml)")
    a = ap.parse_args()
    builds = []
    for spec in a.build or [f"this={os.path.join(REPO, 'devel')}"]:
        name, rest = spec.split("=", 1)
        devel, _, config = rest.partition(":")
        if not config:
            config = os.path.join(os.path.dirname(os.path.abspath(devel)), "config", "tracking.yaml")
        builds.append((name, os.path.abspath(devel), config))
    os.makedirs(a.work, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "2"))
    if "OMP_WAIT_POLICY" not in env:
        # As bench/tracking/run.sh: idle threads spin ~0.1 ms, then sleep.
        env.setdefault("GOMP_SPINCOUNT", "100000")
    results, meta = {}, {}
    for scen in a.scenarios.split(","):
        data = os.path.join(a.work, scen + "_data")
        if not os.path.exists(os.path.join(data, "associations.txt")) and \
                not os.path.exists(os.path.join(data, "rgb.txt")):
            sim = os.path.join(builds[0][1], "lib", "groundfusion_sim", "simulate_dataset")
            run([sim, os.path.join(REPO, "config", "scenarios", scen + ".yaml"), data,
                 "--overwrite", "--no-progress"], env=env)
        for name, devel, config in builds:
            out = os.path.join(a.work, f"{scen}_{name}")
            cmd = [os.path.join(devel, "lib", "groundfusion_core", "run_dataset"), data, out,
                   "--config", config, "--no-progress", "--no-ply", "--mode", a.mode]
            if a.mode != "visual":
                cmd += ["--fusion-config", os.path.join(os.path.dirname(config), "fusion.yaml")]
            if a.max_frames:
                cmd += ["--max-frames", str(a.max_frames)]
            j0 = cpu_jiffies()
            run(cmd, env=env, stdout=subprocess.DEVNULL)
            j1 = cpu_jiffies()
            r = summarise(os.path.join(out, "frames.csv"))
            # The share of the CPU time the hypervisor gave to others while
            # this run wanted it (a shared VM: times are only comparable at
            # a similar steal).
            if j0 and j1:
                busy, steal = j1[0] - j0[0], j1[1] - j0[1]
                r["steal_percent"] = 100.0 * steal / max(1, busy + steal)
            summ = json.load(open(os.path.join(out, "summary.json")))
            r["ate_cm"] = 100.0 * summ["ate_rmse_m"] if "ate_rmse_m" in summ else None
            r["area_m2"] = mapped_area_m2(out)
            r["memory_mb"] = summ.get("memory_mb")
            results[(name, scen)] = r
            print(f"[scaling] {scen} {name}: median {r['all']['total_ms']:.1f} ms, first 10 % "
                  f"{r['first']['total_ms']:.1f}, last 10 % {r['last']['total_ms']:.1f} "
                  f"(ratio {r['ratio_last_first']:.2f}), ATE {r['ate_cm']}", flush=True)
    meta = {
        "command": " ".join([os.path.relpath(sys.argv[0], REPO)] + sys.argv[1:]),
        "code": git("rev-parse", "--short", "HEAD") + (" (dirty)" if git("status", "--porcelain") else ""),
        "builds": {n: {"devel": d, "config": c, "code": git("rev-parse", "--short", "HEAD",
                                                           cwd=os.path.dirname(d))}
                   for n, d, c in builds},
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
                   f"OMP_NUM_THREADS={env['OMP_NUM_THREADS']}, GOMP_SPINCOUNT={env.get('GOMP_SPINCOUNT', 'default')}",
        "load_average_end": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    try:
        cpu = [l for l in open("/proc/cpuinfo") if l.startswith("model name")][0].split(":", 1)[1].strip()
        meta["machine"] = cpu + ", " + meta["machine"]
    except (OSError, IndexError):
        pass
    os.makedirs(a.out, exist_ok=True)
    has_plot = plot(results, os.path.join(a.out, "map_scaling.png"))
    with open(os.path.join(a.out, "map_scaling.json") + ".tmp", "w") as f:
        json.dump({"meta": meta, "results": {f"{s}/{b}": {k: v for k, v in r.items() if k != "series"}
                                             for (b, s), r in results.items()}}, f, indent=1)
    os.replace(os.path.join(a.out, "map_scaling.json") + ".tmp", os.path.join(a.out, "map_scaling.json"))
    lines = [
        "# Per-frame cost against the size of the map (issue 32)",
        "",
        f"Command: `{meta['command']}`; code {meta['code']}; {meta['machine']}; "
        f"load average at the end {meta['load_average_end']}; {meta['date']}.",
        "Builds (same sitting, one after the other): " +
        "; ".join(f"`{n}` = {v['devel']} (code {v['code']})" for n, v in meta["builds"].items()) + ".",
        "",
        f"run_dataset --mode {a.mode}. Times are medians of run_dataset's per-frame times (`frames.csv`, the whole pipeline: "
        "preprocess, tracking, fusion and maintenance, prediction), over all frames and over the "
        "first and the last 10 % of them; ratio = last / first. Active surfels and blocks: medians "
        "over the same frames. Area: the known cells of the saved occupancy grid. CPU stolen: the "
        "share of the CPU time the hypervisor gave to other machines during the run (/proc/stat steal).",
        "",
        "| scenario | build | frames | area [m²] | ATE [cm] | median [ms] | first 10 % [ms] | last 10 % [ms] | ratio | "
        "stages, first 10 % (pre / track / fuse / predict) | stages, last 10 % | active surfels first / last | active blocks last | CPU stolen |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (b, s), r in sorted(results.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        st = lambda p: " / ".join(f"{r[p][c]:.1f}" for c in STAGES[:4])
        area = f"{r['area_m2']:.0f}" if r["area_m2"] else "-"
        ate = f"{r['ate_cm']:.2f}" if r["ate_cm"] is not None else "-"
        blocks = f"{r['last']['active_blocks']:.0f}" if "active_blocks" in r["last"] else "-"
        lines.append(
            f"| {s} | {b} | {r['frames']} | {area} | {ate} | {r['all']['total_ms']:.1f} | "
            f"{r['first']['total_ms']:.1f} | {r['last']['total_ms']:.1f} | {r['ratio_last_first']:.2f} | "
            f"{st('first')} | {st('last')} | {r['first']['surfels_active']:.0f} / "
            f"{r['last']['surfels_active']:.0f} | {blocks} | "
            f"{r.get('steal_percent', float('nan')):.0f} % |")
    if has_plot:
        lines += ["", "![per-frame time against frame index and map size](map_scaling.png)"]
    with open(os.path.join(a.out, "map_scaling.md") + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(os.path.join(a.out, "map_scaling.md") + ".tmp", os.path.join(a.out, "map_scaling.md"))
    print("[scaling] wrote " + os.path.join(a.out, "map_scaling.md"))


if __name__ == "__main__":
    main()
