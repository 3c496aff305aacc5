#!/usr/bin/python3
"""Plays a TUM-layout RGB-D dataset (real TUM / ICL-NUIM or one written by
simulate_dataset) into the SLAM nodelet's topics, in simulated time.

Publishes /clock, the colour image (rgb8), the registered depth (32FC1, metres)
and the camera info in `~camera_frame`, and the TF the nodelet reads: static
base_footprint -> camera (the dataset's extrinsics.yaml `nominal_T_B_C`, else
identity) and,
when the dataset has odometry.txt, odom -> base_footprint at every sample.
Without odometry.txt, run the nodelet with fusion_mode:=visual.

Parameters (~): dataset (required, folder), rate (real-time factor, > 0,
default 1.0), lockstep_topic (a groundfusion_msgs/TrackingHealth topic, e.g.
/slam/health: each frame is published only once the previous one's health
came, as fast as the SLAM takes them, so that none waits or is dropped and the
run does not depend on the machine's speed; rate is then ignored; default ''),
lockstep_timeout_s (wall seconds to wait for a health, default 30), start_time_s (stamp offset when the dataset's stamps are
small, default 0: the dataset's own stamps), loop (bool: replay from the
start, time then goes backwards as with a looping rosbag), camera_frame,
base_frame, odom_frame. Depth PNGs are converted to metres with the
dataset's depth scale (intrinsics.txt, 7th number; TUM's 5000) and published
as 32FC1.

Single-threaded; exits when the dataset ends (unless ~loop).

Without a ROS master, the same data can be written into a rosbag for
replay.launch (bag:=...):
    tum_player.py --to-bag DATASET OUT.bag [--start-time-s S] [--camera-frame F] [--base-frame F]
                  [--odom-frame F]
(/camera/... topics, /tf with odom -> base_footprint, latched /tf_static with the
camera mount; stamps moved by --start-time-s; written to OUT.bag.tmp, then
renamed). In both modes, stamps that would start below 1 s (the simulator's
start at 0, which ROS time treats as unset) are moved by 100 s more, with a
warning."""
import argparse
import os
import sys
import threading
import time

import numpy as np
import rospy
import tf2_ros
import yaml
from PIL import Image as PilImage  # python3-pil (a dependency of python3-matplotlib)
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image


def fail(msg):
    if rospy.core.is_initialized():
        rospy.logfatal('tum_player: %s', msg)
    else:
        sys.stderr.write('tum_player: %s\n' % msg)
    sys.exit(2)


def read_list(path):
    """`timestamp path` lines of rgb.txt / depth.txt."""
    out = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith('#'):
                continue
            parts = line.split()
            if len(parts) < 2:
                fail('%s line %d: expected "timestamp filename", got %r' % (path, n, line))
            try:
                out.append((float(parts[0]), parts[1]))
            except ValueError:
                fail('%s line %d: timestamp %r is not a number' % (path, n, parts[0]))
    return out


def read_intrinsics(path):
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith('#'):
                continue
            v = line.split()
            if len(v) < 7:
                fail('%s line %d: expected "width height fx fy cx cy depth_scale", got %r' % (path, n, line))
            return int(v[0]), int(v[1]), float(v[2]), float(v[3]), float(v[4]), float(v[5]), float(v[6])
    fail('%s: no data line' % path)


def quat_from_rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r / 2), np.sin(r / 2), np.cos(p / 2), np.sin(p / 2), np.cos(y / 2), np.sin(y / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def transform(stamp, parent, child, xyz, q):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
    (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
     t.transform.rotation.w) = q
    return t


def extrinsic(path):
    """T_B_C of extrinsics.yaml's `nominal_T_B_C` block (simulate_dataset; keys
    translation_m and quaternion_xyzw or rotation_xyzw); identity without the file."""
    if not os.path.exists(path):
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    with open(path) as f:
        doc = yaml.safe_load(f)
    block = doc.get('nominal_T_B_C', doc) if isinstance(doc, dict) else None
    try:
        xyz = tuple(float(v) for v in block['translation_m'])
        q = tuple(float(v) for v in block.get('quaternion_xyzw', block.get('rotation_xyzw')))
        if len(xyz) != 3 or len(q) != 4:
            raise ValueError('wrong lengths')
    except (KeyError, TypeError, ValueError) as e:
        fail('%s: expected a nominal_T_B_C block with translation_m [x, y, z] and quaternion_xyzw '
             '[x, y, z, w] (%s)' % (path, e))
    return xyz, q


class Dataset:
    """A TUM-layout folder: colour/depth pairs, intrinsics, odometry, mount."""

    def __init__(self, dataset):
        if not dataset or not os.path.isdir(dataset):
            fail('the dataset must be a TUM-layout folder, got %r' % dataset)
        self.path = dataset
        rgb = read_list(os.path.join(dataset, 'rgb.txt'))
        depth = read_list(os.path.join(dataset, 'depth.txt'))
        self.w, self.h, self.fx, self.fy, self.cx, self.cy, self.scale = read_intrinsics(
            os.path.join(dataset, 'intrinsics.txt'))
        self.odom = []
        odo_path = os.path.join(dataset, 'odometry.txt')
        if os.path.exists(odo_path):
            with open(odo_path) as f:
                for n, line in enumerate(f, 1):
                    if line.strip() and not line.startswith('#'):
                        v = line.split()
                        if len(v) != 4:
                            fail('%s line %d: expected "timestamp x y yaw"' % (odo_path, n))
                        self.odom.append(tuple(float(x) for x in v))
        self.xyz, self.q = extrinsic(os.path.join(dataset, 'extrinsics.yaml'))
        # One-to-one association: each depth with the nearest colour within 20 ms.
        rgb_t = np.array([t for t, _ in rgb])
        self.pairs = []
        for t, dpath in depth:
            i = int(np.argmin(np.abs(rgb_t - t)))
            if abs(rgb_t[i] - t) <= 0.02:
                self.pairs.append((t, rgb[i][1], dpath))
        if not self.pairs:
            fail('%s: no colour/depth pair within 20 ms' % dataset)
        self.t0 = min(self.pairs[0][0], self.odom[0][0] if self.odom else self.pairs[0][0])

    def usable_offset(self, offset, warn):
        """ROS time 0 means 'unset' (and sim time is inactive before the first
        non-zero /clock): stamps that would start below 1 s are moved by 100 s."""
        if self.t0 + offset < 1.0:
            warn('tum_player: the stamps of %s start at %.3f s; moved by %.0f s more (ROS treats time 0 as unset; '
                 'set the start time to choose the offset)' % (self.path, self.t0 + offset, 100.0))
            return offset + 100.0
        return offset

    def camera_info(self, camera_frame):
        info = CameraInfo()
        info.width, info.height = self.w, self.h
        info.distortion_model = 'plumb_bob'
        info.D = [0.0] * 5
        info.K = [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
        info.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
        info.P = [self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        info.header.frame_id = camera_frame
        return info

    def events(self, offset, camera_frame, base_frame, odom_frame, log_error):
        """(stamp, kind, payload) in time order: ('odom', TransformStamped) for each
        odometry sample up to 50 ms past a frame (so that lookups at its stamp
        succeed), then ('frame', (colour Image, depth Image, CameraInfo))."""
        info = self.camera_info(camera_frame)
        oi = 0
        for t, rgb_file, depth_file in self.pairs:
            while oi < len(self.odom) and self.odom[oi][0] <= t + 0.05:
                ot, x, y, yaw = self.odom[oi]
                st = rospy.Time.from_sec(ot + offset)
                yield st, 'odom', transform(st, odom_frame, base_frame, (x, y, 0.0), quat_from_rpy(0.0, 0.0, yaw))
                oi += 1
            stamp = rospy.Time.from_sec(t + offset)
            try:
                colour = np.ascontiguousarray(np.array(PilImage.open(os.path.join(self.path, rgb_file)).convert('RGB')))
                d = np.array(PilImage.open(os.path.join(self.path, depth_file)))
            except (OSError, ValueError) as e:
                log_error('cannot read %s or %s (%s); frame skipped' % (rgb_file, depth_file, e))
                continue
            if d.ndim != 2 or d.shape != colour.shape[:2]:
                log_error('%s is %s, expected a 16-bit single-channel image of %dx%d; frame skipped'
                          % (depth_file, d.shape, colour.shape[1], colour.shape[0]))
                continue
            # As run_dataset converts it (OpenCV's convertTo: float32 times the float32 reciprocal).
            dm = d.astype(np.float32) * np.float32(1.0 / self.scale)
            img = Image(height=colour.shape[0], width=colour.shape[1], encoding='rgb8', step=colour.shape[1] * 3,
                        data=colour.tobytes())
            img.header.stamp, img.header.frame_id = stamp, camera_frame
            dimg = Image(height=dm.shape[0], width=dm.shape[1], encoding='32FC1', step=dm.shape[1] * 4,
                         data=dm.tobytes())
            dimg.header.stamp, dimg.header.frame_id = stamp, camera_frame
            info.header.stamp = stamp
            yield stamp, 'frame', (img, dimg, info)


class Lockstep:
    """The stamps of the health messages a SLAM node published for its frames."""

    def __init__(self, topic):
        from groundfusion_msgs.msg import TrackingHealth  # only this mode needs the messages
        self.cv = threading.Condition()
        self.stamps = set()
        self.sub = rospy.Subscriber(topic, TrackingHealth, self.on_health, queue_size=50)

    def on_health(self, msg):
        with self.cv:
            self.stamps.add(msg.header.stamp)
            self.cv.notify_all()

    def wait(self, stamp, timeout_s):
        deadline = time.monotonic() + timeout_s
        with self.cv:
            while stamp not in self.stamps and not rospy.is_shutdown():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cv.wait(min(left, 0.1))
            self.stamps.discard(stamp)
            return True


RGB_TOPIC, DEPTH_TOPIC, INFO_TOPIC = ('/camera/rgb/image_raw', '/camera/depth_registered/image_raw',
                                      '/camera/rgb/camera_info')


def write_bag(dataset, out, offset, camera_frame, base_frame, odom_frame):
    """The dataset as a rosbag at its own stamps (see the module comment)."""
    import rosbag  # python3-rosbag; only this mode needs it
    from tf2_msgs.msg import TFMessage
    ds = Dataset(dataset)
    offset = ds.usable_offset(offset, lambda m: sys.stderr.write(m + '\n'))
    tmp = out + '.tmp'
    frames = 0
    try:
        with rosbag.Bag(tmp, 'w') as bag:
            st0 = rospy.Time.from_sec(ds.t0 + offset)
            mount = TFMessage([transform(st0, base_frame, camera_frame, ds.xyz, ds.q)])
            bag.write('/tf_static', mount, st0,
                      connection_header={'topic': '/tf_static', 'type': mount._type, 'md5sum': mount._md5sum,
                                         'message_definition': mount._full_text, 'latching': '1'})
            errors = []
            for stamp, kind, payload in ds.events(offset, camera_frame, base_frame, odom_frame, errors.append):
                if kind == 'odom':
                    bag.write('/tf', TFMessage([payload]), stamp)
                else:
                    img, dimg, info = payload
                    bag.write(RGB_TOPIC, img, stamp)
                    bag.write(DEPTH_TOPIC, dimg, stamp)
                    bag.write(INFO_TOPIC, info, stamp)
                    frames += 1
            for e in errors:
                sys.stderr.write('tum_player: %s\n' % e)
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    print('tum_player: wrote %d frames and %d odometry samples of %s to %s' % (frames, len(ds.odom), dataset, out))


def play():
    rospy.init_node('tum_player')
    dataset = rospy.get_param('~dataset', '')
    rate = float(rospy.get_param('~rate', 1.0))
    loop = bool(rospy.get_param('~loop', False))
    offset = float(rospy.get_param('~start_time_s', 0.0))
    camera_frame = rospy.get_param('~camera_frame', 'camera_rgb_optical_frame')
    base_frame = rospy.get_param('~base_frame', 'base_footprint')
    odom_frame = rospy.get_param('~odom_frame', 'odom')
    lockstep_topic = rospy.get_param('~lockstep_topic', '')
    lockstep_timeout_s = float(rospy.get_param('~lockstep_timeout_s', 30.0))
    if not rate > 0.0:
        fail('~rate must be > 0, got %r' % rate)
    if not lockstep_timeout_s > 0.0:
        fail('~lockstep_timeout_s must be > 0, got %r' % lockstep_timeout_s)
    answered = Lockstep(lockstep_topic) if lockstep_topic else None
    ds = Dataset(dataset)
    offset = ds.usable_offset(offset, rospy.logwarn)
    rospy.loginfo('tum_player: %d frames from %s at %.2fx real time%s', len(ds.pairs), dataset, rate,
                  ', with odometry' if ds.odom else ' (no odometry.txt: use fusion_mode visual)')
    clock_pub = rospy.Publisher('/clock', Clock, queue_size=10)
    rgb_pub = rospy.Publisher(RGB_TOPIC, Image, queue_size=5)
    depth_pub = rospy.Publisher(DEPTH_TOPIC, Image, queue_size=5)
    info_pub = rospy.Publisher(INFO_TOPIC, CameraInfo, queue_size=5)
    static_tf = tf2_ros.StaticTransformBroadcaster()
    tf_pub = tf2_ros.TransformBroadcaster()
    time.sleep(0.5)  # let subscribers connect
    if answered is not None:
        # In lockstep every frame must reach the SLAM: wait for it to subscribe.
        deadline = time.monotonic() + lockstep_timeout_s
        while (min(p.get_num_connections() for p in (rgb_pub, depth_pub, info_pub)) == 0 or
               answered.sub.get_num_connections() == 0) and not rospy.is_shutdown():
            if time.monotonic() > deadline:
                fail('lockstep: nothing subscribed to the images or published %s within %.0f s'
                     % (lockstep_topic, lockstep_timeout_s))
            time.sleep(0.05)
    while not rospy.is_shutdown():
        clock_pub.publish(Clock(clock=rospy.Time.from_sec(ds.t0 + offset)))
        static_tf.sendTransform(transform(rospy.Time.from_sec(ds.t0 + offset), base_frame, camera_frame,
                                          ds.xyz, ds.q))
        wall0 = time.monotonic()
        for stamp, kind, payload in ds.events(offset, camera_frame, base_frame, odom_frame,
                                              lambda m: rospy.logerr_throttle(2.0, 'tum_player: ' + m)):
            if kind == 'odom':
                tf_pub.sendTransform(payload)
                continue
            if answered is None:
                due = wall0 + (stamp.to_sec() - offset - ds.t0) / rate
                while time.monotonic() < due and not rospy.is_shutdown():
                    time.sleep(min(0.005, due - time.monotonic()) if due > time.monotonic() else 0)
            if rospy.is_shutdown():
                return
            clock_pub.publish(Clock(clock=stamp))
            img, dimg, info = payload
            rgb_pub.publish(img)
            depth_pub.publish(dimg)
            info_pub.publish(info)
            if answered is not None and not answered.wait(stamp, lockstep_timeout_s):
                rospy.logerr('tum_player: no health on %s for the frame at %.6f within %.0f s; going on',
                             lockstep_topic, stamp.to_sec(), lockstep_timeout_s)
        if not loop:
            break
    rospy.loginfo('tum_player: done')


def main():
    if '--to-bag' in sys.argv:
        ap = argparse.ArgumentParser(description='Write a TUM-layout dataset into a rosbag.')
        ap.add_argument('--to-bag', nargs=2, metavar=('DATASET', 'OUT_BAG'), required=True)
        ap.add_argument('--start-time-s', type=float, default=0.0)
        ap.add_argument('--camera-frame', default='camera_rgb_optical_frame')
        ap.add_argument('--base-frame', default='base_footprint')
        ap.add_argument('--odom-frame', default='odom')
        a = ap.parse_args()
        write_bag(a.to_bag[0], a.to_bag[1], a.start_time_s, a.camera_frame, a.base_frame, a.odom_frame)
    else:
        play()


if __name__ == '__main__':
    main()
