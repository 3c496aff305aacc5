#!/usr/bin/python3
"""Drives the live simulator node with velocity commands and checks that the
odometry, TF and camera topics arrive at their rates and that the robot moved
as commanded (ground truth within 2 cm and 1 degree after 5 s of straight
driving and turning)."""
import math
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

PKG = 'groundfusion_sim'


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


class StampLog(object):
    """Collects header stamps of one topic (thread-safe)."""

    def __init__(self, topic, msg_type):
        self.lock = threading.Lock()
        self.stamps = []
        self.last = None
        self.sub = rospy.Subscriber(topic, msg_type, self.cb, queue_size=100)

    def cb(self, msg):
        with self.lock:
            self.stamps.append(msg.header.stamp.to_sec())
            self.last = msg

    def rate_between(self, t0, t1):
        with self.lock:
            n = len([s for s in self.stamps if t0 <= s <= t1])
        return n / (t1 - t0)


def profile(t, duration, peak, accel):
    """Trapezoidal speed profile within the base's acceleration limits."""
    if t < 0.0 or t > duration:
        return 0.0
    return min(peak, accel * t, accel * (duration - t))


class SimNodeTest(unittest.TestCase):

    def wait_for_clock(self, timeout_s):
        """With /use_sim_time, time is 0 until the simulator's first /clock."""
        deadline = time.monotonic() + timeout_s
        while rospy.Time.now().is_zero():
            if time.monotonic() > deadline or rospy.is_shutdown():
                self.fail('no /clock from the simulator within %.0f s' % timeout_s)
            time.sleep(0.05)

    def wait_for(self, predicate, timeout_s, what):
        deadline = rospy.Time.now() + rospy.Duration(timeout_s)
        while not rospy.is_shutdown() and rospy.Time.now() < deadline:
            if predicate():
                return
            rospy.sleep(0.05)
        self.fail('timed out waiting for ' + what)

    def test_drive_rates_tf_and_motion(self):
        odom = StampLog('/odom', Odometry)
        gt = StampLog('/ground_truth/odom', Odometry)
        rgb = StampLog('/camera/rgb/image_raw', Image)
        depth = StampLog('/camera/depth_registered/image_raw', Image)
        info = StampLog('/camera/rgb/camera_info', CameraInfo)
        pub = rospy.Publisher('/mobile_base/commands/velocity', Twist, queue_size=10)
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)

        self.wait_for_clock(30.0)
        self.wait_for(lambda: gt.last is not None and rgb.last is not None and
                      pub.get_num_connections() > 0, 30.0, 'the simulator topics')
        rospy.sleep(0.5)
        start = gt.last.pose.pose
        start_odom = odom.last.pose.pose
        t_start = rospy.Time.now().to_sec()

        # 2.5 s straight at up to 0.2 m/s, then 2.5 s turning at up to 0.4 rad/s,
        # commanded at 50 Hz; the commanded motion is the integral of what was sent.
        rate = rospy.Rate(50)
        dist = 0.0
        angle = 0.0
        t0 = rospy.Time.now()
        last = t0
        while not rospy.is_shutdown():
            now = rospy.Time.now()
            t = (now - t0).to_sec()
            if t > 5.0:
                break
            cmd = Twist()
            cmd.linear.x = profile(t, 2.5, 0.2, 0.5)
            cmd.angular.z = profile(t - 2.5, 2.5, 0.4, 1.0)
            pub.publish(cmd)
            rate.sleep()
            held = (rospy.Time.now() - now).to_sec()
            dist += cmd.linear.x * held
            angle += cmd.angular.z * held
        pub.publish(Twist())
        rospy.sleep(1.0)  # let the base come to rest
        t_end = rospy.Time.now().to_sec()

        end = gt.last.pose.pose
        yaw0 = yaw_of(start.orientation)
        ex = start.position.x + dist * math.cos(yaw0)
        ey = start.position.y + dist * math.sin(yaw0)
        pos_err = math.hypot(end.position.x - ex, end.position.y - ey)
        yaw_err = abs(wrap(yaw_of(end.orientation) - (yaw0 + angle)))
        rospy.loginfo('commanded %.3f m, %.2f deg; position error %.4f m, yaw error %.3f deg',
                      dist, math.degrees(angle), pos_err, math.degrees(yaw_err))
        self.assertGreater(dist, 0.4)
        self.assertGreater(angle, 0.8)
        self.assertLess(pos_err, 0.02)
        self.assertLess(math.degrees(yaw_err), 1.0)
        self.assertAlmostEqual(end.position.z, 0.0, places=6)

        # Odometry follows the motion (noisy, but far better than 10 cm here).
        eo = odom.last.pose.pose
        odo_dist = math.hypot(eo.position.x - start_odom.position.x,
                              eo.position.y - start_odom.position.y)
        self.assertLess(abs(odo_dist - dist), 0.05)

        # Rates over the driving interval, in simulated time.
        for log, name, hz in ((odom, '/odom', 50.0), (gt, '/ground_truth/odom', 50.0),
                              (rgb, 'rgb', 30.0), (depth, 'depth', 30.0), (info, 'camera_info', 30.0)):
            r = log.rate_between(t_start, t_end)
            rospy.loginfo('%s: %.1f Hz', name, r)
            self.assertGreater(r, 0.9 * hz, name)
            self.assertLess(r, 1.1 * hz, name)

        # Image contents: sizes, encodings and the optical frame.
        img = rgb.last
        self.assertEqual((img.width, img.height, img.encoding), (640, 480, 'rgb8'))
        self.assertEqual(img.header.frame_id, 'camera_rgb_optical_frame')
        self.assertEqual(depth.last.encoding, '16UC1')
        self.assertAlmostEqual(info.last.K[0], 525.0)

        # TF: odometry and the camera mount.
        tf_odom = buf.lookup_transform('odom', 'base_footprint', rospy.Time(0), rospy.Duration(2.0))
        self.assertAlmostEqual(tf_odom.transform.translation.x, eo.position.x, delta=0.02)
        tf_cam = buf.lookup_transform('base_footprint', 'camera_rgb_optical_frame', rospy.Time(0),
                                      rospy.Duration(2.0))
        self.assertAlmostEqual(tf_cam.transform.translation.z, 1.6, delta=0.05)


if __name__ == '__main__':
    rospy.init_node('sim_node_test')
    rostest.rosrun(PKG, 'sim_node_drive', SimNodeTest)
