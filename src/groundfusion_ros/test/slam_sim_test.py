#!/usr/bin/python3
"""The SLAM nodelet on the live simulator: for 20 s of simulated time the
map -> odom transform is published and the estimated camera motion stays within
5 cm of the ground truth."""
import bisect
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped

PKG = 'groundfusion_ros'


def matrix(pose):
    q = pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3] = R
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
            best = None
            for j in (i - 1, i):
                if 0 <= j < len(self.stamps) and abs(self.stamps[j] - t) <= tol:
                    if best is None or abs(self.stamps[j] - t) < abs(self.stamps[best] - t):
                        best = j
            return None if best is None else self.poses[best]


class SlamSimTest(unittest.TestCase):

    def test_tracks_the_simulated_robot(self):
        est = Log('/slam/pose')
        gt = Log('/ground_truth/camera_pose')
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        deadline = time.monotonic() + 60.0
        while rospy.Time.now().is_zero() and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertFalse(rospy.Time.now().is_zero(), 'no /clock from the simulator')
        start = rospy.Time.now()
        while not rospy.is_shutdown() and (rospy.Time.now() - start).to_sec() < 22.0:
            if time.monotonic() > deadline + 120.0:
                self.fail('simulated time did not advance')
            time.sleep(0.1)
        tf = buf.lookup_transform('map', 'odom', rospy.Time(0), rospy.Duration(5.0))
        self.assertIsNotNone(tf)
        with est.lock:
            stamps = list(est.stamps)
            poses = list(est.poses)
        self.assertGreater(len(stamps), 20, 'too few poses from the SLAM nodelet')
        first = None
        worst = 0.0
        checked = 0
        travelled = 0.0
        for t, E in zip(stamps, poses):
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
        rospy.loginfo('SLAM poses: %d checked over %.1f s, camera moved up to %.2f m, '
                      'worst error %.3f m', checked, stamps[-1] - stamps[0], travelled, worst)
        self.assertGreater(checked, 20)
        self.assertGreater(stamps[-1] - stamps[0], 15.0)
        self.assertGreater(travelled, 0.5)
        self.assertLess(worst, 0.05)


if __name__ == '__main__':
    rospy.init_node('slam_sim_test')
    rostest.rosrun(PKG, 'slam_sim', SlamSimTest)
