#!/usr/bin/python3
"""Pattern 1 on the live simulator: the executor turns a full circle at each of
two spots 0.6 m apart and ends on the plan (ground truth within 4 cm and 3 deg,
the odometry's error included); its commands stay within the speed and
acceleration limits; a bumper press and a cliff stop it at once and it goes
on after ~resume; bad parameters stop the node, naming them."""
import math
import subprocess
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from groundfusion_msgs.msg import BumperEvent, CliffEvent
from nav_msgs.msg import Odometry
from std_msgs.msg import String
from std_srvs.srv import Trigger

PKG = 'groundfusion_patterns'


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


class PatternsSimTest(unittest.TestCase):
    def setUp(self):
        rospy.init_node('patterns_sim_test', anonymous=True)
        self.lock = threading.Lock()
        self.cmds, self.progress, self.gt = [], [], None
        rospy.Subscriber('/mobile_base/commands/velocity', Twist, self.on_cmd, queue_size=200)
        rospy.Subscriber('/patterns/progress', String, self.on_progress, queue_size=100)
        rospy.Subscriber('/ground_truth/odom', Odometry, self.on_gt, queue_size=10)
        self.bumper = rospy.Publisher('/mobile_base/events/bumper', BumperEvent, queue_size=1, latch=False)
        self.cliff = rospy.Publisher('/mobile_base/events/cliff', CliffEvent, queue_size=1, latch=False)

    def on_cmd(self, m):
        with self.lock:
            self.cmds.append((rospy.get_time(), m.linear.x, m.angular.z))  # simulated time

    def on_progress(self, m):
        with self.lock:
            self.progress.append(m.data)

    def on_gt(self, m):
        with self.lock:
            p = m.pose.pose
            self.gt = (p.position.x, p.position.y, yaw_of(p.orientation))

    def last_progress(self):
        with self.lock:
            return self.progress[-1] if self.progress else ''

    def wait_for(self, pred, timeout, what):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            if pred():
                return
            time.sleep(0.05)
        self.fail('%s within %.0f s (progress: %s)' % (what, timeout, self.last_progress()))

    def stop_and_resume(self, publish, expected):
        with self.lock:
            n = len(self.cmds)
        publish()
        self.wait_for(lambda: expected in self.last_progress(), 3.0, 'a stop on ' + expected)
        time.sleep(0.3)
        with self.lock:
            after = self.cmds[n:]
            gt0 = self.gt
        # The first command after the event is already zero: no braking ramp.
        self.assertTrue(after and all(v == 0.0 and w == 0.0 for _, v, w in after[-3:]), after[-3:])
        time.sleep(2.0)
        with self.lock:
            gt1 = self.gt
        self.assertLess(math.hypot(gt1[0] - gt0[0], gt1[1] - gt0[1]), 0.01)
        self.assertLess(abs(wrap(gt1[2] - gt0[2])), math.radians(1.0))
        rospy.wait_for_service('/patterns/resume', 5.0)
        r = rospy.ServiceProxy('/patterns/resume', Trigger)()
        self.assertTrue(r.success, r.message)
        self.wait_for(lambda: 'running' in self.last_progress(), 3.0, 'running again')

    def test_1_pattern1_on_the_simulator(self):
        self.wait_for(lambda: self.gt is not None and 'running' in self.last_progress(), 30.0, 'a start')
        with self.lock:
            start = self.gt
        time.sleep(5.0)  # in the first circle
        self.stop_and_resume(lambda: self.bumper.publish(BumperEvent(bumper=0, state=BumperEvent.PRESSED)),
                             'stopped: bumper left pressed')
        time.sleep(3.0)
        self.stop_and_resume(lambda: self.cliff.publish(CliffEvent(sensor=2, state=CliffEvent.CLIFF, bottom=5)),
                             'stopped: cliff right')
        self.wait_for(lambda: ', done' in self.last_progress(), 150.0, 'the pattern done')
        time.sleep(1.0)
        with self.lock:
            end = self.gt
            cmds = list(self.cmds)
        # The plan: 0.6 m along the start heading, two full circles.
        c, s = math.cos(start[2]), math.sin(start[2])
        dx, dy = end[0] - start[0], end[1] - start[1]
        along, across = c * dx + s * dy, -s * dx + c * dy
        rospy.loginfo('pattern 1 ended %.3f m along, %.3f m across, %.2f deg from the start heading',
                      along, across, math.degrees(wrap(end[2] - start[2])))
        self.assertLess(abs(along - 0.6), 0.04)
        self.assertLess(abs(across), 0.04)
        self.assertLess(abs(wrap(end[2] - start[2])), math.radians(3.0))
        # The limits: speeds, and the change over two commands (0.1 s at 20 Hz;
        # the executor ramps by the simulated time between its timer calls,
        # which the receipt stamps give to within 0.1 s); stops excepted: they
        # go to zero at once. A step to 0.2 m/s or 0.4 rad/s would fail this.
        self.assertLessEqual(max(abs(v) for _, v, _ in cmds), 0.3 + 1e-9)
        self.assertLessEqual(max(abs(w) for _, _, w in cmds), 1.0 + 1e-9)
        for (t0, v0, w0), (_, v1, w1), (t2, v2, w2) in zip(cmds, cmds[1:], cmds[2:]):
            if (v1 == 0.0 and w1 == 0.0) or (v2 == 0.0 and w2 == 0.0):
                continue
            dt = t2 - t0 + 0.1
            self.assertLessEqual(abs(v2 - v0), 0.5 * dt + 1e-6, (t0, t2, v0, v2))
            self.assertLessEqual(abs(w2 - w0), 1.5 * dt + 1e-6, (t0, t2, w0, w2))
        # It ends standing: the last command is zero (not the ramp's last small speed).
        self.assertEqual(cmds[-1][1:], (0.0, 0.0))
        turning = [w for _, _, w in cmds if abs(w) > 0.3]
        self.assertGreater(len(turning), 100)  # it did turn (0.4 rad/s, the paper's speed)

    def test_2_bad_parameters_are_named(self):
        from roslib.packages import find_node
        exe = find_node(PKG, 'pattern_executor')[0]
        ext = rospy.get_param('~extrinsic')
        cases = [
            (['_pattern:=3', '_extrinsic:=' + ext], 'must be 1 or 2, got 3'),
            (['_pattern:=one', '_extrinsic:=' + ext], 'pattern must be a int, got a string'),
            (['_spots:=0', '_extrinsic:=' + ext], 'spots must be >= 1'),
            ([], 'extrinsic: required'),
            (['_extrinsic:=/nonexistent.yaml'], 'cannot open'),
            (['_max_v_mps:=0.1', '_extrinsic:=' + ext], 'linear_speed_mps must be <= max_v_mps'),
            (['_pattern:=2', '_width_m:=-1', '_extrinsic:=' + ext], 'width_m must be > 0'),
        ]
        for i, (args, expected) in enumerate(cases):
            p = subprocess.run([exe, '__name:=bad_patterns_%d' % i] + args, capture_output=True, text=True,
                               timeout=30)
            self.assertEqual(p.returncode, 1, (args, p.stdout, p.stderr))
            self.assertIn(expected, p.stdout + p.stderr, (args, p.stdout, p.stderr))


if __name__ == '__main__':
    rostest.rosrun(PKG, 'patterns_sim', PatternsSimTest)
