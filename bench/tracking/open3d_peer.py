#!/usr/bin/python3
"""Open3D's frame-to-model dense SLAM (open3d.t.pipelines.slam, CPU) on the
frames listed by opencv_peers (OUT_DIR/frames.txt), as in Open3D's
dense_slam.py example: depth only (point-to-plane ICP against the raycast
model, the example's default), or with --colour the joint depth and colour
term (Method.Hybrid, the model's colour raycast). Writes
OUT_DIR/open3d_slam[_colour]_trajectory.txt (TUM, T_W_C, first camera = world)
and OUT_DIR/open3d_slam[_colour]_times.txt (ms per frame, image loading
excluded). Exits 3 with a message when open3d cannot be imported (the
benchmark then skips it).

usage: open3d_peer.py DATASET_DIR OUT_DIR [--threads N] [--colour]
"""
import os
import sys
import time


def read_intrinsics(path):
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith('#'):
                v = [float(x) for x in line.split()]
                return v[0], v[1], v[2], v[3], v[4], v[5], v[6]
    raise RuntimeError(path + ': no intrinsics line')


def quaternion(R):
    import numpy as np
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2.0
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    return x, y, z, w


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    dataset, out = sys.argv[1], sys.argv[2]
    threads = 2
    if '--threads' in sys.argv:
        threads = int(sys.argv[sys.argv.index('--threads') + 1])
    colour = '--colour' in sys.argv
    prefix = 'open3d_slam_colour' if colour else 'open3d_slam'
    os.environ.setdefault('OMP_NUM_THREADS', str(threads))
    try:
        import numpy as np
        import open3d as o3d
        import open3d.core as o3c
    except ImportError as e:
        print('open3d_peer: open3d is not importable (%s); skipped' % e)
        return 3
    w, h, fx, fy, cx, cy, depth_scale = read_intrinsics(
        os.path.join(dataset, 'intrinsics.txt'))
    frames = []
    with open(os.path.join(out, 'frames.txt')) as f:
        for line in f:
            t, rgb, depth = line.split()
            frames.append((float(t), rgb, depth))
    device = o3c.Device('CPU:0')
    intr = o3c.Tensor([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], o3c.Dtype.Float64)
    T = np.identity(4)
    # Parameters of Open3D's dense_slam.py defaults.
    voxel_size, block_count, depth_max, depth_min = 3.0 / 512, 40000, 3.0, 0.1
    trunc_mult, odom_thr = 8.0, 0.07
    model = o3d.t.pipelines.slam.Model(voxel_size, 16, block_count,
                                       o3c.Tensor(T), device)
    input_frame = o3d.t.pipelines.slam.Frame(int(h), int(w), intr, device)
    raycast_frame = o3d.t.pipelines.slam.Frame(int(h), int(w), intr, device)
    poses, times = [], []
    for i, (t, rgb_path, depth_path) in enumerate(frames):
        depth = o3d.t.io.read_image(depth_path).to(device)
        color = o3d.t.io.read_image(rgb_path).to(device)
        t0 = time.perf_counter()
        input_frame.set_data_from_image('depth', depth)
        input_frame.set_data_from_image('color', color)
        if i > 0:
            result = model.track_frame_to_model(input_frame, raycast_frame,
                                                depth_scale, depth_max, odom_thr,
                                                o3d.t.pipelines.odometry.Method.Hybrid if colour else
                                                o3d.t.pipelines.odometry.Method.PointToPlane)
            T = T @ result.transformation.cpu().numpy()
        model.update_frame_pose(i, o3c.Tensor(T))
        model.integrate(input_frame, depth_scale, depth_max, trunc_mult)
        model.synthesize_model_frame(raycast_frame, depth_scale, depth_min,
                                     depth_max, trunc_mult, colour)
        if i > 0:
            times.append(1000.0 * (time.perf_counter() - t0))
        poses.append((t, T.copy()))
    tmp = os.path.join(out, prefix + '_trajectory.txt.tmp')
    with open(tmp, 'w') as f:
        f.write('# open3d.t.pipelines.slam frame-to-model (%s), T_W_C\n' % ('hybrid' if colour else 'point-to-plane'))
        for t, P in poses:
            x, y, z, qw = quaternion(P[:3, :3])[0], quaternion(P[:3, :3])[1], \
                quaternion(P[:3, :3])[2], quaternion(P[:3, :3])[3]
            f.write('%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n' %
                    (t, P[0, 3], P[1, 3], P[2, 3], x, y, z, qw))
    os.replace(tmp, os.path.join(out, prefix + '_trajectory.txt'))
    with open(os.path.join(out, prefix + '_times.txt'), 'w') as f:
        f.write(''.join('%.3f\n' % v for v in times))
    print('%s: %d frames, median %.1f ms' %
          (prefix, len(frames), float(np.median(times)) if times else 0.0))
    return 0


if __name__ == '__main__':
    sys.exit(main())
