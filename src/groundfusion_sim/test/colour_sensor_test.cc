// The colour sensor's faults (ColourSensorConfig, renderer stage 4b): the
// image shifts of misregistration, the colour-depth time offset and the rolling
// shutter; auto exposure and white balance; the presets, their parsing and
// errors; bit-identity of the ideal preset; thread-count independence.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "groundfusion_sim/renderer.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/simulator.h"
#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

constexpr double kF = 525.0;  // the default camera's focal length (px)

// Camera at the world origin looking along +x (optical z = world x, optical
// x = -world y, optical y = -world z).
SE3 lookAlongX() { return SE3(Simulator::linkToOptical().rotation(), Eigen::Vector3d::Zero()); }

// A fronto-parallel plane at distance d with a value-noise texture (features
// of ~5 cm), filling the view.
SceneMesh texturedPlane(double d) {
  SceneMesh mesh;
  Material m;
  m.name = "texture";
  m.type = MaterialType::kNoise;
  m.color = {0.85f, 0.8f, 0.75f};
  m.color2 = {0.05f, 0.06f, 0.08f};
  m.scale_m = 0.05;
  m.contrast = 1.0;
  mesh.addMaterial(m);
  const int mats[6] = {0, 0, 0, 0, 0, 0};
  addBox(&mesh, Eigen::Vector3d(d + 0.5, 0, 0), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 6, 6), mats,
         true, false, "plane");
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  return mesh;
}

// A plain plane of one albedo under ambient light only (uniform image).
SceneMesh plainPlane(float albedo) {
  SceneMesh mesh;
  Material m;
  m.name = "plain";
  m.color = {albedo, albedo, albedo};
  m.contrast = 0.0;
  mesh.addMaterial(m);
  const int mats[6] = {0, 0, 0, 0, 0, 0};
  addBox(&mesh, Eigen::Vector3d(2.5, 0, 0), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 6, 6), mats, true,
         false, "plane");
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  return mesh;
}

// A small camera for the photometric tests (the gains do not depend on it).
PinholeCamera smallCamera() {
  PinholeCamera cam;
  cam.width = 160;
  cam.height = 120;
  cam.fx = cam.fy = 131.25;
  cam.cx = 79.5;
  cam.cy = 59.5;
  return cam;
}

cv::Mat render(Renderer& r, const SceneMesh& mesh, long frame, const Renderer::Motion& motion) {
  Renderer::Output out;
  r.render(mesh, lookAlongX(), frame, motion, &out);
  return out.rgb;
}

// The horizontal offset s (px) at which `img` samples `ref` over rows
// [v0, v1) and columns [u0, u1): img(u, v) ~ ref(u + s, v). Green channel,
// sum of squared differences over integer s in [-range, range], refined by
// a parabola through the minimum and its neighbours.
double horizontalShift(const cv::Mat& ref, const cv::Mat& img, int v0, int v1, int u0, int u1,
                       int range = 20) {
  std::vector<double> ssd(2 * range + 1, 0.0);
  for (int s = -range; s <= range; ++s) {
    double sum = 0.0;
    for (int v = v0; v < v1; ++v) {
      for (int u = u0; u < u1; ++u) {
        const double d = img.at<cv::Vec3b>(v, u)[1] - ref.at<cv::Vec3b>(v, u + s)[1];
        sum += d * d;
      }
    }
    ssd[s + range] = sum;
  }
  int best = 1;
  for (int i = 1; i < 2 * range; ++i) {
    if (ssd[i] < ssd[best]) best = i;
  }
  const double a = ssd[best - 1], b = ssd[best], c = ssd[best + 1];
  const double denom = a - 2 * b + c;
  const double frac = denom > 0 ? 0.5 * (a - c) / denom : 0.0;
  return best - range + frac;
}

// Over the central columns (the rotational flow is f (1 + x^2) delta: 1 %
// more than f delta at |x| <= 0.19).
double centralShift(const cv::Mat& ref, const cv::Mat& img, int v0 = 200, int v1 = 280) {
  return horizontalShift(ref, img, v0, v1, 220, 420);
}

TEST(ColourSensorTest, RotationMisregistrationShiftsByFocalTimesAngle) {
  const SceneMesh mesh = texturedPlane(2.0);
  Renderer ideal(test::exactRendererConfig());
  const cv::Mat ref = render(ideal, mesh, 0, Renderer::Motion());
  EXPECT_NEAR(centralShift(ref, ref), 0.0, 0.01);  // the measurement itself
  for (double delta : {0.01, -0.006}) {
    SCOPED_TRACE(delta);
    Renderer::Config c = test::exactRendererConfig();
    c.colour_sensor.misregistration_rpy_rad = Eigen::Vector3d(0.0, delta, 0.0);  // about optical y
    Renderer r(c);
    const cv::Mat img = render(r, mesh, 0, Renderer::Motion());
    // The colour camera turned right (+delta about y, down): the scene moves
    // left in its image, pixel u shows what the depth camera sees at u + f delta.
    const double shift = centralShift(ref, img);
    std::printf("rotation misregistration %.4f rad: shift %.3f px, f delta %.3f px\n", delta, shift, kF * delta);
    EXPECT_NEAR(shift, kF * delta, 0.03 * kF * std::abs(delta) + 0.05);
    // No vertical component: the shift is the same in the top and bottom bands.
    EXPECT_NEAR(centralShift(ref, img, 60, 120), centralShift(ref, img, 360, 420), 0.15);
  }
}

TEST(ColourSensorTest, TranslationMisregistrationShiftDependsOnDepth) {
  // 1 cm to the right: f t / z = 5.25 px at 1 m, 2.6 px at 2 m.
  for (double d : {1.0, 2.0}) {
    SCOPED_TRACE(d);
    const SceneMesh mesh = texturedPlane(d);
    Renderer ideal(test::exactRendererConfig());
    Renderer::Config c = test::exactRendererConfig();
    c.colour_sensor.misregistration_xyz_m = Eigen::Vector3d(0.01, 0.0, 0.0);
    Renderer r(c);
    const double expected = kF * 0.01 / d;
    const double shift = centralShift(render(ideal, mesh, 0, {}), render(r, mesh, 0, {}));
    std::printf("translation misregistration 0.01 m at %.1f m: shift %.3f px, f t / z %.3f px\n", d, shift,
                expected);
    EXPECT_NEAR(shift, expected, 0.03 * expected + 0.05);
  }
}

TEST(ColourSensorTest, TimeOffsetWithAYawRateShiftsByFocalTimesRateTimesOffset) {
  const SceneMesh mesh = texturedPlane(2.0);
  Renderer ideal(test::exactRendererConfig());
  Renderer::Motion yaw;
  yaw.omega_C_radps = Eigen::Vector3d(0.0, 1.0, 0.0);  // 1 rad/s about the optical y axis
  // Without the colour sensor's faults the velocity changes nothing (no blur).
  const cv::Mat ref = render(ideal, mesh, 0, Renderer::Motion());
  EXPECT_EQ(cv::norm(ref, render(ideal, mesh, 0, yaw), cv::NORM_INF), 0.0);
  for (double dt : {0.012, -0.008}) {
    SCOPED_TRACE(dt);
    Renderer::Config c = test::exactRendererConfig();
    c.colour_sensor.time_offset_s = dt;
    Renderer r(c);
    const double expected = kF * 1.0 * dt;  // 6.3 px, -4.2 px
    const double shift = centralShift(ref, render(r, mesh, 0, yaw));
    std::printf("time offset %.3f s at 1 rad/s: shift %.3f px, f w dt %.3f px\n", dt, shift, expected);
    EXPECT_NEAR(shift, expected, 0.03 * std::abs(expected) + 0.05);
    // A stationary camera: no shift, and the colour path gives today's output bit for bit.
    EXPECT_EQ(cv::norm(ref, render(r, mesh, 0, Renderer::Motion()), cv::NORM_INF), 0.0);
  }
  // Translation: 0.5 m/s to the right for 20 ms at 2 m: f v dt / z = 2.6 px.
  Renderer::Config c = test::exactRendererConfig();
  c.colour_sensor.time_offset_s = 0.02;
  Renderer r(c);
  Renderer::Motion slide;
  slide.v_C_mps = Eigen::Vector3d(0.5, 0.0, 0.0);
  const double expected = kF * 0.5 * 0.02 / 2.0;
  const double shift = centralShift(ref, render(r, mesh, 0, slide));
  std::printf("time offset 0.02 s at 0.5 m/s, 2 m: shift %.3f px, f v dt / z %.3f px\n", shift, expected);
  EXPECT_NEAR(shift, expected, 0.03 * expected + 0.05);
}

TEST(ColourSensorTest, RollingShutterShiftVariesLinearlyWithTheRow) {
  const SceneMesh mesh = texturedPlane(2.0);
  Renderer ideal(test::exactRendererConfig());
  Renderer::Config c = test::exactRendererConfig();
  c.colour_sensor.rolling_shutter_s = 0.03;
  Renderer r(c);
  Renderer::Motion yaw;
  yaw.omega_C_radps = Eigen::Vector3d(0.0, 2.0, 0.0);
  const cv::Mat ref = render(ideal, mesh, 0, {});
  const cv::Mat img = render(r, mesh, 0, yaw);
  // Row v is exposed at rs (v / (H - 1) - 0.5): shift f w rs (v / 479 - 0.5),
  // from -15.75 px (top) to +15.75 px (bottom).
  std::vector<double> rows, shifts;
  for (int v0 = 24; v0 + 24 <= 456; v0 += 48) {
    rows.push_back(v0 + 11.5);  // centre of rows v0 .. v0 + 23
    shifts.push_back(centralShift(ref, img, v0, v0 + 24));
  }
  ASSERT_EQ(rows.size(), 9u);
  // Least-squares line through (row, shift).
  double mr = 0, ms = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    mr += rows[i] / rows.size();
    ms += shifts[i] / rows.size();
  }
  double srr = 0, srs = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    srr += (rows[i] - mr) * (rows[i] - mr);
    srs += (rows[i] - mr) * (shifts[i] - ms);
  }
  const double slope = srs / srr;
  const double expected_slope = kF * 2.0 * 0.03 / 479.0;  // 0.066 px per row
  std::printf("rolling shutter: slope %.5f px/row (expected %.5f), shift at the middle row %.3f px\n", slope,
              expected_slope, ms + slope * (239.5 - mr));
  EXPECT_NEAR(slope, expected_slope, 0.03 * expected_slope);
  EXPECT_NEAR(ms + slope * (239.5 - mr), 0.0, 0.15);  // no shift at the middle row
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_NEAR(shifts[i], kF * 2.0 * 0.03 * (rows[i] / 479.0 - 0.5), 0.25) << "row " << rows[i];
  }
}

struct AeRun {
  std::vector<double> gain, mean;
};

AeRun runAutoExposure(float albedo, double ambient, double gain_min, double gain_max, int frames) {
  Renderer::Config c;
  c.camera = smallCamera();
  c.lighting.ambient = ambient;
  c.lighting.sun_intensity = 0.0;
  c.colour_sensor.auto_exposure = true;
  c.colour_sensor.ae_target = 0.45;
  c.colour_sensor.ae_time_constant_s = 0.2;
  c.colour_sensor.ae_gain_min = gain_min;
  c.colour_sensor.ae_gain_max = gain_max;
  c.frame_period_s = 1.0 / 30.0;
  Renderer r(c);
  const SceneMesh mesh = plainPlane(albedo);
  AeRun run;
  for (int k = 0; k < frames; ++k) {
    Renderer::Output out;
    r.render(mesh, lookAlongX(), k, Eigen::Vector3d::Zero(), &out);
    run.gain.push_back(r.colourState().exposure_gain);
    run.mean.push_back(r.colourState().mean_brightness);
    const cv::Scalar m = cv::mean(out.rgb);
    EXPECT_NEAR(run.mean.back(), (m[0] + m[1] + m[2]) / (3 * 255.0), 1e-9);
  }
  return run;
}

TEST(ColourSensorTest, AutoExposureBringsADarkSceneToTheTargetWithinTheGainLimits) {
  // Linear 0.2 * 0.1 = 0.02: encoded 0.169; the target 0.45 needs a gain of
  // 0.45^2.2 / 0.02 = 8.6.
  const double want = std::pow(0.45, 2.2) / 0.02;
  const AeRun run = runAutoExposure(0.2f, 0.1, 0.25, 16.0, 60);
  EXPECT_DOUBLE_EQ(run.gain[0], 1.0);
  EXPECT_NEAR(run.mean[0], std::pow(0.02, 1 / 2.2), 0.01);
  EXPECT_NEAR(run.mean.back(), 0.45, 0.01);
  EXPECT_NEAR(run.gain.back(), want, 0.05 * want);
  for (size_t k = 0; k < run.gain.size(); ++k) {
    EXPECT_GE(run.gain[k], 0.25);
    EXPECT_LE(run.gain[k], 16.0);
    if (k > 0) {
      EXPECT_GE(run.mean[k], run.mean[k - 1] - 0.002) << k;  // approaches from below
    }
  }
  // Time constant 0.2 s: after 6 frames (0.2 s) 1 - 1/e of the way in log gain.
  EXPECT_NEAR(std::log(run.gain[6]) / std::log(run.gain.back()), 1.0 - std::exp(-1.0), 0.05);

  // Capped at ae_gain_max = 4: the gain stops there, the image stays darker.
  const AeRun capped = runAutoExposure(0.2f, 0.1, 0.25, 4.0, 60);
  for (double g : capped.gain) EXPECT_LE(g, 4.0);
  EXPECT_DOUBLE_EQ(capped.gain.back(), 4.0);
  EXPECT_NEAR(capped.mean.back(), std::pow(0.08, 1 / 2.2), 0.01);
  EXPECT_LT(capped.mean.back(), 0.40);

  // A bright scene (linear 0.9) wants 0.19, held at ae_gain_min = 0.5.
  const AeRun bright = runAutoExposure(0.9f, 1.0, 0.5, 4.0, 60);
  for (double g : bright.gain) EXPECT_GE(g, 0.5);
  EXPECT_DOUBLE_EQ(bright.gain.back(), 0.5);
  EXPECT_NEAR(bright.mean.back(), std::pow(0.45, 1 / 2.2), 0.01);
}

TEST(ColourSensorTest, WhiteBalanceDriftIsBoundedDeterministicAndSeenInTheImage) {
  auto run = [](std::uint64_t seed, std::vector<double>* red, std::vector<double>* blue,
                std::vector<cv::Scalar>* means) {
    Renderer::Config c;
    c.camera = smallCamera();
    c.color_noise.enabled = false;
    c.lighting.ambient = 0.6;
    c.lighting.sun_intensity = 0.0;
    c.seed = seed;
    c.colour_sensor.white_balance_drift_per_sqrt_s = 0.05;
    c.colour_sensor.white_balance_max_deviation = 0.1;
    Renderer r(c);
    const SceneMesh mesh = plainPlane(0.5f);  // linear 0.3
    for (int k = 0; k < 300; ++k) {
      Renderer::Output out;
      r.render(mesh, lookAlongX(), k, Eigen::Vector3d::Zero(), &out);
      red->push_back(r.colourState().red_gain);
      blue->push_back(r.colourState().blue_gain);
      if (means) means->push_back(cv::mean(out.rgb));
    }
  };
  std::vector<double> red, blue, red2, blue2, red3, blue3;
  std::vector<cv::Scalar> means;
  run(7, &red, &blue, &means);
  run(7, &red2, &blue2, nullptr);
  run(8, &red3, &blue3, nullptr);
  EXPECT_EQ(red, red2);  // deterministic for a seed
  EXPECT_EQ(blue, blue2);
  EXPECT_NE(red, red3);  // and another seed drifts otherwise
  double max_dev = 0.0, s2 = 0.0;
  int n = 0;
  for (size_t k = 0; k < red.size(); ++k) {
    for (double g : {red[k], blue[k]}) {
      EXPECT_LE(std::abs(g - 1.0), 0.1 + 1e-12) << k;
      max_dev = std::max(max_dev, std::abs(g - 1.0));
    }
    if (k > 0) {
      s2 += (red[k] - red[k - 1]) * (red[k] - red[k - 1]) + (blue[k] - blue[k - 1]) * (blue[k] - blue[k - 1]);
      n += 2;
    }
    // Green is the reference; red / green in the image is red_gain^(1 / 2.2).
    EXPECT_NEAR(means[k][1], means[0][1], 0.5) << k;
    EXPECT_NEAR(means[k][0] / means[k][1], std::pow(red[k], 1 / 2.2), 0.01) << k;
    EXPECT_NEAR(means[k][2] / means[k][1], std::pow(blue[k], 1 / 2.2), 0.01) << k;
  }
  EXPECT_GT(max_dev, 0.05);  // it does wander (10 s at 0.05 / sqrt(s))
  // Per-frame steps: 0.05 sqrt(1/30) = 0.0091 (reflections keep their size).
  EXPECT_NEAR(std::sqrt(s2 / n), 0.05 * std::sqrt(1.0 / 30.0), 0.15 * 0.05 * std::sqrt(1.0 / 30.0));
  EXPECT_DOUBLE_EQ(red[0], 1.0);
}

TEST(ColourSensorTest, RealisticOutputIsIndependentOfThreadCount) {
  // A textured wall with a box in front of it (depth edges), moving.
  SceneMesh mesh = texturedPlane(3.0);
  const int mats[6] = {0, 0, 0, 0, 0, 0};
  addBox(&mesh, Eigen::Vector3d(1.5, 0.2, 0.0), Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.2, 0.2, 0.3), mats,
         true, false, "box");
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  Renderer::Config c;
  c.colour_sensor = ColourSensorConfig::fromPreset("realistic");
  c.motion_blur = true;
  Renderer::Motion m;
  m.omega_C_radps = Eigen::Vector3d(0.1, -0.8, 0.05);
  m.v_C_mps = Eigen::Vector3d(0.1, 0.0, 0.3);
  Renderer r1(c), r2(c), ideal((Renderer::Config()));
  const int threads = omp_get_max_threads();
  for (long k = 0; k < 3; ++k) {
    Renderer::Output a, b, i;
    omp_set_num_threads(1);
    r1.render(mesh, lookAlongX(), k, m, &a);
    omp_set_num_threads(2);
    r2.render(mesh, lookAlongX(), k, m, &b);
    ideal.render(mesh, lookAlongX(), k, m, &i);
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0) << k;
    EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0) << k;
    EXPECT_EQ(r1.colourState().exposure_gain, r2.colourState().exposure_gain);
    EXPECT_GT(cv::norm(a.rgb, i.rgb, cv::NORM_L1), 0.0) << k;  // the faults change the colour
    EXPECT_EQ(cv::norm(a.depth_m, i.depth_m, cv::NORM_INF), 0.0) << k;  // ... not the depth
  }
  omp_set_num_threads(threads);
}

// ---- Scenarios ----

// A textured room for the simulator tests.
std::string texturedWorldYaml() {
  return "name: textured_room\n"
         "materials:\n"
         "  tex: {type: noise, color: [0.8, 0.75, 0.7], color2: [0.1, 0.1, 0.12], scale_m: 0.1, contrast: 0.9}\n"
         "rooms:\n"
         "  - {name: room, min_m: [0.0, 0.0], max_m: [5.0, 4.0], height_m: 2.5, wall_thickness_m: 0.1,\n"
         "     wall_material: tex, floor_material: tex}\n";
}

// A 320x240 camera (plus `camera_extra` keys) and `extra` at the top level.
std::string scenarioYaml(const std::string& extra, const std::string& camera_extra = "") {
  return test::simpleScenarioYaml("w.yaml", 1.0, 2.0, 0.0,
                                  "duration_s: 10\n"
                                  "camera: {width: 320, height: 240, fx: 262.5, fy: 262.5, cx: 159.5, cy: 119.5" +
                                      camera_extra + "}\n" + extra);
}

Scenario load(const TempDir& tmp, const std::string& name, const std::string& extra,
              const std::string& camera_extra = "") {
  tmp.write("worlds/w.yaml", texturedWorldYaml());
  return loadScenario(tmp.write("scenarios/" + name + ".yaml", scenarioYaml(extra, camera_extra)));
}

// Drives an arc (0.3 m/s, 0.6 rad/s) and returns the colour of frames after 1 s.
std::vector<cv::Mat> driveAndRender(const Scenario& sc, int frames, double extra_time_s = 0.0) {
  Simulator sim(sc);
  sim.setVelocityCommand(0.3, 0.6);
  sim.step(1.0);  // at constant velocity
  sim.step(extra_time_s);
  std::vector<cv::Mat> out;
  for (int k = 0; k < frames; ++k) {
    out.push_back(sim.renderFrame().rgb);
    sim.step(1.0 / 30.0);
  }
  return out;
}

TEST(ColourSensorTest, IdealPresetIsBitIdenticalToNoBlock) {
  TempDir tmp;
  const std::vector<cv::Mat> none = driveAndRender(load(tmp, "none", ""), 4);
  const std::vector<cv::Mat> ideal = driveAndRender(load(tmp, "ideal", "colour_sensor: {preset: ideal}\n"), 4);
  // Every fault zeroed on top of the realistic preset, motion blur off: the same.
  const Scenario z = load(tmp, "zeroed",
                          "colour_sensor: {preset: realistic, misregistration_xyz_m: [0, 0, 0], "
                          "misregistration_rpy_deg: [0, 0, 0], time_offset_s: 0, rolling_shutter_s: 0, "
                          "auto_exposure: false, white_balance_drift_per_sqrt_s: 0}\n",
                          ", motion_blur: false");
  EXPECT_EQ(z.colour_sensor.preset, "realistic");
  const std::vector<cv::Mat> zero = driveAndRender(z, 4);
  const std::vector<cv::Mat> realistic =
      driveAndRender(load(tmp, "realistic", "colour_sensor: {preset: realistic}\n"), 4);
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE(k);
    ASSERT_FALSE(none[k].empty());
    EXPECT_EQ(cv::norm(none[k], ideal[k], cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(none[k], zero[k], cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(none[k], realistic[k], cv::NORM_L1) / none[k].total(), 1.0);
  }
}

TEST(ColourSensorTest, SimulatorTimeOffsetShowsTheLaterPose) {
  // With time_offset_s = 0.05 (and nothing else), the colour at t is about the
  // ideal colour at t + 0.05 s (the camera's constant-velocity arc, rotation
  // and translation): much closer to it than the colour at t is.
  TempDir tmp;
  const std::string quiet = "color_noise: {enabled: false}\n";
  const Scenario ideal = load(tmp, "ideal", quiet);
  const Scenario offset = load(tmp, "offset", quiet + "colour_sensor: {time_offset_s: 0.05}\n");
  const cv::Mat at_t = driveAndRender(ideal, 1)[0];
  const cv::Mat later = driveAndRender(ideal, 1, 0.05)[0];
  const cv::Mat shown = driveAndRender(offset, 1)[0];
  const cv::Rect centre(40, 30, 240, 180);
  auto mad = [&](const cv::Mat& a, const cv::Mat& b) {
    return cv::norm(a(centre), b(centre), cv::NORM_L1) / (3.0 * centre.area());
  };
  const double before = mad(at_t, later), after = mad(shown, later);
  std::printf("mean abs difference to the later frame: %.2f without the offset, %.2f with it\n", before, after);
  EXPECT_GT(before, 3.0);  // the motion is visible
  EXPECT_LT(after, 0.3 * before);
}

TEST(ColourSensorTest, RealisticPresetSetsTheDocumentedDefaultsAndKeysOverride) {
  TempDir tmp;
  const Scenario none = load(tmp, "none", "");
  EXPECT_EQ(none.colour_sensor.preset, "ideal");
  EXPECT_FALSE(none.colour_sensor.geometricErrors());
  EXPECT_FALSE(none.colour_sensor.photometricErrors());
  EXPECT_FALSE(none.camera.motion_blur);

  const Scenario r = load(tmp, "realistic", "colour_sensor: {preset: realistic}\n");
  const ColourSensorConfig& c = r.colour_sensor;
  const double deg = M_PI / 180.0;
  EXPECT_EQ(c.preset, "realistic");
  EXPECT_NEAR((c.misregistration_xyz_m - Eigen::Vector3d(0.004, -0.002, 0.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((c.misregistration_rpy_rad - Eigen::Vector3d(0.15, -0.1, 0.2) * deg).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(c.time_offset_s, 0.012);
  EXPECT_DOUBLE_EQ(c.rolling_shutter_s, 0.02);
  EXPECT_TRUE(c.auto_exposure);
  EXPECT_DOUBLE_EQ(c.ae_target, 0.45);
  EXPECT_DOUBLE_EQ(c.ae_time_constant_s, 0.5);
  EXPECT_DOUBLE_EQ(c.ae_gain_min, 0.25);
  EXPECT_DOUBLE_EQ(c.ae_gain_max, 4.0);
  EXPECT_DOUBLE_EQ(c.white_balance_drift_per_sqrt_s, 0.01);
  EXPECT_DOUBLE_EQ(c.white_balance_max_deviation, 0.1);
  EXPECT_TRUE(r.camera.motion_blur);
  EXPECT_DOUBLE_EQ(r.camera.exposure_s, 0.02);

  const Scenario o = load(tmp, "override",
                          "colour_sensor: {preset: realistic, time_offset_s: -0.005, auto_exposure: false,\n"
                          "                misregistration_rpy_deg: [0, 0.5, 0], ae_gain_max: 8}\n",
                          ", motion_blur: false, exposure_s: 0.01");
  EXPECT_DOUBLE_EQ(o.colour_sensor.time_offset_s, -0.005);
  EXPECT_FALSE(o.colour_sensor.auto_exposure);
  EXPECT_NEAR((o.colour_sensor.misregistration_rpy_rad - Eigen::Vector3d(0, 0.5, 0) * deg).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(o.colour_sensor.ae_gain_max, 8.0);
  EXPECT_FALSE(o.camera.motion_blur);
  EXPECT_DOUBLE_EQ(o.camera.exposure_s, 0.01);
  // The rest stays realistic.
  EXPECT_DOUBLE_EQ(o.colour_sensor.rolling_shutter_s, 0.02);
  EXPECT_NEAR((o.colour_sensor.misregistration_xyz_m - Eigen::Vector3d(0.004, -0.002, 0.0)).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(o.colour_sensor.white_balance_drift_per_sqrt_s, 0.01);

  // The effective scenario round-trips (preset and keys).
  for (const Scenario* sc : {&r, &o}) {
    const std::string text = scenarioToYaml(*sc, "w.yaml");
    EXPECT_NE(text.find("colour_sensor:\n  preset: "), std::string::npos);
    const Scenario back = loadScenario(tmp.write("scenarios/back.yaml", text));
    EXPECT_EQ(scenarioToYaml(back, "w.yaml"), text);
  }
}

TEST(ColourSensorTest, ShippedRealisticOfficeLoopIsOfficeLoopWithThePreset) {
  const Scenario base = loadScenario(test::configDir() + "/scenarios/office_loop.yaml");
  const Scenario real = loadScenario(test::configDir() + "/scenarios/office_loop_realistic.yaml");
  EXPECT_EQ(real.name, "office_loop_realistic");
  EXPECT_EQ(real.colour_sensor.preset, "realistic");
  EXPECT_TRUE(real.camera.motion_blur);
  Scenario same = real;
  same.name = base.name;
  same.description = base.description;
  same.colour_sensor = base.colour_sensor;
  same.camera.motion_blur = base.camera.motion_blur;
  EXPECT_EQ(scenarioToYaml(same, "small_office.yaml"), scenarioToYaml(base, "small_office.yaml"));
  EXPECT_EQ(real.world_path, base.world_path);
}

TEST(ColourSensorTest, BadValuesNameTheKey) {
  TempDir tmp;
  struct Case {
    const char* name;
    std::string yaml;
    const char* key;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {"negative_time_constant", "colour_sensor: {ae_time_constant_s: -0.5}\n", "colour_sensor.ae_time_constant_s",
       "a positive number"},
      {"gain_min_above_max", "colour_sensor: {ae_gain_min: 2.0, ae_gain_max: 1.0}\n", "colour_sensor.ae_gain_max",
       "ae_gain_min <= ae_gain_max"},
      {"gain_min_above_default_max", "colour_sensor: {ae_gain_min: 5.0}\n", "colour_sensor.ae_gain_min",
       "ae_gain_min <= ae_gain_max"},
      {"unknown_preset", "colour_sensor: {preset: cinematic}\n", "colour_sensor.preset", "one of ideal, realistic"},
      {"short_xyz", "colour_sensor: {misregistration_xyz_m: [0.01, 0.0]}\n", "colour_sensor.misregistration_xyz_m",
       "3 numbers in a list"},
      {"long_rpy", "colour_sensor: {misregistration_rpy_deg: [0, 0, 0, 0]}\n",
       "colour_sensor.misregistration_rpy_deg", "3 numbers in a list"},
      {"huge_xyz", "colour_sensor: {misregistration_xyz_m: [0.2, 0, 0]}\n", "colour_sensor.misregistration_xyz_m",
       "offsets within +-0.05 m"},
      {"huge_rpy", "colour_sensor: {misregistration_rpy_deg: [0, 10, 0]}\n", "colour_sensor.misregistration_rpy_deg",
       "angles within +-5 deg"},
      {"target", "colour_sensor: {ae_target: 1.5}\n", "colour_sensor.ae_target", "a number in [0.05, 0.95]"},
      {"negative_rolling_shutter", "colour_sensor: {rolling_shutter_s: -0.01}\n", "colour_sensor.rolling_shutter_s",
       "a number in [0, 0.1]"},
      {"time_offset", "colour_sensor: {time_offset_s: 0.5}\n", "colour_sensor.time_offset_s",
       "a number in [-0.1, 0.1]"},
      {"negative_drift", "colour_sensor: {white_balance_drift_per_sqrt_s: -1}\n",
       "colour_sensor.white_balance_drift_per_sqrt_s", "a number >= 0"},
      {"bad_bool", "colour_sensor: {auto_exposure: maybe}\n", "colour_sensor.auto_exposure", "true or false"},
      {"unknown_key", "colour_sensor: {exposure_s: 0.02}\n", "colour_sensor.exposure_s", "a known key"},
      {"not_a_map", "colour_sensor: realistic\n", "colour_sensor", "a map of keys"},
  };
  tmp.write("worlds/w.yaml", texturedWorldYaml());
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = tmp.write(std::string("scenarios/") + c.name + ".yaml", scenarioYaml(c.yaml));
    try {
      loadScenario(path);
      ADD_FAILURE() << "accepted";
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expected), std::string::npos) << msg;
    }
  }
  // The same checks guard a Renderer configured in code.
  Renderer::Config rc;
  rc.colour_sensor.ae_gain_min = 3.0;
  rc.colour_sensor.ae_gain_max = 2.0;
  try {
    Renderer r(rc);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ae_gain_max"), std::string::npos) << e.what();
  }
  rc = Renderer::Config();
  rc.colour_sensor.ae_time_constant_s = -1.0;
  EXPECT_THROW(Renderer r(rc), std::invalid_argument);
  EXPECT_THROW(ColourSensorConfig::fromPreset("cinematic"), std::invalid_argument);
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
