#!/usr/bin/python3
"""Makes a deterministic 'estimated' trajectory from a TUM ground truth.

The estimate is the ground truth subsampled (every --step-th pose, some
dropped), with timestamp jitter, white noise on every pose (translation and
rotation, in the camera frame), a slow drift, and finally a known similarity
transform of the whole trajectory (rotation, translation and --scale). Only
the Python standard library is used, so it runs with Debian's python3.

Usage: make_perturbed_trajectory.py GT OUT [--seed N] [--scale S] ...
"""

import argparse
import math
import os
import random
import sys
import tempfile


def quat_mul(a, b):
    """Hamilton product of quaternions stored (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_from_rotvec(v):
    angle = math.sqrt(sum(c * c for c in v))
    if angle < 1e-15:
        return (1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2])
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * v[0], s * v[1], s * v[2])


def quat_rotate(q, p):
    w, x, y, z = quat_mul(quat_mul(q, (0.0, p[0], p[1], p[2])),
                          (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def read_tum(path):
    poses = []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            fields = line.split()
            if not fields or fields[0].startswith('#'):
                continue
            if len(fields) != 8:
                sys.exit('%s:%d: expected 8 fields, got %d'
                         % (path, number, len(fields)))
            t, tx, ty, tz, qx, qy, qz, qw = map(float, fields)
            poses.append((t, (tx, ty, tz), (qw, qx, qy, qz)))
    if not poses:
        sys.exit('%s: no poses' % path)
    return poses


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('gt')
    parser.add_argument('out')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--step', type=int, default=3,
                        help='keep every STEP-th ground-truth pose')
    parser.add_argument('--drop', type=float, default=0.1,
                        help='fraction of the kept poses dropped at random')
    parser.add_argument('--jitter-s', type=float, default=0.003,
                        help='uniform timestamp jitter, +- seconds')
    parser.add_argument('--noise-m', type=float, default=0.01,
                        help='translation noise sigma per axis, metres')
    parser.add_argument('--noise-deg', type=float, default=0.5,
                        help='rotation noise sigma per axis, degrees')
    parser.add_argument('--drift-m-per-s', type=float, default=0.002,
                        help='translation drift along x of the world, m/s')
    parser.add_argument('--scale', type=float, default=1.0)
    args = parser.parse_args()

    rng = random.Random(args.seed)
    gt = read_tum(args.gt)
    # The similarity applied to the whole estimate.
    axis = (0.3, -0.5, 0.8)
    norm = math.sqrt(sum(c * c for c in axis))
    q_g = quat_from_rotvec(tuple(math.radians(40.0) * c / norm for c in axis))
    t_g = (1.0, -2.0, 0.5)
    sigma_r = math.radians(args.noise_deg)

    lines = ['# perturbed copy of %s: seed %d, step %d, drop %g, jitter %g s, '
             'noise %g m / %g deg, drift %g m/s, scale %g'
             % (args.gt, args.seed, args.step, args.drop, args.jitter_s,
                args.noise_m, args.noise_deg, args.drift_m_per_s, args.scale),
             '# timestamp tx ty tz qx qy qz qw']
    t0 = gt[0][0]
    last_t = -math.inf
    for i in range(0, len(gt), args.step):
        if rng.random() < args.drop:
            continue
        t, p, q = gt[i]
        t_out = t + rng.uniform(-args.jitter_s, args.jitter_s)
        # Noise in the camera frame: T <- T * exp(noise).
        dq = quat_from_rotvec(tuple(rng.gauss(0.0, sigma_r) for _ in range(3)))
        dp = tuple(rng.gauss(0.0, args.noise_m) for _ in range(3))
        q_n = quat_mul(q, dq)
        p_n = tuple(a + b for a, b in zip(p, quat_rotate(q, dp)))
        p_n = (p_n[0] + args.drift_m_per_s * (t - t0), p_n[1], p_n[2])
        # World similarity: p' = s R p + t, q' = q_g q.
        rp = quat_rotate(q_g, p_n)
        p_w = tuple(args.scale * a + b for a, b in zip(rp, t_g))
        q_w = quat_mul(q_g, q_n)
        n = math.sqrt(sum(c * c for c in q_w))
        q_w = tuple(c / n for c in q_w)
        if q_w[0] < 0.0:
            q_w = tuple(-c for c in q_w)
        stamp = '%.6f' % t_out
        if float(stamp) <= last_t:
            continue
        last_t = float(stamp)
        lines.append('%s %.9g %.9g %.9g %.9g %.9g %.9g %.9g'
                     % (stamp, p_w[0], p_w[1], p_w[2],
                        q_w[1], q_w[2], q_w[3], q_w[0]))

    out_dir = os.path.dirname(os.path.abspath(args.out))
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix='.perturbed_')
    with os.fdopen(fd, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    os.replace(tmp, args.out)
    print('%s: %d poses from %d ground-truth poses'
          % (args.out, len(lines) - 2, len(gt)))


if __name__ == '__main__':
    main()
