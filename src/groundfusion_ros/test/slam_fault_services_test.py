#!/usr/bin/python3
"""Two faults of the fault suite against the live nodelet, written so that they
also run against the service of the code before map_dir (its request field was
`directory`): both failed there (the map written into a nested folder outside
any map folder; ~path re-sent with every frame) and pass now.
 - save_map with an absolute path outside ~map_dir writes nothing anywhere;
 - ~path is published at most once per path_publish_period_s, not per frame.
Same harness as slam_bad_input_test.py: synthetic frames at 10 Hz."""
import os
import shutil
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from nav_msgs.msg import Path
from groundfusion_msgs.srv import SaveMap

from slam_bad_input_test import BadInputTest


class FaultServices(BadInputTest):
    def test_bad_input_services_and_standalone(self):
        pass  # slam_bad_input runs it; only the harness is shared

    def test_save_outside_the_map_dir_writes_nothing(self):
        self.good_frames(10)
        outside = tempfile.mkdtemp(prefix='gf_outside_')
        target = os.path.join(outside, 'nested', 'elsewhere')
        rospy.wait_for_service('/slam/save_map', 10.0)
        save = rospy.ServiceProxy('/slam/save_map', SaveMap)
        req = SaveMap._request_class()
        if hasattr(req, 'directory'):
            req.directory = target
        else:
            req.name = target
        try:
            res = save(req)
            rospy.loginfo('save outside: save_map(%s) answered %s', target, str(res).replace('\n', ' '))
        except rospy.ServiceException as e:
            rospy.loginfo('save outside: save_map(%s) failed: %s', target, e)
        written = []
        for root, _, files in os.walk(outside):
            written += [os.path.join(root, f) for f in files]
        shutil.rmtree(outside)
        self.assertEqual(written, [], 'save_map wrote outside the map folder: %s' % written)

    def test_path_is_not_resent_every_frame(self):
        msgs = []
        lock = threading.Lock()

        def on_path(m):
            with lock:
                msgs.append(len(m.poses))
        rospy.Subscriber('/slam/path', Path, on_path, queue_size=100)
        time.sleep(1.0)
        t0 = time.monotonic()
        self.good_frames(30)
        dt = time.monotonic() - t0
        time.sleep(0.5)
        with lock:
            n, poses = len(msgs), list(msgs)
        rospy.loginfo('path: %d ~path messages in %.1f s for 30 frames, poses %s', n, dt, poses[-5:])
        self.assertLessEqual(n, dt + 2, '~path re-sent %d times in %.1f s (every frame)' % (n, dt))


if __name__ == '__main__':
    rospy.init_node('slam_fault_services_test')
    rostest.rosrun('groundfusion_ros', 'slam_fault_services', FaultServices)
