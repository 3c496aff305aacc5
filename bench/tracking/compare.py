#!/usr/bin/python3
"""Side-by-side table of the tracking benchmark.

Reads, per dataset folder WORK/<name>/: ours (run_dataset's frames.csv and
trajectory.txt) and the peers (<method>_trajectory.txt, <method>_times.txt),
evaluates each trajectory against the dataset's groundtruth.txt (ATE RMSE
after SE(3) Umeyama alignment; translational drift over 1 m segments of the
reference path, as a percentage, when the path is long enough), and writes
OUT/tracking.md, OUT/tracking.csv and OUT/tracking.json atomically.

usage: compare.py OUT_DIR WORK_DIR NAME=DATASET_DIR [NAME=DATASET_DIR ...]
"""
import csv
import json
import os
import platform
import subprocess
import sys

import numpy as np

METHODS = [
    ('groundfusion', 'groundfusion frame-to-model (ours)'),
    ('groundfusion_icp', 'groundfusion frame-to-model, ICP only (ours, w_rgb 0)'),
    ('opencv_fast_icp', 'OpenCV rgbd FastICPOdometry (frame-to-frame)'),
    ('opencv_rgbd_icp', 'OpenCV rgbd RgbdICPOdometry (frame-to-frame)'),
    ('open3d_slam', 'Open3D t.pipelines.slam frame-to-model (CPU), depth only'),
    ('open3d_slam_colour', 'Open3D t.pipelines.slam frame-to-model (CPU), depth and colour (Hybrid)'),
]


def read_tum(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith('#'):
                continue
            v = [float(x) for x in line.split()]
            rows.append(v[:8])
    return np.array(rows)


def quat_to_rot(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def to_poses(rows):
    poses = []
    for r in rows:
        T = np.identity(4)
        T[:3, :3] = quat_to_rot(r[4:8])
        T[:3, 3] = r[1:4]
        poses.append(T)
    return poses


def associate(gt, est, max_dt=0.02):
    """Nearest ground-truth sample for each estimate, within max_dt."""
    pairs = []
    for i, t in enumerate(est[:, 0]):
        j = int(np.argmin(np.abs(gt[:, 0] - t)))
        if abs(gt[j, 0] - t) <= max_dt:
            pairs.append((j, i))
    return pairs


def umeyama_se3(src, dst):
    mu_s, mu_d = src.mean(0), dst.mean(0)
    C = (dst - mu_d).T @ (src - mu_s) / len(src)
    U, _, Vt = np.linalg.svd(C)
    S = np.identity(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    return R, mu_d - R @ mu_s


def evaluate(gt_rows, est_rows):
    pairs = associate(gt_rows, est_rows)
    if len(pairs) < 3:
        return None
    gt_p = [to_poses(gt_rows[[j]])[0] for j, _ in pairs]
    est_p = [to_poses(est_rows[[i]])[0] for _, i in pairs]
    P = np.array([T[:3, 3] for T in est_p])
    Q = np.array([T[:3, 3] for T in gt_p])
    R, t = umeyama_se3(P, Q)
    err = np.linalg.norm((P @ R.T + t) - Q, axis=1)
    res = {'ate_rmse_m': float(np.sqrt(np.mean(err ** 2))), 'poses': len(pairs)}
    # Drift over consecutive 1 m segments of the reference path.
    steps = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    dist = np.concatenate([[0.0], np.cumsum(steps)])
    res['path_m'] = float(dist[-1])
    if dist[-1] >= 2.0:
        drifts, start = [], 0
        for k in range(1, len(dist)):
            if dist[k] - dist[start] >= 1.0:
                E = np.linalg.inv(np.linalg.inv(gt_p[start]) @ gt_p[k]) @ \
                    (np.linalg.inv(est_p[start]) @ est_p[k])
                drifts.append(100.0 * np.linalg.norm(E[:3, 3]) / (dist[k] - dist[start]))
                start = k
        if drifts:
            res['drift_percent_1m'] = float(np.mean(drifts))
    return res


def ours_dir(work, method):
    """Where run_dataset wrote a variant of ours (None for a peer)."""
    return {'groundfusion': work, 'groundfusion_icp': os.path.join(work, 'groundfusion_icp')}.get(method)


def rounds_of(work):
    """The dataset's folder and its later rounds' (round2/, round3/, ...), in order."""
    extra = sorted((d for d in os.listdir(work) if d.startswith('round') and d[5:].isdigit()),
                   key=lambda d: int(d[5:])) if os.path.isdir(work) else []
    return [work] + [os.path.join(work, d) for d in extra]


def times_of(work, method):
    """The method's per-frame times pooled over the rounds, and its failures (first round)."""
    times, failures = None, None
    for i, w in enumerate(rounds_of(work)):
        t, f = times_of_round(w, method)
        if t is None:
            continue
        times = (times or []) + t
        if i == 0:
            failures = f
    return times, failures


def times_of_round(work, method):
    if ours_dir(work, method):
        path = os.path.join(ours_dir(work, method), 'frames.csv')
        if not os.path.exists(path):
            return None, None
        with open(path) as f:
            rows = list(csv.DictReader(f))
        ok = [r for r in rows if r['status'] in ('ok', 'tracking_failed')]
        times = [float(r['total_ms']) for r in ok[1:]]  # frame 0 has no tracking
        failures = sum(1 for r in rows if r['status'] == 'tracking_failed')
        return times, failures
    path = os.path.join(work, method + '_times.txt')
    if not os.path.exists(path):
        return None, None
    with open(path) as f:
        return [float(x) for x in f if x.strip()], None


STAGES = ['preprocess_ms', 'tracking_ms', 'tracking_l2_ms', 'tracking_l1_ms', 'tracking_l0_ms',
          'fusion_ms', 'prediction_ms']


def stage_medians(work):
    """Median of each pipeline stage over the tracked frames (frames.csv) of every round."""
    ok = []
    for w in rounds_of(work):
        path = os.path.join(w, 'frames.csv')
        if os.path.exists(path):
            with open(path) as f:
                ok += [r for r in csv.DictReader(f) if r['status'] in ('ok', 'tracking_failed')][1:]
    return {c: float(np.median([float(r[c]) for r in ok])) for c in STAGES if c in ok[0]} if ok else {}


def write_atomic(path, text):
    tmp = path + '.tmp'
    with open(tmp, 'w') as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    out, work = sys.argv[1], sys.argv[2]
    datasets = [a.split('=', 1) for a in sys.argv[3:]]
    results = []
    for name, ddir in datasets:
        gt_path = os.path.join(ddir, 'groundtruth.txt')
        gt = read_tum(gt_path) if os.path.exists(gt_path) else None
        wdir = os.path.join(work, name)
        for method, label in METHODS:
            traj = (os.path.join(ours_dir(wdir, method), 'trajectory.txt') if ours_dir(wdir, method)
                    else os.path.join(wdir, method + '_trajectory.txt'))
            entry = {'dataset': name, 'method': method, 'label': label, 'rounds': len(rounds_of(wdir))}
            if not os.path.exists(traj):
                entry['skipped'] = True
                results.append(entry)
                continue
            times, failures = times_of(wdir, method)
            if times:
                entry['median_ms'] = float(np.median(times))
                entry['p90_ms'] = float(np.percentile(times, 90))
                entry['frames_timed'] = len(times)
            if failures is not None:
                entry['tracking_failures'] = failures
            if method == 'groundfusion':
                entry['stages_ms'] = stage_medians(wdir)
            if gt is not None:
                ev = evaluate(gt, read_tum(traj))
                if ev:
                    entry.update(ev)
            results.append(entry)
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()
    md = ['# Tracking benchmark (issue 4)', '',
          'Measured by `bench/tracking/run.sh` on %s, 2 threads, 640x480. '
          'Time per frame: ours = the whole pipeline (pyramid, tracking, fusion, '
          'prediction), peers = their odometry / SLAM step; image loading excluded, '
          'first frame excluded. Load average at the end: %.2f %.2f %.2f '
          '(the machine is shared; times are wall clock).' % (cpu, *load)
          + ''.join(' %s ran in %d rounds (every method once a round, one round after the other): '
                    'its times pool the rounds, its ATE is the first round\'s.' % (n, k)
                    for n, k in sorted({(r['dataset'], r['rounds']) for r in results if r['rounds'] > 1})),
          '',
          '| dataset | method | ATE RMSE [cm] | drift / 1 m [%] | median [ms] | p90 [ms] | '
          'failures |', '|---|---|---|---|---|---|---|']
    for r in results:
        if r.get('skipped'):
            md.append('| %s | %s | skipped (not available) | | | | |' % (r['dataset'], r['label']))
            continue
        f = lambda k, s=1.0, fmt='%.2f': (fmt % (r[k] * s)) if k in r else '-'
        md.append('| %s | %s | %s | %s | %s | %s | %s |' % (
            r['dataset'], r['label'], f('ate_rmse_m', 100.0, '%.3f'), f('drift_percent_1m'),
            f('median_ms', fmt='%.1f'), f('p90_ms', fmt='%.1f'),
            r.get('tracking_failures', '-')))
    md += ['', 'Our pipeline by stage (medians over the frames, ms; they need not add up '
           'to the median total): preprocess = checks, filtering, pyramids; tracking = '
           'Gauss-Newton over the pyramid (and per level, 2 coarsest, 0 640x480); fusion = '
           'fusion and map maintenance; prediction = rendering the map and its pyramid.', '',
           '| dataset | preprocess | tracking | level 2 | level 1 | level 0 | fusion | prediction |',
           '|---|---|---|---|---|---|---|---|']
    for r in results:
        if r.get('method') == 'groundfusion' and r.get('stages_ms'):
            md.append('| %s | %s |' % (r['dataset'], ' | '.join(
                '%.1f' % r['stages_ms'][c] if c in r['stages_ms'] else '-' for c in STAGES)))
    md += ['', 'Targets: ATE <= 0.5 cm on tum_fr1_xyz_first37; median <= 33 ms '
           '(goal 16 ms); office_loop drift < 1 % with no tracking failure.', '']
    write_atomic(os.path.join(out, 'tracking.md'), '\n'.join(md) + '\n')
    keys = ['dataset', 'method', 'ate_rmse_m', 'drift_percent_1m', 'path_m', 'median_ms',
            'p90_ms', 'frames_timed', 'rounds', 'tracking_failures', 'poses', 'skipped']
    lines = [','.join(keys)]
    for r in results:
        lines.append(','.join(str(r.get(k, '')) for k in keys))
    write_atomic(os.path.join(out, 'tracking.csv'), '\n'.join(lines) + '\n')
    write_atomic(os.path.join(out, 'tracking.json'),
                 json.dumps({'cpu': cpu, 'threads': 2, 'load_average': load,
                             'results': results}, indent=2) + '\n')
    print('\n'.join(md))
    return 0


if __name__ == '__main__':
    sys.exit(main())
