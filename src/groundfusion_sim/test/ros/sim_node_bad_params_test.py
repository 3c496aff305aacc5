#!/usr/bin/python3
"""Starts sim_node with one bad parameter at a time and checks that it refuses to
start: exit status 1 and a fatal error that names the parameter (the node must
not run with a contradictory or impossible configuration)."""
import subprocess
import unittest

import rospy
import rostest
from roslib.packages import find_node

PKG = 'groundfusion_sim'

# (private parameter assignments, the parameter the error must name)
CASES = [
    (['_max_lag_s:=-0.5'], 'max_lag_s'),
    (['_realtime_factor:=-1.0'], 'realtime_factor'),
    (['_depth_encoding:=8UC1'], 'depth_encoding'),
    (['_cmd_timeout_s:=0.0'], 'cmd_timeout_s'),
    (['_scenario:=no_such_scenario'], 'scenario'),
]


class SimNodeBadParams(unittest.TestCase):
    def test_bad_parameters_refused_with_their_names(self):
        nodes = find_node(PKG, 'sim_node')
        self.assertTrue(nodes, 'sim_node not found in the workspace')
        for i, (args, name) in enumerate(CASES):
            base = ['_scenario:=empty_hall'] if not any(a.startswith('_scenario:=') for a in args) else []
            cmd = [nodes[0], '__name:=sim_bad_%d' % i] + base + args
            p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60)
            out = p.stdout.decode('utf-8', 'replace')
            self.assertEqual(p.returncode, 1, '%s: exit status %d, output:\n%s' % (args, p.returncode, out))
            self.assertIn('not started', out, '%s: no fatal start-up error:\n%s' % (args, out))
            self.assertIn(name, out, '%s: the error does not name %s:\n%s' % (args, name, out))


if __name__ == '__main__':
    rospy.init_node('sim_node_bad_params_test', anonymous=True)
    rostest.rosrun(PKG, 'sim_node_bad_params', SimNodeBadParams)
