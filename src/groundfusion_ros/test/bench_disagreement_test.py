#!/usr/bin/python3
"""bench/study/disagreement.py on a synthetic study folder whose errors are
known: a camera driving straight ahead, odometry with a 10 % scale error
(0.5 mm of error per 5 mm frame) and a visual estimate that jitters +-0.2 mm
sideways (0.4 mm of error per frame, none over an even number of frames). The
table's e_vis, e_odo, d and a* are checked against those numbers, and bad
input is refused by name. No simulator or SLAM run."""
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import rostest

PKG = 'groundfusion_ros'
REPO = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..'))
SCRIPT = os.path.join(REPO, 'bench', 'study', 'disagreement.py')
FUSION = os.path.join(REPO, 'config', 'fusion.yaml')

# Camera optical frame in the base: z forward = base x, x right = -base y, y down = -base z.
T_B_C = [0, 0, 1, 0.1, -1, 0, 0, 0, 0, -1, 0, 1.0, 0, 0, 0, 1]
SPEED = 0.15  # m/s: 5 mm per frame at 30 Hz
FRAMES = 61
IDENTITY = '0 0 0 1'  # the camera keeps the orientation of the first camera frame


class DisagreementTest(unittest.TestCase):

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='bench_disagreement_test_')
        self.work = os.path.join(self.tmp, 'work')
        tag = 'office_loop_s1'
        self.ds = os.path.join(self.work, 'datasets', tag)
        self.vis = os.path.join(self.work, 'runs', tag, 'visual')
        os.makedirs(self.ds)
        os.makedirs(self.vis)
        with open(os.path.join(self.ds, 'groundtruth.txt'), 'w') as gt, \
                open(os.path.join(self.vis, 'trajectory.txt'), 'w') as est:
            for i in range(FRAMES):
                t = i / 30.0
                z = SPEED * t  # along the camera's optical axis
                gt.write('%.6f 0 0 %.9f %s\n' % (t, z, IDENTITY))
                x = 0.0002 if i % 2 else -0.0002  # sideways jitter of the visual estimate
                est.write('%.6f %.9f 0 %.9f %s\n' % (t, x, z, IDENTITY))
        with open(os.path.join(self.ds, 'odometry.txt'), 'w') as f:
            f.write('# t x y yaw\n')
            for k in range(int(FRAMES / 30.0 * 50) + 2):
                t = k / 50.0
                f.write('%.6f %.9f 0 0\n' % (t, 1.1 * SPEED * t))  # 10 % scale error
        with open(os.path.join(self.ds, 'extrinsics.yaml'), 'w') as f:
            f.write('nominal_T_B_C:\n  matrix_row_major: [%s]\n' % ', '.join(str(v) for v in T_B_C))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_script(self, *args):
        return subprocess.run([sys.executable, SCRIPT] + list(args), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, universal_newlines=True, timeout=60)

    def rows(self, text, horizon):
        """The bin rows of the table over `horizon` frames: {bin: [cells]}."""
        head = 'Motions over %d frame%s:' % (horizon, 's' if horizon > 1 else '')
        lines = text.splitlines()
        i = lines.index(head)
        out = {}
        for line in lines[i + 4:]:
            if not line.startswith('|'):
                break
            cells = [c.strip() for c in line.strip('|').split('|')]
            out[cells[0]] = cells
        return out

    def test_errors_and_the_optimal_weight_match_the_synthetic_errors(self):
        out = os.path.join(self.tmp, 'd.md')
        r = self.run_script(self.work, '--out', out, '--fusion-config', FUSION, '--horizons', '1,30')
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            text = f.read()
        self.assertIn('## office_loop_s1', text)
        one = self.rows(text, 1)
        # d = |(0.4 sideways, 0.5 ahead)| = 0.64 mm: every frame pair in the 0.5-1 bin.
        self.assertEqual(list(one), ['0.5-1', 'all'])
        b = one['0.5-1']
        self.assertEqual(int(b[1]), FRAMES - 1)
        self.assertAlmostEqual(float(b[3]), 0.4, places=3)  # e_vis mm
        self.assertAlmostEqual(float(b[4]), 0.5, places=3)  # e_odo mm
        self.assertAlmostEqual(float(b[5]), 0.16 / (0.16 + 0.25), places=2)  # a* = 0.39
        self.assertEqual(b[6], '0.13')  # the shipped weight at 0.64 mm: on the ramp, s d = 200 x 0.64 mm
        # Over 30 frames (even): no visual error, 15 mm of odometry error: a* = 0.
        thirty = self.rows(text, 30)
        a = thirty['all']
        self.assertAlmostEqual(float(a[3]), 0.0, places=3)
        self.assertAlmostEqual(float(a[4]), 15.0, places=2)
        self.assertEqual(a[5], '0.00')

    def test_bad_input_is_named(self):
        r = self.run_script(os.path.join(self.tmp, 'nowhere'))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn('no runs/ folder', r.stderr)
        r = self.run_script(self.work, '--horizons', 'one')
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--horizons 'one'", r.stderr)
        with open(os.path.join(self.vis, 'trajectory.txt'), 'a') as f:
            f.write('2.5 0 0\n')
        r = self.run_script(self.work)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn('trajectory.txt:%d: expected 8 columns, got 3' % (FRAMES + 1), r.stderr)
        os.remove(os.path.join(self.ds, 'groundtruth.txt'))
        r = self.run_script(self.work)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn('dataset not kept', r.stderr)
        self.assertIn('no scenario with a visual run and its dataset', r.stderr)


if __name__ == '__main__':
    rostest.rosrun(PKG, 'bench_disagreement', DisagreementTest)
