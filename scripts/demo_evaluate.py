#!/usr/bin/python3
"""Evaluates a demo run (the folder demo_recorder.py and the save service wrote):
ATE of trajectory.txt against the simulator's ground truth, the OctoMap's
occupied-cell precision / recall against the world's occupancy, the frame
counts, and a PNG of the trajectories over the occupancy grid.

usage: demo_evaluate.py OUT_DIR WORLD_OCCUPANCY_BT [SCENARIO]

SCENARIO names the run in the plot's title (default: the run's folder name).

Reads OUT_DIR/{trajectory.txt, groundtruth.txt, camera.txt, summary.json,
map.bt, map.pgm, map.yaml}; writes OUT_DIR/{groundtruth_at_frames.txt,
octomap_eval.json, trajectory_over_grid.png, results.json} and prints a summary.
The ground truth (50 Hz) is interpolated to the image stamps (linear position,
slerp rotation) before the ATE; the ATE uses evaluate_trajectory (SE(3)
alignment) and the OctoMap evaluation evaluate_octomap (1-voxel tolerance over
the observed volume, see its header). Exit status: 0, or 2 on missing input.
"""
import json
import os
import re
import subprocess
import sys

import numpy as np


def fail(msg):
    print('demo_evaluate: ' + msg, file=sys.stderr)
    sys.exit(2)


def read_tum(path):
    if not os.path.exists(path):
        fail('missing %s' % path)
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip() or line.startswith('#'):
                continue
            v = line.split()
            if len(v) != 8:
                fail('%s line %d: expected 8 numbers "t tx ty tz qx qy qz qw", got %d' % (path, n, len(v)))
            rows.append([float(x) for x in v])
    if not rows:
        fail('%s has no poses' % path)
    return np.array(rows)


def slerp(q0, q1, a):
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + a * (q1 - q0)
    else:
        th = np.arccos(d)
        q = (np.sin((1 - a) * th) * q0 + np.sin(a * th) * q1) / np.sin(th)
    return q / np.linalg.norm(q)


def interpolate(gt, stamps, max_gap=0.05):
    out = []
    for t in stamps:
        i = int(np.searchsorted(gt[:, 0], t))
        if i == 0 or i >= len(gt):
            continue
        t0, t1 = gt[i - 1, 0], gt[i, 0]
        if t1 - t0 > max_gap:
            continue
        a = (t - t0) / (t1 - t0)
        p = (1 - a) * gt[i - 1, 1:4] + a * gt[i, 1:4]
        q = slerp(gt[i - 1, 4:8], gt[i, 4:8], a)
        out.append([t] + list(p) + list(q))
    return np.array(out)


def umeyama(src, dst):
    ms, md = src.mean(0), dst.mean(0)
    U, _, Vt = np.linalg.svd((dst - md).T @ (src - ms))
    S = np.eye(3)
    S[2, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ S @ Vt
    return R, md - R @ ms


def read_map_yaml(path):
    info = {}
    with open(path) as f:
        for line in f:
            if ':' in line:
                k, v = line.split(':', 1)
                info[k.strip()] = v.strip()
    origin = [float(x) for x in info['origin'].strip('[]').split(',')]
    return float(info['resolution']), origin, info['image']


def read_pgm(path):
    with open(path, 'rb') as f:
        data = f.read()
    m = re.match(rb'P5\s+(?:#[^\n]*\n\s*)*(\d+)\s+(\d+)\s+(\d+)\s', data)
    if not m:
        fail('%s is not a binary PGM' % path)
    w, h = int(m.group(1)), int(m.group(2))
    return np.frombuffer(data[m.end():m.end() + w * h], dtype=np.uint8).reshape(h, w)


def main():
    if len(sys.argv) not in (3, 4):
        fail('usage: demo_evaluate.py OUT_DIR WORLD_OCCUPANCY_BT [SCENARIO]')
    out, truth_bt = sys.argv[1], sys.argv[2]
    scenario = sys.argv[3] if len(sys.argv) == 4 else os.path.basename(os.path.normpath(out))
    est = read_tum(os.path.join(out, 'trajectory.txt'))
    gt = read_tum(os.path.join(out, 'groundtruth.txt'))
    gt_i = interpolate(gt, est[:, 0])
    if len(gt_i) < 3:
        fail('fewer than 3 estimated poses have ground truth around their stamps')
    gt_path = os.path.join(out, 'groundtruth_at_frames.txt')
    with open(gt_path + '.tmp', 'w') as f:
        f.write('# ground truth T_world_C interpolated to the image stamps of trajectory.txt\n')
        for r in gt_i:
            f.write('%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n' % tuple(r))
    os.replace(gt_path + '.tmp', gt_path)

    ate = subprocess.run(['evaluate_trajectory', gt_path, os.path.join(out, 'trajectory.txt'), '--max-dt', '0.005'],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    if ate.returncode != 0:
        fail('evaluate_trajectory failed:\n' + ate.stdout)
    m = re.search(r'ATE translation\s+\[cm\]\s+rmse\s+([0-9.eE+-]+).*max\s+([0-9.eE+-]+)', ate.stdout)
    ate_rmse_cm, ate_max_cm = float(m.group(1)), float(m.group(2))
    mr = re.search(r'ATE rotation\s+\[deg\]\s+rmse\s+([0-9.eE+-]+)', ate.stdout)
    ate_rot_deg = float(mr.group(1)) if mr else None

    cam_file = os.path.join(out, 'camera.txt')
    if not os.path.exists(cam_file):
        fail('missing %s (no camera_info was recorded)' % cam_file)
    cam = open(cam_file).read().split()
    oct_json = os.path.join(out, 'octomap_eval.json')
    ev = subprocess.run(['rosrun', 'groundfusion_ros', 'evaluate_octomap', '--estimate', os.path.join(out, 'map.bt'), '--truth', truth_bt,
                         '--trajectory', os.path.join(out, 'trajectory.txt'), '--groundtruth', gt_path,
                         '--camera'] + cam + ['--json', oct_json], stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, universal_newlines=True)
    if ev.returncode != 0:
        fail('evaluate_octomap failed:\n' + ev.stdout)
    with open(oct_json) as f:
        octo = json.load(f)
    with open(os.path.join(out, 'summary.json')) as f:
        summary = json.load(f)

    # Trajectories over the grid (the ground truth aligned into the map frame).
    png = os.path.join(out, 'trajectory_over_grid.png')
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        res, origin, image = read_map_yaml(os.path.join(out, 'map.yaml'))
        grid = read_pgm(os.path.join(out, image))
        R, t = umeyama(gt_i[:, 1:4], est[np.isin(est[:, 0], gt_i[:, 0]), 1:4])
        gt_map = gt_i[:, 1:4] @ R.T + t
        h, w = grid.shape
        fig, ax = plt.subplots(figsize=(7, 7 * h / max(w, 1) + 0.5))
        ax.imshow(grid, cmap='gray', vmin=0, vmax=255,
                  extent=[origin[0], origin[0] + w * res, origin[1], origin[1] + h * res])
        ax.plot(gt_map[:, 0], gt_map[:, 1], '-', color='tab:green', lw=2, label='ground truth (aligned)')
        ax.plot(est[:, 0 + 1], est[:, 2], '--', color='tab:orange', lw=1.5, label='SLAM estimate')
        ax.set_xlabel('x [m] (map)')
        ax.set_ylabel('y [m] (map)')
        ax.set_title('%s: ATE %.2f cm; OctoMap P %.3f R %.3f' % (scenario, ate_rmse_cm, octo['precision'],
                                                               octo['recall']))
        ax.legend(loc='best', fontsize=8)
        fig.tight_layout()
        fig.savefig(png + '.tmp.png', dpi=110)
        os.replace(png + '.tmp.png', png)
    except ImportError:
        png = None
        print('demo_evaluate: python3-matplotlib missing, no PNG', file=sys.stderr)

    results = {
        'ate_rmse_cm': ate_rmse_cm, 'ate_max_cm': ate_max_cm, 'ate_rotation_rmse_deg': ate_rot_deg,
        'poses_evaluated': int(len(gt_i)),
        'octomap_precision': octo['precision'], 'octomap_recall': octo['recall'],
        'octomap_estimated_occupied': octo['estimated_occupied'], 'octomap_observed_truth': octo['observed_truth'],
        'frames_in': summary['frames_in'], 'frames_processed': summary['frames_processed'],
        'frames_dropped': summary['frames_dropped'], 'frames_rejected': summary['frames_rejected'],
        'frames_track_only': summary.get('frames_track_only', 0),
        'frames_waiting_for_odometry': summary.get('frames_waiting_for_odometry', 0),
        'failures': summary['failures'], 'recoveries': summary['recoveries'],
        'processing_median_ms': (summary['processing_median_s'] or 0) * 1e3,
        'processing_p90_ms': (summary['processing_p90_s'] or 0) * 1e3,
        'latency_median_ms': (summary['latency_median_s'] or 0) * 1e3,
        'latency_p90_ms': (summary['latency_p90_s'] or 0) * 1e3,
        'realtime_factor_achieved': summary.get('realtime_factor_achieved'),
        'loop_closure': bool(summary.get('loop_closure', False)),
        'loops_accepted': summary.get('loops_accepted'), 'loop_corrections': summary.get('loop_corrections'),
        'loop_keyframes': summary.get('loop_keyframes'), 'relocalisations': summary.get('relocalisations'),
        'max_correction_ms': summary.get('max_correction_ms'),
    }
    with open(os.path.join(out, 'results.json.tmp'), 'w') as f:
        json.dump(results, f, indent=2)
    os.replace(os.path.join(out, 'results.json.tmp'), os.path.join(out, 'results.json'))

    print('')
    print('groundfusion demo results (%s)' % out)
    print('  ATE (SE(3)-aligned, %d poses): rmse %.2f cm, max %.2f cm, rotation rmse %.2f deg'
          % (len(gt_i), ate_rmse_cm, ate_max_cm, ate_rot_deg or float('nan')))
    print('  OctoMap %.2f m vs world occupancy (observed volume, 1-voxel tolerance): precision %.3f, recall %.3f'
          % (octo['resolution_m'], octo['precision'], octo['recall']))
    print('  frames: %d synchronised, %d processed (%d of them tracked only, not fused: behind real time), '
          '%d dropped (busy), %d rejected, %d waited for the first odometry; %d failures, %d recoveries'
          % (summary['frames_in'] + summary['frames_dropped'], summary['frames_processed'],
             summary.get('frames_track_only', 0), summary['frames_dropped'], summary['frames_rejected'],
             summary.get('frames_waiting_for_odometry', 0), summary['failures'], summary['recoveries']))
    print('  per frame: processing median %.0f ms, p90 %.0f ms; image stamp -> pose median %.0f ms, p90 %.0f ms'
          ' (ROS time)' % (results['processing_median_ms'], results['processing_p90_ms'],
                           results['latency_median_ms'], results['latency_p90_ms']))
    if results['loop_closure']:
        print('  loop closure: %s keyframes, %s loops accepted, %s corrections applied (longest %.1f ms), '
              '%s relocalisations' % (results['loop_keyframes'], results['loops_accepted'],
                                     results['loop_corrections'], results['max_correction_ms'] or 0.0,
                                     results['relocalisations']))
    else:
        print('  loop closure: off')
    if results['realtime_factor_achieved'] is not None:
        print('  simulated time ran at %.2f x the wall clock (the simulator slows down rather than burst when '
              'short of CPU)' % results['realtime_factor_achieved'])
    print('  outputs: ' + ', '.join(os.path.join(out, n) for n in
                                    ('map.ply', 'map.bt', 'map.pgm', 'map.yaml', 'trajectory.txt')))
    if png:
        print('  plot:    ' + png)


if __name__ == '__main__':
    main()
