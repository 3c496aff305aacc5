#!/usr/bin/python3
"""The executor's ~execute action on the live simulator (patterns_action.test).

1. Malformed goals (negative sizes, an area too small for the pattern, as a
   rectangle or as a grid given in the map frame, speeds and limits above the
   base's or the executor's, an unknown area, a grid topic without a grid) are
   refused with the reason in the result, and the base does not move.
2. A small Pattern 2 (2 loops from 1.0 x 0.8 m, growing 0.2 m) runs to
   completion; the true path stays within 10 cm of the plan; the feedback
   counts down; the result says what was driven.
3. A Pattern 2 planned over a rectangle, cancelled during a forward at the
   paper's 0.2 m/s: the true velocity is below 0.01 m/s and 0.02 rad/s within
   0.5 s (simulated time) of the cancel, the commands ramp down, the result
   comes preempted once the base stands.
4. A Pattern 1 planned over a grid (the map frame, through TF) is preempted by
   a new goal from another client: the old one ends preempted, then the new
   one runs.
5. An executor without odometry refuses goals, saying so.
"""
import math
import threading
import time
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Twist
from groundfusion_msgs.msg import ExecutePatternAction, ExecutePatternGoal, ExecutePatternResult
from nav_msgs.msg import OccupancyGrid, Odometry

PKG = 'groundfusion_patterns'
# small_office's free loop area (world frame; config/worlds/small_office.yaml).
FREE_MIN, FREE_MAX = (1.4, 1.6), (3.6, 4.4)
# patterns_action.test's static map -> odom (x, y, yaw).
MAP_T_ODOM = (0.5, -0.3, 0.3)
G = ExecutePatternGoal


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def compose(a, b):
    """a * b for planar poses (x, y, yaw)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])


def distance_to_polyline(p, pts):
    best = float('inf')
    for (ax, ay), (bx, by) in zip(pts, pts[1:]):
        dx, dy = bx - ax, by - ay
        L2 = dx * dx + dy * dy
        t = 0.0 if L2 == 0.0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
        best = min(best, math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy))
    return best


def goal(**fields):
    """A fixed Pattern 2 (2 loops from 1.0 x 0.8 m, growing 0.2 m), changed by `fields`."""
    g = ExecutePatternGoal(pattern=G.PATTERN_2, area=G.AREA_NONE, loops=2, length_m=1.0, width_m=0.8,
                           growth_m=0.2, settle_s=0.5)
    for k, v in fields.items():
        setattr(g, k, v)
    return g


class PatternsActionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('patterns_action_test')
        cls.lock = threading.Lock()
        cls.cmds, cls.gt, cls.odom = [], [], None
        rospy.Subscriber('/mobile_base/commands/velocity', Twist, cls.on_cmd, queue_size=500)
        rospy.Subscriber('/ground_truth/odom', Odometry, cls.on_gt, queue_size=100)
        rospy.Subscriber('/odom', Odometry, cls.on_odom, queue_size=10)
        cls.grid_pub = rospy.Publisher('/test_grid', OccupancyGrid, queue_size=1, latch=True)
        cls.client = actionlib.SimpleActionClient('/patterns/execute', ExecutePatternAction)
        cls.client2 = actionlib.SimpleActionClient('/patterns/execute', ExecutePatternAction)
        deadline = time.time() + 60.0
        while time.time() < deadline and not rospy.is_shutdown():
            if (cls.client.wait_for_server(rospy.Duration(0.5)) and cls.client2.wait_for_server(rospy.Duration(0.5))
                    and cls.gt and cls.odom is not None):
                break
            time.sleep(0.1)
        else:
            raise AssertionError('no action server, ground truth or odometry within 60 s')

    @classmethod
    def on_cmd(cls, m):
        with cls.lock:
            cls.cmds.append((rospy.get_time(), m.linear.x, m.angular.z))  # simulated time

    @classmethod
    def on_gt(cls, m):
        p = m.pose.pose
        with cls.lock:
            cls.gt.append((m.header.stamp.to_sec(), p.position.x, p.position.y, yaw_of(p.orientation),
                           m.twist.twist.linear.x, m.twist.twist.angular.z))

    @classmethod
    def on_odom(cls, m):
        p = m.pose.pose
        with cls.lock:
            cls.odom = (p.position.x, p.position.y, yaw_of(p.orientation))

    # --- helpers ------------------------------------------------------------------
    def wait_for(self, pred, timeout_s, what):
        deadline = time.time() + timeout_s
        while time.time() < deadline and not rospy.is_shutdown():
            if pred():
                return
            time.sleep(0.02)
        self.fail('%s within %.0f s (wall)' % (what, timeout_s))

    def latest_gt(self):
        with self.lock:
            return self.gt[-1]

    def world_t_odom(self):
        """The odometry frame in the world, from the ground truth and the odometry now."""
        with self.lock:
            g, o = self.gt[-1], self.odom
        return compose(g[1:4], inverse(o))

    def wait_standing(self):
        self.wait_for(lambda: abs(self.latest_gt()[4]) < 1e-4 and abs(self.latest_gt()[5]) < 1e-4, 20.0,
                      'the base standing')

    def run_goal(self, client, g, timeout_s, feedback=None):
        client.send_goal(g, feedback_cb=(lambda f: feedback.append((rospy.get_time(), time.time(), f)))
                         if feedback is not None else None)
        self.assertTrue(client.wait_for_result(rospy.Duration(timeout_s)), 'no result within %.0f s' % timeout_s)
        return client.get_state(), client.get_result()

    def free_rectangle_in_odom(self):
        """The free loop area as (x, y, yaw, size_x, size_y) in the odometry frame."""
        odom_t_world = inverse(self.world_t_odom())
        corner = compose(odom_t_world, (FREE_MIN[0], FREE_MIN[1], 0.0))
        return corner[0], corner[1], wrap(corner[2]), FREE_MAX[0] - FREE_MIN[0], FREE_MAX[1] - FREE_MIN[1]

    def publish_grid(self, world_corner, size_x, size_y):
        """A free grid over the world-frame rectangle, in the map frame (through the static map -> odom)."""
        map_t_world = compose(MAP_T_ODOM, inverse(self.world_t_odom()))
        o = compose(map_t_world, (world_corner[0], world_corner[1], 0.0))
        g = OccupancyGrid()
        g.header.frame_id = 'map'
        g.header.stamp = rospy.Time.now()
        g.info.resolution = 0.05
        g.info.width, g.info.height = int(round(size_x / 0.05)), int(round(size_y / 0.05))
        g.info.origin.position.x, g.info.origin.position.y = o[0], o[1]
        g.info.origin.orientation.z, g.info.origin.orientation.w = math.sin(o[2] / 2), math.cos(o[2] / 2)
        g.data = [0] * (g.info.width * g.info.height)
        self.grid_pub.publish(g)

    # --- tests --------------------------------------------------------------------
    def test_1_malformed_goals_are_refused(self):
        self.wait_standing()
        gt0 = self.latest_gt()
        with self.lock:
            n_cmds = len(self.cmds)
        # An area too small for a 1.0 x 0.8 m loop, around the robot.
        ox, oy, oyaw = self.odom
        c, s = math.cos(oyaw), math.sin(oyaw)
        small = dict(area=G.AREA_RECTANGLE, rect_x_m=ox - 0.6 * c + 0.5 * s, rect_y_m=oy - 0.6 * s - 0.5 * c,
                     rect_yaw_rad=oyaw, rect_size_x_m=1.2, rect_size_y_m=1.0, loop_length_m=1.0,
                     loop_width_m=0.8)
        # The same as a grid in the map frame: if the node put the robot in the
        # wrong place of it, the refusal would say the start is not free.
        self.publish_grid((gt0[1] - 0.6, gt0[2] - 0.5), 1.2, 1.0)
        grid = dict(area=G.AREA_GRID, grid_topic='/test_grid', loop_length_m=1.0, loop_width_m=0.8)
        cases = [
            (goal(length_m=-1.0), 'pattern2 length_m must be > 0'),
            (goal(pattern=G.PATTERN_1, spots=-2), 'pattern1 spots must be >= 1'),
            (goal(growth_m=-0.2), 'pattern2 growth_m must be >= 0'),
            (goal(settle_s=-1.0), 'settle_s must be >= 0'),
            (goal(area=G.AREA_RECTANGLE, rect_size_x_m=-2.0, rect_size_y_m=2.0), 'rectangle size_x_m must be > 0'),
            (goal(**small), 'Pattern 2: the area is too small for one 1.00 x 0.80 m loop'),
            (goal(**grid), 'Pattern 2: the area is too small for one 1.00 x 0.80 m loop'),
            (goal(area=G.AREA_GRID, grid_topic='/no_such_grid'), 'no nav_msgs/OccupancyGrid on /no_such_grid'),
            (goal(linear_speed_mps=1.0), "linear_speed_mps = 1 m/s is above the base's limit base_max_v_mps = 0.7"),
            (goal(max_w_radps=4.0), "max_w_radps = 4 rad/s is above the base's limit base_max_w_radps = 3.14"),
            (goal(max_v_mps=0.5), "max_v_mps = 0.5 m/s is above the executor's limit ~max_v_mps = 0.3"),
            (goal(max_accel_mps2=-0.5), 'max_accel_mps2 must be > 0'),
            (goal(pattern=3), 'pattern must be 1 or 2, got 3'),
            (goal(area=7), 'area must be 0 (none), 1 (rectangle) or 2 (grid), got 7'),
        ]
        for g, expected in cases:
            state, result = self.run_goal(self.client, g, 20.0)
            rospy.loginfo('refused: %s', result.message)
            self.assertEqual(state, GoalStatus.ABORTED, (expected, result))
            self.assertEqual(result.outcome, ExecutePatternResult.REFUSED, (expected, result))
            self.assertIn(expected, result.message)
            self.assertIn(expected, self.client.get_goal_status_text())
            self.assertEqual(result.distance_m, 0.0)
        rospy.sleep(0.5)
        gt1 = self.latest_gt()
        with self.lock:
            after = self.cmds[n_cmds:]
        self.assertTrue(all(v == 0.0 and w == 0.0 for _, v, w in after), after)
        self.assertLess(math.hypot(gt1[1] - gt0[1], gt1[2] - gt0[2]), 0.001)
        self.assertLess(abs(wrap(gt1[3] - gt0[3])), math.radians(0.1))

    def test_2_pattern2_runs_to_completion_on_the_plan(self):
        self.wait_standing()
        t0_wall = time.time()
        gt0 = self.latest_gt()
        with self.lock:
            n_gt, n_cmds = len(self.gt), len(self.cmds)
        feedback = []
        state, result = self.run_goal(self.client, goal(), 240.0, feedback)
        wall_s = time.time() - t0_wall
        with self.lock:
            path = self.gt[n_gt:]
            cmds = self.cmds[n_cmds:]
        self.assertEqual(state, GoalStatus.SUCCEEDED, result)
        self.assertEqual(result.outcome, ExecutePatternResult.COMPLETED)
        self.assertEqual(result.message, 'completed')
        self.assertEqual(result.description, 'Pattern 2: 2 loops from 1.00 x 0.80 m, growing 0.20 m')
        self.assertEqual(result.segment_count, 18)  # 2 x (4 sides + 4 quarter turns) + 2 settles
        self.assertEqual(result.segments_done, 18)
        self.assertAlmostEqual(result.planned_distance_m, 8.0, places=6)
        self.assertAlmostEqual(result.distance_m, 8.0, delta=0.3)
        self.assertAlmostEqual(result.turned_rad, 4 * math.pi, delta=0.1 * 4 * math.pi)  # gyro noise adds
        self.assertEqual(result.planned_coverage, -1.0)
        self.assertEqual(result.frame_id, 'odom')
        # The plan in the world: the loops from the true start pose.
        corners = [(0.0, 0.0)]
        for k in range(2):
            L, W = 1.0 + 0.2 * k, 0.8 + 0.2 * k
            corners += [(L, 0.0), (L, W), (0.0, W), (0.0, 0.0)]
        plan = [compose(gt0[1:4], (x, y, 0.0))[:2] for x, y in corners]
        worst = max(distance_to_polyline(p[1:3], plan) for p in path)
        end = path[-1]
        rospy.loginfo('pattern 2 done in %.1f s simulated (%.1f s wall, planned %.1f s): %.2f m driven, true path '
                      'at most %.3f m from the plan, ends %.3f m from the start; %d feedback messages',
                      result.duration_s, wall_s, result.planned_duration_s, result.distance_m, worst,
                      math.hypot(end[1] - gt0[1], end[2] - gt0[2]), len(feedback))
        self.assertLess(worst, 0.10)
        self.assertLess(math.hypot(end[1] - gt0[1], end[2] - gt0[2]), 0.10)
        self.assertLess(abs(end[4]), 0.01)
        self.assertAlmostEqual(result.duration_s, result.planned_duration_s, delta=0.25 * result.planned_duration_s)
        # The feedback: bounded rate (5 Hz of wall time), counting down.
        self.assertGreater(len(feedback), 20)
        self.assertLessEqual(len(feedback), 5.0 * wall_s * 1.1 + 3)
        first, last = feedback[0][2], feedback[-1][2]
        self.assertEqual(first.segment_count, 18)
        self.assertAlmostEqual(first.distance_left_m, 8.0, delta=0.1)
        self.assertAlmostEqual(first.time_left_s, result.planned_duration_s, delta=2.0)
        self.assertLess(last.distance_left_m, 0.1)
        self.assertGreater(last.progress, 0.9)
        progress = [f.progress for _, _, f in feedback]
        self.assertTrue(all(b >= a - 0.02 for a, b in zip(progress, progress[1:])), progress)
        self.assertTrue(all(f.state == f.RUNNING for _, _, f in feedback))
        self.assertIn('forward 1.00 m', [f.segment_type for _, _, f in feedback])
        # The node's limits, and a stand at the end: the last command zero.
        self.assertLessEqual(max(abs(v) for _, v, _ in cmds), 0.3 + 1e-9)
        self.assertLessEqual(max(abs(w) for _, _, w in cmds), 1.0 + 1e-9)
        self.assertEqual(cmds[-1][1:], (0.0, 0.0))

    def test_3_preemption_brakes_to_a_stand_within_half_a_second(self):
        self.wait_standing()
        x, y, yaw, sx, sy = self.free_rectangle_in_odom()
        g = goal(area=G.AREA_RECTANGLE, rect_x_m=x, rect_y_m=y, rect_yaw_rad=yaw, rect_size_x_m=sx,
                 rect_size_y_m=sy, loop_length_m=1.0, loop_width_m=0.8, overlap=0.3, safety_margin_m=0.2)
        feedback = []
        self.client.send_goal(g, feedback_cb=lambda f: feedback.append(f))
        # Mid-segment: in a forward, at the paper's speed.
        self.wait_for(lambda: feedback and feedback[-1].segment_type.startswith('forward')
                      and feedback[-1].state == feedback[-1].RUNNING and self.latest_gt()[4] > 0.195,
                      60.0, 'a forward at 0.2 m/s')
        with self.lock:
            n_gt, n_cmds = len(self.gt), len(self.cmds)
        t0 = rospy.get_time()
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)))
        state, result = self.client.get_state(), self.client.get_result()
        rospy.sleep(1.0)
        with self.lock:
            after = [p for p in self.gt[n_gt:] if p[0] >= t0]
            cmds = [c for c in self.cmds[n_cmds:]]
        self.assertEqual(state, GoalStatus.PREEMPTED, result)
        self.assertEqual(result.outcome, ExecutePatternResult.PREEMPTED)
        self.assertEqual(result.message, 'preempted')
        self.assertIn('over the 2.20 x 2.80 m rectangle', result.description)
        self.assertGreater(result.planned_coverage, 0.5)
        self.assertGreater(result.distance_m, 0.05)
        self.assertLess(result.segments_done, result.segment_count)
        # The first moment from which the base stands.
        moving = [p for p in after if abs(p[4]) >= 0.01 or abs(p[5]) >= 0.02]
        t_stop = max(p[0] for p in moving) + 0.02 if moving else t0  # the next 50 Hz sample stands
        rospy.loginfo('preempted at %.1f m/s: the base stands %.3f s later (the result after %.1f m, %.1f s)',
                      after[0][4] if after else float('nan'), t_stop - t0, result.distance_m, result.duration_s)
        self.assertTrue(any(p[0] > t_stop for p in after))
        self.assertLessEqual(t_stop - t0, 0.5)
        # Braked, not stopped dead: the commands come down a ramp within max_decel_mps2 (1.0 m/s^2).
        vs = [v for _, v, _ in cmds]
        self.assertTrue(vs and vs[-1] == 0.0, vs)
        self.assertTrue(all(b <= a + 1e-9 for a, b in zip(vs, vs[1:])), vs)
        self.assertGreaterEqual(len([v for v in vs if 0.0 < v < 0.15]), 2, vs)
        # And it stays put.
        gt_a = self.latest_gt()
        rospy.sleep(1.0)
        gt_b = self.latest_gt()
        self.assertLess(math.hypot(gt_b[1] - gt_a[1], gt_b[2] - gt_a[2]), 0.001)

    def test_4_a_new_goal_preempts_the_running_one(self):
        self.wait_standing()
        self.publish_grid(FREE_MIN, FREE_MAX[0] - FREE_MIN[0], FREE_MAX[1] - FREE_MIN[1])
        fa, fb = [], []
        a = goal(pattern=G.PATTERN_1, area=G.AREA_GRID, grid_topic='/test_grid', spot_spacing_m=1.0,
                 safety_margin_m=0.2)
        self.client.send_goal(a, feedback_cb=lambda f: fa.append(rospy.get_time()))
        self.wait_for(lambda: len(fa) >= 5 and abs(self.latest_gt()[5]) + abs(self.latest_gt()[4]) > 0.05, 30.0,
                      'the grid goal driving')
        self.client2.send_goal(goal(pattern=G.PATTERN_1, spots=1, settle_s=0.0),
                               feedback_cb=lambda f: fb.append((rospy.get_time(), f)))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)))
        ra = self.client.get_result()
        self.assertEqual(self.client.get_state(), GoalStatus.PREEMPTED, ra)
        self.assertEqual(ra.message, 'preempted by a new goal')
        self.assertIn("over the grid's free space (44 x 56 cells of 0.050 m)", ra.description)
        self.assertGreater(ra.planned_coverage, 0.5)
        self.wait_for(lambda: len(fb) >= 3, 20.0, 'the new goal driving')
        self.assertEqual(fb[-1][1].segment_count, 1)
        self.assertEqual(self.client2.get_state(), GoalStatus.ACTIVE)
        self.client2.cancel_goal()
        self.assertTrue(self.client2.wait_for_result(rospy.Duration(5.0)))
        self.assertEqual(self.client2.get_state(), GoalStatus.PREEMPTED)
        rb = self.client2.get_result()
        self.assertEqual(rb.message, 'preempted')
        # The new goal started where the old one had braked to a stand.
        self.assertLess(math.hypot(rb.start_x_m - ra.end_x_m, rb.start_y_m - ra.end_y_m), 0.002, (ra, rb))
        self.assertLess(abs(wrap(rb.start_yaw_rad - ra.end_yaw_rad)), math.radians(0.2))

    def test_5_without_odometry_a_goal_is_refused(self):
        client = actionlib.SimpleActionClient('/patterns_no_odom/execute', ExecutePatternAction)
        self.assertTrue(client.wait_for_server(rospy.Duration(10.0)))
        state, result = self.run_goal(client, goal(), 10.0)
        self.assertEqual(state, GoalStatus.ABORTED, result)
        self.assertEqual(result.outcome, ExecutePatternResult.REFUSED)
        self.assertEqual(result.message, 'no odometry on /no_odom for the start pose')


if __name__ == '__main__':
    rostest.rosrun(PKG, 'patterns_action', PatternsActionTest)
