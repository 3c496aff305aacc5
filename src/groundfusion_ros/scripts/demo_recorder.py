#!/usr/bin/python3
"""The demo's conductor: records the ground truth and the SLAM nodelet's health
while the simulator drives its scripted scenario, then saves the map and ends
the launch.

It records /ground_truth/camera_pose (T_world_C, TUM) and the camera intrinsics
(/camera/rgb/camera_info), and every ~health message of the SLAM nodelet. The
drive is over when the true camera pose has not changed (1 mm, 0.1 deg) for
~still_s of simulated time after it moved at least 0.5 m, or at ~max_duration_s;
it then waits ~settle_s, calls ~save_service with ~save_name (the SLAM saves
into a folder of that name inside its ~map_dir; "" = map_dir itself: the demo
launch sets the SLAM's map_dir to out_dir), and writes into ~out_dir:
groundtruth.txt, camera.txt (`width height fx fy cx cy`) and
health.csv, plus summary.json with the frame counts and the latency from image
stamp to pose (median, 90th percentile). Then it shuts down (run it with
required="true" so the launch ends with it).

For rviz it also hangs the simulator's ground-truth tree under the SLAM map
(static TF map -> gt_world): the map frame is the odom frame at the first
frame, so map -> gt_world = (odom -> base) (gt_world -> gt_base)^-1 at the
first ground-truth pose (~gt_alignment, default true; visualisation only).

Parameters (~): out_dir (required), save_service (/slam/save_map), save_name (""), health_topic
(/slam/health), still_s (3.0), settle_s (2.0), max_duration_s (300.0, simulated),
gt_alignment (true).
"""
import collections
import json
import math
import os
import threading
import time

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from groundfusion_msgs.msg import TrackingHealth
from groundfusion_msgs.srv import SaveMap
from sensor_msgs.msg import CameraInfo


# One ~health message as recorded (health.csv has these columns, in this order).
HealthRow = collections.namedtuple('HealthRow', (
    'stamp state fusion_mode weight distance icp_inlier_ratio icp_rmse_m fused processing_time_s '
    'latency_s frames_in frames_processed frames_dropped frames_rejected failures recoveries surfels '
    'frames_track_only arrival_delay_s queue_wait_s frames_waiting_for_odometry problem').split())


def write_atomic(path, text):
    tmp = path + '.tmp'
    with open(tmp, 'w') as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def matrix(p, q):
    x, y, z, w = q.x, q.y, q.z, q.w
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = [p.x, p.y, p.z]
    return T


def quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method: stable for any angle)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s)
    i = int(np.argmax([R[0, 0], R[1, 1], R[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(max(1e-12, 1.0 + R[i, i] - R[j, j] - R[k, k]))
    q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return tuple(q)


class Recorder(object):
    def __init__(self):
        self.out_dir = rospy.get_param('~out_dir', '')
        if not self.out_dir:
            raise rospy.ROSInitException('~out_dir is required (the folder for the map and the results)')
        os.makedirs(self.out_dir, exist_ok=True)
        self.save_service = rospy.get_param('~save_service', '/slam/save_map')
        self.save_name = rospy.get_param('~save_name', '')
        self.still_s = float(rospy.get_param('~still_s', 3.0))
        self.settle_s = float(rospy.get_param('~settle_s', 2.0))
        self.max_duration_s = float(rospy.get_param('~max_duration_s', 300.0))
        self.lock = threading.Lock()
        self.gt = []
        self.health = []
        self.first_health = self.last_health = None
        self.camera = None
        self.moved = 0.0
        self.start = None
        self.last_change = None
        self.last_pose = None
        rospy.Subscriber('/ground_truth/camera_pose', PoseStamped, self.on_gt, queue_size=200)
        rospy.Subscriber(rospy.get_param('~health_topic', '/slam/health'), TrackingHealth, self.on_health,
                         queue_size=200)
        rospy.Subscriber('/camera/rgb/camera_info', CameraInfo, self.on_info, queue_size=1)
        self.aligned = not rospy.get_param('~gt_alignment', True)
        if not self.aligned:
            self.tf_buffer = tf2_ros.Buffer()
            self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
            self.static_tf = tf2_ros.StaticTransformBroadcaster()
            rospy.Subscriber('/ground_truth/odom', Odometry, self.on_gt_odom, queue_size=5)

    def on_gt_odom(self, msg):
        if self.aligned:
            return
        try:
            t = self.tf_buffer.lookup_transform('odom', 'base_footprint', msg.header.stamp, rospy.Duration(0.2))
        except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
            return
        T_ob = matrix(t.transform.translation, t.transform.rotation)
        T_wb = matrix(msg.pose.pose.position, msg.pose.pose.orientation)
        T_mw = T_ob @ np.linalg.inv(T_wb)  # map = odom at the start
        out = TransformStamped()
        out.header.stamp = msg.header.stamp
        out.header.frame_id, out.child_frame_id = 'map', msg.header.frame_id or 'gt_world'
        out.transform.translation.x, out.transform.translation.y, out.transform.translation.z = T_mw[:3, 3]
        (out.transform.rotation.x, out.transform.rotation.y, out.transform.rotation.z,
         out.transform.rotation.w) = quaternion(T_mw[:3, :3])
        self.static_tf.sendTransform(out)
        self.aligned = True

    def on_info(self, msg):
        with self.lock:
            self.camera = (msg.width, msg.height, msg.K[0], msg.K[4], msg.K[2], msg.K[5])

    def on_gt(self, msg):
        p, q = msg.pose.position, msg.pose.orientation
        row = (msg.header.stamp.to_sec(), p.x, p.y, p.z, q.x, q.y, q.z, q.w)
        with self.lock:
            if self.gt and row[0] <= self.gt[-1][0]:
                return
            self.gt.append(row)
            if self.start is None:
                self.start = self.last_pose = row
                self.last_change = row[0]
                return
            dp = math.dist(row[1:4], self.last_pose[1:4])
            dq = 2.0 * math.acos(min(1.0, abs(sum(a * b for a, b in zip(row[4:], self.last_pose[4:])))))
            if dp > 0.001 or dq > math.radians(0.1):
                self.last_change = row[0]
                self.last_pose = row
            self.moved = max(self.moved, math.dist(row[1:4], self.start[1:4]))

    def on_health(self, msg):
        with self.lock:
            # (wall, simulated) time of the first and the last frame: the real-time factor achieved.
            now = (time.monotonic(), rospy.Time.now().to_sec())
            if self.first_health is None:
                self.first_health = now
            self.last_health = now
            self.health.append(HealthRow(
                stamp=msg.header.stamp.to_sec(), fused=int(msg.fused),
                **{f: getattr(msg, f) for f in HealthRow._fields if f not in ('stamp', 'fused')}))

    def drive_done(self):
        with self.lock:
            if self.start is None:
                return False
            now = rospy.Time.now().to_sec()
            if now - self.start[0] > self.max_duration_s:
                rospy.logwarn('demo_recorder: ~max_duration_s %.0f s reached', self.max_duration_s)
                return True
            return self.moved > 0.5 and now - self.last_change > self.still_s

    def finish(self):
        rospy.loginfo('demo_recorder: drive finished; saving the map (%s, name %r)', self.save_service,
                      self.save_name)
        rospy.wait_for_service(self.save_service, timeout=30.0)
        res = rospy.ServiceProxy(self.save_service, SaveMap)(self.save_name)
        with self.lock:
            gt = list(self.gt)
            health = list(self.health)
            camera = self.camera
            span = (self.first_health, self.last_health)
        write_atomic(os.path.join(self.out_dir, 'groundtruth.txt'),
                     '# ground-truth camera poses T_world_C (simulator)\n' +
                     ''.join('%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n' % r for r in gt))
        if camera is not None:
            write_atomic(os.path.join(self.out_dir, 'camera.txt'), '%d %d %.9g %.9g %.9g %.9g\n' % camera)
        write_atomic(os.path.join(self.out_dir, 'health.csv'),
                     ','.join(HealthRow._fields) + '\n' +
                     ''.join(','.join(str(v).replace(',', ';') for v in r) + '\n' for r in health))
        ok = [r for r in health if not r.problem]
        last = health[-1] if health else None

        def values(field, rows=ok):
            return np.array([getattr(r, field) for r in rows], dtype=float)

        lat, proc = values('latency_s'), values('processing_time_s')
        arrival, waited = values('arrival_delay_s'), values('queue_wait_s')
        proc_fused = values('processing_time_s', [r for r in ok if r.fused])
        proc_track = values('processing_time_s', [r for r in ok if not r.fused])
        counters = ('frames_in', 'frames_processed', 'frames_dropped', 'frames_rejected', 'failures',
                    'recoveries', 'surfels', 'frames_track_only', 'frames_waiting_for_odometry')
        summary = {
            'save_success': bool(res.success), 'save_message': res.message, 'files': list(res.files),
            **{c: getattr(last, c) if last else 0 for c in counters},
            'latency_median_s': float(np.median(lat)) if lat.size else None,
            'latency_p90_s': float(np.percentile(lat, 90)) if lat.size else None,
            'arrival_delay_median_s': float(np.median(arrival)) if arrival.size else None,
            'arrival_delay_p90_s': float(np.percentile(arrival, 90)) if arrival.size else None,
            'queue_wait_median_s': float(np.median(waited)) if waited.size else None,
            'queue_wait_p90_s': float(np.percentile(waited, 90)) if waited.size else None,
            'processing_median_s': float(np.median(proc)) if proc.size else None,
            'processing_p90_s': float(np.percentile(proc, 90)) if proc.size else None,
            'processing_fused_median_s': float(np.median(proc_fused)) if proc_fused.size else None,
            'processing_track_only_median_s': float(np.median(proc_track)) if proc_track.size else None,
            'ground_truth_poses': len(gt),
            # simulated seconds per wall second between the first and the last frame
            'realtime_factor_achieved': ((span[1][1] - span[0][1]) / (span[1][0] - span[0][0])
                                         if span[0] and span[1][0] > span[0][0] else None),
        }
        # The map's own summary (written by save_map) with the run's figures added.
        saved = os.path.join(self.out_dir, 'summary.json')
        if res.success and os.path.exists(saved):
            try:
                with open(saved) as f:
                    summary = {**json.load(f), **summary}
            except (OSError, ValueError) as e:
                rospy.logwarn('demo_recorder: cannot read the map summary %s (%s); writing the run\'s alone', saved, e)
        write_atomic(saved, json.dumps(summary, indent=2) + '\n')
        if not res.success:
            rospy.logerr('demo_recorder: save failed: %s', res.message)
        rospy.loginfo('demo_recorder: %s', res.message)


def main():
    rospy.init_node('demo_recorder')
    rec = Recorder()
    deadline = time.monotonic() + 60.0
    while not rospy.is_shutdown() and rospy.Time.now().is_zero():
        if time.monotonic() > deadline:
            rospy.logfatal('demo_recorder: no /clock after 60 s')
            return
        time.sleep(0.05)
    while not rospy.is_shutdown() and not rec.drive_done():
        time.sleep(0.2)
    if rospy.is_shutdown():
        return
    end = rospy.Time.now() + rospy.Duration(rec.settle_s)
    while not rospy.is_shutdown() and rospy.Time.now() < end:
        time.sleep(0.1)
    rec.finish()
    rospy.signal_shutdown('demo done')


if __name__ == '__main__':
    main()
