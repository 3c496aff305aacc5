#!/usr/bin/python3
"""launch/replay.launch with a rosbag: 3 s of the simulated office (rendered by
simulate_dataset, written into a bag by `tum_player.py --to-bag`) are played
with --clock into the SLAM nodelet (adaptive fusion, odometry from the bag's
/tf). Checks: every frame of the bag gives a pose, the poses follow the
ground truth within 2 cm, map -> odom is published, the map cloud is not empty."""
import math
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped
from groundfusion_msgs.msg import TrackingHealth

PKG = 'groundfusion_ros'
OFFSET_S = 100.0  # bag stamps = dataset stamps + this (the simulator starts at 0)


def matrix_of(p, q):
    x, y, z, w = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def read_tum(path):
    out = {}
    with open(path) as f:
        for line in f:
            if line.strip() and not line.startswith('#'):
                v = [float(x) for x in line.split()]
                out[round(v[0], 4)] = matrix_of(v[1:4], v[4:8])
    return out


class ReplayBagTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='gf_replay_bag_')
        self.poses = []
        self.health = []
        self.lock = threading.Lock()
        rospy.Subscriber('/slam/pose', PoseStamped, self.on_pose, queue_size=100)
        rospy.Subscriber('/slam/health', TrackingHealth, self.on_health, queue_size=100)

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def on_pose(self, msg):
        p, q = msg.pose.position, msg.pose.orientation
        with self.lock:
            self.poses.append((msg.header.stamp.to_sec(), matrix_of((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))))

    def on_health(self, msg):
        with self.lock:
            self.health.append(msg)

    def run_checked(self, cmd, what):
        r = subprocess.run(cmd, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, '%s failed (%s):\n%s\n%s' % (what, ' '.join(cmd), r.stdout[-2000:],
                                                                     r.stderr[-2000:]))

    def test_bag_replay(self):
        scenario = rospy.get_param('~scenario')
        replay_launch = rospy.get_param('~replay_launch')
        dataset = os.path.join(self.tmp, 'office')
        bag = os.path.join(self.tmp, 'office.bag')
        self.run_checked(['rosrun', 'groundfusion_sim', 'simulate_dataset', scenario, dataset, '--duration', '3',
                          '--no-progress', '--no-world-truth'], 'simulate_dataset')
        self.run_checked(['rosrun', PKG, 'tum_player.py', '--to-bag', dataset, bag, '--start-time-s', str(OFFSET_S)],
                         'tum_player.py --to-bag')
        self.assertTrue(os.path.exists(bag))
        self.assertFalse(os.path.exists(bag + '.tmp'))
        n_frames = sum(1 for line in open(os.path.join(dataset, 'depth.txt'))
                       if line.strip() and not line.startswith('#'))
        launch = subprocess.Popen(['roslaunch', replay_launch, 'bag:=' + bag, 'rate:=0.25',
                                   'fusion_mode:=adaptive'],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  start_new_session=True)
        tf_buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(tf_buffer)
        map_odom = False
        try:
            # The bag lasts 3 s at 0.25x: 12 s, plus start-up; the poses stop when it ends.
            deadline = time.time() + 90.0
            last_count, last_change = 0, time.time()
            while time.time() < deadline:
                time.sleep(0.5)
                if not map_odom:
                    try:
                        tf_buffer.lookup_transform('map', 'odom', rospy.Time(0))
                        map_odom = True
                    except (tf2_ros.LookupException, tf2_ros.ExtrapolationException,
                            tf2_ros.ConnectivityException):
                        pass
                with self.lock:
                    n = len(self.poses)
                if n != last_count:
                    last_count, last_change = n, time.time()
                elif n > 0 and time.time() - last_change > 8.0:
                    break  # the bag has ended
        finally:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                out, _ = launch.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)
                out, _ = launch.communicate()
        with self.lock:
            poses = list(self.poses)
            health = list(self.health)
        self.assertGreater(len(poses), 0, 'no pose from the replayed bag; roslaunch said:\n' + out[-3000:])
        # Every frame of the bag tracked (the first one starts the map); at 0.25x
        # real time none is dropped.
        self.assertGreaterEqual(len(poses), n_frames - 2, '%d poses for %d frames' % (len(poses), n_frames))
        self.assertTrue(map_odom, 'map -> odom was never published')
        self.assertTrue(any(h.odometry_used for h in health), 'odometry from the bag was never used')
        self.assertGreater(health[-1].surfels, 10000)
        # The poses against the ground truth, relative to the first pose.
        gt = read_tum(os.path.join(dataset, 'groundtruth.txt'))
        t0, E0 = poses[0]
        G0 = gt[round(t0 - OFFSET_S, 4)]
        worst = 0.0
        for t, E in poses:
            G = gt[round(t - OFFSET_S, 4)]
            rel_e = np.linalg.inv(E0) @ E
            rel_g = np.linalg.inv(G0) @ G
            worst = max(worst, float(np.linalg.norm(rel_e[:3, 3] - rel_g[:3, 3])))
        rospy.loginfo('replay_bag_test: %d poses for %d frames, worst position error %.1f mm', len(poses),
                      n_frames, worst * 1e3)
        self.assertLess(worst, 0.02)


if __name__ == '__main__':
    rospy.init_node('replay_bag_test')
    rostest.rosrun(PKG, 'replay_bag', ReplayBagTest)
