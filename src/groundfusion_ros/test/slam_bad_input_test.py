#!/usr/bin/python3
"""Bad input on every subscribed topic of the SLAM nodelet: a wrong encoding, a
colour / depth size mismatch, an uncalibrated and a missing camera_info, TF
unavailable, time going backwards. Each gives an error naming the problem (on
/rosout, throttled, and in the ~health message), the nodelet stays up and the
map is unchanged. Also: save to an unwritable directory, reset, set_fusion_mode,
dynamic_reconfigure (a contradictory update is refused), and the standalone
node. Synthetic frames: a wavy textured surface 1.5-2.5 m away, fixed seed."""
import os
import shutil
import tempfile
import threading
import time
import unittest

import dynamic_reconfigure.client
import numpy as np
import rospy
import rostest
import tf2_ros
import yaml
from geometry_msgs.msg import TransformStamped
from groundfusion_msgs.msg import TrackingHealth
from groundfusion_msgs.srv import SaveMap, SetFusionMode
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger

PKG = 'groundfusion_ros'
W, H, F = 640, 480, 525.0


def make_scene():
    rng = np.random.RandomState(7)
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    depth = (2.0 + 0.3 * np.sin(u / 37.0) * np.cos(v / 29.0) + 0.2 * np.sin((u + v) / 71.0)).astype(np.float32)
    noise = rng.rand(H // 8 + 1, W // 8 + 1)
    tex = np.kron(noise, np.ones((8, 8)))[:H, :W]
    grey = (40 + 180 * (0.5 + 0.5 * np.sin(u / 13.0) * np.cos(v / 11.0)) * 0.5 + 90 * tex).clip(0, 255)
    rgb = np.stack([grey, grey * 0.8, grey * 0.6], axis=-1).astype(np.uint8)
    return rgb, depth


def image(stamp, arr, encoding, frame='camera_rgb_optical_frame'):
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.height, msg.width = arr.shape[0], arr.shape[1]
    msg.encoding = encoding
    msg.step = arr.strides[0]
    msg.data = arr.tobytes()
    return msg


def camera_info(stamp, width=W, height=H, fx=F):
    info = CameraInfo()
    info.header.stamp, info.header.frame_id = stamp, 'camera_rgb_optical_frame'
    info.width, info.height = width, height
    info.K = [fx, 0.0, (width - 1) / 2.0, 0.0, fx, (height - 1) / 2.0, 0.0, 0.0, 1.0]
    info.P = [fx, 0.0, (width - 1) / 2.0, 0.0, 0.0, fx, (height - 1) / 2.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


class NodeletFixture(unittest.TestCase):
    """The nodelet of the .test file fed by the test: frames published here,
    odometry on TF (identity, its x in odom_x), health and /rosout recorded."""
    odom_x = 0.0  # the odometry's x on TF (m)

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.health = []
        cls.logs = []
        rospy.Subscriber('/slam/health', TrackingHealth, cls.on_health, queue_size=100)
        rospy.Subscriber('/rosout', Log, cls.on_log, queue_size=200)
        cls.rgb_pub = rospy.Publisher('/camera/rgb/image_raw', Image, queue_size=5)
        cls.depth_pub = rospy.Publisher('/camera/depth_registered/image_raw', Image, queue_size=5)
        cls.info_pub = rospy.Publisher('/camera/rgb/camera_info', CameraInfo, queue_size=5)
        cls.static_tf = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id, t.child_frame_id = 'base_footprint', 'camera_rgb_optical_frame'
        t.transform.translation.z = 1.0
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = \
            -0.5, 0.5, -0.5, 0.5
        cls.static_tf.sendTransform(t)
        cls.odom_on = True
        cls.tf = tf2_ros.TransformBroadcaster()
        cls.stop = False
        cls.odom_thread = threading.Thread(target=cls.odom_loop)
        cls.odom_thread.start()
        cls.rgb, cls.depth = make_scene()
        deadline = time.monotonic() + 20.0
        # The nodelet (in /manager) subscribed to the images and to /tf (the
        # odometry; the standalone node's /tf subscription does not count), so
        # the first good frame finds odom -> base_footprint on a loaded machine.
        def manager_on_tf():
            return any(getattr(c, 'endpoint_id', '') == '/manager' for c in cls.tf.pub_tf.impl.connections)
        while (cls.rgb_pub.get_num_connections() == 0 or cls.info_pub.get_num_connections() == 0 or
               not manager_on_tf()):
            if time.monotonic() > deadline:
                raise RuntimeError('the SLAM nodelet did not subscribe to the images and /tf')
            time.sleep(0.1)
        time.sleep(1.0)

    @classmethod
    def tearDownClass(cls):
        cls.stop = True
        cls.odom_thread.join()

    @classmethod
    def odom_loop(cls):
        while not cls.stop and not rospy.is_shutdown():
            if cls.odom_on:
                t = TransformStamped()
                t.header.stamp = rospy.Time.now()
                t.header.frame_id, t.child_frame_id = 'odom', 'base_footprint'
                t.transform.translation.x = cls.odom_x  # 0; slam_fault's teleports move it
                t.transform.rotation.w = 1.0
                cls.tf.sendTransform(t)
            time.sleep(0.02)

    @classmethod
    def on_health(cls, msg):
        with cls.lock:
            cls.health.append(msg)

    @classmethod
    def on_log(cls, msg):
        # The nodelet logs under its manager's node name (/manager).
        with cls.lock:
            cls.logs.append((msg.name, msg.level, msg.msg))

    def send(self, stamp=None, rgb=None, depth=None, rgb_enc='rgb8', depth_enc='32FC1', info=None,
             send_info=True):
        """Publishes one frame and returns the health message it produced (or None)."""
        stamp = stamp or (rospy.Time.now() - rospy.Duration(0.06))
        with self.lock:
            n = len(self.health)
        self.rgb_pub.publish(image(stamp, self.rgb if rgb is None else rgb, rgb_enc))
        self.depth_pub.publish(image(stamp, self.depth if depth is None else depth, depth_enc))
        if send_info:
            self.info_pub.publish(info or camera_info(stamp))
        return self.wait_health(stamp, n)

    def wait_health(self, stamp, first=0):
        """The health message of the frame stamped `stamp` (among those from
        index `first` on), or None after 10 s."""
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            with self.lock:
                for h in self.health[first:]:
                    if h.header.stamp == stamp:
                        return h
            time.sleep(0.02)
        return None

    def good_frames(self, n):
        last = None
        for _ in range(n):
            last = self.send()
            self.assertIsNotNone(last, 'no health for a good frame')
            self.assertEqual(last.problem, '', last.problem)
            time.sleep(0.1)
        return last

    def assert_rejected(self, h, words, surfels):
        self.assertIsNotNone(h, 'no health message for the bad frame')
        for w in words:
            self.assertIn(w, h.problem)
        self.assertEqual(h.surfels, surfels, 'the map changed')
        self.assertFalse(h.fused)

    def logged(self, word):
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            with self.lock:
                hits = [m for n, lvl, m in self.logs if n == '/manager' and lvl >= Log.ERROR and word in m]
            if hits:
                return hits
            time.sleep(0.05)
        with self.lock:
            rospy.logerr('no error with %r; logs seen: %s', word, sorted(set((n, lvl) for n, lvl, _ in self.logs)))
        return []



class BadInputTest(NodeletFixture):

    def test_bad_input_services_and_standalone(self):
        # Start-up: a frame that comes before the base's odometry has reached
        # TF is a wait (a warning, frames_waiting_for_odometry), not bad input.
        self.__class__.odom_on = False
        time.sleep(0.3)
        h = self.send(stamp=rospy.Time.now())
        self.assertIsNotNone(h, 'no health message for the frame before the odometry')
        self.assertIn('waiting for odometry', h.problem)
        self.assertEqual((h.frames_processed, h.frames_rejected, h.frames_waiting_for_odometry), (0, 0, 1))
        with self.lock:
            errors = [m for n, lvl, m in self.logs if n == '/manager' and lvl >= Log.ERROR]
        self.assertEqual(errors, [], 'errors logged at start-up')
        self.__class__.odom_on = True
        time.sleep(0.3)

        h = self.good_frames(4)
        surfels = h.surfels
        self.assertGreater(surfels, 1000)
        self.assertEqual(h.frames_processed, 4)

        # Wrong encodings (colour and depth), sent repeatedly: throttled errors.
        for _ in range(8):
            bad = self.send(rgb=self.rgb[:, :, 0].copy(), rgb_enc='mono16')
        self.assert_rejected(bad, ["'mono16'", 'encoding'], surfels)
        hits = self.logged("'mono16'")
        self.assertGreaterEqual(len(hits), 1)
        self.assertLessEqual(len(hits), 3, 'errors are not throttled: %d' % len(hits))
        bad = self.send(depth=(self.depth * 1000).astype(np.uint8), depth_enc='8UC1')
        self.assert_rejected(bad, ["'8UC1'", 'depth'], surfels)
        self.assertTrue(self.logged("'8UC1'"))

        # Colour / depth size mismatch.
        bad = self.send(depth=self.depth[::2, ::2].copy())
        self.assert_rejected(bad, ['size mismatch', '640x480', '320x240'], surfels)
        self.assertTrue(self.logged('size mismatch'))

        # Uncalibrated camera_info (K = 0).
        info = camera_info(rospy.Time.now())
        info.K = [0.0] * 9
        stamp = rospy.Time.now() - rospy.Duration(0.06)
        info.header.stamp = stamp
        bad = self.send(stamp=stamp, info=info)
        self.assert_rejected(bad, ['camera_info'], surfels)
        self.assertTrue(self.logged('camera_info'))

        # Missing camera_info: colour and depth keep coming, nothing synchronises.
        for _ in range(15):
            stamp = rospy.Time.now() - rospy.Duration(0.06)
            self.rgb_pub.publish(image(stamp, self.rgb, 'rgb8'))
            self.depth_pub.publish(image(stamp, self.depth, '32FC1'))
            time.sleep(0.2)
        self.assertTrue(self.logged('nothing on camera_info (/camera/rgb/camera_info)'))

        # TF unavailable: the odometry stops.
        self.__class__.odom_on = False
        time.sleep(0.3)
        bad = self.send(stamp=rospy.Time.now())
        self.assert_rejected(bad, ['no odometry', 'odom -> base_footprint'], surfels)
        self.assertTrue(self.logged('no odometry'))
        self.__class__.odom_on = True
        time.sleep(0.3)

        # Time going backwards (0.5 s before the last processed frame).
        with self.lock:
            last_ok = [x for x in self.health if not x.problem][-1].header.stamp
        bad = self.send(stamp=last_ok - rospy.Duration(0.5))
        self.assert_rejected(bad, ['time going backwards'], surfels)
        self.assertTrue(self.logged('time going backwards'))
        # A frame 5 s old with a bad encoding, then a good one as old: each is
        # dropped with a warning, never a reset (the map keeps its surfels).
        bad = self.send(stamp=last_ok - rospy.Duration(5.0), rgb=self.rgb[:, :, 0].copy(), rgb_enc='mono16')
        self.assert_rejected(bad, ["'mono16'"], surfels)
        bad = self.send(stamp=last_ok - rospy.Duration(5.0))
        self.assert_rejected(bad, ['stale frame'], surfels)

        # Still up: a good frame is processed again.
        h = self.good_frames(1)
        self.assertEqual(h.frames_processed, 5)
        self.assertEqual(h.frames_rejected, 15)  # 8 + 7 bad frames above

        self.check_services()
        # The standalone node runs the same nodelet with its own names.
        rospy.wait_for_service('/slam_standalone/save_map', timeout=20.0)
        rospy.wait_for_service('/slam_standalone/set_fusion_mode', timeout=5.0)
        self.check_defaults_are_fusion_yamls()

    def check_defaults_are_fusion_yamls(self):
        # The standalone node was started without any parameter file: it runs
        # config/fusion.yaml's fusion, and so do dynamic_reconfigure's defaults.
        from groundfusion_ros.cfg import SlamFusionConfig
        with open(rospy.get_param('~fusion_yaml')) as f:
            shipped = yaml.safe_load(f)['fusion']
        live = dynamic_reconfigure.client.Client('/slam_standalone', timeout=10.0).get_configuration(timeout=5.0)
        for key, name in (('fusion_mode', 'mode'), ('balance_scale', 'balance_scale'),
                          ('fixed_weight', 'fixed_weight'), ('weight_min', 'weight_min'),
                          ('weight_max', 'weight_max'), ('planar_weight', 'planar_weight')):
            self.assertEqual(live[key], shipped[name], key)
            self.assertEqual(SlamFusionConfig.defaults[key], shipped[name], key)

    def check_services(self):
        # Saves go into ~map_dir alone: a name that is a path, '..' or hidden is
        # refused by name and nothing is written anywhere; an unwritable folder
        # is an error in the response, no file.
        map_dir = rospy.get_param('/slam/map_dir')
        os.makedirs(map_dir, exist_ok=True)
        outside = tempfile.mkdtemp(prefix='slam_bad_input_outside_')
        try:
            save = rospy.ServiceProxy('/slam/save_map', SaveMap)
            for name in ('..', '../escape', outside, os.path.join(outside, 'maps'), 'a/b', '.hidden', 'x' * 101,
                         'map;rm'):
                res = save(name)
                self.assertFalse(res.success, name)
                self.assertIn('refused the name', res.message)
                self.assertEqual(len(res.files), 0)
            self.assertEqual(os.listdir(outside), [])
            self.assertFalse(os.path.exists(os.path.join(os.path.dirname(map_dir), 'escape')))
            self.assertEqual(os.listdir(map_dir), [])
            blocker = os.path.join(map_dir, 'file')
            with open(blocker, 'w') as f:
                f.write('x')
            res = save('file')
            self.assertFalse(res.success)
            self.assertIn(blocker, res.message)
            self.assertEqual(os.listdir(map_dir), ['file'])
            res = save('ok')
            self.assertTrue(res.success, res.message)
            self.assertEqual(sorted(os.listdir(os.path.join(map_dir, 'ok'))),
                             ['map.bt', 'map.pgm', 'map.ply', 'map.yaml', 'summary.json', 'trajectory.txt'])
        finally:
            shutil.rmtree(outside, ignore_errors=True)

        # Fusion mode: unknown refused by name, a valid one applied.
        mode = rospy.ServiceProxy('/slam/set_fusion_mode', SetFusionMode)
        res = mode('bogus')
        self.assertFalse(res.success)
        self.assertIn('bogus', res.message)
        self.assertTrue(mode('visual').success)
        self.assertEqual(self.good_frames(1).fusion_mode, 'visual')

        # dynamic_reconfigure: the same parameters; a contradiction is refused.
        client = dynamic_reconfigure.client.Client('/slam', timeout=10.0)
        self.assertEqual(client.get_configuration(timeout=5.0)['fusion_mode'], 'visual')
        cfg = client.update_configuration({'fusion_mode': 'fixed', 'fixed_weight': 0.25})
        self.assertEqual(cfg['fusion_mode'], 'fixed')
        self.assertEqual(self.good_frames(1).fusion_mode, 'fixed')
        cfg = client.update_configuration({'weight_min': 0.9, 'weight_max': 0.1})
        self.assertEqual((cfg['weight_min'], cfg['weight_max']), (0.1, 0.8))
        self.assertTrue(self.logged('weight_min'))
        # The planar constraint's weight, from fusion_config (0.9) at start,
        # can be lowered at run time (a ramp); the mode service keeps it.
        self.assertAlmostEqual(cfg['planar_weight'], 0.9)
        cfg = client.update_configuration({'planar_weight': 0.0})
        self.assertEqual(cfg['planar_weight'], 0.0)
        self.assertTrue(mode('adaptive').success)
        self.assertEqual(client.get_configuration(timeout=5.0)['planar_weight'], 0.0)
        self.assertEqual(self.good_frames(1).fusion_mode, 'adaptive')

        # Reset: the map and trajectory restart from the next frame (identical
        # synthetic frames give the same surfel count, so count the poses saved).
        res = rospy.ServiceProxy('/slam/reset', Trigger)()
        self.assertTrue(res.success)
        self.good_frames(6)  # surfels become stable after a few frames
        tmp = os.path.join(rospy.get_param('/slam/map_dir'), 'after_reset')
        try:
            self.assertTrue(rospy.ServiceProxy('/slam/save_map', SaveMap)('after_reset').success)
            with open(os.path.join(tmp, 'trajectory.txt')) as f:
                poses = [line for line in f if line.strip() and not line.startswith('#')]
            self.assertEqual(len(poses), 6)
        finally:
            shutil.rmtree(os.path.dirname(tmp), ignore_errors=True)


if __name__ == '__main__':
    rospy.init_node('slam_bad_input_test')
    rostest.rosrun(PKG, 'slam_bad_input', BadInputTest)
