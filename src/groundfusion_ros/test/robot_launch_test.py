#!/usr/bin/python3
"""launch/robot.launch with the simulator standing in for the drivers, in
wall-clock time: the SLAM nodelet takes the extrinsic from the calibration
YAML (not from TF), tracks, and its camera motion over 12 s follows the ground
truth within 5 cm; map -> odom is on /tf."""
import bisect
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped

PKG = 'groundfusion_ros'


def matrix(pose):
    q = pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return T


class Log(object):
    def __init__(self, topic):
        self.lock = threading.Lock()
        self.stamps, self.poses = [], []
        rospy.Subscriber(topic, PoseStamped, self.cb, queue_size=200)

    def cb(self, msg):
        with self.lock:
            self.stamps.append(msg.header.stamp.to_sec())
            self.poses.append(matrix(msg.pose))

    def nearest(self, t, tol=0.011):
        with self.lock:
            i = bisect.bisect_left(self.stamps, t)
            cands = [j for j in (i - 1, i) if 0 <= j < len(self.stamps) and abs(self.stamps[j] - t) <= tol]
            if not cands:
                return None
            return self.poses[min(cands, key=lambda j: abs(self.stamps[j] - t))]


class RobotLaunchTest(unittest.TestCase):

    def test_robot_launch_tracks(self):
        self.assertFalse(rospy.get_param('/use_sim_time', False), 'robot.launch must run in wall-clock time')
        est = Log('/slam/pose')
        gt = Log('/ground_truth/camera_pose')
        config = {}
        lock = threading.Lock()

        def on_diag(msg):
            for status in msg.status:
                with lock:
                    for kv in status.values:
                        config[kv.key] = kv.value
        rospy.Subscriber('/diagnostics', DiagnosticArray, on_diag, queue_size=10)
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        deadline = time.monotonic() + 60.0
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            with est.lock:
                if est.stamps:
                    break
            time.sleep(0.1)
        with est.lock:
            self.assertTrue(est.stamps, 'no /slam/pose within 60 s of the launch')
        time.sleep(12.0)
        with lock:
            source = config.get('extrinsic_source', '')
        self.assertTrue(source.endswith('calibration/camera_to_base.yaml'),
                        'extrinsic_source on /diagnostics: %r' % source)
        tf = buf.lookup_transform('map', 'odom', rospy.Time(0), rospy.Duration(5.0))
        self.assertIsNotNone(tf)
        with est.lock:
            rows = list(zip(est.stamps, est.poses))
        first, worst, travelled, checked = None, 0.0, 0.0, 0
        for t, E in rows:
            G = gt.nearest(t)
            if G is None:
                continue
            if first is None:
                first = (E, G)
                continue
            rel_e = np.linalg.inv(first[0]) @ E
            rel_g = np.linalg.inv(first[1]) @ G
            worst = max(worst, np.linalg.norm(rel_e[:3, 3] - rel_g[:3, 3]))
            travelled = max(travelled, np.linalg.norm(rel_g[:3, 3]))
            checked += 1
        rospy.loginfo('robot.launch: %d poses checked over %.1f s, camera moved up to %.2f m, worst error '
                      '%.3f m, extrinsic from %s', checked, rows[-1][0] - rows[0][0], travelled, worst, source)
        self.assertGreater(checked, 20)
        self.assertGreater(travelled, 0.3)
        self.assertLess(worst, 0.05)


if __name__ == '__main__':
    rospy.init_node('robot_launch_test')
    rostest.rosrun(PKG, 'robot_launch', RobotLaunchTest)
