// Renderer: analytic depth of planes, exact pixel coverage of a known box,
// watertight meshes, the projector shadow, the noise on rendered planes,
// range limits, motion blur and thread-count independence.
#include "groundfusion_sim/renderer.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "groundfusion_sim/kinect_model.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

// Camera at the world origin looking along +x (optical z = world x, optical
// x = -world y, optical y = -world z).
SE3 lookAlongX(const Eigen::Vector3d& position = Eigen::Vector3d::Zero()) {
  return SE3(Simulator::linkToOptical().rotation(), position);
}

SceneMesh emptyMesh(MaterialType type = MaterialType::kPaint) {
  SceneMesh mesh;
  Material m;
  m.name = "m";
  m.type = type;
  m.color = {0.6f, 0.5f, 0.4f};
  mesh.addMaterial(m);
  return mesh;
}

void addSimpleBox(SceneMesh* mesh, const Eigen::Vector3d& center, const Eigen::Vector3d& half) {
  const int mats[6] = {0, 0, 0, 0, 0, 0};
  addBox(mesh, center, Eigen::Matrix3d::Identity(), half, mats, true, false, "box");
  mesh->static_triangles = static_cast<int>(mesh->triangles.size());
}

TEST(RendererTest, FrontoParallelPlaneDepthWithinQuantisationStep) {
  for (double d : {0.8, 1.0, 2.0, 3.0, 4.0}) {
    SCOPED_TRACE(d);
    SceneMesh mesh = emptyMesh();
    addSimpleBox(&mesh, Eigen::Vector3d(d + 0.5, 0, 0), Eigen::Vector3d(0.5, 5, 5));
    Renderer r(test::exactRendererConfig());
    Renderer::Output out;
    r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &out);
    const double step = quantizationStep(r.config().depth_noise, d);
    int valid = 0;
    double max_err = 0.0;
    for (int v = 0; v < out.depth_m.rows; ++v) {
      for (int u = 0; u < out.depth_m.cols; ++u) {
        const float z = out.depth_m.at<float>(v, u);
        EXPECT_NEAR(out.clean_depth.at<float>(v, u), d, 1e-5 * d);
        if (z > 0) {
          ++valid;
          max_err = std::max(max_err, std::abs(z - d));
        }
      }
    }
    EXPECT_EQ(valid, 640 * 480);
    EXPECT_LE(max_err, 0.5 * step + 1e-5) << "step " << step;
    // With the full noise model the mean stays within the quantisation step.
    Renderer::Config noisy;
    noisy.depth_noise.projector_shadow = false;
    Renderer rn(noisy);
    rn.render(mesh, lookAlongX(), 3, Eigen::Vector3d::Zero(), &out);
    const cv::Scalar mean = cv::mean(out.depth_m, out.depth_m > 0);
    EXPECT_NEAR(mean[0], d, step);
  }
}

TEST(RendererTest, TiltedFloorDepthIsExact) {
  SceneMesh mesh = emptyMesh();
  addSimpleBox(&mesh, Eigen::Vector3d(0, 0, -0.5), Eigen::Vector3d(50, 50, 0.5));
  Renderer::Config c = test::exactRendererConfig();
  c.depth_noise.enabled = false;
  Renderer r(c);
  const double pitch = 25.0 * M_PI / 180.0, h = 1.6;
  const SE3 T_W_link(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                     Eigen::Vector3d(0, 0, h));
  const SE3 T_W_C = T_W_link * Simulator::linkToOptical();
  Renderer::Output out;
  r.render(mesh, T_W_C, 0, Eigen::Vector3d::Zero(), &out);
  int checked = 0;
  for (int v = 0; v < 480; v += 7) {
    for (int u = 0; u < 640; u += 7) {
      const Eigen::Vector3d d_C = c.camera.backProject(u, v, 1.0);
      const Eigen::Vector3d d_W = T_W_C.rotation() * d_C;
      ASSERT_LT(d_W.z(), 0.0);
      const double z = -h / d_W.z();  // optical-axis depth, d_C.z = 1
      const float got = out.depth_m.at<float>(v, u);
      if (z >= 0.5 && z <= 4.5) {
        EXPECT_NEAR(got, z, 1e-4 * z) << u << "," << v;
        ++checked;
      } else {
        EXPECT_EQ(got, 0.0f);
      }
    }
  }
  EXPECT_GT(checked, 3000);
}

TEST(RendererTest, KnownPointProjectsToItsPixel) {
  // A 10 cm cube whose front face (world x = 2) is centred on p = (2, 0.3, 0.2):
  // in the camera p = (-0.3, -0.2, 2) -> pixel (240.75, 187.0); the face spans
  // optical x in [-0.35, -0.25], y in [-0.25, -0.15]: u in [227.6, 253.9],
  // v in [173.9, 200.1], i.e. pixels 228..253 x 174..200 (centres at integers).
  SceneMesh mesh = emptyMesh();
  addSimpleBox(&mesh, Eigen::Vector3d(2.05, 0.3, 0.2), Eigen::Vector3d(0.05, 0.05, 0.05));
  Renderer r(test::exactRendererConfig());
  Renderer::Output out;
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &out);
  const PinholeCamera& cam = r.config().camera;
  const Eigen::Vector2d px = cam.project(Eigen::Vector3d(-0.3, -0.2, 2.0));
  EXPECT_NEAR(px.x(), 240.75, 1e-9);
  EXPECT_NEAR(px.y(), 187.0, 1e-9);
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  EXPECT_NEAR(out.clean_depth.at<float>(v, u), 2.0f, 1e-5);
  const int face_plus_x_id = out.triangle_id.at<int>(v, u);
  ASSERT_GE(face_plus_x_id, 0);
  EXPECT_NEAR(mesh.triangles[face_plus_x_id].normal.x(), -1.0f, 1e-6);  // the -x face
  // Pixels showing the front face (normal -x); the side faces facing the
  // camera (-y, -z) appear right of and below it.
  auto covered = [&](int uu, int vv) {
    const int id = out.triangle_id.at<int>(vv, uu);
    return id >= 0 && mesh.triangles[id].normal.x() < -0.99f;
  };
  EXPECT_TRUE(covered(228, 187));
  EXPECT_FALSE(covered(227, 187));
  EXPECT_TRUE(covered(253, 187));
  EXPECT_FALSE(covered(254, 187));
  EXPECT_TRUE(covered(240, 174));
  EXPECT_FALSE(covered(240, 173));
  EXPECT_TRUE(covered(240, 200));
  EXPECT_FALSE(covered(240, 201));
  int front = 0;
  for (int vv = 0; vv < 480; ++vv) {
    for (int uu = 0; uu < 640; ++uu) front += covered(uu, vv);
  }
  EXPECT_EQ(front, (253 - 228 + 1) * (200 - 174 + 1));
}

TEST(RendererTest, SharedEdgesLeaveNoGapsOrOverlaps) {
  // A wall at x = 2 made of a jittered 16 x 12 grid of triangles.
  SceneMesh mesh = emptyMesh();
  Face f;
  f.normal = Eigen::Vector3f(-1, 0, 0);
  f.u_axis = Eigen::Vector3f(0, -1, 0);
  f.v_axis = Eigen::Vector3f(0, 0, 1);
  mesh.faces.push_back(f);
  const int nx = 16, ny = 12;
  std::vector<Eigen::Vector3f> grid((nx + 1) * (ny + 1));
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      float y = -2.0f + 4.0f * i / nx, z = -1.5f + 3.0f * j / ny;
      if (i > 0 && i < nx && j > 0 && j < ny) {
        y += 0.07f * std::sin(1.7f * i + 0.3f * j);
        z += 0.06f * std::cos(0.9f * i + 2.1f * j);
      }
      grid[j * (nx + 1) + i] = Eigen::Vector3f(2.0f, y, z);
    }
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector3f& a = grid[j * (nx + 1) + i];
      const Eigen::Vector3f& b = grid[j * (nx + 1) + i + 1];
      const Eigen::Vector3f& c = grid[(j + 1) * (nx + 1) + i + 1];
      const Eigen::Vector3f& d = grid[(j + 1) * (nx + 1) + i];
      MeshTriangle t1{{a, b, c}, f.normal, 0}, t2{{a, c, d}, f.normal, 0};
      mesh.triangles.push_back(t1);
      mesh.triangles.push_back(t2);
    }
  }
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  Renderer r(test::exactRendererConfig());
  Renderer::Output out;
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &out);
  EXPECT_EQ(cv::countNonZero(out.triangle_id < 0), 0) << "holes between triangles";
  double mn, mx;
  cv::minMaxLoc(out.clean_depth, &mn, &mx);
  EXPECT_NEAR(mn, 2.0, 1e-5);
  EXPECT_NEAR(mx, 2.0, 1e-5);
}

TEST(RendererTest, ProjectorShadowLeftOfForegroundObjects) {
  // Wall at 3 m, a 10 cm wide pole at 1.5 m: the IR projector 7.5 cm to the
  // camera's right leaves a band of f b (1/1.5 - 1/3) = 13.1 px without depth
  // left of the pole.
  SceneMesh mesh = emptyMesh();
  addSimpleBox(&mesh, Eigen::Vector3d(3.5, 0, 0), Eigen::Vector3d(0.5, 5, 5));
  addSimpleBox(&mesh, Eigen::Vector3d(1.55, 0, 0), Eigen::Vector3d(0.05, 0.05, 1.0));
  Renderer::Config c = test::exactRendererConfig();
  c.depth_noise.projector_shadow = true;
  Renderer r(c);
  Renderer::Output out;
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &out);
  const int v = 240;
  // The pole's left edge: optical x = -0.05 at z = 1.5 -> u = 302.0.
  int left = -1;
  for (int u = 0; u < 640; ++u) {
    if (std::abs(out.clean_depth.at<float>(v, u) - 1.5f) < 1e-3) {
      left = u;
      break;
    }
  }
  ASSERT_NEAR(left, 302, 1);
  const double width = 525.0 * 0.075 * (1.0 / 1.5 - 1.0 / 3.0);
  for (int u = left - static_cast<int>(width) + 1; u < left; ++u) {
    EXPECT_EQ(out.depth_m.at<float>(v, u), 0.0f) << "u " << u;
  }
  EXPECT_GT(out.depth_m.at<float>(v, left - static_cast<int>(width) - 2), 0.0f);
  EXPECT_GT(out.depth_m.at<float>(v, left + 3), 0.0f);  // the pole itself
  // Right of the pole: lit.
  EXPECT_GT(out.depth_m.at<float>(v, left + 25), 0.0f);
}

TEST(RendererTest, RenderedPlaneNoiseMatchesNguyenWithin10Percent) {
  for (double d : {1.0, 2.0, 3.0}) {
    SCOPED_TRACE(d);
    // A wall tilted by 8 degrees about the vertical, centred at distance d, so
    // that depths spread over several quantisation steps.
    SceneMesh mesh = emptyMesh();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(8.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const int mats[6] = {0, 0, 0, 0, 0, 0};
    addBox(&mesh, Eigen::Vector3d(d, 0, 0) + R * Eigen::Vector3d(0.5, 0, 0), R,
           Eigen::Vector3d(0.5, 6, 6), mats, true, false, "wall");
    mesh.static_triangles = static_cast<int>(mesh.triangles.size());
    Renderer::Config c = test::exactRendererConfig();
    c.depth_noise.sigma_a_m = 0.0012;
    c.depth_noise.sigma_b_per_m = 0.0019;
    Renderer r(c);
    double s2 = 0.0;
    long n = 0;
    for (long frame = 0; frame < 4; ++frame) {
      Renderer::Output out;
      r.render(mesh, lookAlongX(), frame, Eigen::Vector3d::Zero(), &out);
      for (int v = 0; v < 480; v += 2) {
        for (int u = 0; u < 640; u += 2) {
          const float z = out.clean_depth.at<float>(v, u), m = out.depth_m.at<float>(v, u);
          if (z <= 0 || m <= 0) continue;
          const double sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
          s2 += (m - z) * (m - z) / (sigma * sigma);
          ++n;
        }
      }
    }
    ASSERT_GT(n, 100000);
    EXPECT_NEAR(std::sqrt(s2 / n), 1.0, 0.10);
  }
}

TEST(RendererTest, BeyondRangeHasNoDepthButColour) {
  SceneMesh mesh = emptyMesh();
  addSimpleBox(&mesh, Eigen::Vector3d(5.5, 0, 0), Eigen::Vector3d(0.5, 8, 8));
  Renderer r((Renderer::Config()));
  Renderer::Output out;
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &out);
  EXPECT_EQ(cv::countNonZero(out.depth_m), 0);
  EXPECT_GT(cv::mean(out.rgb)[0], 50.0);
}

TEST(RendererTest, OutputIsIndependentOfThreadCountAndKeyedByFrame) {
  const Scenario sc = loadScenario(test::configDir() + "/scenarios/office_loop.yaml");
  const SceneMesh mesh = buildStaticScene(sc.world);
  Renderer::Config c;
  c.lighting = sc.world.lighting;
  c.seed = 99;
  const SE3 T_W_C = SE3::fromXYYaw(1.7, 2.0, 0.3) *
                    SE3(Eigen::AngleAxisd(25.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                        Eigen::Vector3d(0, 0, 1.6)) *
                    Simulator::linkToOptical();
  Renderer r1(c), r2(c);
  Renderer::Output a, b, again, other;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  r1.render(mesh, T_W_C, 5, Eigen::Vector3d::Zero(), &a);
  omp_set_num_threads(2);
  r2.render(mesh, T_W_C, 5, Eigen::Vector3d::Zero(), &b);
  r2.render(mesh, T_W_C, 5, Eigen::Vector3d::Zero(), &again);
  r2.render(mesh, T_W_C, 6, Eigen::Vector3d::Zero(), &other);
  omp_set_num_threads(threads);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(b.rgb, again.rgb, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(b.rgb, other.rgb, cv::NORM_L1), 0.0);      // new noise per frame
  EXPECT_GT(cv::norm(b.depth_m, other.depth_m, cv::NORM_L1), 0.0);
  EXPECT_GT(cv::countNonZero(a.depth_m), 640 * 480 / 2);
}

TEST(RendererTest, MotionBlurSmearsAlongTheRotation) {
  // A vertical black/white edge; a yaw rate blurs it horizontally over about
  // f * w * T pixels.
  SceneMesh mesh = emptyMesh();
  Material white;
  white.name = "white";
  white.color = {0.9f, 0.9f, 0.9f};
  white.contrast = 0.0;
  mesh.addMaterial(white);
  Material black = white;
  black.name = "black";
  black.color = {0.02f, 0.02f, 0.02f};
  mesh.addMaterial(black);
  const int wm[6] = {1, 1, 1, 1, 1, 1}, bm[6] = {2, 2, 2, 2, 2, 2};
  addBox(&mesh, Eigen::Vector3d(2.5, 2.5, 0), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 2.5, 3), wm, true, false, "w");
  addBox(&mesh, Eigen::Vector3d(2.5, -2.5, 0), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 2.5, 3), bm, true, false, "b");
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  Renderer::Config c = test::exactRendererConfig();
  c.motion_blur = true;
  c.exposure_s = 0.02;
  Renderer r(c);
  Renderer::Output sharp, blurred;
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d::Zero(), &sharp);
  const double w = 2.0;  // rad/s about the optical y axis
  r.render(mesh, lookAlongX(), 0, Eigen::Vector3d(0, w, 0), &blurred);
  const int g_white = sharp.rgb.at<cv::Vec3b>(240, 100)[1];
  const int g_black = sharp.rgb.at<cv::Vec3b>(240, 540)[1];
  ASSERT_GT(g_white - g_black, 80);
  auto transition = [&](const cv::Mat& rgb) {
    const double lo = g_black + 0.1 * (g_white - g_black), hi = g_white - 0.1 * (g_white - g_black);
    int n = 0;
    for (int u = 0; u < 640; ++u) {
      const int g = rgb.at<cv::Vec3b>(240, u)[1];
      if (g > lo && g < hi) ++n;
    }
    return n;
  };
  EXPECT_LE(transition(sharp.rgb), 1);
  const double expected = 525.0 * w * c.exposure_s;  // 21 px
  EXPECT_GT(transition(blurred.rgb), 0.4 * expected);
  EXPECT_LT(transition(blurred.rgb), 1.1 * expected);
  EXPECT_EQ(cv::norm(sharp.depth_m, blurred.depth_m, cv::NORM_INF), 0.0);  // depth not blurred
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
