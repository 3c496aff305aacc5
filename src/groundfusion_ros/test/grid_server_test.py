#!/usr/bin/python3
"""grid_server: the saved grid arrives on /map (latched) and from static_map with the
cells, geometry and frame of the file; bad files are named and the node exits 1."""
import os
import subprocess
import tempfile
import unittest

import rospy
import rostest
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap

PKG = "groundfusion_ros"
# The test grid's image rows top to bottom: 0 occupied, 254 free, 205 unknown.
EXPECTED = [0, 0, 0, 0,          # grid row 0 = the image's bottom row
            0, 0, 100, -1,
            100, 0, 0, -1]


class GridServerTest(unittest.TestCase):
    def check(self, m):
        self.assertEqual(m.header.frame_id, "map")
        self.assertEqual((m.info.width, m.info.height), (4, 3))
        self.assertAlmostEqual(m.info.resolution, 0.05, places=6)
        self.assertAlmostEqual(m.info.origin.position.x, -1.0)
        self.assertAlmostEqual(m.info.origin.position.y, 2.0)
        self.assertAlmostEqual(m.info.origin.orientation.w, 1.0)
        self.assertEqual(list(m.data), EXPECTED)

    def test_topic_and_service(self):
        self.check(rospy.wait_for_message("/map", OccupancyGrid, timeout=20.0))
        meta = rospy.wait_for_message("/map_metadata", MapMetaData, timeout=5.0)
        self.assertEqual((meta.width, meta.height), (4, 3))
        rospy.wait_for_service("/static_map", timeout=10.0)
        self.check(rospy.ServiceProxy("/static_map", GetMap)().map)

    def run_bad(self, yaml_text, image=None):
        d = tempfile.mkdtemp()
        if image is not None:
            with open(os.path.join(d, "m.pgm"), "wb") as f:
                f.write(image)
        path = os.path.join(d, "m.yaml")
        with open(path, "w") as f:
            f.write(yaml_text)
        ns = "bad_%d" % abs(hash(yaml_text))
        p = subprocess.run(["/usr/bin/python3", rospy.get_param("~script"), "__name:=" + ns, "_map:=" + path],
                           capture_output=True, text=True, timeout=30)
        return p.returncode, p.stdout + p.stderr

    def test_bad_files_are_named(self):
        good = b"P5\n2 2\n255\n" + bytes([0, 254, 254, 205])
        cases = [
            ("resolution: 0.05\norigin: [0, 0, 0]\n", good, "missing key 'image'"),
            ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", good, "'resolution' must be > 0"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n", good, "'origin' must be [x, y, yaw]"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", good,
             "free_thresh < occupied_thresh"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", b"P5\n4 4\n255\n" + bytes(3),
             "expected 16 for 4x4"),
            ("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", b"GIF89a", "not a PGM image"),
            ("image: other.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", good, "does not exist"),
            ("image: [m.pgm\n", None, "not YAML"),
        ]
        for text, image, why in cases:
            rc, out = self.run_bad(text, image)
            self.assertEqual(rc, 1, out)
            self.assertIn(why, out)


if __name__ == "__main__":
    rospy.init_node("grid_server_test")
    rostest.rosrun(PKG, "grid_server_test", GridServerTest)
