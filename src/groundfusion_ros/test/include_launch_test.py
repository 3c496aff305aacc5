#!/usr/bin/python3
"""The package's launch file included from another launch file
(include_launch.test): inside <group ns="robot">, manager my_manager, the camera
on /my_cam/... through the includer's remaps and an argument, map frame
robot_map. Checks: the nodelet is loaded into /robot/my_manager, the manager
subscribes to the /my_cam topics (and nothing to the default /camera ones),
/robot/slam/pose follows the ground truth's motion within 5 cm over 12 s,
robot_map -> odom is on /tf, the grid is on /robot/grid, the diagnostics
report the frames and the configuration read from config/."""
import threading
import time
import unittest

import rosgraph
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import OccupancyGrid
from nodelet.srv import NodeletList
from pose_log import PoseLog, relative_motion_error

PKG = 'groundfusion_ros'


class IncludeLaunchTest(unittest.TestCase):

    def test_included_launch_runs_the_slam(self):
        rospy.wait_for_service('/robot/my_manager/list', timeout=60.0)
        listed = rospy.ServiceProxy('/robot/my_manager/list', NodeletList)()
        self.assertIs(rospy.get_param('/robot/slam/loop_closure'), True)
        self.assertIn('/robot/slam', listed.nodelets)

        est = PoseLog('/robot/slam/pose')
        gt = PoseLog('/ground_truth/camera_pose')
        values = {}
        lock = threading.Lock()

        def on_diag(msg):
            for status in msg.status:
                if status.name.startswith('/robot/slam'):
                    with lock:
                        values.update({kv.key: kv.value for kv in status.values})
        rospy.Subscriber('/diagnostics', DiagnosticArray, on_diag, queue_size=10)
        grids = []
        rospy.Subscriber('/robot/grid', OccupancyGrid, lambda m: grids.append(m.header.frame_id), queue_size=2)
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)

        deadline = time.monotonic() + 90.0
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            with est.lock:
                if est.stamps:
                    break
            time.sleep(0.1)
        with est.lock:
            self.assertTrue(est.stamps, 'no /robot/slam/pose within 90 s')
        time.sleep(12.0)

        # Who subscribes to what: the manager process (the nodelet's host) on the
        # user's names, nobody on the defaults.
        _, subscribers, _ = rosgraph.Master('/include_launch_test').getSystemState()
        subs = {topic: nodes for topic, nodes in subscribers}
        for topic in ('/my_cam/rgb/image_raw', '/my_cam/depth_registered/image_raw', '/my_cam/rgb/camera_info'):
            self.assertIn('/robot/my_manager', subs.get(topic, []), '%s: subscribers %s' % (topic, subs.get(topic)))
        for topic in ('/camera/rgb/image_raw', '/robot/camera/rgb/image_raw', '/camera/rgb/camera_info',
                      '/robot/camera/rgb/camera_info', '/robot/camera/depth_registered/image_raw'):
            self.assertNotIn(topic, subs, '%s is subscribed: %s' % (topic, subs.get(topic)))

        tf = buf.lookup_transform('robot_map', 'odom', rospy.Time(0), rospy.Duration(5.0))
        self.assertIsNotNone(tf)
        with lock:
            self.assertEqual(values.get('map_frame'), 'robot_map', values)
            self.assertEqual(values.get('loop_closure'), 'on', values)
            self.assertGreater(int(values.get('loop_keyframes', '0')), 0, values)
            self.assertTrue(values.get('fusion_config', '').endswith('config/fusion.yaml'), values)
            self.assertTrue(values.get('tracking_config', '').endswith('config/tracking.yaml'), values)
        stamps, poses = est.snapshot()
        checked, worst, travelled = relative_motion_error(stamps, poses, gt)
        rospy.loginfo('include_launch: %d poses checked over %.1f s, camera moved up to %.2f m, worst error %.3f m',
                      checked, stamps[-1] - stamps[0], travelled, worst)
        self.assertGreater(checked, 20)
        self.assertGreater(travelled, 0.3)
        self.assertLess(worst, 0.05)
        # The grid (every octomap_period_s, 5 s) on the includer's topic, in its map frame.
        deadline = time.monotonic() + 20.0
        while not grids and time.monotonic() < deadline:
            time.sleep(0.2)
        self.assertTrue(grids, 'nothing on /robot/grid')
        self.assertEqual(grids[-1], 'robot_map')


if __name__ == '__main__':
    rospy.init_node('include_launch_test')
    rostest.rosrun(PKG, 'include_launch', IncludeLaunchTest)
