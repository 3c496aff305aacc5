#!/usr/bin/python3
"""launch/robot.launch with the simulator standing in for the drivers, in
wall-clock time: the SLAM nodelet takes the extrinsic from the calibration
YAML (not from TF), tracks, and its camera motion over 12 s follows the ground
truth within 5 cm; map -> odom is on /tf."""
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from pose_log import PoseLog, relative_motion_error

PKG = 'groundfusion_ros'


class RobotLaunchTest(unittest.TestCase):

    def test_robot_launch_tracks(self):
        self.assertFalse(rospy.get_param('/use_sim_time', False), 'robot.launch must run in wall-clock time')
        est = PoseLog('/slam/pose')
        gt = PoseLog('/ground_truth/camera_pose')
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
        stamps, poses = est.snapshot()
        checked, worst, travelled = relative_motion_error(stamps, poses, gt)
        rospy.loginfo('robot.launch: %d poses checked over %.1f s, camera moved up to %.2f m, worst error '
                      '%.3f m, extrinsic from %s', checked, stamps[-1] - stamps[0], travelled, worst, source)
        self.assertGreater(checked, 20)
        self.assertGreater(travelled, 0.3)
        self.assertLess(worst, 0.05)


if __name__ == '__main__':
    rospy.init_node('robot_launch_test')
    rostest.rosrun(PKG, 'robot_launch', RobotLaunchTest)
