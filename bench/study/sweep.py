#!/usr/bin/python3
"""Variants of the fusion config on tuning seeds, scored as the fusion study scores a run.

    bench/study/sweep.py VARIANTS.yaml --scenarios office_loop[,...] [--seed-offset 10]
                         [--work DIR] [--devel DEVEL] [--max-frames N] [--jobs 2]

VARIANTS.yaml maps a name to the keys of the `fusion:` block of config/fusion.yaml
that the variant changes, plus `mode` and, optionally, `extrinsic` and `tracking`
(blocks of config/tracking.yaml and the keys they change):

    fixed:          {mode: fixed}
    fixed_true:     {mode: fixed, extrinsic: true}          # the dataset's true_T_B_C
    fixed_mine:     {mode: fixed, extrinsic: "FILE:BLOCK"}  # any calibration YAML block
    adaptive_w06:   {mode: adaptive, weight_min: 0.6}
    visual_rgb02:   {mode: visual, tracking: {tracker: {w_rgb: 0.2}}}

Seeds: each scenario's own seed plus --seed-offset (default 10: outside the fusion
study's seeds, which are the scenario's own and +1), so that what is chosen here is
judged on other seeds there. Each dataset is rendered once into WORK/ds/; each run
goes to WORK/runs/<dataset>/<variant>/ with the fusion.yaml and tracking.yaml it used, and is scored by
run_study.evaluate_run (ATE, failures, lost, map mean / p90 against the world's
surfaces). Results accumulate in WORK/results.json (a finished run is not redone);
a line per run is printed, and a table at the end.
"""
import argparse
import concurrent.futures as cf
import copy
import fcntl
import json
import os
import sys

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import run_study as rs  # noqa: E402

REPO = rs.REPO


def load_variants(path):
    try:
        with open(path) as f:
            variants = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        sys.exit(f"sweep: cannot read {path}: {e}")
    if not isinstance(variants, dict) or not variants:
        sys.exit(f"sweep: {path}: expected a mapping of variant names to fusion keys")
    fusion_keys = set(load_base()["fusion"])
    tracking = load_tracking()
    for name, v in variants.items():
        if not isinstance(v, dict) or "mode" not in v:
            sys.exit(f"sweep: {path}: variant '{name}' needs a mapping with a 'mode'")
        unknown = sorted(set(v) - fusion_keys - {"mode", "extrinsic", "tracking"})
        if unknown:
            sys.exit(f"sweep: {path}: variant '{name}': unknown keys {', '.join(unknown)} "
                     f"(not in the fusion: block of config/fusion.yaml)")
        t = v.get("tracking", {})
        if not isinstance(t, dict) or not all(isinstance(b, dict) for b in t.values()):
            sys.exit(f"sweep: {path}: variant '{name}': tracking must map blocks of "
                     f"config/tracking.yaml to the keys they change")
        for block, keys in t.items():
            if block not in tracking:
                sys.exit(f"sweep: {path}: variant '{name}': no block '{block}' in "
                         f"config/tracking.yaml (one of {', '.join(tracking)})")
            bad = sorted(set(keys) - set(tracking[block]))
            if bad:
                sys.exit(f"sweep: {path}: variant '{name}': unknown keys {', '.join(bad)} "
                         f"in the {block}: block of config/tracking.yaml")
    return variants


def load_base():
    with open(os.path.join(REPO, "config", "fusion.yaml")) as f:
        return yaml.safe_load(f)


def load_tracking():
    with open(os.path.join(REPO, "config", "tracking.yaml")) as f:
        return yaml.safe_load(f)


def write_yaml(path, data):
    with open(path + ".tmp", "w") as f:
        yaml.safe_dump(data, f)
    os.replace(path + ".tmp", path)


def read_results(res_path):
    """WORK/results.json's runs ({} before the first); a corrupt file is refused by name."""
    if not os.path.exists(res_path):
        return {}
    try:
        with open(res_path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"sweep: cannot read {res_path} ({e}): move it away to redo its runs")


def save_result(res_path, key, result):
    """Adds one run to WORK/results.json and returns the file's runs.

    Under a lock, the file is read again and merged, so that sweeps sharing a work
    folder (e.g. one per seed, side by side) do not drop each other's runs; it is
    replaced atomically (written to a temporary file of this process first)."""
    with open(res_path + ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        results = read_results(res_path)
        results[key] = result
        tmp = f"{res_path}.{os.getpid()}.tmp"
        with open(tmp, "w") as f:
            json.dump(results, f, indent=1)
        os.replace(tmp, res_path)
    return results


def scenario_seed(scenario, offset):
    path = os.path.join(REPO, "config", "scenarios", scenario + ".yaml")
    if not os.path.exists(path):
        sys.exit(f"sweep: no scenario {path}")
    with open(path) as f:
        return int(yaml.safe_load(f).get("seed", 1)) + offset


def render(args, scenario):
    seed = scenario_seed(scenario, args.seed_offset)
    ds = os.path.join(args.work, "ds", f"{scenario}_s{seed}")
    if not os.path.exists(os.path.join(ds, "rgb.txt")):
        os.makedirs(os.path.dirname(ds), exist_ok=True)
        rs.run([rs.tool(args.devel, "groundfusion_sim", "simulate_dataset"),
                os.path.join(REPO, "config", "scenarios", scenario + ".yaml"), ds,
                "--seed", str(seed), "--no-progress", "--overwrite"], ds + ".log")
    return ds


def extrinsic_args(ds, v):
    e = v.get("extrinsic")
    if e is None or e is False:
        return []
    if e is True:
        return ["--extrinsic", os.path.join(ds, "extrinsics.yaml") + ":true_T_B_C"]
    return ["--extrinsic", str(e)]


def run_variant(args, base, ds, name, v):
    rd = os.path.join(args.work, "runs", os.path.basename(ds), name)
    os.makedirs(rd, exist_ok=True)
    cfg = copy.deepcopy(base)
    cfg["fusion"].update({k: val for k, val in v.items() if k not in ("extrinsic", "tracking")})
    fy = os.path.join(rd, "fusion.yaml")
    write_yaml(fy, cfg)
    tracking = load_tracking()
    for block, keys in v.get("tracking", {}).items():
        tracking[block].update(keys)
    ty = os.path.join(rd, "tracking.yaml")
    write_yaml(ty, tracking)
    cmd = [rs.tool(args.devel, "groundfusion_core", "run_dataset"), ds, rd, "--mode", v["mode"],
           "--config", ty, "--fusion-config", fy,
           "--no-octomap", "--no-grid", "--no-progress"] + extrinsic_args(ds, v)
    if args.max_frames:
        cmd += ["--max-frames", str(args.max_frames)]
    rs.run(cmd, os.path.join(rd, "run.log"))
    return rs.evaluate_run(args.devel, ds, rd, rs.tables_of(os.path.join(ds, "world.yaml")))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("variants")
    ap.add_argument("--scenarios", required=True, help="comma-separated scenario names")
    ap.add_argument("--seed-offset", type=int, default=10)
    ap.add_argument("--work", default=os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                   "groundfusion_sweep"))
    ap.add_argument("--devel", default=os.path.join(REPO, "devel"))
    ap.add_argument("--max-frames", type=int, default=0, help="limit each run (0: all)")
    ap.add_argument("--jobs", type=int, default=2, help="runs side by side (one thread each)")
    args = ap.parse_args()
    variants = load_variants(args.variants)
    base = load_base()
    scenarios = [s for s in args.scenarios.split(",") if s]
    os.makedirs(args.work, exist_ok=True)
    os.environ["OMP_NUM_THREADS"] = "1"
    res_path = os.path.join(args.work, "results.json")
    results = read_results(res_path)

    def job(ds, name, v):
        key = f"{os.path.basename(ds)}/{name}"
        if key in results:
            return key, results[key]
        return key, run_variant(args, base, ds, name, v)

    with cf.ThreadPoolExecutor(max(1, args.jobs)) as ex:
        datasets = list(ex.map(lambda s: render(args, s), scenarios))
        futures = [ex.submit(job, ds, n, v) for ds in datasets for n, v in variants.items()]
        for fut in cf.as_completed(futures):
            key, r = fut.result()
            print(f"{key}: map mean {1e3 * r['map_mean_m']:.3f} mm, ATE {100 * r['ate_m']:.3f} cm, "
                  f"failures {r['failures']}, lost {r['lost']}", flush=True)
            results = save_result(res_path, key, r)
    print("\n| dataset | variant | map mean mm | map p90 mm | ATE cm | failures | lost |")
    print("|---|---|---|---|---|---|---|")
    for ds in datasets:
        for name in variants:
            r = results[f"{os.path.basename(ds)}/{name}"]
            print(f"| {os.path.basename(ds)} | {name} | {1e3 * r['map_mean_m']:.2f} | "
                  f"{1e3 * r['map_p90_m']:.2f} | {100 * r['ate_m']:.3f} | {r['failures']} | "
                  f"{r['lost']} |")


if __name__ == "__main__":
    main()
