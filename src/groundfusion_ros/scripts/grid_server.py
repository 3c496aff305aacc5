#!/usr/bin/python3
"""grid_server: a saved 2D occupancy grid (map_server's map.yaml + image) for a
navigation stack, as map_server serves it (Debian 12 packages no map_server).

Publishes nav_msgs/OccupancyGrid on `map` and nav_msgs/MapMetaData on
`map_metadata` (both latched) and answers nav_msgs/GetMap on `static_map`, from
the YAML given as ~map (or the first argument, as `rosrun map_server map_server
FILE.yaml`). The YAML's keys as map_server reads them: image (relative to the
YAML), resolution [m/cell], origin [x, y, yaw] of the lower-left pixel, negate,
occupied_thresh, free_thresh, mode (trinary, scale or raw). Images: binary or
ASCII PGM (what the SLAM's ~save_map writes), and PNG when OpenCV's Python
bindings are installed. ~frame_id (map) names the grid's frame.

A missing or bad file or key is named and the node exits with status 1 (as
map_server does); nothing is published."""
import os
import sys

import yaml


class MapError(Exception):
    pass


def read_pgm(path):
    """(width, height, maxval, pixels row-major top row first) of a P2 / P5 PGM."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:2] not in (b"P2", b"P5"):
        raise MapError(f"{path}: not a PGM image (magic {data[:2]!r}, expected P5 or P2)")
    tokens, pos = [], 0
    # Header: magic, width, height, maxval, with '#' comments.
    while len(tokens) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if pos < len(data) and data[pos:pos + 1] == b"#":
            while pos < len(data) and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise MapError(f"{path}: truncated PGM header")
        tokens.append(data[start:pos])
    magic = tokens[0]
    try:
        w, h, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    except ValueError:
        raise MapError(f"{path}: bad PGM header {tokens[1:]!r}")
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise MapError(f"{path}: bad PGM size {w}x{h} or maxval {maxval}")
    if magic == b"P5":
        pos += 1  # the single whitespace after maxval
        bpp = 1 if maxval < 256 else 2
        raw = data[pos:pos + w * h * bpp]
        if len(raw) < w * h * bpp:
            raise MapError(f"{path}: PGM data has {len(raw)} bytes, expected {w * h * bpp} for {w}x{h}")
        if bpp == 1:
            px = list(raw)
        else:
            px = [(raw[2 * i] << 8) | raw[2 * i + 1] for i in range(w * h)]
    else:
        vals = data[pos:].split()
        if len(vals) < w * h:
            raise MapError(f"{path}: PGM has {len(vals)} values, expected {w * h} for {w}x{h}")
        px = [int(v) for v in vals[:w * h]]
    return w, h, maxval, px


def read_image(path):
    if path.lower().endswith((".pgm", ".pnm")):
        return read_pgm(path)
    try:
        import cv2
    except ImportError:
        raise MapError(f"{path}: only PGM images can be read without OpenCV's Python bindings")
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise MapError(f"{path}: not a readable image")
    return img.shape[1], img.shape[0], 255, [int(v) for v in img.reshape(-1)]


def load_map(yaml_path):
    """(info dict, cells row-major from the grid's row 0 = the image's bottom row)."""
    try:
        with open(yaml_path) as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise MapError(f"{yaml_path}: {e.strerror}")
    except yaml.YAMLError as e:
        raise MapError(f"{yaml_path}: not YAML ({e})")
    if not isinstance(doc, dict):
        raise MapError(f"{yaml_path}: expected a map with image, resolution, origin, ...")

    def need(key):
        if key not in doc:
            raise MapError(f"{yaml_path}: missing key '{key}'")
        return doc[key]

    def number(key, default=None):
        v = doc.get(key, default) if default is not None else need(key)
        try:
            return float(v)
        except (TypeError, ValueError):
            raise MapError(f"{yaml_path}: '{key}' must be a number, got {v!r}")

    image = need("image")
    if not isinstance(image, str) or not image:
        raise MapError(f"{yaml_path}: 'image' must be a file name, got {image!r}")
    resolution = number("resolution")
    if not resolution > 0:
        raise MapError(f"{yaml_path}: 'resolution' must be > 0, got {resolution}")
    origin = need("origin")
    if not (isinstance(origin, (list, tuple)) and len(origin) == 3):
        raise MapError(f"{yaml_path}: 'origin' must be [x, y, yaw], got {origin!r}")
    try:
        origin = [float(v) for v in origin]
    except (TypeError, ValueError):
        raise MapError(f"{yaml_path}: 'origin' must be three numbers, got {origin!r}")
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapError(f"{yaml_path}: 'negate' must be 0 or 1, got {negate!r}")
    occ = number("occupied_thresh", 0.65)
    free = number("free_thresh", 0.196)
    if not (0.0 <= free < occ <= 1.0):
        raise MapError(f"{yaml_path}: need 0 <= free_thresh < occupied_thresh <= 1, got {free} and {occ}")
    mode = doc.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{yaml_path}: 'mode' must be trinary, scale or raw, got {mode!r}")
    img_path = image if os.path.isabs(image) else os.path.join(os.path.dirname(os.path.abspath(yaml_path)), image)
    if not os.path.exists(img_path):
        raise MapError(f"{yaml_path}: its image {img_path} does not exist")
    w, h, maxval, px = read_image(img_path)
    cells = [0] * (w * h)
    for r in range(h):
        row = h - 1 - r  # grid row 0 is the image's bottom row
        for c in range(w):
            v = px[r * w + c]
            if mode == "raw":
                cells[row * w + c] = v if v <= 100 else -1
                continue
            p = (v / maxval) if negate else (maxval - v) / maxval
            if p > occ:
                cells[row * w + c] = 100
            elif p < free:
                cells[row * w + c] = 0
            elif mode == "scale":
                cells[row * w + c] = int(round(99 * (p - free) / (occ - free)))
            else:
                cells[row * w + c] = -1
    return {"width": w, "height": h, "resolution": resolution, "origin": origin}, cells


def main():
    import math

    import rospy
    from nav_msgs.msg import MapMetaData, OccupancyGrid
    from nav_msgs.srv import GetMap, GetMapResponse

    argv = rospy.myargv(sys.argv)
    rospy.init_node("grid_server")
    path = rospy.get_param("~map", argv[1] if len(argv) > 1 else "")
    frame = rospy.get_param("~frame_id", "map")
    if not path:
        rospy.logfatal("grid_server: no map: set ~map (or give the map.yaml as the first argument)")
        sys.exit(1)
    try:
        info, cells = load_map(path)
    except MapError as e:
        rospy.logfatal("grid_server: %s", e)
        sys.exit(1)
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.header.stamp = rospy.Time.now()
    meta = MapMetaData()
    meta.map_load_time = msg.header.stamp
    meta.resolution = info["resolution"]
    meta.width, meta.height = info["width"], info["height"]
    x, y, yaw = info["origin"]
    meta.origin.position.x, meta.origin.position.y = x, y
    meta.origin.orientation.z, meta.origin.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    msg.info = meta
    msg.data = cells
    map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
    meta_pub = rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True)
    rospy.Service("static_map", GetMap, lambda _req: GetMapResponse(map=msg))
    map_pub.publish(msg)
    meta_pub.publish(meta)
    rospy.loginfo("grid_server: %s, %dx%d cells at %.3f m in %s", path, meta.width, meta.height,
                  meta.resolution, frame)
    rospy.spin()


if __name__ == "__main__":
    main()
