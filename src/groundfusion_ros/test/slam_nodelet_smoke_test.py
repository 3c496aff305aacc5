#!/usr/bin/python3
"""Smoke test: the SLAM nodelet loads in a manager, reads config/slam.yaml,
reports its effective parameters on /diagnostics, and unloads cleanly; with
~mutating_services false it offers ~save_map alone."""
import unittest

import rosgraph
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nodelet.srv import NodeletList, NodeletUnload

PKG = 'groundfusion_ros'


class SlamNodeletSmokeTest(unittest.TestCase):

    def wait_for_status(self, timeout_s):
        deadline = rospy.Time.now() + rospy.Duration(timeout_s)
        while not rospy.is_shutdown() and rospy.Time.now() < deadline:
            try:
                msg = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=1.0)
            except rospy.ROSException:
                continue
            for status in msg.status:
                if status.name.startswith('/slam'):
                    return status
        return None

    def test_loads_reads_config_and_unloads(self):
        rospy.wait_for_service('/manager/list', timeout=20.0)
        listed = rospy.ServiceProxy('/manager/list', NodeletList)()
        self.assertIn('/slam', listed.nodelets)

        status = self.wait_for_status(20.0)
        self.assertIsNotNone(status, 'no diagnostics from the SLAM nodelet')
        self.assertEqual(status.level, DiagnosticStatus.OK, status.message)
        values = {kv.key: kv.value for kv in status.values}
        expected = rospy.get_param('~expected')
        for key in ('map_frame', 'odom_frame', 'base_frame', 'extrinsic_source'):
            self.assertEqual(values[key], str(expected[key]), key)
        # The fusion parameters are config/fusion.yaml's (the core's defaults).
        self.assertEqual(values['fusion_mode'], 'adaptive')
        # The launch file overrides one value: the nodelet must report the override.
        self.assertEqual(float(values['diagnostics_period_s']), 0.2)

        # The locked node: ~save_map, but no ~reset, ~set_fusion_mode or dynamic_reconfigure.
        rospy.wait_for_service('/slam_locked/save_map', timeout=20.0)
        services = [name for name, _ in rosgraph.Master('/smoke').getSystemState()[2]]
        for name in ('/slam/reset', '/slam/set_fusion_mode', '/slam/set_parameters'):
            self.assertIn(name, services)
        for name in ('/slam_locked/reset', '/slam_locked/set_fusion_mode', '/slam_locked/set_parameters'):
            self.assertNotIn(name, services)

        unload = rospy.ServiceProxy('/manager/unload_nodelet', NodeletUnload)
        self.assertTrue(unload(name='/slam').success)
        listed = rospy.ServiceProxy('/manager/list', NodeletList)()
        self.assertNotIn('/slam', listed.nodelets)


if __name__ == '__main__':
    rospy.init_node('slam_nodelet_smoke_test')
    rostest.rosrun(PKG, 'slam_nodelet_smoke', SlamNodeletSmokeTest)
