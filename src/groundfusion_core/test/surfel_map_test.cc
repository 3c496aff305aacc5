#include "groundfusion_core/mapping/surfel_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "groundfusion_core/tracking/dense_tracker.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

struct Prepared {
  cv::Mat vertices, normals;
};

// Vertices from the (noisy) depth, normals from a smoothed copy taken from
// pyramid level `normal_level`, as the pipeline does with its defaults.
Prepared prepare(const RgbdFrame& f, const PinholeCamera& cam, int normal_level = 1) {
  cv::Mat smooth;
  cv::bilateralFilter(f.depth, smooth, 5, 0.03, 3.0);
  smooth.setTo(0.0f, f.depth == 0.0f);
  const TrackingFrame tf = buildTrackingFrame(smooth, f.intensity, cam, 3, cv::Mat(), normal_level);
  return {depthToVertexMap(f.depth, cam), tf.normals[0]};
}

double stddev(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= v.size();
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / v.size());
}

TEST(SurfelMapTest, FusedNoisyPlaneIsFlatterThanItsInput) {
  const PinholeCamera cam;
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, -1.0).normalized();
  const double d = -1.5;  // n . x = d, about 1.5 m in front
  const SyntheticScene scene = SyntheticScene::plane(n, d);
  SurfelMap map{SurfelMapConfig()};
  const double sigma = 0.004;  // 4 mm per-frame depth noise
  std::vector<double> input_dist;
  ModelPrediction pred;
  const int frames = 40;
  for (int i = 0; i < frames; ++i) {
    const SE3 T_W_C = poseFrom({0.003 * std::sin(0.7 * i), 0.002 * std::cos(0.5 * i), 0.0},
                               {0.002 * std::sin(0.3 * i), 0.0, 0.0});
    const RgbdFrame f = scene.render(cam, T_W_C, i / 30.0, sigma, 0.0, 100 + i);
    const Prepared p = prepare(f, cam);
    if (i == 0) {
      for (int y = 0; y < p.vertices.rows; y += 4) {
        for (int x = 0; x < p.vertices.cols; x += 4) {
          const cv::Vec3f v = p.vertices.at<cv::Vec3f>(y, x);
          if (std::isnan(v[2])) continue;
          input_dist.push_back(n.dot(T_W_C * Eigen::Vector3d(v[0], v[1], v[2])) - d);
        }
      }
    }
    const FusionStats fs =
        map.fuse(p.vertices, p.normals, f.rgb, cam, T_W_C, i / 30.0, i, i > 0 ? &pred : nullptr);
    if (i == frames - 1) {
      std::printf("last frame: %d measurements, %d fused, %d covered, %d created, %d outliers "
                  "removed\n",
                  fs.measurements, fs.fused, fs.covered, fs.created, fs.removed_outliers);
    }
    pred = map.predict(cam, T_W_C);
  }
  const SurfelArray& s = map.active();
  std::vector<double> fused_dist;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.confidence[i] < map.config().confidence_stable) continue;
    fused_dist.push_back(n.dot(Eigen::Vector3d(s.px[i], s.py[i], s.pz[i])) - d);
  }
  ASSERT_GT(fused_dist.size(), 100000u);
  const double in = stddev(input_dist), out = stddev(fused_dist);
  std::printf("plane thickness: input %.3f mm, fused %.3f mm (%zu stable surfels)\n", in * 1e3,
              out * 1e3, fused_dist.size());
  EXPECT_NEAR(in, sigma, 0.5e-3);
  EXPECT_LT(out * 3.0, in);
}

TEST(SurfelMapTest, PredictionMatchesDirectRenderingWithoutHoles) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  SurfelMap map{SurfelMapConfig()};
  const double sa = 0.001, sb = 0.0015;  // sigma(z) = 1 mm + 1.5 mm * z^2
  ModelPrediction pred;
  const int frames = 12;
  auto pose = [](double s) {
    return poseFrom({0.06 * s, -0.02 * s, 0.05 * s}, {0.0, 0.06 * s, 0.01 * s});
  };
  for (int i = 0; i < frames; ++i) {
    const SE3 T_W_C = pose(double(i) / (frames - 1));
    const RgbdFrame f = scene.render(cam, T_W_C, i / 30.0, sa, sb, 7 + i);
    const Prepared p = prepare(f, cam);
    map.fuse(p.vertices, p.normals, f.rgb, cam, T_W_C, i / 30.0, i, i > 0 ? &pred : nullptr);
    pred = map.predict(cam, T_W_C);
  }
  const SE3 T_W_V = pose(0.45);  // a view between the fused ones
  const ModelPrediction view = map.predict(cam, T_W_V);
  const RgbdFrame truth = scene.render(cam, T_W_V, 1.0);
  int covered = 0, holes = 0, checked = 0, bad = 0;
  double sq = 0.0, worst_ratio = 0.0;
  // Surfaces seen at grazing incidence are not fused by design
  // (min_view_cosine): they are not "where the map has surface".
  const cv::Mat true_v = depthToVertexMap(truth.depth, cam);
  const cv::Mat true_n = vertexToNormalMap(true_v, 0.05f);
  const float min_cos = map.config().min_view_cosine + 0.1f;
  // Where the map has surface: a pixel within 1 px of the projection of an
  // active surfel centre (computed here, independently of the renderer).
  cv::Mat has_surface(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
  {
    const SE3 T_V_W = T_W_V.inverse();
    const SurfelArray& a = map.active();
    for (size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d pc = T_V_W * Eigen::Vector3d(a.px[i], a.py[i], a.pz[i]);
      if (pc.z() < 0.1) continue;
      const Eigen::Vector2d uv = cam.project(pc);
      const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          if (u + du >= 0 && v + dv >= 0 && u + du < cam.width && v + dv < cam.height) {
            has_surface.at<uint8_t>(v + dv, u + du) = 1;
          }
        }
      }
    }
  }
  const int m = std::max(2, map.config().max_splat_half_px);
  for (int y = m; y < cam.height - m; ++y) {
    for (int x = m; x < cam.width - m; ++x) {
      const float zt = truth.depth.at<float>(y, x);
      if (!(zt > 0.0f) || zt > map.config().max_depth_m) continue;
      const cv::Vec3f tn = true_n.at<cv::Vec3f>(y, x), tv = true_v.at<cv::Vec3f>(y, x);
      if (std::isnan(tn[2]) || std::fabs(tn.dot(tv)) < min_cos * std::sqrt(tv.dot(tv))) continue;
      // Pixels within 2 px (or a larger splat radius, max_splat_half_px) of
      // a depth discontinuity are excluded: a splat of the nearer surface,
      // and the normals of the smoothed depth, legitimately overlap there.
      bool edge = false;
      for (int dy = -m; dy <= m && !edge; ++dy) {
        for (int dx = -m; dx <= m; ++dx) {
          if (std::fabs(truth.depth.at<float>(y + dy, x + dx) - zt) > 0.05f * zt) {
            edge = true;
            break;
          }
        }
      }
      if (edge) continue;
      const float zp = view.depth.at<float>(y, x);
      if (!(zp > 0.0f)) {
        if (has_surface.at<uint8_t>(y, x)) ++holes;
        continue;
      }
      ++covered;
      const double sigma = sa + sb * zt * zt;
      const double err = std::fabs(zp - zt);
      sq += err * err / (sigma * sigma);
      worst_ratio = std::max(worst_ratio, err / sigma);
      ++checked;
      if (err > 3.0 * sigma) ++bad;
    }
  }
  const double rms_ratio = std::sqrt(sq / checked);
  if (std::getenv("GF_DEBUG_DIR")) {
    cv::Mat err(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        const float zt = truth.depth.at<float>(y, x), zp = view.depth.at<float>(y, x);
        if (!(zt > 0.0f)) continue;
        if (!(zp > 0.0f)) { err.at<uint8_t>(y, x) = 255; continue; }
        const double sg = sa + sb * zt * zt;
        err.at<uint8_t>(y, x) = static_cast<uint8_t>(std::min(200.0, 40.0 * std::fabs(zp - zt) / sg));
      }
    }
    cv::imwrite(std::string(std::getenv("GF_DEBUG_DIR")) + "/pred_err.png", err);
  }
  std::printf("prediction: %d covered, %d holes, error rms %.3f sigma, worst %.2f sigma, %d > 3 "
              "sigma\n",
              covered, holes, rms_ratio, worst_ratio, bad);
  // Holes where the map has surface: measured 9 of 283k covered pixels
  // (pixels next to depth edges and grazing surfaces where the 1 px
  // neighbourhood test is loose).
  EXPECT_LT(holes, covered / 5000);
  // Within the depth noise, and better than a single raw frame (rms 1 sigma,
  // 0.27 % beyond 3 sigma): measured rms 0.49 sigma, worst 2.4 sigma. Every
  // covered pixel must be within 3 sigma of the single-frame noise. (Before
  // the confidence-aware rendering 1.2 % were beyond it, worst 6 sigma: the
  // single-measurement surfels fusion creates from the noise tail showed
  // through, and through gaps between the discs of the fused surface.)
  EXPECT_LT(rms_ratio, 0.6);
  EXPECT_EQ(bad, 0);
  EXPECT_LT(worst_ratio, 3.0);
  // Index, vertices and normals are consistent with the depth.
  for (int y = 0; y < cam.height; y += 7) {
    for (int x = 0; x < cam.width; x += 7) {
      const float z = view.depth.at<float>(y, x);
      const int idx = view.index.at<int32_t>(y, x);
      EXPECT_LT(idx, static_cast<int>(map.active().size()));
      if (z > 0.0f) {
        EXPECT_FLOAT_EQ(view.vertices.at<cv::Vec3f>(y, x)[2], z);
        const cv::Vec3f nn = view.normals.at<cv::Vec3f>(y, x);
        EXPECT_NEAR(nn.dot(nn), 1.0, 1e-4);
        EXPECT_LE(nn.dot(view.vertices.at<cv::Vec3f>(y, x)), 0.0f);
      }
    }
  }
}

TEST(SurfelMapTest, FusionAveragesAndUnstableOutliersAreRemoved) {
  const PinholeCamera cam;
  const SyntheticScene wall = SyntheticScene::plane({0, 0, -1}, -2.0);
  SurfelMapConfig c;
  c.unstable_timeout_frames = 10;
  SurfelMap map(c);
  const RgbdFrame f = wall.render(cam, SE3(), 0.0);
  const Prepared p = prepare(f, cam);
  FusionStats s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.0, 0, nullptr);
  const size_t first = map.active().size();
  EXPECT_EQ(s.created, static_cast<int>(first));
  EXPECT_GT(first, 250000u);
  ModelPrediction pred = map.predict(cam, SE3());
  // The same view again: everything associates, nothing new.
  s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.1, 1, &pred);
  EXPECT_TRUE(s.associated);
  EXPECT_GT(s.fused, static_cast<int>(first * 0.95));
  EXPECT_LT(s.created, static_cast<int>(first * 0.01));
  EXPECT_EQ(map.active().last_frame[first / 2], 1);
  EXPECT_NEAR(map.active().pz[first / 2], 2.0f, 1e-4f);
  // Stale prediction (map changed since): no association, a duplicate layer.
  s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.2, 2, &pred);
  EXPECT_FALSE(s.associated);
  EXPECT_EQ(s.fused, 0);
  EXPECT_EQ(map.active().size(), 2 * first);
  // Keep fusing the view: the originals take the measurements and become
  // stable; the duplicates are never confirmed and are removed as outliers
  // once the timeout has passed.
  for (int i = 3; i < 16; ++i) {
    pred = map.predict(cam, SE3());
    s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.1 * i, i, &pred);
  }
  const SurfelMapStats st = map.stats();
  EXPECT_LT(st.active, first + first / 50) << "duplicates not removed";
  // Stable: all but the image corners, whose radial weight is too low to
  // reach confidence_stable within the timeout (they are re-created).
  EXPECT_GT(st.stable_active, first * 8 / 10);
}

TEST(SurfelMapTest, SurfelsSeenThroughAreRemoved) {
  const PinholeCamera cam;
  SurfelMap map{SurfelMapConfig()};
  // A wall at 1.5 m seen once (unstable), then the camera sees a wall at 3 m
  // through the same place: the near surfels violate free space.
  const RgbdFrame near = SyntheticScene::plane({0, 0, -1}, -1.5).render(cam, SE3(), 0.0);
  const Prepared pn = prepare(near, cam);
  map.fuse(pn.vertices, pn.normals, near.rgb, cam, SE3(), 0.0, 0, nullptr);
  const size_t before = map.active().size();
  ModelPrediction pred = map.predict(cam, SE3());
  const RgbdFrame far = SyntheticScene::plane({0, 0, -1}, -3.0).render(cam, SE3(), 0.1);
  const Prepared pf = prepare(far, cam);
  const FusionStats s = map.fuse(pf.vertices, pf.normals, far.rgb, cam, SE3(), 0.1, 1, &pred);
  EXPECT_GT(s.removed_free_space, static_cast<int>(before * 0.95));
  for (size_t i = 0; i < map.active().size(); ++i) {
    ASSERT_GT(map.active().pz[i], 2.9f) << "a near surfel survived";
  }
}

TEST(SurfelMapTest, UnseenSurfelsMoveToInactiveStorageAndMemoryIsBounded) {
  const PinholeCamera cam;
  SurfelMapConfig c;
  c.active_window_frames = 3;
  c.max_surfels = 500000;
  SurfelMap map(c);
  const SyntheticScene room = SyntheticScene::room();
  // Look one way, then turn around 180 degrees and stay there.
  const SE3 a, b = poseFrom({0, 0, 0}, {0, M_PI, 0});
  const RgbdFrame fa = room.render(cam, a, 0.0), fb = room.render(cam, b, 0.0);
  const Prepared pa = prepare(fa, cam), pb = prepare(fb, cam);
  map.fuse(pa.vertices, pa.normals, fa.rgb, cam, a, 0.0, 0, nullptr);
  const size_t seen_a = map.active().size();
  ModelPrediction pred;
  for (int i = 1; i < 8; ++i) {
    const FusionStats s = map.fuse(pb.vertices, pb.normals, fb.rgb, cam, b, 0.1 * i, i,
                                   i > 1 ? &pred : nullptr);
    pred = map.predict(cam, b);
    if (i == 1) {
      EXPECT_EQ(s.created + s.refused, static_cast<int>(map.active().size() - seen_a + s.refused));
    }
  }
  const SurfelMapStats st = map.stats();
  EXPECT_GT(st.inactive, 0u);
  EXPECT_LE(st.active + st.inactive, 500000u);
  EXPECT_GT(st.memory_bytes, (st.active + st.inactive) * SurfelArray::kBytesPerSurfel - 1);
  // The inactive ones are not rendered: looking back the prediction is empty.
  EXPECT_EQ(map.predict(cam, a).valid_pixels, 0);
}

TEST(SurfelMapTest, SurfelsFollowCorrectedAnchorPoses) {
  const PinholeCamera cam;
  SurfelMap map{SurfelMapConfig()};
  const SyntheticScene room = SyntheticScene::room();
  const SE3 a, b = poseFrom({0, 0, 0}, {0, M_PI, 0});
  const RgbdFrame fa = room.render(cam, a, 0.0), fb = room.render(cam, b, 0.1);
  const Prepared pa = prepare(fa, cam), pb = prepare(fb, cam);
  map.fuse(pa.vertices, pa.normals, fa.rgb, cam, a, 0.0, 0, nullptr);
  map.fuse(pb.vertices, pb.normals, fb.rgb, cam, b, 0.1, 1, nullptr);
  const SurfelArray before = map.active();
  const SE3 corrected_b = SE3::fromTranslation({0.1, 0.0, -0.2}) * b;
  map.correctPoses({{1, corrected_b}});
  const SE3 delta = corrected_b * b.inverse();
  const SurfelArray& after = map.active();
  ASSERT_EQ(after.size(), before.size());
  for (size_t i = 0; i < after.size(); i += 97) {
    const Eigen::Vector3d p0(before.px[i], before.py[i], before.pz[i]);
    const Eigen::Vector3d p1(after.px[i], after.py[i], after.pz[i]);
    const Eigen::Vector3d expected = after.anchor_frame[i] == 1 ? delta * p0 : p0;
    ASSERT_LT((p1 - expected).norm(), 1e-5);
  }
  EXPECT_LT(translationDistance(map.framePoses().at(1), corrected_b), 1e-12);
}

TEST(SurfelMapTest, PlyExportWritesAllSurfelsAtomically) {
  const PinholeCamera cam;
  SurfelMap map{SurfelMapConfig()};
  const RgbdFrame f = SyntheticScene::room().render(cam, SE3(), 0.0);
  const Prepared p = prepare(f, cam);
  map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.0, 0, nullptr);
  char dir[] = "/tmp/surfel_map_test_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string path = std::string(dir) + "/map.ply";
  map.exportPly(path);
  std::ifstream in(path, std::ios::binary);
  std::string line, header;
  size_t count = 0;
  while (std::getline(in, line)) {
    header += line + "\n";
    if (line.rfind("element vertex ", 0) == 0) count = std::stoul(line.substr(15));
    if (line == "end_header") break;
  }
  EXPECT_EQ(count, map.active().size());
  EXPECT_NE(header.find("property float nx"), std::string::npos);
  EXPECT_NE(header.find("property uchar red"), std::string::npos);
  const std::streampos data_start = in.tellg();
  in.seekg(0, std::ios::end);
  EXPECT_EQ(static_cast<size_t>(in.tellg() - data_start), count * (6 * 4 + 3 + 2 * 4));
  // Stable-only export of a single frame: nothing is stable yet.
  map.exportPly(path, true);
  std::ifstream in2(path);
  std::getline(in2, line);
  std::getline(in2, line);
  std::getline(in2, line);
  std::getline(in2, line);
  EXPECT_EQ(line, "element vertex 0");
  EXPECT_THROW(map.exportPly("/nonexistent_dir/map.ply"), std::runtime_error);
  std::remove(path.c_str());
  ::rmdir(dir);
}

TEST(SurfelMapTest, RejectsMalformedInput) {
  SurfelMap map{SurfelMapConfig()};
  const PinholeCamera cam;
  cv::Mat v(480, 640, CV_32FC3), rgb_small(240, 320, CV_8UC3);
  EXPECT_THROW(map.fuse(v, v, rgb_small, cam, SE3(), 0.0, 0, nullptr), std::invalid_argument);
  SurfelMapConfig bad;
  bad.max_depth_m = 0.1f;
  EXPECT_THROW(SurfelMap{bad}, std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
