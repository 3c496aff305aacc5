#!/usr/bin/python3
"""How much of a run's error is heading, and does it come from the turns?

For a simulated dataset (its groundtruth.txt: T_W_C of the camera in a world
whose z axis is up) and the runs of run_dataset on it (their trajectory.txt:
T_W_C with the world at the first camera), places each run's first pose on
its true pose and reports, per run:
  turned      the total true heading change of the camera, rad (sum of |step|);
  final       the world yaw error at the last frame, mrad (the rotation error
              R_est R_true^-1 about the vertical; positive: counter-clockwise);
  rms         its RMS over the frames, mrad;
  per turn    the mean change of the yaw error over the frames whose true
              heading turns by more than --turn-mrad, in urad per frame, and
              as a fraction of the turn (+0.1 %: every turn over-estimated by
              a thousandth);
  per straight  the same over the other frames, urad per frame.
A yaw error that grows on the turns and not on the straights is a scale error
of the rotation (a sensor, or a tracker, that over- or under-estimates turns);
one that grows on both is a bias.

usage: yaw_error.py DATASET RUN [RUN ...] [--turn-mrad 2] [--out FILE.md]
"""

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from disagreement import tum_poses  # noqa: E402
from run_study import write_or_print  # noqa: E402


def read_poses(path):
    """{timestamp in microseconds: 4x4 pose} of a TUM trajectory file."""
    if not os.path.isfile(path):
        sys.exit(f"yaw_error: {path}: no such file")
    return tum_poses(path, "yaw_error")


def rotation_about(R, axis):
    """The angle of rotation R about the unit axis (swing-twist: the twist)."""
    w = math.sqrt(max(0.0, 1.0 + np.trace(R))) / 2.0
    if w < 1e-9:  # a half turn: the twist is undefined, take the rotation vector's part
        return math.pi * float(np.sign(axis @ np.array([R[2, 1], R[0, 2], R[1, 0]]) or 1.0))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (4.0 * w)
    return 2.0 * math.atan2(float(axis @ v), w)


def heading(R, up):
    """The heading of the camera's optical axis (its z) about up."""
    z = R[:, 2] - (R[:, 2] @ up) * up
    e1 = np.array([1.0, 0.0, 0.0]) - up[0] * up
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([0.0, 1.0, 0.0]) - up[1] * up
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return math.atan2(float(z @ e2), float(z @ e1))


def analyse(truth, run_dir, up, turn_rad):
    est = read_poses(os.path.join(run_dir, "trajectory.txt"))
    stamps = sorted(t for t in est if t in truth)
    if len(stamps) < 2:
        sys.exit(f"yaw_error: {run_dir}: fewer than 2 of its poses have a ground-truth pose "
                 "at the same timestamp (is it a run on this dataset?)")
    t0 = stamps[0]
    place = truth[t0] @ np.linalg.inv(est[t0])
    yaw, head = [], []
    for t in stamps:
        E = place @ est[t]
        G = truth[t]
        yaw.append(rotation_about(E[:3, :3] @ G[:3, :3].T, up))
        head.append(heading(G[:3, :3], up))
    yaw = np.unwrap(np.array(yaw))
    step = np.diff(np.unwrap(np.array(head)))
    dyaw = np.diff(yaw)
    turning = np.abs(step) > turn_rad
    r = {"frames": len(stamps), "turned_rad": float(np.abs(step).sum()),
         "final_mrad": 1e3 * float(yaw[-1]), "rms_mrad": 1e3 * float(np.sqrt(np.mean(yaw ** 2))),
         "turn_frames": int(turning.sum())}
    if turning.any():
        # Signed by the turn's direction: positive when the turn is over-estimated.
        sgn = np.sign(step[turning])
        r["per_turn_urad"] = 1e6 * float(np.mean(dyaw[turning] * sgn))
        r["per_turn_pct"] = 100.0 * float(np.sum(dyaw[turning] * sgn) / np.sum(np.abs(step[turning])))
    if (~turning).any():
        r["per_straight_urad"] = 1e6 * float(np.mean(dyaw[~turning]))
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--turn-mrad", type=float, default=2.0,
                    help="a frame turns when its true heading changes by more than this")
    ap.add_argument("--up", default="0,0,1", help="the world's vertical in groundtruth.txt")
    ap.add_argument("--out", help="write the table here (atomically) instead of printing it")
    args = ap.parse_args(argv)
    try:
        up = np.array([float(a) for a in args.up.split(",")])
        if up.shape != (3,) or not np.linalg.norm(up) > 0:
            raise ValueError
    except ValueError:
        sys.exit(f"yaw_error: --up {args.up}: expected three numbers x,y,z, not all zero")
    up /= np.linalg.norm(up)
    if not args.turn_mrad > 0:
        sys.exit("yaw_error: --turn-mrad must be > 0")
    truth = read_poses(os.path.join(args.dataset, "groundtruth.txt"))
    md = ["| run | frames | turned rad | final mrad | rms mrad | turning frames | "
          "per turn urad | per turn % | per straight urad |", "|---|---|---|---|---|---|---|---|---|"]

    def f(r, k, fmt):
        return fmt % r[k] if k in r else "-"
    for run in args.runs:
        r = analyse(truth, run, up, args.turn_mrad * 1e-3)
        md.append(f"| {run} | {r['frames']} | {r['turned_rad']:.3f} | {r['final_mrad']:+.2f} | "
                  f"{r['rms_mrad']:.2f} | {r['turn_frames']} | {f(r, 'per_turn_urad', '%+.1f')} | "
                  f"{f(r, 'per_turn_pct', '%+.3f')} | {f(r, 'per_straight_urad', '%+.2f')} |")
    write_or_print("\n".join(md) + "\n", args.out)


if __name__ == "__main__":
    main()
