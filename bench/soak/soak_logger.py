#!/usr/bin/python3
"""The soak's recorder: beside the simulator and the SLAM nodelet, logs once a
minute (wall time) the nodelet manager's resident memory (VmRSS of its
process), the per-frame processing time of the frames of that minute (median,
90th percentile, from ~health), the frame counters, the map's surfels, and the
~path messages of that minute (how many, their largest pose count and size in
bytes), and from the nodelet's /diagnostics what its map and keyframes hold and
what its allocator holds (in use, mmapped, freed but kept). Ends the launch (run it required="true") once ~frames frames went in,
writing ~out (CSV, one row a minute), atomically.

Parameters (~): out (required), frames (20000), health_topic (/slam/health),
path_topic (/slam/path), manager (/slam_manager: the node whose process is
measured), period_s (60, wall clock).
"""
import io
import os
import threading
import time

import numpy as np
import rosgraph
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from groundfusion_msgs.msg import TrackingHealth
from nav_msgs.msg import Path

COLUMNS = ('wall_s', 'sim_s', 'frames_in', 'frames_processed', 'frames_track_only', 'frames_dropped',
           'frames_rejected', 'surfels', 'rss_mb', 'processing_median_ms', 'processing_p90_ms',
           'path_messages', 'path_poses_max', 'path_bytes_max') + (
    # From the nodelet's /diagnostics (its tracking status), the last before the sample.
    'surfels_active', 'surfels_inactive', 'keyframes', 'map_memory_mb', 'keyframes_memory_mb',
    'heap_in_use_mb', 'heap_mmapped_mb', 'heap_free_held_mb')
DIAGNOSTIC_KEYS = COLUMNS[-8:]


def rss_mb(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


class SoakLogger:
    def __init__(self):
        self.out = rospy.get_param('~out')
        self.target = int(rospy.get_param('~frames', 20000))
        self.period_s = float(rospy.get_param('~period_s', 60.0))
        manager = rospy.get_param('~manager', '/slam_manager')
        self.lock = threading.Lock()
        self.last = None
        self.times = []
        self.path_messages, self.path_poses, self.path_bytes = 0, 0, 0
        self.rows = []
        self.pid = self.manager_pid(manager)
        rospy.Subscriber(rospy.get_param('~health_topic', '/slam/health'), TrackingHealth, self.on_health,
                         queue_size=100)
        rospy.Subscriber(rospy.get_param('~path_topic', '/slam/path'), Path, self.on_path, queue_size=5)
        self.diag = {}
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=10)
        self.start = time.monotonic()

    @staticmethod
    def manager_pid(name):
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not rospy.is_shutdown():
            try:
                uri = rosgraph.Master('/soak_logger').lookupNode(name)
                import xmlrpc.client
                code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/soak_logger')
                if code == 1:
                    return int(pid)
            except Exception:  # not up yet
                pass
            time.sleep(0.5)
        raise rospy.ROSInitException('soak_logger: no node %s to measure' % name)

    def on_health(self, msg):
        with self.lock:
            self.last = msg
            if not msg.problem:
                self.times.append(msg.processing_time_s * 1e3)

    def on_diagnostics(self, msg):
        for st in msg.status:
            if not st.name.endswith(': tracking'):
                continue
            values = {kv.key: kv.value for kv in st.values}
            with self.lock:
                for k in DIAGNOSTIC_KEYS:
                    try:
                        self.diag[k] = float(values[k])
                    except (KeyError, ValueError):
                        pass

    def on_path(self, msg):
        buf = io.BytesIO()
        msg.serialize(buf)
        with self.lock:
            self.path_messages += 1
            self.path_poses = max(self.path_poses, len(msg.poses))
            self.path_bytes = max(self.path_bytes, buf.tell())

    def sample(self):
        with self.lock:
            h, times = self.last, self.times
            self.times = []
            path = (self.path_messages, self.path_poses, self.path_bytes)
            diag = tuple(self.diag.get(k, float('nan')) for k in DIAGNOSTIC_KEYS)
            self.path_messages, self.path_poses, self.path_bytes = 0, 0, 0
        if h is None:
            return None
        med = float(np.median(times)) if times else float('nan')
        p90 = float(np.percentile(times, 90)) if times else float('nan')
        row = (time.monotonic() - self.start, rospy.Time.now().to_sec(), h.frames_in, h.frames_processed,
               h.frames_track_only, h.frames_dropped, h.frames_rejected, h.surfels, rss_mb(self.pid), med,
               p90) + path + diag
        self.rows.append(row)
        rospy.loginfo('soak: %d frames in, %d surfels, RSS %.0f MB, processing median %.1f ms', h.frames_in,
                      h.surfels, row[8], med)
        return h

    def write(self):
        text = ','.join(COLUMNS) + '\n' + ''.join(
            ','.join('%.6g' % v if isinstance(v, float) else str(v) for v in r) + '\n' for r in self.rows)
        tmp = self.out + '.tmp'
        with open(tmp, 'w') as f:
            f.write(text)
        os.replace(tmp, self.out)

    def run(self):
        next_t = time.monotonic() + self.period_s
        while not rospy.is_shutdown():
            time.sleep(0.5)
            with self.lock:
                done = self.last is not None and self.last.frames_in >= self.target
            if done or time.monotonic() >= next_t:
                self.sample()
                self.write()
                next_t += self.period_s
            if done:
                rospy.loginfo('soak: %d frames: done', self.target)
                return


if __name__ == '__main__':
    rospy.init_node('soak_logger')
    SoakLogger().run()
