#!/usr/bin/python3
"""Two fusion studies side by side: per scenario and mode, the map mean and ATE
of study A and study B (their fusion_study.json, written by run_study.py), over
the (scenario, seed, mode) runs both have.

    bench/study/compare_studies.py A.json B.json [--names A,B] [--modes fixed,adaptive]
                                   [--out FILE.md]

Used for the planar constraint: the study before it (A) against the study with
it (B). Means are over the seeds both studies ran; B - A per seed is listed.
"""
import argparse
import json
import sys

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from run_study import ALL_SCENARIOS, MODES, write_or_print  # noqa: E402


def load(path):
    try:
        with open(path) as f:
            rows = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"compare_studies: cannot read {path}: {e}")
    try:
        return {(r["scenario"], r["seed"], r["mode"]): r for r in rows}
    except (KeyError, TypeError) as e:
        sys.exit(f"compare_studies: {path} is not a fusion_study.json ({e})")


def mean(v):
    return sum(v) / len(v) if v else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--names", default="A,B", help="labels of the two studies")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--out", help="write the table here (else print it)")
    args = ap.parse_args()
    names = args.names.split(",")
    if len(names) != 2 or not all(names):
        sys.exit("compare_studies: --names takes two labels, e.g. off,on")
    modes = [m for m in args.modes.split(",") if m]
    for m in modes:
        if m not in MODES:
            sys.exit(f"compare_studies: unknown mode '{m}' (one of {', '.join(MODES)})")
    A, B = load(args.a), load(args.b)
    common = sorted(set(A) & set(B))
    if not common:
        sys.exit("compare_studies: the two studies have no (scenario, seed, mode) run in common")
    na, nb = names
    md = [f"| scenario | mode | seeds | map mean mm {na} | {nb} | {nb} - {na} per seed | "
          f"ATE cm {na} | {nb} |", "|---|---|---|---|---|---|---|---|"]
    for sc in ALL_SCENARIOS:
        for m in modes:
            keys = [k for k in common if k[0] == sc and k[2] == m]
            if not keys:
                continue
            ma = [A[k]["map_mean_m"] * 1e3 for k in keys]
            mb = [B[k]["map_mean_m"] * 1e3 for k in keys]
            diff = ", ".join(f"{b - a:+.2f}" for a, b in zip(ma, mb))
            md.append(f"| {sc} | {m} | {len(keys)} | {mean(ma):.2f} | {mean(mb):.2f} | {diff} | "
                      f"{100 * mean([A[k]['ate_m'] for k in keys]):.2f} | "
                      f"{100 * mean([B[k]['ate_m'] for k in keys]):.2f} |")
    text = "\n".join(md) + "\n"
    write_or_print(text, args.out)


if __name__ == "__main__":
    main()
