#!/usr/bin/python3
"""No camera here: the openni2 and freenect camera nodelets report "no device" in
the log and on /diagnostics, retry every retry_period_s (the attempt counts grow),
and the nodelet manager they share stays up; one can be unloaded while retrying
and the other goes on. A nodelet with a bad backend names it and stays inert."""
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nodelet.srv import NodeletList, NodeletUnload
from rosgraph_msgs.msg import Log

PKG = 'groundfusion_camera'


class CameraNoDeviceTest(unittest.TestCase):

    def setUp(self):
        self.lock = threading.Lock()
        self.status = {}   # nodelet name -> list of (time, DiagnosticStatus)
        self.logs = []
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('/rosout', Log, self.on_log, queue_size=200)

    def on_diagnostics(self, msg):
        with self.lock:
            for s in msg.status:
                self.status.setdefault(s.name.split(':')[0], []).append((time.time(), s))

    def on_log(self, msg):
        with self.lock:
            self.logs.append(msg)

    def wait_for(self, condition, timeout_s, what):
        deadline = time.time() + timeout_s
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                if condition():
                    return
            time.sleep(0.05)
        self.fail('timed out waiting for ' + what)

    def latest(self, name):
        entries = self.status.get(name, [])
        return entries[-1][1] if entries else None

    @staticmethod
    def values(status):
        return {kv.key: kv.value for kv in status.values}

    def attempts(self, name):
        s = self.latest(name)
        return int(self.values(s)['open_attempts']) if s and 'open_attempts' in self.values(s) else 0

    def test_no_device_is_named_retried_and_the_manager_survives(self):
        rospy.wait_for_service('/manager/list', timeout=30.0)
        listed = rospy.ServiceProxy('/manager/list', NodeletList)().nodelets
        for name in ('/camera_openni2', '/camera_freenect', '/camera_bad'):
            self.assertIn(name, listed)

        for name, backend in (('/camera_openni2', 'openni2'), ('/camera_freenect', 'freenect')):
            # Retries on the timer: the attempts grow (0.5 s period).
            self.wait_for(lambda: self.attempts(name) >= 2, 30.0, name + ' retrying')
            first = self.attempts(name)
            t0 = time.time()
            self.wait_for(lambda: self.attempts(name) >= first + 4, 20.0, name + ' retrying on')
            rate = (self.attempts(name) - first) / (time.time() - t0)
            self.assertLess(rate, 3.0, name + ' retries faster than every retry_period_s')
            s = self.latest(name)
            self.assertEqual(s.level, DiagnosticStatus.ERROR, s.message)
            self.assertIn('no device', s.message)
            self.assertIn('retrying every 0.5 s', s.message)
            v = self.values(s)
            self.assertEqual(v['backend'], backend)
            self.assertEqual(v['state'], 'waiting')
            self.assertEqual(v['opens'], '0')
            # The log says it too, naming the backend.
            with self.lock:
                said = [m.msg for m in self.logs if m.level >= Log.ERROR and
                        ('camera (%s)' % backend) in m.msg and 'no device' in m.msg and 'retrying' in m.msg]
            self.assertTrue(said, 'no "no device ... retrying" error from the %s nodelet in /rosout' % backend)

        # The bad nodelet: named, inert, on /diagnostics.
        s = self.latest('/camera_bad')
        self.assertIsNotNone(s)
        self.assertEqual(s.level, DiagnosticStatus.ERROR)
        self.assertIn('backend', s.message)
        self.assertIn('kinect2', s.message)

        # Unload the OpenNI2 nodelet while it retries: clean; the freenect one goes on.
        unload = rospy.ServiceProxy('/manager/unload_nodelet', NodeletUnload)
        self.assertTrue(unload(name='/camera_openni2').success)
        before = self.attempts('/camera_freenect')
        self.wait_for(lambda: self.attempts('/camera_freenect') >= before + 3, 20.0, 'freenect retrying on')
        listed = rospy.ServiceProxy('/manager/list', NodeletList)().nodelets
        self.assertNotIn('/camera_openni2', listed)
        self.assertIn('/camera_freenect', listed)


if __name__ == '__main__':
    rospy.init_node('camera_no_device_test')
    rostest.rosrun(PKG, 'camera_no_device', CameraNoDeviceTest)
