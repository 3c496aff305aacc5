#!/usr/bin/python3
"""The live fault suite of the SLAM nodelet (docs/reliability.md): odometry
teleports and a gap on the TF, stamps far in the past and in the future,
malformed image data, NaN in the camera matrix, and a failed save over a
previous one. For each: the frame is refused with a message naming the problem
(or, for a teleport, processed without the camera moving), the map keeps its
surfels, the node goes on with the next good frame, and a failed save leaves
the previous one as it was. The frames and the fixture are slam_bad_input's (NodeletFixture)
(wall-clock time, a synthetic surface 2 m away, the camera standing still)."""
import os
import shutil
import time

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from groundfusion_msgs.srv import SaveMap

from slam_bad_input_test import NodeletFixture, camera_info, image

PKG = 'groundfusion_ros'


class FaultTest(NodeletFixture):

    @classmethod
    def setUpClass(cls):
        cls.poses = []
        rospy.Subscriber('/slam/pose', PoseStamped, cls.on_pose, queue_size=100)
        super().setUpClass()

    @classmethod
    def on_pose(cls, msg):
        with cls.lock:
            cls.poses.append((msg.header.stamp, msg.pose.position.x, msg.pose.position.y))

    def pose_at(self, stamp):
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            with self.lock:
                hit = [p for p in self.poses if p[0] == stamp]
            if hit:
                return hit[0]
            time.sleep(0.02)
        self.fail('no pose for the frame at %s' % stamp.to_sec())

    def test_faults(self):
        h = self.good_frames(4)
        surfels = h.surfels
        rejected = h.frames_rejected

        # Odometry teleports (10 m, then back): the camera stands still, so
        # does its pose; the frames are processed (visually across the jump).
        for x in (10.0, 0.0):
            self.__class__.odom_x = x
            time.sleep(0.3)
            for _ in range(3):
                stamp = rospy.Time.now() - rospy.Duration(0.06)
                h = self.send(stamp=stamp)
                self.assertIsNotNone(h)
                self.assertEqual(h.problem, '', h.problem)
                _, px, py = self.pose_at(stamp)
                self.assertLess(abs(px) + abs(py), 0.05, 'the camera moved with the odometry jump to %g' % x)
                time.sleep(0.1)
        self.assertEqual(h.surfels, surfels, 'a teleport grew the map (a second copy of the scene)')

        # An odometry gap: frames refused, named; then the node goes on.
        self.__class__.odom_on = False
        time.sleep(0.5)
        bad = self.send(stamp=rospy.Time.now())
        self.assert_rejected(bad, ['no odometry'], surfels)
        self.__class__.odom_on = True
        time.sleep(0.3)
        self.good_frames(1)

        # Stamps far in the future and in the past.
        bad = self.send(stamp=rospy.Time.now() + rospy.Duration(100.0))
        self.assert_rejected(bad, ['from the future'], surfels)
        bad = self.send(stamp=rospy.Time.now() - rospy.Duration(5.0))
        self.assert_rejected(bad, ['stale frame'], surfels)

        # Malformed image data: fewer bytes than step x height.
        stamp = rospy.Time.now() - rospy.Duration(0.06)
        msg = image(stamp, self.rgb, 'rgb8')
        msg.data = msg.data[:len(msg.data) // 2]
        self.rgb_pub.publish(msg)
        self.depth_pub.publish(image(stamp, self.depth, '32FC1'))
        self.info_pub.publish(camera_info(stamp))
        bad = self.wait_health(stamp)
        self.assert_rejected(bad, ['bytes, expected step x height'], surfels)

        # NaN in the camera matrix.
        stamp = rospy.Time.now() - rospy.Duration(0.06)
        info = camera_info(stamp)
        info.K = [float('nan')] + list(info.K[1:])
        bad = self.send(stamp=stamp, info=info)
        self.assert_rejected(bad, ['camera_info', 'fx'], surfels)

        h = self.good_frames(1)
        self.assertEqual(h.frames_rejected, rejected + 5)

        # A failed save over a previous one leaves the previous one.
        map_dir = rospy.get_param('/slam/map_dir')
        save = rospy.ServiceProxy('/slam/save_map', SaveMap)
        try:
            res = save('run')
            self.assertTrue(res.success, res.message)
            with open(os.path.join(map_dir, 'run', 'map.ply'), 'rb') as f:
                ply = f.read()
            self.good_frames(2)
            os.remove(os.path.join(map_dir, 'run', 'trajectory.txt'))
            os.mkdir(os.path.join(map_dir, 'run', 'trajectory.txt'))  # cannot be replaced
            res = save('run')
            self.assertFalse(res.success)
            self.assertIn('trajectory.txt', res.message)
            with open(os.path.join(map_dir, 'run', 'map.ply'), 'rb') as f:
                self.assertEqual(f.read(), ply, 'the previous map.ply was replaced or lost')
        finally:
            shutil.rmtree(map_dir, ignore_errors=True)


if __name__ == '__main__':
    rospy.init_node('slam_fault_test')
    rostest.rosrun(PKG, 'slam_fault', FaultTest)
