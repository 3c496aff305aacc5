#!/usr/bin/python3
"""The source monitor's fault states against the faults the simulator injected.

For each run (a run_dataset output folder with frames.csv) of a simulated
dataset (with scenario.yaml), prints the true base-fault windows of the
scenario, the fault states the run named (each state's windows: start, end,
frames), and for each true window the delay from its start to the first frame
that named a state of the base (and whether it is the matching one). A state
named outside every true window is a false alarm; one named inside a window of
another kind (stuck named wheel_slip) is misnamed.

    bench/study/fault_windows.py DATASET RUN_DIR [RUN_DIR ...]
"""
import csv
import os
import sys

import yaml

MATCH = {"stuck": {"stuck"}, "slip": {"wheel_slip"}, "lift": {"lifted"}}
BASE_STATES = ("wheel_slip", "stuck", "lifted")


def windows(rows, state):
    """[(start_s, end_s, frames)] of consecutive frames naming `state`."""
    out, start, last, n = [], None, None, 0
    for r in rows:
        t = float(r["timestamp"])
        on = state in r.get("faults", "-").split("+")
        if on and start is None:
            start, n = t, 0
        if on:
            last, n = t, n + 1
        if not on and start is not None:
            out.append((start, last, n))
            start = None
    if start is not None:
        out.append((start, last, n))
    return out


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    dataset, runs = sys.argv[1], sys.argv[2:]
    with open(os.path.join(dataset, "scenario.yaml")) as f:
        scenario = yaml.safe_load(f)
    truth = [f for f in scenario.get("base_faults") or [] if f["type"] in MATCH]
    print(f"{scenario['name']}: injected " + (", ".join(
        f"{f['type']} {f['start_s']:g}-{f['start_s'] + f['duration_s']:g} s" for f in truth) or "nothing"))
    for run in runs:
        with open(os.path.join(run, "frames.csv")) as f:
            rows = list(csv.DictReader(f))
        if rows and "faults" not in rows[0]:
            sys.exit(f"fault_windows: {run}/frames.csv has no faults column")
        print(f"  {run}:")
        named = {s: windows(rows, s) for s in BASE_STATES}
        def inside(a, f):
            return f["start_s"] - 0.1 <= a <= f["start_s"] + f["duration_s"] + 0.1

        for s in BASE_STATES:
            for a, b, n in named[s]:
                hit = [f for f in truth if inside(a, f)]
                note = ("" if any(s in MATCH[f["type"]] for f in hit) else
                        f"  MISNAMED (the injected fault is {hit[0]['type']})" if hit else "  FALSE ALARM")
                print(f"    {s:10s} {a:7.3f}-{b:7.3f} s, {n:4d} frames{note}")
        for f in truth:
            starts = sorted((a, s) for s in BASE_STATES for a, _, _ in named[s] if inside(a, f))
            if not starts:
                print(f"    injected {f['type']} at {f['start_s']:g} s: NOT NAMED")
                continue
            a, s = starts[0]
            ok = "" if s in MATCH[f["type"]] else " (misnamed)"
            print(f"    injected {f['type']} at {f['start_s']:g} s: named {s} after {1e3 * (a - f['start_s']):.0f} ms{ok}")
        if not any(named.values()):
            print("    no wheel_slip, stuck or lifted state")


if __name__ == "__main__":
    main()
