#!/usr/bin/python3
"""The velocity multiplexer node (cmd_vel_mux.test).

1. Two inputs, low (priority 1) and high (priority 5), both with a 0.3 s
   timeout: the output follows low while it alone publishes, high as soon as
   it publishes (low's commands dropped), low again once high has been silent
   for its timeout, and one zero command once both stop; ~active (latched)
   says idle, low, high, low, idle.
2. Bad ~subscribers lists (a shared priority, a zero timeout, a missing key,
   an unknown key, not a list, unset): the node exits non-zero with a fatal
   error naming the entry and the field, and advertises nothing.
3. The shipped config/cmd_vel_mux.yaml: the patterns input is forwarded, the
   safety controller takes over from it.
"""
import os
import subprocess
import threading
import time
import unittest

import roslib.packages
import rospy
import rostest
from geometry_msgs.msg import Twist
from std_msgs.msg import String

PKG = 'groundfusion_patterns'
TIMEOUT_S = 0.3


class Recorder:
    def __init__(self, output_topic, active_topic):
        self.lock = threading.Lock()
        self.outputs = []  # (wall time, linear.x, angular.z)
        self.actives = []  # (wall time, name)
        self.subs = [rospy.Subscriber(output_topic, Twist, self.on_output, queue_size=100),
                     rospy.Subscriber(active_topic, String, self.on_active, queue_size=100)]

    def on_output(self, m):
        with self.lock:
            self.outputs.append((time.time(), m.linear.x, m.angular.z))

    def on_active(self, m):
        with self.lock:
            self.actives.append((time.time(), m.data))

    def wait(self, what, deadline_s=5.0):
        end = time.time() + deadline_s
        while time.time() < end and not rospy.is_shutdown():
            with self.lock:
                if what(self):
                    return True
            time.sleep(0.01)
        return False


def twist(v):
    t = Twist()
    t.linear.x = v
    return t


def wait_connected(pubs, deadline_s=5.0):
    end = time.time() + deadline_s
    while time.time() < end and not all(p.get_num_connections() > 0 for p in pubs):
        time.sleep(0.02)
    return all(p.get_num_connections() > 0 for p in pubs)


class CmdVelMuxTest(unittest.TestCase):
    def test_1_follows_the_highest_active_input(self):
        rec = Recorder('/mux/output', '/mux/active')
        low = rospy.Publisher('/mux/input/low', Twist, queue_size=10)
        high = rospy.Publisher('/mux_test/high', Twist, queue_size=10)
        self.assertTrue(wait_connected([low, high]), 'the mux does not subscribe to its inputs')
        self.assertTrue(rec.wait(lambda r: r.actives and r.actives[-1][1] == 'idle'), 'no latched idle on ~active')

        def drive(duration_s, send_low, send_high):
            """Publishes at 20 Hz; returns the wall times of the high commands."""
            sent_high = []
            end = time.time() + duration_s
            while time.time() < end:
                if send_low:
                    low.publish(twist(0.1))
                if send_high:
                    high.publish(twist(0.5))
                    sent_high.append(time.time())
                time.sleep(0.05)
            return sent_high

        t0 = time.time()
        drive(0.6, True, False)
        t1 = time.time()
        sent_high = drive(0.8, True, True)
        t2 = time.time()
        drive(1.0, True, False)
        t3 = time.time()
        self.assertTrue(rec.wait(lambda r: r.actives[-1][1] == 'idle', 2.0), 'not idle after both stopped')
        time.sleep(0.3)  # nothing more may come
        with rec.lock:
            outputs, actives = list(rec.outputs), list(rec.actives)

        names = [a[1] for a in actives]
        self.assertEqual(names, ['idle', 'low', 'high', 'low', 'idle'], 'the owners on ~active')
        # Phase 1: only low's commands.
        phase1 = [o for o in outputs if t0 <= o[0] < t1]
        self.assertGreaterEqual(len(phase1), 8)
        self.assertTrue(all(o[1] == 0.1 for o in phase1), phase1)
        # Phase 2: high's from its first command on, low's dropped.
        first_high = next(i for i, o in enumerate(outputs) if o[1] == 0.5)
        last_high = max(i for i, o in enumerate(outputs) if o[1] == 0.5)
        between = outputs[first_high:last_high + 1]
        self.assertTrue(all(o[1] == 0.5 for o in between), 'a low command was forwarded while high was active')
        self.assertGreaterEqual(len(between), 12)
        self.assertLess(outputs[first_high][0] - t1, 0.2, 'high did not take over at once')
        # Phase 3: back to low after high's timeout (not before, not much after).
        back = next(o for o in outputs[last_high + 1:] if o[1] == 0.1)
        gap_s = back[0] - sent_high[-1]
        rospy.loginfo('fell back to low %.3f s after the last high command (timeout %.1f s)', gap_s, TIMEOUT_S)
        self.assertGreater(gap_s, TIMEOUT_S - 0.1)
        self.assertLess(gap_s, TIMEOUT_S + 0.25)
        tail = [o for o in outputs[last_high + 1:] if o[0] < t3]
        self.assertTrue(all(o[1] == 0.1 for o in tail), tail)
        # Phase 4: one zero command after both stopped, within low's timeout.
        after = [o for o in outputs if o[0] >= t3]
        self.assertEqual(len(after), 1, after)
        self.assertEqual((after[0][1], after[0][2]), (0.0, 0.0))
        self.assertLess(after[0][0] - t3, TIMEOUT_S + 0.2)
        self.assertTrue(actives[2][0] >= t1 and actives[3][0] >= t2 and actives[4][0] >= t3)

    def run_bad(self, name, subscribers):
        """Runs the node as `name` with ~subscribers set to `subscribers` (None: unset)."""
        if subscribers is not None:
            rospy.set_param('/%s/subscribers' % name, subscribers)
        exe = roslib.packages.find_node(PKG, 'cmd_vel_mux')
        self.assertTrue(exe, 'cmd_vel_mux not found')
        p = subprocess.run([exe[0], '__name:=' + name], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           timeout=15, env=dict(os.environ), universal_newlines=True)
        return p.returncode, p.stdout + p.stderr

    def test_2_bad_configs_stop_the_node_naming_the_fault(self):
        good = [{'name': 'low', 'topic': 'in/low', 'timeout': 0.3, 'priority': 1},
                {'name': 'high', 'topic': 'in/high', 'timeout': 0.3, 'priority': 5}]

        def with_(i, **kw):
            entries = [dict(e) for e in good]
            for k, v in kw.items():
                if v is None:
                    del entries[i][k]
                else:
                    entries[i][k] = v
            return entries

        cases = [
            ('bad_priority', with_(1, priority=1),
             "input 1 'high' and input 0 'low': the same priority 1"),
            ('bad_timeout', with_(0, timeout=0.0), "input 0 'low': timeout must be > 0 s"),
            ('bad_missing', with_(1, topic=None), "subscribers[1]: 'topic' is missing"),
            ('bad_key', with_(0, timout=0.5), "subscribers[0]: unknown key 'timout'"),
            ('bad_type', with_(1, priority='high'), 'subscribers[1].priority must be an integer'),
            ('bad_list', 'low', 'subscribers must be a list'),
            ('bad_unset', None, 'subscribers is not set'),
            ('bad_empty', [], 'at least one input is needed'),
        ]
        for name, subscribers, why in cases:
            code, out = self.run_bad(name, subscribers)
            rospy.loginfo('%s: exit %d: %s', name, code, out.strip().splitlines()[-1] if out.strip() else '')
            self.assertNotEqual(code, 0, '%s: the node did not exit non-zero' % name)
            self.assertIn(why, out, '%s: the error does not say %r' % (name, why))
            self.assertIn('/%s/subscribers' % name, out, '%s: the parameter is not named' % name)
        published = [t for t, _ in rospy.get_published_topics() if t.startswith('/bad_')]
        self.assertEqual(published, [], 'a badly configured mux advertised topics')

    def test_3_the_kobuki_arrangement(self):
        rec = Recorder('/kobuki_mux/output', '/kobuki_mux/active')
        patterns = rospy.Publisher('/cmd_vel_mux/input/patterns', Twist, queue_size=10)
        safety = rospy.Publisher('/cmd_vel_mux/input/safety_controller', Twist, queue_size=10)
        self.assertTrue(wait_connected([patterns, safety]))
        self.assertTrue(rec.wait(lambda r: r.actives and r.actives[-1][1] == 'idle'))
        for _ in range(10):
            patterns.publish(twist(0.2))
            time.sleep(0.05)
        self.assertTrue(rec.wait(lambda r: r.actives[-1][1] == 'patterns' and r.outputs and r.outputs[-1][1] == 0.2))
        for _ in range(5):
            patterns.publish(twist(0.2))
            safety.publish(twist(-0.1))
            time.sleep(0.05)
        self.assertTrue(rec.wait(lambda r: r.actives[-1][1] == 'safety_controller'))
        with rec.lock:
            self.assertEqual(rec.outputs[-1][1], -0.1)
        self.assertTrue(rec.wait(lambda r: r.actives[-1][1] == 'idle', 2.0))


if __name__ == '__main__':
    rospy.init_node('cmd_vel_mux_test')
    rostest.rosrun(PKG, 'cmd_vel_mux', CmdVelMuxTest)
