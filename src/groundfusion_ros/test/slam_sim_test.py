#!/usr/bin/python3
"""The SLAM nodelet on the live simulator: for 20 s of simulated time the
map -> odom transform is published and the estimated camera motion stays within
5 cm of the ground truth; the map cloud grows; the per-frame health arrives; the
save service writes all files, whose OctoMap reads back (liboctomap, through
evaluate_octomap) with occupied cells where the simulated world has walls; /map
has free space where the robot drove; a save to an unwritable directory fails
and leaves nothing."""
import bisect
import json
import math
import os
import shutil
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np
import rospkg
import rospy
import rostest
import tf2_ros
from groundfusion_msgs.msg import TrackingHealth
from groundfusion_msgs.srv import SaveMap
from nav_msgs.msg import OccupancyGrid
from pose_log import PoseLog, relative_motion_error
from sensor_msgs.msg import PointCloud2

PKG = 'groundfusion_ros'


def quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method: stable for any angle)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    i = int(np.argmax([R[0, 0], R[1, 1], R[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(max(1e-12, 1.0 + R[i, i] - R[j, j] - R[k, k]))
    q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return tuple(q)


class Topics(object):
    """The latest /map, every map cloud's size and every health message."""

    def __init__(self):
        self.lock = threading.Lock()
        self.cloud_sizes, self.health, self.grid = [], [], None
        rospy.Subscriber('/slam/map_cloud', PointCloud2, self.on_cloud, queue_size=2)
        rospy.Subscriber('/slam/health', TrackingHealth, self.on_health, queue_size=100)
        rospy.Subscriber('/map', OccupancyGrid, self.on_grid, queue_size=1)

    def on_cloud(self, msg):
        with self.lock:
            self.cloud_sizes.append(msg.width)

    def on_health(self, msg):
        with self.lock:
            self.health.append(msg)

    def on_grid(self, msg):
        with self.lock:
            self.grid = msg


class SlamSimTest(unittest.TestCase):

    def test_tracks_the_simulated_robot(self):
        est = PoseLog('/slam/pose')
        gt = PoseLog('/ground_truth/camera_pose')
        topics = Topics()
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
        stamps, poses = est.snapshot()
        self.assertGreater(len(stamps), 20, 'too few poses from the SLAM nodelet')
        checked, worst, travelled = relative_motion_error(stamps, poses, gt)
        rospy.loginfo('SLAM poses: %d checked over %.1f s, camera moved up to %.2f m, '
                      'worst error %.3f m', checked, stamps[-1] - stamps[0], travelled, worst)
        self.assertGreater(checked, 20)
        self.assertGreater(stamps[-1] - stamps[0], 15.0)
        self.assertGreater(travelled, 0.5)
        self.assertLess(worst, 0.05)

        # The map cloud grows (published every second while subscribed).
        with topics.lock:
            sizes = list(topics.cloud_sizes)
            health = list(topics.health)
            grid = topics.grid
        rospy.loginfo('map cloud sizes: %s', sizes)
        self.assertGreaterEqual(len(sizes), 5, 'too few map clouds')
        self.assertGreater(sizes[-1], sizes[0] * 1.5, 'the map cloud did not grow')
        # Per-frame health, counters consistent.
        self.assertGreater(len(health), 20)
        last = health[-1]
        lost = [round(h.header.stamp.to_sec() - start.to_sec(), 1) for h in health if h.state != 'tracking']
        rospy.loginfo('health: %d in, %d processed (%d track-only), %d dropped, %d rejected, %d failures, '
                      '%d recoveries, %d frames fused of %d messages; not tracking at t = %s',
                      last.frames_in, last.frames_processed, last.frames_track_only, last.frames_dropped,
                      last.frames_rejected, last.failures, last.recoveries, sum(h.fused for h in health),
                      len(health), lost[:5] + (['...'] + lost[-3:] if len(lost) > 5 else []))
        self.assertEqual(health[-1].fusion_mode, 'adaptive')
        self.assertEqual(health[-1].state, 'tracking')
        # Every pose up to the last health message's frame was a processed
        # frame (the two topics arrive in no particular order between them).
        self.assertGreaterEqual(health[-1].frames_processed,
                                bisect.bisect_right(stamps, health[-1].header.stamp.to_sec()))
        self.assertGreater(health[-1].surfels, 0)

        tmp = tempfile.mkdtemp(prefix='slam_sim_test_')
        try:
            self.check_save_and_octomap(tmp, gt, stamps)
            self.check_grid(grid, poses)
            self.check_unwritable(tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def check_save_and_octomap(self, tmp, gt, stamps):
        rospy.wait_for_service('/slam/save_map', timeout=10.0)
        out = os.path.join(rospy.get_param('/slam/map_dir'), 'map')
        res = rospy.ServiceProxy('/slam/save_map', SaveMap)('map')
        self.assertTrue(res.success, res.message)
        names = ('map.ply', 'map.bt', 'map.pgm', 'map.yaml', 'trajectory.txt', 'summary.json')
        for n in names:
            self.assertGreater(os.path.getsize(os.path.join(out, n)), 0, n)
        self.assertEqual(sorted(os.listdir(out)), sorted(names))
        # Ground truth of the world (the simulator's dataset writer) and the
        # true camera poses, for the OctoMap check.
        with gt.lock:
            rows = list(zip(gt.stamps, gt.poses))
        with open(os.path.join(tmp, 'groundtruth.txt'), 'w') as f:
            for t, T in rows:
                q = quaternion(T[:3, :3])
                f.write('%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n' % ((t,) + tuple(T[:3, 3]) + q))
        truth = os.path.join(tmp, 'truth')
        scenario = os.path.join(rospkg.RosPack().get_path(PKG), '..', '..', 'config', 'scenarios',
                                'office_loop.yaml')
        subprocess.run(['rosrun', 'groundfusion_sim', 'simulate_dataset', scenario, truth, '--frames', '1',
                        '--point-spacing', '0.05', '--no-progress'], check=True, stdout=subprocess.DEVNULL)
        result = os.path.join(tmp, 'octomap_eval.json')
        run = subprocess.run(['rosrun', 'groundfusion_ros', 'evaluate_octomap', '--estimate',
                              os.path.join(out, 'map.bt'), '--truth', os.path.join(truth, 'world_occupancy.bt'),
                              '--trajectory', os.path.join(out, 'trajectory.txt'), '--groundtruth',
                              os.path.join(tmp, 'groundtruth.txt'), '--camera', '640', '480', '525', '525',
                              '319.5', '239.5', '--json', result], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, universal_newlines=True)
        rospy.loginfo('evaluate_octomap: %s', run.stdout.strip().splitlines()[-1] if run.stdout.strip() else '')
        self.assertEqual(run.returncode, 0, run.stdout)
        with open(result) as f:
            ev = json.load(f)
        # Occupied cells where the world has walls (and furniture).
        self.assertGreater(ev['estimated_occupied'], 500)
        self.assertGreater(ev['precision'], 0.8, ev)  # 1.000 measured (5 cm cells, 1 cell tolerance)
        self.assertGreater(ev['recall'], 0.6, ev)  # 0.87-0.92 measured at half real time with 1-2 cores busy

    def check_grid(self, grid, poses):
        self.assertIsNotNone(grid, 'no /map')
        self.assertEqual(grid.header.frame_id, 'map')
        data = np.array(grid.data, dtype=np.int8).reshape(grid.info.height, grid.info.width)
        free = occupied = outside = 0
        for T in poses[len(poses) // 2:]:  # the floor the robot drove on after it first saw it
            x, y = T[0, 3], T[1, 3]
            cx = int(np.floor((x - grid.info.origin.position.x) / grid.info.resolution))
            cy = int(np.floor((y - grid.info.origin.position.y) / grid.info.resolution))
            if not (0 <= cx < grid.info.width and 0 <= cy < grid.info.height):
                outside += 1
                continue
            free += data[cy, cx] == 0
            occupied += data[cy, cx] == 100
        rospy.loginfo('/map %dx%d: path cells free %d, occupied %d, outside %d', grid.info.width,
                      grid.info.height, free, occupied, outside)
        self.assertGreater((data == 0).sum(), 200, 'no free space in /map')
        self.assertGreater((data == 100).sum(), 50, 'no obstacles in /map')
        self.assertGreater(free, 0.6 * len(poses[len(poses) // 2:]), 'the path is not free in /map')
        self.assertEqual(occupied, 0, 'the path crosses occupied cells')

    def check_unwritable(self, tmp):
        map_dir = rospy.get_param('/slam/map_dir')
        blocker = os.path.join(map_dir, 'not_a_dir')
        with open(blocker, 'w') as f:
            f.write('x')
        res = rospy.ServiceProxy('/slam/save_map', SaveMap)('not_a_dir')
        self.assertFalse(res.success)
        self.assertIn('not_a_dir', res.message)
        self.assertEqual(len(res.files), 0)
        self.assertEqual(open(blocker).read(), 'x')
        shutil.rmtree(map_dir, ignore_errors=True)


if __name__ == '__main__':
    rospy.init_node('slam_sim_test')
    rostest.rosrun(PKG, 'slam_sim', SlamSimTest)
