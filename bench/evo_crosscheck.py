#!/usr/bin/python3
"""Cross-checks groundfusion's evaluate_trajectory against evo.

Runs evo_ape / evo_rpe and evaluate_trajectory on the same pair of TUM files
for several settings, reads evo's full-precision statistics from its
--save_results archive and ours from our printed block, and compares
rmse/mean/median/std/min/max and the number of poses or pairs.
Standard library only. Usage (normally through evo_crosscheck.sh):

  evo_crosscheck.py --evo-dir DIR --ours BIN --gt GT --est EST
                    --est-scaled EST2 --work DIR [--tol 1e-6]
"""

import argparse
import json
import os
import re
import struct
import subprocess
import sys
import zipfile

STATS = ('rmse', 'mean', 'median', 'std', 'min', 'max')
OUR_LINE = re.compile(
    r'^(ATE|RPE) (translation|rotation)\s+\[(m|deg)\]\s+rmse (\S+)'
    r'\s+mean (\S+)\s+median (\S+)\s+std (\S+)\s+min (\S+)\s+max (\S+)')


def npy_length(data):
    """Number of float64 elements in a 1-D .npy file (format 1.0/2.0)."""
    if data[:6] != b'\x93NUMPY':
        raise ValueError('not a .npy file')
    major = data[6]
    if major == 1:
        header_len = struct.unpack('<H', data[8:10])[0]
        offset = 10 + header_len
    else:
        header_len = struct.unpack('<I', data[8:12])[0]
        offset = 12 + header_len
    header = data[offset - header_len:offset].decode('latin1')
    if "'<f8'" not in header:
        raise ValueError('unexpected dtype in ' + header)
    return (len(data) - offset) // 8


def run_evo(evo_dir, tool, args, zip_path):
    cmd = [os.path.join(evo_dir, tool), 'tum'] + args + [
        '--save_results', zip_path, '--no_warnings', '--silent']
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit('evo failed (%s):\n%s%s' % (' '.join(cmd), proc.stdout,
                                             proc.stderr))
    with zipfile.ZipFile(zip_path) as z:
        stats = json.loads(z.read('stats.json'))
        count = npy_length(z.read('error_array.npy'))
    return stats, count, ' '.join([tool, 'tum'] + args)


def run_ours(ours, args, kind, quantity):
    cmd = [ours] + args
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit('evaluate_trajectory failed (%s):\n%s%s'
                 % (' '.join(cmd), proc.stdout, proc.stderr))
    stats = None
    count = None
    for line in proc.stdout.splitlines():
        m = OUR_LINE.match(line)
        if m and m.group(1) == kind and m.group(2) == quantity:
            stats = dict(zip(STATS, map(float, m.groups()[3:])))
        if kind == 'ATE' and line.startswith('associated'):
            count = int(line.split()[1])
        if kind == 'RPE' and line.startswith('RPE pairs'):
            count = int(line.split()[2])
    if stats is None or count is None:
        sys.exit('could not find the %s %s block in:\n%s'
                 % (kind, quantity, proc.stdout))
    return stats, count, ' '.join(['evaluate_trajectory'] + args)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--evo-dir', required=True)
    parser.add_argument('--ours', required=True)
    parser.add_argument('--gt', required=True)
    parser.add_argument('--est', required=True)
    parser.add_argument('--est-scaled', required=True)
    parser.add_argument('--work', required=True)
    parser.add_argument('--tol', type=float, default=1e-6)
    a = parser.parse_args()

    gt, est, est_s = a.gt, a.est, a.est_scaled
    # name, evo tool, evo args, our args, our block (kind, quantity)
    cases = [
        ('ATE se3', 'evo_ape', [gt, est, '-a'],
         [gt, est], 'ATE', 'translation'),
        ('ATE sim3', 'evo_ape', [gt, est_s, '-as'], [gt, est_s, '--sim3'],
         'ATE', 'translation'),
        ('ATE no-align', 'evo_ape', [gt, est], [gt, est, '--no-align'],
         'ATE', 'translation'),
        ('ATE rot se3', 'evo_ape', [gt, est, '-a', '-r', 'angle_deg'],
         [gt, est], 'ATE', 'rotation'),
        ('RPE t 1f', 'evo_rpe',
         [gt, est, '-r', 'trans_part', '-d', '1', '-u', 'f'],
         [gt, est], 'RPE', 'translation'),
        ('RPE rot 1f', 'evo_rpe',
         [gt, est, '-r', 'angle_deg', '-d', '1', '-u', 'f'],
         [gt, est], 'RPE', 'rotation'),
        ('RPE t 10f all', 'evo_rpe',
         [gt, est, '-r', 'trans_part', '-d', '10', '-u', 'f', '--all_pairs'],
         [gt, est, '--rpe-delta', '10', '--rpe-all-pairs'],
         'RPE', 'translation'),
        ('RPE rot 10f all', 'evo_rpe',
         [gt, est, '-r', 'angle_deg', '-d', '10', '-u', 'f', '--all_pairs'],
         [gt, est, '--rpe-delta', '10', '--rpe-all-pairs'], 'RPE', 'rotation'),
        ('RPE t 0.1m', 'evo_rpe',
         [gt, est, '-r', 'trans_part', '-d', '0.1', '-u', 'm',
          '--pairs_from_reference'],
         [gt, est, '--rpe-delta', '0.1', '--rpe-unit', 'meters'],
         'RPE', 'translation'),
        ('RPE t 0.1m all', 'evo_rpe',
         [gt, est, '-r', 'trans_part', '-d', '0.1', '-u', 'm',
          '--pairs_from_reference', '--all_pairs'],
         [gt, est, '--rpe-delta', '0.1', '--rpe-unit', 'meters',
          '--rpe-all-pairs'], 'RPE', 'translation'),
        ('RPE t 0.1m est', 'evo_rpe',
         [gt, est, '-r', 'trans_part', '-d', '0.1', '-u', 'm'],
         [gt, est, '--rpe-delta', '0.1', '--rpe-unit', 'meters',
          '--rpe-pairs-from-estimate'], 'RPE', 'translation'),
        ('RPE t 5f sim3', 'evo_rpe',
         [gt, est_s, '-as', '-r', 'trans_part', '-d', '5', '-u', 'f'],
         [gt, est_s, '--sim3', '--rpe-delta', '5'], 'RPE', 'translation'),
    ]

    failures = 0
    worst = 0.0
    print('%-16s %-6s %-16s %-16s %-9s %s'
          % ('case', 'stat', 'evo', 'groundfusion', '|diff|', 'result'))
    for k, (name, tool, evo_args, our_args, kind,
            quantity) in enumerate(cases):
        zip_path = os.path.join(a.work, 'evo_%02d.zip' % k)
        evo_stats, evo_n, evo_cmd = run_evo(
            a.evo_dir, tool, evo_args, zip_path)
        our_stats, our_n, our_cmd = run_ours(a.ours, our_args, kind, quantity)
        unit = 'deg' if quantity == 'rotation' else 'm'
        ok_n = evo_n == our_n
        failures += 0 if ok_n else 1
        print('%-16s %-6s %-16d %-16d %-9d %s'
              % (name, 'count', evo_n, our_n, abs(evo_n - our_n),
                 'PASS' if ok_n else 'FAIL'))
        for s in STATS:
            diff = abs(evo_stats[s] - our_stats[s])
            worst = max(worst, diff)
            ok = diff <= a.tol
            failures += 0 if ok else 1
            print('%-16s %-6s %-16.9f %-16.9f %-9.1e %s %s'
                  % (name, s, evo_stats[s], our_stats[s], diff, unit,
                     'PASS' if ok else 'FAIL'))
        print('  evo:  %s\n  ours: %s' % (evo_cmd, our_cmd))
    print()
    print('largest difference %.2e (tolerance %.0e, m or deg); %d case(s), '
          '%d check(s) failed' % (worst, a.tol, len(cases), failures))
    print('PASS' if failures == 0 else 'FAIL')
    return 0 if failures == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
