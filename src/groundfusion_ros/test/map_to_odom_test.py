#!/usr/bin/python3
"""map -> odom on a timer (REP-105): in every fusion mode, while frames arrive
at 30 Hz, the transform arrives at 15 Hz or more (simulated time) stamped
within 0.1 s of now; with no frames at all it keeps arriving, with the last
correction."""
import threading
import time
import unittest

import rospy
import rostest
from groundfusion_msgs.msg import TrackingHealth
from groundfusion_msgs.srv import SetFusionMode
from tf2_msgs.msg import TFMessage
from topic_tools.srv import MuxSelect

PKG = 'groundfusion_ros'
MODES = ('adaptive', 'visual', 'odometry', 'fixed', 'tight')
WINDOW_S = 3.0  # simulated seconds measured per mode


class Recorder(object):
    """map -> odom messages (receipt time, stamp, transform) and processed frames."""

    def __init__(self):
        self.lock = threading.Lock()
        self.tf = []
        self.frames = []
        rospy.Subscriber('/tf', TFMessage, self.on_tf, queue_size=100)
        rospy.Subscriber('/slam/health', TrackingHealth, self.on_health, queue_size=100)

    def on_tf(self, msg):
        now = rospy.Time.now().to_sec()
        for t in msg.transforms:
            if t.header.frame_id == 'map' and t.child_frame_id == 'odom':
                tr, q = t.transform.translation, t.transform.rotation
                with self.lock:
                    self.tf.append((now, t.header.stamp.to_sec(), (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w)))

    def on_health(self, msg):
        with self.lock:
            self.frames.append(rospy.Time.now().to_sec())

    def window(self, t0, t1):
        with self.lock:
            return ([r for r in self.tf if t0 <= r[0] < t1], [f for f in self.frames if t0 <= f < t1])


def sleep_sim(seconds):
    end = rospy.Time.now() + rospy.Duration(seconds)
    while not rospy.is_shutdown() and rospy.Time.now() < end:
        rospy.sleep(0.05)


class MapToOdomTest(unittest.TestCase):

    def test_rate_stamp_and_hold(self):
        rec = Recorder()
        rospy.wait_for_service('/slam/set_fusion_mode', timeout=60.0)
        set_mode = rospy.ServiceProxy('/slam/set_fusion_mode', SetFusionMode)
        # Until the nodelet tracks (the simulator's clock, its first frames).
        wall_deadline = time.time() + 60.0
        while not rec.frames and time.time() < wall_deadline:
            time.sleep(0.1)
        self.assertTrue(rec.frames, 'the SLAM nodelet processed no frame')
        for mode in MODES:
            res = set_mode(mode=mode)
            self.assertTrue(res.success, res.message)
            sleep_sim(0.5)  # the switch settles
            t0 = rospy.Time.now().to_sec()
            sleep_sim(WINDOW_S)
            t1 = rospy.Time.now().to_sec()
            tf, frames = rec.window(t0, t1)
            rate = len(tf) / (t1 - t0)
            rospy.loginfo('%s: map -> odom %.1f Hz, %d frames processed in %.1f s', mode, rate, len(frames), t1 - t0)
            self.assertGreater(len(frames), 0, '%s: no frame processed' % mode)
            gaps = sorted(b[1] - a[1] for a, b in zip(tf, tf[1:]))
            rospy.loginfo('%s: stamp gaps median %.3f s, max %.3f s', mode, gaps[len(gaps) // 2], gaps[-1])
            self.assertGreaterEqual(rate, 15.0, '%s: map -> odom at %.1f Hz' % (mode, rate))
            worst = max(abs(stamp - now) for now, stamp, _ in tf)
            self.assertLessEqual(worst, 0.1, '%s: a stamp %.3f s from now' % (mode, worst))

        # No frames any more: camera_info switched off, the simulator goes on.
        rospy.wait_for_service('/gate/mux/select', timeout=10.0)  # topic_tools mux: <ns>/mux/select
        select = rospy.ServiceProxy('/gate/mux/select', MuxSelect)
        select(topic='__none')
        sleep_sim(1.0)
        t0 = rospy.Time.now().to_sec()
        sleep_sim(WINDOW_S)
        t1 = rospy.Time.now().to_sec()
        tf, frames = rec.window(t0, t1)
        self.assertEqual(len(frames), 0, 'frames processed with camera_info switched off')
        rate = len(tf) / (t1 - t0)
        self.assertGreaterEqual(rate, 15.0, 'without frames: map -> odom at %.1f Hz' % rate)
        values = set(v for _, _, v in tf)
        self.assertEqual(len(values), 1, 'without frames map -> odom changed: %s' % sorted(values)[:3])
        # The value held is the one the last processed frame left: the same
        # from shortly after that frame on.
        with rec.lock:
            last_frame = max(rec.frames)
            after = [r for r in rec.tf if last_frame + 0.2 < r[0] < t0]
        self.assertTrue(after, 'no map -> odom between the last frame and the window')
        self.assertEqual(set(v for _, _, v in after), values, 'the held value is not the last correction')
        self.assertLessEqual(max(abs(stamp - now) for now, stamp, _ in tf), 0.1)


if __name__ == '__main__':
    rospy.init_node('map_to_odom_test')
    rostest.rosrun(PKG, 'map_to_odom', MapToOdomTest)
