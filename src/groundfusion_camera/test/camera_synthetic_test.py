#!/usr/bin/python3
"""The camera nodelet with the synthetic source: the openni2_launch topics with
their encodings, sizes, frames and camera_info (from a YAML), about 30 Hz, stamps
mapped onto ROS time, the camera TF frames, Bayer colour debayered to the right
colours, unregistered depth on depth/, lost frames counted, an unplug recovered."""
import collections
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import CameraInfo, Image

PKG = 'groundfusion_camera'
BARS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255)]


class Recorder:
    """Counts the messages of a topic and keeps the last ones with their arrival times."""

    def __init__(self, topic, cls, keep=60):
        self.lock = threading.Lock()
        self.count = 0
        self.msgs = collections.deque(maxlen=keep)
        self.sub = rospy.Subscriber(topic, cls, self.on_msg, queue_size=100, buff_size=2 ** 24)

    def on_msg(self, msg):
        with self.lock:
            self.count += 1
            self.msgs.append((rospy.Time.now(), msg))

    def snapshot(self):
        with self.lock:
            return list(self.msgs)

    def received(self):
        with self.lock:
            return self.count

    def close(self):
        self.sub.unregister()


class CameraSyntheticTest(unittest.TestCase):

    def wait_for(self, condition, timeout_s, what):
        deadline = time.time() + timeout_s
        while time.time() < deadline and not rospy.is_shutdown():
            if condition():
                return
            time.sleep(0.05)
        self.fail('timed out waiting for ' + what)

    def test_topics_encodings_camera_info_rate_and_tf(self):
        rgb = Recorder('/camera/rgb/image_raw', Image)
        rgb_info = Recorder('/camera/rgb/camera_info', CameraInfo)
        depth = Recorder('/camera/depth_registered/image_raw', Image)
        depth_info = Recorder('/camera/depth_registered/camera_info', CameraInfo)
        recorders = [rgb, rgb_info, depth, depth_info]
        self.addCleanup(lambda: [r.close() for r in recorders])
        self.wait_for(lambda: rgb.received() > 5 and depth.received() > 5, 30.0, 'images')
        # Rate over 3 s.
        n0, d0, t0 = rgb.received(), depth.received(), time.time()
        time.sleep(3.0)
        dt = time.time() - t0
        rgb_hz, depth_hz = (rgb.received() - n0) / dt, (depth.received() - d0) / dt
        self.assertGreater(rgb_hz, 26.0)
        self.assertLess(rgb_hz, 34.0)
        self.assertGreater(depth_hz, 26.0)
        self.assertLess(depth_hz, 34.0)

        arrived, img = rgb.snapshot()[-1]
        self.assertEqual(img.encoding, 'rgb8')
        self.assertEqual((img.width, img.height, img.step), (640, 480, 1920))
        self.assertEqual(img.header.frame_id, 'camera_rgb_optical_frame')
        _, d = depth.snapshot()[-1]
        self.assertEqual(d.encoding, '16UC1')
        self.assertEqual((d.width, d.height, d.step), (640, 480, 1280))
        self.assertEqual(d.header.frame_id, 'camera_rgb_optical_frame')  # registered: the colour camera's
        values = np.frombuffer(d.data, dtype=np.uint16).reshape(480, 640)
        self.assertEqual(int(values[10, 300]), 2000)  # the wall at 2 m, in mm
        self.assertEqual(int(values[240, 3]), 0)      # no reading

        # Stamps: increasing, before their arrival, within the synthetic latency (10 ms) + jitter.
        stamps = [m.header.stamp.to_sec() for _, m in rgb.snapshot()]
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])), 'rgb stamps not increasing')
        for arrival, m in rgb.snapshot()[-30:]:
            lag = (arrival - m.header.stamp).to_sec()
            self.assertGreater(lag, 0.0)
            self.assertLess(lag, 0.2)
        # Colour is captured 4 ms after depth (the synthetic's unsynchronised sensors).
        depth_stamps = [m.header.stamp.to_sec() for _, m in depth.snapshot()[-40:]]
        matched = [m for _, m in rgb.snapshot()[-20:]
                   if any(abs(m.header.stamp.to_sec() - ds - 0.004) < 0.0005 for ds in depth_stamps)]
        self.assertGreater(len(matched), 15)

        # camera_info: from the YAML for colour and registered depth, same stamps as the images.
        _, info = rgb_info.snapshot()[-1]
        self.assertAlmostEqual(info.K[0], 517.3)
        self.assertAlmostEqual(info.K[5], 255.3)
        self.assertEqual(info.distortion_model, 'plumb_bob')
        self.assertAlmostEqual(info.D[0], 0.2624)
        self.assertEqual(info.header.frame_id, 'camera_rgb_optical_frame')
        self.assertIn(info.header.stamp, [m.header.stamp for _, m in rgb.snapshot()])
        _, dinfo = depth_info.snapshot()[-1]
        self.assertAlmostEqual(dinfo.K[0], 517.3)

        # TF: openni2_launch's frames.
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        t = buf.lookup_transform('camera_link', 'camera_rgb_optical_frame', rospy.Time(0), rospy.Duration(10.0))
        self.assertAlmostEqual(t.transform.translation.y, -0.045)
        q = t.transform.rotation
        self.assertAlmostEqual(q.x, -0.5)
        self.assertAlmostEqual(q.y, 0.5)
        self.assertAlmostEqual(q.z, -0.5)
        self.assertAlmostEqual(q.w, 0.5)
        t = buf.lookup_transform('camera_link', 'camera_depth_optical_frame', rospy.Time(0), rospy.Duration(5.0))
        self.assertAlmostEqual(t.transform.translation.y, -0.02)

        # Diagnostics: streaming, OK.
        msg = None
        deadline = time.time() + 10.0
        while time.time() < deadline:
            arr = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=5.0)
            mine = [s for s in arr.status if s.name.startswith('/camera/driver')]
            if mine:
                msg = mine[0]
                break
        self.assertIsNotNone(msg)
        self.assertEqual(msg.level, DiagnosticStatus.OK, msg.message)
        v = {kv.key: kv.value for kv in msg.values}
        self.assertEqual(v['state'], 'streaming')
        self.assertEqual(v['depth_registered'], 'true')
        self.assertGreater(float(v['publish_rate_hz']), 20.0)

    def test_bayer_unregistered_lost_frames_and_unplug(self):
        rgb = Recorder('/camera2/rgb/image_raw', Image)
        depth = Recorder('/camera2/depth/image_raw', Image)
        depth_info = Recorder('/camera2/depth/camera_info', CameraInfo)
        registered = Recorder('/camera2/depth_registered/image_raw', Image)
        recorders = [rgb, depth, depth_info, registered]
        self.addCleanup(lambda: [r.close() for r in recorders])
        self.wait_for(lambda: rgb.received() > 3 and depth.received() > 3, 30.0, 'camera2 images')
        # Unregistered depth: on depth/, in the depth optical frame, with the depth camera's info.
        _, d = depth.snapshot()[-1]
        self.assertEqual(d.header.frame_id, 'camera_depth_optical_frame')
        self.wait_for(lambda: depth_info.snapshot(), 10.0, 'depth camera_info')
        self.assertAlmostEqual(depth_info.snapshot()[-1][1].K[0], 580.5)
        self.assertEqual(registered.received(), 0)

        # Bayer debayered: the bars left to right in their order (red, green, blue, yellow,
        # cyan, magenta); red and blue swapped would reverse it.
        _, img = rgb.snapshot()[-1]
        self.assertEqual(img.encoding, 'rgb8')
        row = np.frombuffer(img.data, dtype=np.uint8).reshape(480, 640, 3)[240]
        seq = []
        for u in range(4, 636):
            c = tuple(int(x) for x in row[u])
            if c in BARS and (not seq or seq[-1] != BARS.index(c)):
                seq.append(BARS.index(c))
        self.assertGreater(len(seq), 10, seq)
        for a, b in zip(seq, seq[1:]):
            self.assertEqual(b, (a + 1) % 6, 'bar order %s' % seq)
        pure = sum(1 for u in range(640) if tuple(int(x) for x in row[u]) in BARS)
        self.assertGreater(pure, 560)

        # Lost frames counted, an unplug every 45 frames recovered (0.5 s retry).
        def diag():
            arr = rospy.wait_for_message('/diagnostics', DiagnosticArray, timeout=5.0)
            mine = [s for s in arr.status if s.name.startswith('/camera2/driver')]
            return {kv.key: kv.value for kv in mine[0].values} if mine else None
        deadline = time.time() + 30.0
        v = None
        while time.time() < deadline:
            v = diag()
            if v and int(v['streams_lost']) >= 1 and int(v['opens']) >= 2 and int(v['frames_dropped']) >= 3:
                break
        self.assertIsNotNone(v)
        self.assertGreaterEqual(int(v['streams_lost']), 1, v)
        self.assertGreaterEqual(int(v['opens']), 2, v)
        self.assertGreaterEqual(int(v['frames_dropped']), 3, v)
        self.assertIn('unplugged', v['last_error'])
        # Still streaming afterwards.
        n = rgb.received()
        self.wait_for(lambda: rgb.received() > n + 10, 10.0, 'images after the reconnect')


if __name__ == '__main__':
    rospy.init_node('camera_synthetic_test')
    rostest.rosrun(PKG, 'camera_synthetic', CameraSyntheticTest)
