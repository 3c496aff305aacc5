#!/usr/bin/python3
"""Record on the laptop, map on the desktop, as a round trip (record_replay.test).

Live: launch/slam.launch and launch/record.launch are started first; once both
subscribe to the camera, launch/sim.launch runs office_loop for a few simulated
seconds (slowed down, so that the live SLAM keeps up); the live map is saved
through ~save_map. Replay: the bag goes through launch/replay.launch into a
fresh SLAM (same configuration, same extrinsic source) and that map is saved
too. Compared: the frames (the bag has the simulator's frames from the first
one the recorder was connected for to the last, with no gap; every complete
frame of the bag reaches the replayed SLAM), the trajectories (trajectory.txt,
same stamps), the OctoMaps (compare_octomaps) and the surfel counts (map.ply).

What a replay can and cannot reproduce: the mapping runtime is deterministic
on the same frames fused in the same order (the mapper_equivalence rostest: 1 mm),
but the live run decides on wall-clock timing which frames it only tracks
(track_only_backlog_s) and which it drops (a full queue), and so does the
replay. Two cases: config/slam.yaml as shipped (the fused frames differ; the
poses agree within a measured tolerance), and every frame fused on both sides
(the same trajectory within 1 mm and the same OctoMap). Measurements: printed
as one JSON line per case ("record_replay: {...}"); docs/record_replay.md.
GF_RECORD_REPLAY_KEEP=1 keeps the bags, maps and logs."""
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np
import rosbag
import rosgraph
import rospy
import rostest
from groundfusion_msgs.msg import TrackingHealth
from groundfusion_msgs.srv import SaveMap

PKG = 'groundfusion_ros'
CAMERA = ('/camera/rgb/image_raw', '/camera/depth_registered/image_raw', '/camera/rgb/camera_info')


def read_tum(path):
    """{stamp (0.1 ms): (position, quaternion xyzw)} of a TUM trajectory."""
    out = {}
    with open(path) as f:
        for line in f:
            if line.strip() and not line.startswith('#'):
                v = [float(x) for x in line.split()]
                out[round(v[0], 4)] = (np.array(v[1:4]), np.array(v[4:8]))
    return out


def angle_deg(qa, qb):
    d = abs(float(np.dot(qa / np.linalg.norm(qa), qb / np.linalg.norm(qb))))
    return float(np.degrees(2.0 * np.arccos(min(1.0, d))))


def ply_vertices(path):
    with open(path, 'rb') as f:
        for raw in f:
            line = raw.decode('ascii', 'replace').strip()
            if line.startswith('element vertex'):
                return int(line.split()[2])
            if line == 'end_header':
                break
    return -1


class Launch(object):
    """A roslaunch in its own process group, its output kept."""

    def __init__(self, args, log_path):
        self.log_path = log_path
        self.log = open(log_path, 'w')
        self.proc = subprocess.Popen(['roslaunch'] + args, stdout=self.log, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)

    def running(self):
        return self.proc.poll() is None

    def wait(self, timeout):
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self):
        if self.running():
            os.killpg(self.proc.pid, signal.SIGINT)
            if self.wait(40.0) is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()

    def output(self):
        with open(self.log_path) as f:
            return f.read()


class RecordReplayTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix='gf_record_replay_')
        self.launches = []
        self.lock = threading.Lock()
        self.health = []
        rospy.Subscriber('/slam/health', TrackingHealth, self.on_health, queue_size=200)

    def tearDown(self):
        for launch in reversed(self.launches):
            launch.stop()
        if os.environ.get('GF_RECORD_REPLAY_KEEP'):
            print('record_replay: kept %s' % self.tmp)
        else:
            shutil.rmtree(self.tmp, ignore_errors=True)

    def on_health(self, msg):
        with self.lock:
            self.health.append(msg)

    def launch(self, name, args):
        launch = Launch(args, os.path.join(self.tmp, name + '.log'))
        self.launches.append(launch)
        return launch

    def subscribers(self):
        _, subs, _ = rosgraph.Master('/record_replay_test').getSystemState()
        return {topic: nodes for topic, nodes in subs}

    def wait_subscribed(self, nodes, launches, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            subs = self.subscribers()
            if all(n in subs.get(t, []) for t in CAMERA for n in nodes):
                return
            for launch in launches:
                self.assertTrue(launch.running(), 'a launch ended early:\n' + launch.output()[-3000:])
            time.sleep(0.2)
        self.fail('%s did not subscribe to %s within %.0f s' % (nodes, CAMERA, timeout))

    def wait_idle(self, expected_in, quiet_s, timeout):
        """Until the SLAM took expected_in frames (or nothing came for quiet_s)."""
        deadline = time.monotonic() + timeout
        last_n, last_change = -1, time.monotonic()
        while time.monotonic() < deadline:
            with self.lock:
                n = len(self.health)
                last = self.health[-1] if self.health else None
            if n != last_n:
                last_n, last_change = n, time.monotonic()
            if last is not None and expected_in is not None and last.frames_in >= expected_in and \
                    time.monotonic() - last_change > 2.0:
                return last
            if time.monotonic() - last_change > quiet_s and last is not None:
                return last
            time.sleep(0.2)
        return last

    def save(self, name):
        rospy.wait_for_service('/slam/save_map', timeout=60.0)
        res = rospy.ServiceProxy('/slam/save_map', SaveMap)(name)
        self.assertTrue(res.success, res.message)

    def take_health(self):
        with self.lock:
            health, self.health = self.health, []
        return health

    def round_trip(self, case, realtime_factor, replay_rate, slam_overrides):
        """Live run + recording, then the replay; returns the measurements."""
        launch_dir = rospy.get_param('~launch_dir')
        duration_s = float(rospy.get_param('~duration_s', 6.0))
        fusion_mode = rospy.get_param('~fusion_mode', 'adaptive')
        tmp = os.path.join(self.tmp, case)
        os.makedirs(tmp)
        live_dir, replay_dir = os.path.join(tmp, 'live'), os.path.join(tmp, 'replay')
        bag = os.path.join(tmp, 'office.bag')
        slam_args = ['fusion_mode:=' + fusion_mode]
        if slam_overrides:
            # The shipped config/slam.yaml with some values changed, through the
            # launch files' config argument.
            config = os.path.join(tmp, 'slam.yaml')
            with open(os.path.join(launch_dir, '..', 'config', 'slam.yaml')) as f:
                text = f.read()
            for key, value in slam_overrides.items():
                text, k = re.subn(r'^%s:.*$' % key, '%s: %s' % (key, value), text, flags=re.M)
                self.assertEqual(k, 1, key)
            with open(config, 'w') as f:
                f.write(text)
            slam_args.append('config:=' + config)

        # --- live: the SLAM and the recorder first, then the simulator (once a
        # previous case's nodes have left the master).
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and any(
                n in nodes for t, nodes in self.subscribers().items() if t in CAMERA
                for n in ('/slam_manager', '/record')):
            time.sleep(0.5)
        slam = self.launch(case + '_live_slam', [os.path.join(launch_dir, 'slam.launch'),
                                                 'map_dir:=' + live_dir] + slam_args)
        record = self.launch(case + '_record', [os.path.join(launch_dir, 'record.launch'), 'bag:=' + bag])
        self.wait_subscribed(['/slam_manager', '/record'], [slam, record], 90.0)
        sim = self.launch(case + '_sim', [os.path.join(launch_dir, 'sim.launch'), 'scenario:=office_loop',
                                          'drive_script:=true', 'use_sim_time:=true', 'shutdown_when_done:=true',
                                          'duration_s:=%g' % duration_s, 'realtime_factor:=%g' % realtime_factor])
        self.assertIsNotNone(sim.wait(60.0 + 3.0 * duration_s / realtime_factor),
                             'the simulator did not end:\n' + sim.output()[-3000:])
        m = re.search(r'(\d+) frames published', sim.output())
        self.assertIsNotNone(m, 'no end-of-run line from the simulator:\n' + sim.output()[-3000:])
        sim_frames = int(m.group(1))
        live_last = self.wait_idle(sim_frames, 15.0, 120.0)
        self.assertIsNotNone(live_last, 'no health from the live SLAM:\n' + slam.output()[-3000:])
        self.save('live')
        live_health = self.take_health()
        record.stop()
        slam.stop()
        self.assertTrue(os.path.exists(bag), 'no bag:\n' + record.output()[-3000:])

        # --- the bag: what was recorded.
        stamps = {}
        with rosbag.Bag(bag) as b:
            info = b.get_type_and_topic_info().topics
            for topic in CAMERA:
                stamps[topic] = [round(msg.header.stamp.to_sec(), 4) for _, msg, _ in b.read_messages(topics=[topic])]
            counts = {t: (info[t].message_count if t in info else 0)
                      for t in list(CAMERA) + ['/tf', '/tf_static', '/odom']}
        complete = sorted(set(stamps[CAMERA[0]]) & set(stamps[CAMERA[1]]) & set(stamps[CAMERA[2]]))

        # --- replay: a fresh SLAM on the bag.
        replay = self.launch(case + '_replay', [os.path.join(launch_dir, 'replay.launch'), 'bag:=' + bag,
                                                'rate:=%g' % replay_rate, 'map_dir:=' + replay_dir] + slam_args)
        replay_last = self.wait_idle(len(complete), 20.0, 120.0 + 3.0 * duration_s / replay_rate)
        self.assertIsNotNone(replay_last, 'no health from the replayed SLAM:\n' + replay.output()[-3000:])
        self.save('replay')
        replay_health = self.take_health()
        replay.stop()

        # --- compare.
        live_traj = read_tum(os.path.join(live_dir, 'live', 'trajectory.txt'))
        replay_traj = read_tum(os.path.join(replay_dir, 'replay', 'trajectory.txt'))
        common = sorted(set(live_traj) & set(replay_traj))
        dpos = [float(np.linalg.norm(live_traj[t][0] - replay_traj[t][0])) for t in common]
        dang = [angle_deg(live_traj[t][1], replay_traj[t][1]) for t in common]
        fused = {}
        for name, health in (('live', live_health), ('replay', replay_health)):
            fused[name] = {round(h.header.stamp.to_sec(), 4) for h in health if h.fused and not h.problem}
        octo = subprocess.run(['rosrun', 'groundfusion_core', 'compare_octomaps',
                               os.path.join(live_dir, 'live', 'map.bt'),
                               os.path.join(replay_dir, 'replay', 'map.bt')], capture_output=True, text=True)
        self.assertEqual(octo.returncode, 0, octo.stdout + octo.stderr)
        n = {k: int(v) for k, v in (line.split() for line in octo.stdout.splitlines() if line.strip())
             if v.isdigit()}
        counters = ('frames_in', 'frames_processed', 'frames_track_only', 'frames_dropped', 'frames_rejected',
                    'frames_waiting_for_odometry')
        r = {
            'case': case, 'duration_s': duration_s, 'realtime_factor': realtime_factor, 'replay_rate': replay_rate,
            'slam_overrides': slam_overrides, 'sim_frames_published': sim_frames, 'bag_messages': counts,
            'bag_complete_frames': len(complete),
            'bag_first_frame_s': {t: (v[0] if v else None) for t, v in stamps.items()},
            'bag_gaps': {t: sum(1 for a, b in zip(v, v[1:]) if b - a > 1.5 / 30.0) for t, v in stamps.items()},
            'bag_last_frame_s': max(stamps[CAMERA[0]]) if stamps[CAMERA[0]] else None,
            'live': {k: getattr(live_last, k) for k in counters},
            'replay': {k: getattr(replay_last, k) for k in counters},
            'poses_live': len(live_traj), 'poses_replay': len(replay_traj), 'poses_common': len(common),
            'live_only': sorted(set(live_traj) - set(replay_traj)),
            'fused_live': len(fused['live']), 'fused_replay': len(fused['replay']),
            'fused_differently': len((fused['live'] ^ fused['replay']) & set(common)),
            'position_diff_max_mm': 1e3 * max(dpos) if dpos else None,
            'position_diff_median_mm': 1e3 * float(np.median(dpos)) if dpos else None,
            'angle_diff_max_deg': max(dang) if dang else None,
            'surfels_ply': (ply_vertices(os.path.join(live_dir, 'live', 'map.ply')),
                            ply_vertices(os.path.join(replay_dir, 'replay', 'map.ply'))),
            'octomap': n,
            # What each SLAM refused, and why (a live run can refuse a frame the
            # replay takes, e.g. one whose TF came too late on a busy machine).
            'problems_live': ['%.4f: %s' % (h.header.stamp.to_sec(), h.problem) for h in live_health
                              if h.problem][:10],
            'problems_replay': ['%.4f: %s' % (h.header.stamp.to_sec(), h.problem) for h in replay_health
                                if h.problem][:10],
        }
        print('record_replay: ' + json.dumps(r, sort_keys=True))
        rospy.loginfo('record_replay: %s', json.dumps(r, sort_keys=True))
        r['_stamps'], r['_complete'], r['_dpos'] = stamps, complete, dpos
        r['_live_traj'], r['_replay_traj'] = live_traj, replay_traj
        return r

    def check_recording_and_replay(self, r):
        """What the chain guarantees, whatever the machine's speed."""
        summary = {k: v for k, v in r.items() if not k.startswith('_')}
        stamps, complete = r['_stamps'], r['_complete']
        # The recording: the simulator's frames with no gap; only the first few
        # can be missing (sim_node publishes from its first frame on, before the
        # subscribers' connections are up: a race at start), and its very last
        # one (it exits right after publishing it: a race at the end).
        self.assertGreater(r['sim_frames_published'], 0.9 * 30 * r['duration_s'], summary)
        for topic in CAMERA:
            self.assertEqual(r['bag_gaps'][topic], 0, summary)
            self.assertLessEqual(max(stamps[topic]) - 100.0, r['duration_s'] + 1e-3, summary)
            self.assertGreaterEqual(max(stamps[topic]) - 100.0, r['duration_s'] - 1.5 / 30.0, summary)
        self.assertGreaterEqual(len(complete), 0.8 * r['sim_frames_published'], summary)
        self.assertGreaterEqual(len(complete), r['sim_frames_published'] - 30, summary)
        for topic in ('/tf', '/tf_static', '/odom'):
            self.assertGreater(r['bag_messages'][topic], 0, summary)
        # The replay: every complete frame of the bag reached the fresh SLAM and
        # was tracked (or waited for the first odometry); none dropped or rejected.
        rp = r['replay']
        self.assertEqual(rp['frames_in'], len(complete), summary)
        self.assertEqual((rp['frames_dropped'], rp['frames_rejected']), (0, 0), summary)
        self.assertEqual(rp['frames_processed'] + rp['frames_waiting_for_odometry'], len(complete), summary)
        self.assertEqual(len(r['_replay_traj']), rp['frames_processed'], summary)
        # The trajectories have the same stamps (the bag keeps the header stamps).
        # Each subscriber (the recorder, the live SLAM) may miss the first frames
        # (the start race); from the later of the two first poses on, the replay
        # has every frame the live run tracked, and the live run misses only the
        # frames it dropped or rejected itself.
        live, replay = set(r['_live_traj']), set(r['_replay_traj'])
        self.assertTrue(replay <= set(complete), summary)
        t0 = max(min(live), min(replay))
        live_after, replay_after = {t for t in live if t >= t0}, {t for t in replay if t >= t0}
        self.assertTrue(live_after <= replay_after, summary)
        lv = r['live']
        self.assertLessEqual(len(replay_after - live_after), lv['frames_dropped'] + lv['frames_rejected'], summary)
        self.assertTrue(all(t < min(replay) for t in r['live_only']), summary)
        self.assertGreaterEqual(r['poses_common'], 0.9 * len(complete), summary)
        self.assertGreater(r['octomap']['occupied_a'], 1000, summary)

    def test_as_configured(self):
        """config/slam.yaml as shipped: both runs only track (not fuse) a frame that
        starts processing more than track_only_backlog_s after it arrived, a
        wall-clock decision each run makes for itself: the fused frames differ, and
        so do the maps' surfels. The poses of the frames both tracked agree within
        position_tolerance_differing_m (5 mm; measured 0.2-0.6 mm at a quarter of real
        time on two busy cores), and the OctoMaps differ by a few occupied voxels
        (at most 1 % of them farther than a voxel from the other map's; measured
        up to 0.14 %)."""
        r = self.round_trip('as_configured', float(rospy.get_param('~realtime_factor', 0.25)),
                            float(rospy.get_param('~replay_rate', 0.25)), {})
        self.check_recording_and_replay(r)
        summary = {k: v for k, v in r.items() if not k.startswith('_')}
        self.assertLess(max(r['_dpos']), float(rospy.get_param('~position_tolerance_differing_m', 0.005)), summary)
        n = r['octomap']
        self.assertLessEqual(n['occupied_a_far_from_b'] + n['occupied_b_far_from_a'], 0.01 * n['occupied_a'],
                             summary)

    def test_every_frame_fused(self):
        """Every frame fused on both sides (track_only_backlog_s 0, as run_dataset
        and the mapper_equivalence rostest do) and a queue that holds the whole
        backlog: both runs fuse the same frames in the same order, so the replay
        gives the live trajectory within position_tolerance_m (1 mm) and the same
        OctoMap (mapper_equivalence's criteria) when both took the same frames. The
        start race (see check_recording_and_replay) can cost the live SLAM or the
        recorder a few first frames the other has; the poses are then still held to
        1 mm, the maps to the shipped case's bound."""
        r = self.round_trip('every_frame_fused', float(rospy.get_param('~fused_realtime_factor', 0.15)),
                            float(rospy.get_param('~fused_replay_rate', 0.15)),
                            {'track_only_backlog_s': 0.0, 'max_queued_frames': 30})
        self.check_recording_and_replay(r)
        summary = {k: v for k, v in r.items() if not k.startswith('_')}
        self.assertEqual(r['live']['frames_dropped'], 0, summary)
        self.assertEqual((r['live']['frames_track_only'], r['replay']['frames_track_only']), (0, 0), summary)
        self.assertLess(max(r['_dpos']), float(rospy.get_param('~position_tolerance_m', 0.001)), summary)
        n = r['octomap']
        live_surfels, replay_surfels = r['surfels_ply']
        if set(r['_live_traj']) != set(r['_replay_traj']):
            # One side has frames the other has not: the start race (the live SLAM
            # and the recorder each miss their own number of the simulator's first
            # frames), or a frame one SLAM refused (problems_live / problems_replay
            # say why). Those are in one map only, so the maps are held to the
            # shipped case's bound, the poses still to 1 mm.
            print('record_replay: the live SLAM placed %d frames, the replay %d (%d in common): the maps differ'
                  % (len(r['_live_traj']), len(r['_replay_traj']), r['poses_common']))
            self.assertLessEqual(n['occupied_a_far_from_b'] + n['occupied_b_far_from_a'], 0.01 * n['occupied_a'],
                                 summary)
            self.assertLessEqual(abs(live_surfels - replay_surfels), 0.05 * live_surfels, summary)
            return
        # mapper_equivalence's criteria: at most 0.05 % of the occupied voxels alone
        # in one map (a surfel at the edge of stability in one run only).
        self.assertLessEqual(n['occupied_a_far_from_b'] + n['occupied_b_far_from_a'], 0.0005 * n['occupied_a'],
                             summary)
        differ = n['occupied_a_free_b'] + n['free_a_occupied_b'] + n['known_a_unknown_b'] + n['unknown_a_known_b']
        self.assertLessEqual(differ, 0.005 * n['known_a'], summary)
        self.assertLessEqual(abs(live_surfels - replay_surfels), 0.005 * live_surfels, summary)


if __name__ == '__main__':
    rospy.init_node('record_replay_test')
    rostest.rosrun(PKG, 'record_replay', RecordReplayTest)
