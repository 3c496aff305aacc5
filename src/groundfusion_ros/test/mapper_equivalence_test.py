#!/usr/bin/python3
"""run_dataset and the SLAM nodelet drive one mapping runtime (the core's
Mapper): on the same input they must give the same trajectory (within 1 mm)
and the same OctoMap. The two paths cannot be equal to the bit (TF normalises
quaternions and interpolates in nanoseconds, the player's stamps are 100 s
later), and a Gauss-Newton tracker turns a difference of 1e-12 into one of
1e-5 m within a few frames; such a difference moves a surface across a voxel
boundary here and there. So "the same OctoMap" is checked as: at most 0.05 %
of the occupied voxels of either map without an occupied voxel of the other
within one voxel, and at most 0.5 % of the known voxels in a different state. The input: 3 s of the simulated office
(simulate_dataset), run offline by run_dataset and played into the nodelet by
tum_player.py in lockstep (each frame once the previous one was processed, so
that the machine's speed changes nothing); the nodelet's map is saved through
~save_map."""
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
import rospy
import rostest
from groundfusion_msgs.srv import SaveMap

PKG = 'groundfusion_ros'
OFFSET_S = 100.0  # the player's stamps = the dataset's + this (the simulator starts at 0)


def read_tum(path, offset=0.0):
    """{stamp (dataset time, 0.1 ms): position} of a TUM trajectory."""
    out = {}
    with open(path) as f:
        for line in f:
            if line.strip() and not line.startswith('#'):
                v = [float(x) for x in line.split()]
                out[round(v[0] - offset, 4)] = np.array(v[1:4])
    return out


class MapperEquivalenceTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='gf_mapper_equivalence_')

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_checked(self, cmd, what, timeout=240):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        self.assertEqual(r.returncode, 0, '%s failed (%s):\n%s\n%s' % (what, ' '.join(cmd), r.stdout[-3000:],
                                                                     r.stderr[-3000:]))
        return r.stdout

    def test_same_trajectory_and_octomap(self):
        dataset = os.path.join(self.tmp, 'office')
        self.run_checked(['rosrun', 'groundfusion_sim', 'simulate_dataset', rospy.get_param('~scenario'), dataset,
                          '--duration', '3', '--no-progress', '--no-world-truth'], 'simulate_dataset')
        offline = os.path.join(self.tmp, 'offline')
        self.run_checked(['rosrun', 'groundfusion_core', 'run_dataset', dataset, offline, '--mode', 'adaptive',
                          '--config', rospy.get_param('~tracking_config'),
                          '--fusion-config', rospy.get_param('~fusion_config'), '--no-progress'], 'run_dataset')
        self.run_checked(['rosrun', PKG, 'tum_player.py', '_dataset:=' + dataset,
                          '_start_time_s:=%g' % OFFSET_S, '_lockstep_topic:=/slam/health',
                          '__name:=tum_player_lockstep'], 'tum_player.py (lockstep)')
        live = os.path.join(rospy.get_param('/slam/map_dir'), 'live')
        rospy.wait_for_service('/slam/save_map', timeout=30.0)
        res = rospy.ServiceProxy('/slam/save_map', SaveMap)('live')
        self.assertTrue(res.success, res.message)

        a = read_tum(os.path.join(offline, 'trajectory.txt'))
        b = read_tum(os.path.join(live, 'trajectory.txt'), OFFSET_S)
        n_frames = sum(1 for line in open(os.path.join(dataset, 'depth.txt'))
                       if line.strip() and not line.startswith('#'))
        self.assertEqual(len(a), n_frames, 'run_dataset: %d poses for %d frames' % (len(a), n_frames))
        self.assertEqual(sorted(a), sorted(b), 'the two trajectories have different frames')
        worst = max(float(np.linalg.norm(a[t] - b[t])) for t in a)
        print('mapper_equivalence: %d poses, largest position difference %.3g m' % (len(a), worst))
        self.assertLess(worst, 0.001)

        out = self.run_checked(['rosrun', 'groundfusion_core', 'compare_octomaps',
                                os.path.join(offline, 'map.bt'), os.path.join(live, 'map.bt')], 'compare_octomaps')
        counts = dict(line.split() for line in out.splitlines() if line.strip())
        print('mapper_equivalence: OctoMaps (a: run_dataset, b: the nodelet)\n' + out)
        n = {k: int(v) for k, v in counts.items() if v.isdigit()}
        self.assertGreater(n['occupied_a'], 1000)
        # A surfel at the edge of stability can become stable in one run only
        # (the 1e-5 m differences above): an occupied voxel alone in one map.
        # At most 0.05 % of the occupied voxels (2 of ~5,600 here) may be such.
        far = n['occupied_a_far_from_b'] + n['occupied_b_far_from_a']
        self.assertLessEqual(far, 0.0005 * n['occupied_a'], out)
        differ = (n['occupied_a_free_b'] + n['free_a_occupied_b'] + n['known_a_unknown_b'] +
                  n['unknown_a_known_b'])
        self.assertLessEqual(differ, 0.005 * n['known_a'], out)
        # The grid and the PLY come from the same exporter.
        for name in ('map.pgm', 'map.yaml', 'map.ply', 'summary.json'):
            self.assertTrue(os.path.exists(os.path.join(offline, name)), name)
            self.assertTrue(os.path.exists(os.path.join(live, name)), name)


if __name__ == '__main__':
    rospy.init_node('mapper_equivalence_test')
    rostest.rosrun(PKG, 'mapper_equivalence', MapperEquivalenceTest)
