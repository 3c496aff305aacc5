#!/usr/bin/python3
"""The calibration node on the live simulator: after the calibration drive's
seven stops it writes the extrinsic, which is within 3 mm and 0.2 deg of the
simulator's true mount (the nominal one is 10 mm and 0.78 deg off), and
publishes it as a static transform; bad parameters stop the node, naming them."""
import math
import os
import subprocess
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
import yaml
from std_msgs.msg import String

PKG = 'groundfusion_calibration'


def quat_angle(a, b):
    """Angle (rad) between two unit quaternions (x, y, z, w)."""
    d = abs(sum(x * y for x, y in zip(a, b)))
    return 2.0 * math.acos(min(1.0, d))


def tf_tuple(t):
    tr, q = t.transform.translation, t.transform.rotation
    return (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)


class CalibrationSimTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node('calibration_sim_test', anonymous=True)
        self.output = rospy.get_param('~output')
        self.initial = rospy.get_param('~initial_extrinsic')
        self.progress = []
        self.lock = threading.Lock()
        rospy.Subscriber('/calibration/progress', String, self.on_progress, queue_size=50)

    def on_progress(self, msg):
        with self.lock:
            self.progress.append(msg.data)

    def test_calibration_on_the_simulated_drive(self):
        start = time.time()
        if os.path.exists(self.output):
            os.remove(self.output)
        deadline = start + 200.0
        while not os.path.exists(self.output) and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.5)
        self.assertTrue(os.path.exists(self.output),
                        'the node wrote no %s within 200 s (progress: %s)' % (self.output, self.progress[-1:]))
        with open(self.output) as f:
            out = yaml.safe_load(f)
        cal = out['calibration']
        self.assertEqual(cal['method'], 'hand_eye')
        self.assertEqual(cal['stops'], 7)
        self.assertEqual(cal['views'], 35)
        self.assertEqual(cal['unobserved'], [])
        self.assertGreaterEqual(cal['floor_views'], 5)
        self.assertLess(cal['reprojection_rms_px'], 0.5)
        with self.lock:
            self.assertTrue(any('35 views at 7 stops' in p for p in self.progress), self.progress[-3:])

        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        true_t = buf.lookup_transform('base_footprint', 'camera_rgb_optical_frame', rospy.Time(0),
                                      rospy.Duration(10.0))
        cal_t = buf.lookup_transform('base_footprint', 'camera_rgb_optical_frame_calibrated',
                                     rospy.Time(0), rospy.Duration(10.0))
        (tt, tq), (ct, cq) = tf_tuple(true_t), tf_tuple(cal_t)
        # The static transform is the YAML's.
        self.assertLess(math.dist(ct, out['translation_m']), 1e-6)
        self.assertLess(quat_angle(cq, out['rotation_xyzw']), 1e-5)  # acos near 1: ~1e-6 of rounding
        # The calibration against the true mount, and the nominal against it.
        with open(self.initial) as f:
            nom = yaml.safe_load(f)
        err_t, err_a = math.dist(ct, tt), quat_angle(cq, tq)
        nom_t, nom_a = math.dist(nom['translation_m'], tt), quat_angle(nom['rotation_xyzw'], tq)
        rospy.loginfo('calibrated: %.2f mm, %.3f deg from the true mount (nominal: %.2f mm, %.3f deg)',
                      1e3 * err_t, math.degrees(err_a), 1e3 * nom_t, math.degrees(nom_a))
        self.assertGreater(nom_t, 0.009)
        self.assertGreater(math.degrees(nom_a), 0.7)
        self.assertLess(err_t, 0.003)
        self.assertLess(math.degrees(err_a), 0.2)

    def test_bad_parameters_are_named(self):
        from roslib.packages import find_node
        exe = find_node(PKG, 'calibration_node')
        self.assertTrue(exe, 'calibration_node not found')
        cases = [
            (['_initial_extrinsic:=' + self.initial], 'output: required'),
            (['_output:=/tmp/x.yaml'], 'initial_extrinsic: required'),
            (['_output:=/tmp/x.yaml', '_initial_extrinsic:=/nonexistent.yaml'], 'cannot open'),
            (['_output:=/tmp/x.yaml', '_initial_extrinsic:=' + self.initial, '_method:=tsai'], "method must be 'known_board' or 'hand_eye'"),
            (['_output:=/tmp/x.yaml', '_initial_extrinsic:=' + self.initial, '_method:=known_board'],
             'board_pose: required by method known_board'),
            (['_output:=/tmp/x.yaml', '_initial_extrinsic:=' + self.initial, '_board_cols:=6',
              '_board_rows:=6'], 'differ'),
            (['_output:=/tmp/x.yaml', '_initial_extrinsic:=' + self.initial, '_views_per_stop:=0'],
             'views_per_stop'),
        ]
        for i, (args, expected) in enumerate(cases):
            p = subprocess.run([exe[0], '__name:=bad_calibration_%d' % i] + args, capture_output=True,
                               text=True, timeout=30)
            self.assertEqual(p.returncode, 1, (args, p.stdout, p.stderr))
            self.assertIn(expected, p.stdout + p.stderr, (args, p.stdout, p.stderr))


if __name__ == '__main__':
    rostest.rosrun(PKG, 'calibration_sim', CalibrationSimTest)
