// Peers for the tracking benchmark: OpenCV contrib rgbd FastICPOdometry and
// RgbdICPOdometry, frame to frame, on the frames of a TUM-layout dataset as
// associated by groundfusion's own reader (so every method sees the same
// frames). Writes OUT_DIR/<method>_trajectory.txt (TUM, T_W_C with the first
// camera as world), OUT_DIR/<method>_times.txt (ms per frame: frame
// preparation + odometry, image loading excluded) and OUT_DIR/frames.txt
// (timestamp rgb depth, for the Open3D script). Threads: cv::setNumThreads(N).
//
//   opencv_peers DATASET_DIR OUT_DIR [--threads N] [--max-frames N]
#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>
#include <string>
#include <vector>

#include "groundfusion_core/io/trajectory_io.h"
#include "groundfusion_core/io/tum_dataset.h"

using namespace groundfusion;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: opencv_peers DATASET_DIR OUT_DIR [--threads N] [--max-frames N]\n");
    return 2;
  }
  const std::string dir = argv[1], out = argv[2];
  int threads = 2;
  long max_frames = -1;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--threads") {
      threads = std::atoi(argv[i + 1]);
    } else if (a == "--max-frames") {
      max_frames = std::atol(argv[i + 1]);
    } else {
      std::fprintf(stderr, "opencv_peers: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  cv::setNumThreads(threads);
  try {
    const TumDataset ds = TumDataset::load(dir);
    const PinholeCamera& cam = ds.camera();
    size_t n = ds.size();
    if (max_frames >= 0) n = std::min<size_t>(n, max_frames);
    {
      std::ofstream f(out + "/frames.txt");
      f.precision(6);
      f << std::fixed;
      for (size_t i = 0; i < n; ++i) {
        f << ds.pair(i).timestamp_s << " " << ds.pair(i).rgb_path << " " << ds.pair(i).depth_path
          << "\n";
      }
    }
    cv::Mat K = (cv::Mat_<float>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    struct Method {
      std::string name;
      cv::Ptr<cv::rgbd::Odometry> odo;
    };
    std::vector<Method> methods;
    methods.push_back({"opencv_fast_icp", cv::rgbd::FastICPOdometry::create(K)});
    methods.push_back({"opencv_rgbd_icp", cv::rgbd::RgbdICPOdometry::create(K)});
    std::vector<cv::Mat> grey(n), depth(n);
    for (size_t i = 0; i < n; ++i) {
      const RgbdFrame f = ds.loadFrame(i);
      f.intensity.convertTo(grey[i], CV_8UC1, 255.0);
      depth[i] = f.depth;
    }
    for (Method& m : methods) {
      std::vector<StampedPose> traj;
      std::vector<double> ms;
      cv::Mat T_W = cv::Mat::eye(4, 4, CV_64FC1);
      cv::Ptr<cv::rgbd::OdometryFrame> prev;
      int failures = 0;
      for (size_t i = 0; i < n; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        cv::Ptr<cv::rgbd::OdometryFrame> cur =
            cv::rgbd::OdometryFrame::create(grey[i], depth[i], cv::Mat(), cv::Mat(), int(i));
        if (prev) {
          cv::Mat Rt;
          // As OpenCV's odometry_evaluation sample: Rt maps the current frame
          // into the previous one, T_W_cur = T_W_prev * Rt.
          const bool ok = m.odo->compute(cur, prev, Rt);
          if (ok && !Rt.empty()) {
            T_W = T_W * Rt;
          } else {
            ++failures;
          }
          ms.push_back(std::chrono::duration<double, std::milli>(
                           std::chrono::steady_clock::now() - t0).count());
        } else {
          m.odo->prepareFrameCache(cur, cv::rgbd::OdometryFrame::CACHE_ALL);
        }
        prev = cur;
        Eigen::Matrix4d T;
        cv::cv2eigen(T_W, T);
        traj.push_back({ds.pair(i).timestamp_s, SE3::fromMatrix(T)});
      }
      writeTrajectoryTum(out + "/" + m.name + "_trajectory.txt", traj, m.name);
      std::ofstream tf(out + "/" + m.name + "_times.txt");
      for (double v : ms) tf << v << "\n";
      std::printf("%s: %zu frames, %d failures\n", m.name.c_str(), n, failures);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "opencv_peers: %s\n", e.what());
    return 1;
  }
  return 0;
}
