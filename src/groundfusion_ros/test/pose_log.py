"""Helpers of the rostests that compare the SLAM nodelet's poses with the
simulator's ground truth (slam_sim_test.py, robot_launch_test.py)."""
import bisect
import threading

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped


def matrix(pose):
    """4x4 matrix of a geometry_msgs/Pose."""
    q = pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return T


class PoseLog(object):
    """Every PoseStamped of a topic, by stamp."""

    def __init__(self, topic):
        self.lock = threading.Lock()
        self.stamps, self.poses = [], []
        rospy.Subscriber(topic, PoseStamped, self.cb, queue_size=200)

    def cb(self, msg):
        with self.lock:
            self.stamps.append(msg.header.stamp.to_sec())
            self.poses.append(matrix(msg.pose))

    def snapshot(self):
        with self.lock:
            return list(self.stamps), list(self.poses)

    def nearest(self, t, tol=0.011):
        """The pose whose stamp is nearest t, within tol seconds (else None)."""
        with self.lock:
            i = bisect.bisect_left(self.stamps, t)
            cands = [j for j in (i - 1, i) if 0 <= j < len(self.stamps) and abs(self.stamps[j] - t) <= tol]
            if not cands:
                return None
            return self.poses[min(cands, key=lambda j: abs(self.stamps[j] - t))]


def relative_motion_error(stamps, poses, truth):
    """Compares the estimated camera motion since the first pose that has a
    true pose (truth: a PoseLog) with the true motion. Returns (poses checked,
    worst position error in metres, largest true distance from the start)."""
    first, worst, travelled, checked = None, 0.0, 0.0, 0
    for t, E in zip(stamps, poses):
        G = truth.nearest(t)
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
    return checked, worst, travelled
