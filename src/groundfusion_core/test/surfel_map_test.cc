#include "groundfusion_core/mapping/surfel_map.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "groundfusion_core/tracking/dense_tracker.h"
#include "groundfusion_core/camera/pinhole_camera.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::poseFrom;
using test::SyntheticScene;

struct Prepared {
  cv::Mat vertices, normals;
};

// Vertices from the (noisy) depth, normals from a smoothed copy taken from
// pyramid level `normal_level`, as the pipeline does with its defaults. With
// fusion_level 1 (the pipeline's default), the vertices are those of the
// 2x2-downsampled raw depth and the normals those of pyramid level 1, for
// the camera cam.level(1); `rgb` is then the colour resized to that level.
struct PreparedLevel {
  cv::Mat vertices, normals, rgb;
  PinholeCamera camera;
};
PreparedLevel prepareLevel(const RgbdFrame& f, const PinholeCamera& cam, int fusion_level,
                           int normal_level = 1) {
  cv::Mat smooth;
  cv::bilateralFilter(f.depth, smooth, 5, 0.03, 3.0);
  smooth.setTo(0.0f, f.depth == 0.0f);
  const TrackingFrame tf = buildTrackingFrame(smooth, f.intensity, cam, 3, cv::Mat(), normal_level);
  PreparedLevel p;
  p.camera = cam.level(fusion_level);
  cv::Mat depth = f.depth;
  for (int l = 0; l < fusion_level; ++l) depth = downsampleDepth(depth);
  p.vertices = depthToVertexMap(depth, p.camera);
  p.normals = tf.normals[fusion_level];
  p.rgb = f.rgb;
  if (fusion_level > 0) {
    cv::resize(f.rgb, p.rgb, cv::Size(p.camera.width, p.camera.height), 0, 0, cv::INTER_AREA);
  }
  return p;
}
Prepared prepare(const RgbdFrame& f, const PinholeCamera& cam, int normal_level = 1) {
  const PreparedLevel p = prepareLevel(f, cam, 0, normal_level);
  return {p.vertices, p.normals};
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

// Accuracy and coverage of a prediction against the direct rendering of the
// true scene (noise sigma(z) = sa + sb z^2 of one raw frame).
struct PredictionCheck {
  int covered = 0, holes = 0, bad = 0, truth = 0;
  double rms_ratio = 0.0, worst_ratio = 0.0;
};

// "Where the map has surface": a pixel whose cell on the grid of
// `surface_camera` (the camera the map was fused at; full resolution or a
// pyramid level of it) is within 1 cell of the projection of an active
// surfel centre (computed here, independently of the renderer). Pixels near
// depth edges and on surfaces seen at grazing incidence are not checked.
PredictionCheck checkPrediction(const SurfelMap& map, const SyntheticScene& scene,
                                const PinholeCamera& cam, const PinholeCamera& surface_camera,
                                const SE3& T_W_V, const ModelPrediction& view, double sa,
                                double sb) {
  const RgbdFrame truth = scene.render(cam, T_W_V, 1.0);
  const int scale = cam.width / surface_camera.width;
  PredictionCheck r;
  double sq = 0.0;
  // Surfaces seen at grazing incidence are not fused by design
  // (min_view_cosine): they are not "where the map has surface".
  const cv::Mat true_v = depthToVertexMap(truth.depth, cam);
  const cv::Mat true_n = vertexToNormalMap(true_v, 0.05f);
  const float min_cos = map.config().min_view_cosine + 0.1f;
  const PinholeCamera& sc = surface_camera;
  cv::Mat has_surface(sc.height, sc.width, CV_8UC1, cv::Scalar(0));
  {
    const SE3 T_V_W = T_W_V.inverse();
    const SurfelArray& a = map.active();
    for (size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d pc = T_V_W * Eigen::Vector3d(a.px[i], a.py[i], a.pz[i]);
      if (pc.z() < 0.1) continue;
      const Eigen::Vector2d uv = sc.project(pc);
      const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          if (u + du >= 0 && v + dv >= 0 && u + du < sc.width && v + dv < sc.height) {
            has_surface.at<uint8_t>(v + dv, u + du) = 1;
          }
        }
      }
    }
  }
  // Debugging (GF_DEBUG_HOLES): the active centres near a pixel.
  auto printNear = [&](int x, int y, float zt) {
    const SE3 T_V_W = T_W_V.inverse();
    const SurfelArray& a = map.active();
    std::vector<std::pair<double, size_t>> near;
    for (size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d pc = T_V_W * Eigen::Vector3d(a.px[i], a.py[i], a.pz[i]);
      if (pc.z() < 0.1) continue;
      const Eigen::Vector2d uv = cam.project(pc);
      const double d = std::hypot(uv.x() - x, uv.y() - y);
      if (d < 3.0 && pc.z() < 3.7) near.push_back({d, i});
    }
    std::sort(near.begin(), near.end());
    std::printf("near %d,%d z %.3f:", x, y, zt);
    for (size_t k = 0; k < std::min<size_t>(4, near.size()); ++k) {
      const size_t i = near[k].second;
      const Eigen::Vector3d pc = T_V_W * Eigen::Vector3d(a.px[i], a.py[i], a.pz[i]);
      const Eigen::Vector2d uv = cam.project(pc);
      std::printf(" [d %.2f at %.1f,%.1f r %.2f px c %.2f z %.3f]", near[k].first, uv.x(), uv.y(),
          a.radius_m[i] * cam.fx / pc.z(), a.confidence[i], pc.z());
    }
    std::printf("\n");
  };
  const int m = std::max(2, map.config().max_splat_half_px) * scale;
  for (int y = m; y < cam.height - m; ++y) {
    for (int x = m; x < cam.width - m; ++x) {
      const float zt = truth.depth.at<float>(y, x);
      if (!(zt > 0.0f) || zt > map.config().max_depth_m) continue;
      const cv::Vec3f tn = true_n.at<cv::Vec3f>(y, x), tv = true_v.at<cv::Vec3f>(y, x);
      if (std::isnan(tn[2]) || std::fabs(tn.dot(tv)) < min_cos * std::sqrt(tv.dot(tv))) continue;
      // Pixels within 2 px (or a larger splat radius, max_splat_half_px; in
      // pixels of the fused level) of a depth discontinuity are excluded: a
      // splat of the nearer surface, and the normals of the smoothed depth,
      // legitimately overlap there.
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
      ++r.truth;
      const float zp = view.depth.at<float>(y, x);
      if (!(zp > 0.0f)) {
        if (has_surface.at<uint8_t>(y / scale, x / scale)) {
          ++r.holes;
          if (std::getenv("GF_DEBUG_HOLES") && r.holes < 25) {
            printNear(x, y, zt);
          }
        }
        continue;
      }
      ++r.covered;
      const double sigma = sa + sb * zt * zt;
      const double err = std::fabs(zp - zt);
      sq += err * err / (sigma * sigma);
      r.worst_ratio = std::max(r.worst_ratio, err / sigma);
      if (err > 3.0 * sigma) {
        ++r.bad;
        if (std::getenv("GF_DEBUG_HOLES")) {
          std::printf("bad %d,%d true z %.4f predicted %.4f (%.1f sigma), index %d\n", x, y, zt, zp,
                      err / sigma, view.index.at<int32_t>(y, x));
          printNear(x, y, zt);
        }
      }
    }
  }
  r.rms_ratio = std::sqrt(sq / std::max(1, r.covered));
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
    cv::imwrite(std::string(std::getenv("GF_DEBUG_DIR")) + "/pred_err_" +
                    std::to_string(surface_camera.width) + ".png", err);
  }
  std::printf("prediction (fused at %dx%d): %d of %d checked pixels covered, %d holes, error rms "
              "%.3f sigma, worst %.2f sigma, %d > 3 sigma\n",
              sc.width, sc.height, r.covered, r.truth, r.holes, r.rms_ratio, r.worst_ratio, r.bad);
  return r;
}

// Index, vertices and normals are consistent with the depth.
void expectConsistentPrediction(const ModelPrediction& view, const SurfelMap& map) {
  for (int y = 0; y < view.depth.rows; y += 7) {
    for (int x = 0; x < view.depth.cols; x += 7) {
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

// Fuses 12 noisy frames of the room along a short path at pyramid level
// `fusion_level` (associating with the full-resolution prediction, as the
// pipeline does) and returns the map.
SurfelMap fuseRoom(const PinholeCamera& cam, int fusion_level, double sa, double sb,
                   SE3 (*pose)(double)) {
  const SyntheticScene scene = SyntheticScene::room();
  SurfelMap map{SurfelMapConfig()};
  ModelPrediction pred;
  const int frames = 12;
  for (int i = 0; i < frames; ++i) {
    const SE3 T_W_C = pose(double(i) / (frames - 1));
    const RgbdFrame f = scene.render(cam, T_W_C, i / 30.0, sa, sb, 7 + i);
    const PreparedLevel p = prepareLevel(f, cam, fusion_level);
    map.fuse(p.vertices, p.normals, p.rgb, p.camera, T_W_C, i / 30.0, i, i > 0 ? &pred : nullptr);
    pred = map.predict(cam, T_W_C);
  }
  return map;
}

SE3 roomPath(double s) {
  return poseFrom({0.06 * s, -0.02 * s, 0.05 * s}, {0.0, 0.06 * s, 0.01 * s});
}

TEST(SurfelMapTest, PredictionMatchesDirectRenderingWithoutHoles) {
  const PinholeCamera cam;
  const double sa = 0.001, sb = 0.0015;  // sigma(z) = 1 mm + 1.5 mm * z^2
  const SurfelMap map = fuseRoom(cam, 0, sa, sb, roomPath);
  const SE3 T_W_V = roomPath(0.45);  // a view between the fused ones
  const ModelPrediction view = map.predict(cam, T_W_V);
  const PredictionCheck r =
      checkPrediction(map, SyntheticScene::room(), cam, cam, T_W_V, view, sa, sb);
  // Holes where the map has surface: measured 9 of 283k covered pixels
  // (pixels next to depth edges and grazing surfaces where the 1 px
  // neighbourhood test is loose).
  EXPECT_LT(r.holes, r.covered / 5000);
  // Within the depth noise, and better than a single raw frame (rms 1 sigma,
  // 0.27 % beyond 3 sigma): measured rms 0.49 sigma, worst 2.4 sigma. Every
  // covered pixel must be within 3 sigma of the single-frame noise. (Before
  // the confidence-aware rendering 1.2 % were beyond it, worst 6 sigma: the
  // single-measurement surfels fusion creates from the noise tail showed
  // through, and through gaps between the discs of the fused surface.)
  EXPECT_LT(r.rms_ratio, 0.6);
  EXPECT_EQ(r.bad, 0);
  EXPECT_LT(r.worst_ratio, 3.0);
  expectConsistentPrediction(view, map);
}

// The room fused as the pipeline fuses it (fusion_level 1: the 2x2-downsampled
// raw depth at 320x240), and a view between the fused poses.
struct HalfFusedRoom {
  PinholeCamera cam;
  double sa = 0.001, sb = 0.0015;
  SurfelMap map = fuseRoom(cam, 1, sa, sb, roomPath);
  SE3 T_W_V = roomPath(0.45);
};

TEST(SurfelMapTest, HalfResolutionFusionPredictsFullResolutionWithoutHoles) {
  // As the pipeline runs (fusion_level 1): the surfels are ~2 px apart at
  // 640x480, and predict() renders at 640x480, where ~3 of 4 pixels have no
  // centre of their own and are filled by the discs of their neighbours.
  const HalfFusedRoom room;
  const PinholeCamera& cam = room.cam;
  const double sa = room.sa, sb = room.sb;
  const SurfelMap& map = room.map;
  const SE3& T_W_V = room.T_W_V;
  const ModelPrediction view = map.predict(cam, T_W_V);
  const PredictionCheck r =
      checkPrediction(map, SyntheticScene::room(), cam, cam.level(1), T_W_V, view, sa, sb);
  // Measured: all 273498 checked pixels covered (0 holes; before the
  // hole_fill_half_px fallback 294 holes where a pixel's nearest centres
  // were 2 px away), error rms 0.17 sigma, worst 1.6 sigma (before the
  // isolated unstable centres were hidden: one pixel at 6.2 sigma, a
  // single-measurement surfel 13 cm in front of the wall at 3.8 m).
  EXPECT_EQ(r.holes, 0);
  EXPECT_GT(r.covered, r.truth * 0.999);
  EXPECT_EQ(r.bad, 0);
  EXPECT_LT(r.worst_ratio, 3.0);
  EXPECT_LT(r.rms_ratio, 0.3);
  expectConsistentPrediction(view, map);
}

// prediction_level 1: the surface images rendered at 320x240 from the map
// fused at 320x240 (one centre per pixel there), the index image for fusion
// still at 640x480 and that of the full-resolution rendering.
TEST(SurfelMapTest, HalfResolutionRenderingKeepsTheFullResolutionIndex) {
  const HalfFusedRoom room;
  const SurfelMap& map = room.map;
  const PinholeCamera& cam = room.cam;
  const ModelPrediction full = map.predict(cam, room.T_W_V);
  const ModelPrediction half = map.predict(cam, room.T_W_V, 1);
  const PinholeCamera hc = cam.level(1);
  EXPECT_EQ(half.render_level, 1);
  EXPECT_EQ(half.renderCamera().width, hc.width);
  for (const cv::Mat* m : {&half.vertices, &half.normals, &half.intensity, &half.depth}) {
    EXPECT_EQ(m->size(), cv::Size(hc.width, hc.height));
  }
  ASSERT_EQ(half.index.size(), full.index.size());
  // The index: the same centres (the full-resolution rendering also leaves
  // out unstable centres floating alone in front of a surface).
  int set = 0, differ = 0;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const int a = full.index.at<int32_t>(y, x), b = half.index.at<int32_t>(y, x);
      if (a >= 0) ++set;
      if (a >= 0 && a != b) ++differ;
    }
  }
  EXPECT_GT(set, cam.width * cam.height / 8);
  EXPECT_EQ(differ, 0);
  // The surface at half resolution: no holes, within the noise, as the
  // full-resolution rendering is at its pixels.
  const PredictionCheck r =
      checkPrediction(map, SyntheticScene::room(), hc, hc, room.T_W_V, half, room.sa, room.sb);
  EXPECT_EQ(r.holes, 0);
  EXPECT_GT(r.covered, r.truth * 0.999);
  EXPECT_EQ(r.bad, 0);
  EXPECT_LT(r.rms_ratio, 0.3);
  EXPECT_NEAR(half.validFraction(), full.validFraction(), 0.01);
  expectConsistentPrediction(half, map);
  // Its pyramid serves the tracker's finest level with the rendered level.
  const std::vector<PredictionLevel> pyr = buildPredictionPyramid(half, 3);
  ASSERT_EQ(pyr.size(), 3u);
  EXPECT_EQ(pyr[0].vertices.data, pyr[1].vertices.data);
  EXPECT_EQ(pyr[0].camera.width, hc.width);
  EXPECT_EQ(pyr[2].vertices.cols, cam.level(2).width);
  EXPECT_THROW(buildPredictionPyramid(half, 1), std::invalid_argument);
  EXPECT_THROW(map.predict(cam, room.T_W_V, 4), std::invalid_argument);
  EXPECT_THROW(map.predict(cam, room.T_W_V, -1), std::invalid_argument);
}

// The horizontal shift (pixels) of the predicted intensity against the true
// image at T_W_V: the least-squares d of I_pred(u) = I_true(u + d), over the
// pixels the prediction covers with both neighbours on the same surface.
double predictedIntensityShiftPx(const SurfelMap& map, const PinholeCamera& cam,
                                 const SE3& T_W_V) {
  const ModelPrediction view = map.predict(cam, T_W_V);
  const RgbdFrame truth = SyntheticScene::room().render(cam, T_W_V, 0.0);
  double sxy = 0.0, sxx = 0.0;
  for (int v = 2; v < cam.height - 2; ++v) {
    for (int u = 2; u < cam.width - 2; ++u) {
      const float z = truth.depth.at<float>(v, u);
      if (!(view.depth.at<float>(v, u) > 0.0f) || !(z > 0.0f)) continue;
      if (std::fabs(truth.depth.at<float>(v, u - 1) - z) > 0.02f ||
          std::fabs(truth.depth.at<float>(v, u + 1) - z) > 0.02f) {
        continue;  // depth edge: the colour is not a smooth function there
      }
      const double gx =
          0.5 * (truth.intensity.at<float>(v, u + 1) - truth.intensity.at<float>(v, u - 1));
      const double r = view.intensity.at<float>(v, u) - truth.intensity.at<float>(v, u);
      sxy += r * gx;
      sxx += gx * gx;
    }
  }
  return sxx > 0.0 ? sxy / sxx : 0.0;
}

// A camera panning at 13 mrad per frame (office_loop's turns: 0.4 rad/s at
// 30 Hz), fused at half resolution as the pipeline does. The surfels seen
// longest, with the highest confidence, lie on the side the camera turns
// away from; a prediction that shows the most confident disc's colour shifts
// the texture towards them, and the photometric term then over-estimates the
// turn (office_loop, visual: +6.4 mrad of yaw over one loop with that
// rendering, -1.1 mrad with the blend).
TEST(SurfelMapTest, PredictedColourIsNotShiftedOnATurn) {
  const PinholeCamera cam;
  const SyntheticScene scene = SyntheticScene::room();
  auto pan = [](int i) { return poseFrom({0.0, 0.0, 0.0}, {0.0, 0.013 * i, 0.0}); };
  double shift[2];
  for (const bool blend : {false, true}) {
    SurfelMapConfig config;
    config.blend_colour = blend;
    SurfelMap map{config};
    ModelPrediction pred;
    const int frames = 12;
    for (int i = 0; i < frames; ++i) {
      const RgbdFrame f = scene.render(cam, pan(i), i / 30.0, 0.001, 0.0015, 7 + i);
      const PreparedLevel p = prepareLevel(f, cam, 1);
      map.fuse(p.vertices, p.normals, p.rgb, p.camera, pan(i), i / 30.0, i,
               i > 0 ? &pred : nullptr);
      pred = map.predict(cam, pan(i));
    }
    // The next frame's reference: the model at the last pose.
    shift[blend] = predictedIntensityShiftPx(map, cam, pan(frames - 1));
  }
  std::printf("texture shift of the prediction: %+.4f px (most confident disc), %+.4f px "
              "(blend)\n", shift[0], shift[1]);
  // Measured: -0.0119 px with the most confident disc's colour, +0.0030 px
  // with the blend. (A yaw error of 16.6 urad per turning frame, what
  // office_loop's visual tracking showed, is 0.0087 px at f = 525 px.)
  EXPECT_LT(std::fabs(shift[1]), 0.006);
  EXPECT_GT(std::fabs(shift[0]), 0.008);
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

// A frame fused with a confidence scale (placed by odometry while tracking was
// lost) adds that fraction of the weight: its surfels need as many more views
// to become stable, and count that much less in the averages.
TEST(SurfelMapTest, ConfidenceScaleWeighsTheMeasurements) {
  const PinholeCamera cam;
  const SyntheticScene wall = SyntheticScene::plane({0, 0, -1}, -2.0);
  const RgbdFrame f = wall.render(cam, SE3(), 0.0);
  const Prepared p = prepare(f, cam);
  SurfelMap full{SurfelMapConfig()}, low{SurfelMapConfig()};
  full.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.0, 0, nullptr);
  low.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.0, 0, nullptr, 0.25f);
  ASSERT_EQ(full.active().size(), low.active().size());
  const size_t i = full.active().size() / 2;
  EXPECT_FLOAT_EQ(low.active().confidence[i], 0.25f * full.active().confidence[i]);
  // A full-weight view of the wall 2 mm nearer moves the full surfel half way
  // (weights 1 : 1) and the low-confidence one 4/5 of the way (0.25 : 1).
  const RgbdFrame g = SyntheticScene::plane({0, 0, -1}, -1.998).render(cam, SE3(), 0.1);
  const Prepared q = prepare(g, cam);
  ModelPrediction pf = full.predict(cam, SE3()), pl = low.predict(cam, SE3());
  full.fuse(q.vertices, q.normals, g.rgb, cam, SE3(), 0.1, 1, &pf);
  low.fuse(q.vertices, q.normals, g.rgb, cam, SE3(), 0.1, 1, &pl);
  full.predict(cam, SE3());  // completes the write-back of the fused surfels
  low.predict(cam, SE3());
  EXPECT_NEAR(2.0f - full.active().pz[i], 0.001f, 1e-4f);
  EXPECT_NEAR(2.0f - low.active().pz[i], 0.0016f, 1e-4f);
  // Outside (0, 1]: refused, the map unchanged.
  const size_t n = low.active().size();
  EXPECT_THROW(low.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.2, 2, nullptr, 0.0f),
               std::invalid_argument);
  EXPECT_THROW(low.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.2, 2, nullptr, 1.5f),
               std::invalid_argument);
  EXPECT_EQ(low.active().size(), n);
}

// Frames that are tracked but not fused (the ROS nodelet behind real time)
// leave gaps in the frame indices the map sees: the unstable timeout and the
// active window count fused frames, not frame indices.
TEST(SurfelMapTest, TimeoutsCountFusedFramesNotFrameIndices) {
  const PinholeCamera cam;
  const SyntheticScene wall = SyntheticScene::plane({0, 0, -1}, -2.0);
  SurfelMapConfig c;
  c.unstable_timeout_frames = 3;
  c.confidence_stable = 1e9f;  // never stable: every surfel is subject to the timeout
  c.active_window_frames = 2;
  SurfelMap map(c);
  const RgbdFrame f = wall.render(cam, SE3(), 0.0);
  const Prepared p = prepare(f, cam);
  map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 0.0, 0, nullptr);
  const size_t first = map.active().size();
  ASSERT_GT(first, 250000u);
  // Fused every 10th frame: 3 more fusions are within the timeout (the old
  // frame-index rule removed everything at the second one).
  for (int k = 1; k <= 3; ++k) {
    const ModelPrediction pred = map.predict(cam, SE3());
    const FusionStats s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), k, 10 * k, &pred);
    EXPECT_EQ(s.removed_outliers, 0) << "fusion " << k;
    EXPECT_EQ(s.moved_inactive, 0) << "fusion " << k;
  }
  EXPECT_GT(map.active().size(), first * 95 / 100);
  // The fourth one later: the surfels created at the first are timed out.
  const ModelPrediction pred = map.predict(cam, SE3());
  const FusionStats s = map.fuse(p.vertices, p.normals, f.rgb, cam, SE3(), 4.0, 40, &pred);
  EXPECT_GT(s.removed_outliers, static_cast<int>(first * 9 / 10));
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

TEST(SurfelMapTest, MemoryFollowsTheSurfelsHeldNotTheMostEverActive) {
  const PinholeCamera cam;
  SurfelMapConfig c;
  c.active_window_frames = 3;
  SurfelMap map(c);
  const SyntheticScene room = SyntheticScene::room();
  // A full view at pose a (~300k surfels), then at pose b, turned away, a
  // view whose depth is a 100 x 100 window only: a's surfels go inactive.
  const SE3 a, b = poseFrom({0, 0, 0}, {0, M_PI, 0});
  const RgbdFrame fa = room.render(cam, a, 0.0);
  RgbdFrame fb = room.render(cam, b, 0.0);
  cv::Mat keep = cv::Mat::zeros(fb.depth.size(), CV_8UC1);
  keep(cv::Rect(270, 190, 100, 100)).setTo(255);
  fb.depth.setTo(0.0f, keep == 0);
  const Prepared pa = prepare(fa, cam), pb = prepare(fb, cam);
  map.fuse(pa.vertices, pa.normals, fa.rgb, cam, a, 0.0, 0, nullptr);
  const size_t peak = map.active().size();
  ASSERT_GT(peak, 250000u);
  ModelPrediction pred;
  for (int i = 1; i < 8; ++i) {
    map.fuse(pb.vertices, pb.normals, fb.rgb, cam, b, 0.1 * i, i, i > 1 ? &pred : nullptr);
    pred = map.predict(cam, b);
  }
  const SurfelMapStats st = map.stats();
  ASSERT_GT(st.inactive, peak * 9 / 10);
  ASSERT_LT(st.active, peak / 10);
  // Arrays sized to what they hold: the active ones at most twice their
  // surfels (+ per-surfel scratch), the inactive ones 1.25 times. Keeping the
  // active arrays at their peak would be ~2x this.
  const size_t per_surfel = SurfelArray::kBytesPerSurfel;
  const size_t bound = (2 * st.active + 8192) * (per_surfel + 64) + (st.inactive + st.inactive / 4 + 4096) * per_surfel +
                       (1u << 20);
  EXPECT_LE(st.memory_bytes, bound) << st.active << " active, " << st.inactive << " inactive";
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

// Fuses the room along a path that turns 90 degrees (noisy depth, short
// unstable timeout: outliers are removed every frame) into a map with blocks
// of `block_size_m`.
SurfelMap fuseTurningRoom(float block_size_m, std::vector<SE3>* poses) {
  const PinholeCamera cam;
  SurfelMapConfig c;
  c.block_size_m = block_size_m;
  c.unstable_timeout_frames = 5;
  SurfelMap map(c);
  const SyntheticScene scene = SyntheticScene::room();
  ModelPrediction pred;
  const int frames = 20;
  for (int i = 0; i < frames; ++i) {
    const double s = double(i) / (frames - 1);
    const SE3 T_W_C = poseFrom({0.1 * s, 0.0, 0.05 * s}, {0.0, 0.5 * M_PI * s, 0.0});
    poses->push_back(T_W_C);
    const RgbdFrame f = scene.render(cam, T_W_C, i / 30.0, 0.002, 0.002, 31 + i);
    const Prepared p = prepare(f, cam);
    map.fuse(p.vertices, p.normals, f.rgb, cam, T_W_C, i / 30.0, i, i > 0 ? &pred : nullptr);
    pred = map.predict(cam, T_W_C);
  }
  return map;
}

// Every active surfel is in exactly one block, the one it was indexed in,
// and the stable count is that of the arrays.
void expectConsistentIndex(const SurfelMap& map) {
  const SurfelBlockIndex& index = map.blockIndex();
  const SurfelArray& a = map.active();
  ASSERT_EQ(index.surfelCount(), a.size());
  std::vector<int> seen(a.size(), 0);
  size_t members = 0;
  for (const int32_t b : index.blockIds()) {
    for (const int32_t i : index.block(b).members) {
      ASSERT_GE(i, 0);
      ASSERT_LT(static_cast<size_t>(i), a.size());
      ++seen[i];
      ++members;
      ASSERT_EQ(index.blockOf(i), b);
    }
  }
  EXPECT_EQ(members, a.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(seen[i], 1) << "surfel " << i;
  size_t stable = 0;
  for (size_t i = 0; i < a.size(); ++i) stable += a.confidence[i] >= map.config().confidence_stable;
  EXPECT_EQ(map.stats().stable_active, stable);
}

TEST(SurfelMapTest, SpatialIndexChangesTheCostNotTheResult) {
  // Blocks of 0.25 m (the room spans hundreds) and of 100 m (the whole room
  // in the 8 blocks around the origin): the same frames give the same map
  // and the same predictions, while culling visits fewer surfels.
  std::vector<SE3> poses_fine, poses_coarse;
  const SurfelMap fine = fuseTurningRoom(0.25f, &poses_fine);
  const SurfelMap coarse = fuseTurningRoom(100.0f, &poses_coarse);
  EXPECT_GT(fine.blockIndex().blockCount(), 100u);
  EXPECT_LE(coarse.blockIndex().blockCount(), 8u);
  // Each map lays its surfels out by its own blocks; of equally confident
  // surfels on a pixel the renderer takes the one of the lower index, which
  // the two layouts may order differently: beyond that the maps agree.
  const SurfelArray &a = fine.active(), &b = coarse.active();
  ASSERT_GT(a.size(), 100000u);
  EXPECT_NEAR(double(a.size()), double(b.size()), 1e-3 * a.size());
  EXPECT_NEAR(double(fine.stats().stable_active), double(coarse.stats().stable_active),
              1e-3 * a.size());
  expectConsistentIndex(fine);
  expectConsistentIndex(coarse);
  const PinholeCamera cam;
  for (const SE3& T : {poses_fine.front(), poses_fine[7], poses_fine.back()}) {
    const ModelPrediction pf = fine.predict(cam, T), pc = coarse.predict(cam, T);
    ASSERT_GT(pf.valid_pixels, 100000);
    EXPECT_NEAR(pf.valid_pixels, pc.valid_pixels, 1e-3 * pf.valid_pixels);
    cv::Mat differ = cv::abs(pf.depth - pc.depth) > 1e-4f;
    EXPECT_LT(cv::countNonZero(differ), pf.valid_pixels / 200);
    EXPECT_LE(pf.candidates, pc.candidates);
  }
  // Looking back at where the path started, the blocks seen at its end are
  // behind the camera: the prediction considers under 70 % of the surfels.
  const ModelPrediction start = fine.predict(cam, poses_fine.front());
  std::printf("prediction at the start: %zu of %zu surfels considered (blocks of 0.25 m)\n",
              start.candidates, a.size());
  EXPECT_LT(start.candidates, a.size() * 7 / 10);
}

TEST(SurfelMapTest, BlocksLeaveTheActiveWindowWholeAndTheIndexStaysConsistent) {
  const PinholeCamera cam;
  SurfelMapConfig c;
  c.active_window_frames = 3;
  c.block_size_m = 0.3f;
  SurfelMap map(c);
  const SyntheticScene room = SyntheticScene::room();
  // Look one way for 5 frames, then turn around and stay: the first view's
  // blocks leave the window (stable and unstable surfels alike).
  const SE3 a, b = poseFrom({0, 0, 0}, {0, M_PI, 0});
  ModelPrediction pred;
  size_t moved = 0, first = 0;
  const int frames = 14;
  for (int i = 0; i < frames; ++i) {
    const SE3& T = i < 5 ? a : b;
    const RgbdFrame f = room.render(cam, T, 0.1 * i, 0.002, 0.002, 5 + i);
    const Prepared p = prepare(f, cam);
    const FusionStats s = map.fuse(p.vertices, p.normals, f.rgb, cam, T, 0.1 * i, i,
                                   i > 0 && i != 5 ? &pred : nullptr);
    moved += s.moved_inactive;
    if (i == 4) first = map.active().size();
    pred = map.predict(cam, T);
    expectConsistentIndex(map);
  }
  EXPECT_GT(moved, first * 9 / 10);
  EXPECT_EQ(map.stats().inactive, moved);
  // No active block that nothing was fused into for the window.
  for (const int32_t id : map.blockIndex().blockIds()) {
    EXPECT_GE(map.blockIndex().block(id).last_frame, frames - 1 - c.active_window_frames);
  }
  // Looking back, nothing is rendered: the first view's blocks are inactive.
  EXPECT_EQ(map.predict(cam, a).valid_pixels, 0);
}

TEST(BlockIndexTest, FrustumCullingIsConservative) {
  // Random boxes and points: a point inside a box that projects into the
  // image within the depth range always has its box reported visible.
  const PinholeCamera cam;
  const ViewFrustum f = ViewFrustum::of(cam, poseFrom({0.3, -0.2, 0.1}, {0.2, 0.7, -0.1}), 0.3f, 5.0f);
  std::srand(7);
  auto uniform = [](float lo, float hi) { return lo + (hi - lo) * float(std::rand()) / RAND_MAX; };
  int visible_points = 0, culled = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Eigen::Vector3f lo(uniform(-6, 6), uniform(-6, 6), uniform(-6, 6));
    const Eigen::Vector3f hi = lo + Eigen::Vector3f::Constant(uniform(0.05f, 0.6f));
    const bool may = f.mayIntersect(lo, hi);
    culled += !may;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3f w(uniform(lo.x(), hi.x()), uniform(lo.y(), hi.y()), uniform(lo.z(), hi.z()));
      const Eigen::Vector3f p = f.R_C_W * w + f.t_C_W;
      if (p.z() < f.near_m || p.z() > f.far_m) continue;
      const float u = f.fx * p.x() / p.z() + f.cx, v = f.fy * p.y() / p.z() + f.cy;
      if (u < -0.5f || v < -0.5f || u >= cam.width - 0.5f || v >= cam.height - 0.5f) continue;
      ++visible_points;
      ASSERT_TRUE(may) << "a visible point's box was culled (trial " << trial << ")";
    }
  }
  EXPECT_GT(visible_points, 100);
  EXPECT_GT(culled, 15000);  // most random boxes are outside a 57 x 43 degree view
}

TEST(BlockIndexTest, DetachAndRenumberKeepEveryBlockConsistent) {
  SurfelBlockIndex index(0.5f, 0.1f);
  std::vector<Eigen::Vector3f> pos;
  std::srand(3);
  auto uniform = [](float lo, float hi) { return lo + (hi - lo) * float(std::rand()) / RAND_MAX; };
  for (int round = 0; round < 20; ++round) {
    for (int k = 0; k < 500; ++k) {
      pos.emplace_back(uniform(-2, 2), uniform(-2, 2), uniform(0, 1));
      index.add(static_cast<int32_t>(pos.size() - 1), pos.back().x(), pos.back().y(), pos.back().z());
    }
    // Remove a random fifth, largest index first, the last taking each place.
    std::vector<int32_t> gone;
    for (size_t i = 0; i < pos.size(); ++i) {
      if (std::rand() % 5 == 0) gone.push_back(static_cast<int32_t>(i));
    }
    std::sort(gone.begin(), gone.end(), std::greater<int32_t>());
    for (const int32_t i : gone) {
      index.detach(i);
      const int32_t last = static_cast<int32_t>(pos.size() - 1);
      if (i != last) {
        pos[i] = pos[last];
        index.renumber(last, i);
      }
      pos.pop_back();
    }
    index.truncate(pos.size());
  }
  ASSERT_EQ(index.surfelCount(), pos.size());
  size_t members = 0;
  for (const int32_t b : index.blockIds()) {
    const SurfelBlockIndex::Block& blk = index.block(b);
    for (const int32_t i : blk.members) {
      ++members;
      ASSERT_EQ(index.blockOf(i), b);
      ASSERT_EQ(index.keyOf(pos[i].x(), pos[i].y(), pos[i].z()), blk.key) << "surfel " << i;
    }
  }
  EXPECT_EQ(members, pos.size());
  EXPECT_LE(index.blockCount(), 8u * 8u * 2u);
  EXPECT_THROW(SurfelBlockIndex(0.0f, 0.1f), std::invalid_argument);
  EXPECT_THROW(index.add(0, 0, 0, 0), std::logic_error);
}

TEST(SurfelMapTest, RejectsMalformedInput) {
  SurfelMap map{SurfelMapConfig()};
  const PinholeCamera cam;
  cv::Mat v(480, 640, CV_32FC3), rgb_small(240, 320, CV_8UC3);
  EXPECT_THROW(map.fuse(v, v, rgb_small, cam, SE3(), 0.0, 0, nullptr), std::invalid_argument);
  SurfelMapConfig bad;
  bad.max_depth_m = 0.1f;
  EXPECT_THROW(SurfelMap{bad}, std::invalid_argument);
  SurfelMapConfig bad_block;
  bad_block.block_size_m = 0.0f;
  EXPECT_THROW(SurfelMap{bad_block}, std::invalid_argument);
  SurfelMapConfig bad_far;
  bad_far.render_max_depth_m = -1.0f;
  EXPECT_THROW(SurfelMap{bad_far}, std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
