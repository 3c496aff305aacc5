// CPU RGB-D renderer: a triangle rasteriser with a z-buffer, deferred
// procedural shading and the Kinect sensor model.
//
// Pipeline per frame:
//  1. Triangles to the camera frame, back faces culled, clipped against the
//     near plane and a guard band, projected to 24.8 fixed-point screen
//     coordinates (exact integer edge functions, top-left fill rule: no gaps or
//     double coverage on shared edges).
//  2. Rasterised in bands of rows in parallel (OpenMP). The z-buffer holds the
//     inverse depth from the triangle's plane (affine in screen space), ties
//     broken by the lower triangle index, so the result is order-independent.
//  3. Shading per pixel: the exact ray/plane intersection gives depth and the
//     world position; the face's texture frame gives (s, t); the procedural
//     albedo (filtered by the pixel footprint) is lit by ambient + sun + point
//     lights (Lambertian, no shadows) and gamma-encoded (sRGB-like, 1/2.2).
//  4. Optional motion blur of the colour along the rotational image motion of
//     the camera's angular velocity during the exposure.
//  4b. The colour sensor's faults (Config::colour_sensor, all off by default):
//     misregistration, colour-depth time offset and rolling shutter as one
//     backward warp (cv::remap, bilinear) of the linear colour: colour pixel
//     (u, v) with clean depth z (pixels without one: the median depth) shows
//     the rendered image at pi(T_e p), p = z K^-1 (u, v, 1), where the colour
//     camera when row v is exposed is C * T_e, T_e = exp(tau(v) xi) * T_mis,
//     tau(v) = time_offset + rolling_shutter (v / (H - 1) - 0.5), xi the
//     camera's twist (Motion). Auto exposure and white balance are per-frame
//     gains in linear colour; their state advances with the frame index.
//  5. Depth: IR projector shadow (projector baseline_m to the camera's +x),
//     dropouts at depth edges, grazing angles and at random, axial noise,
//     disparity quantisation, range limits (kinect_model.h).
//  6. Colour noise (Gaussian, constant + shot term) and 8-bit rounding.
// All noise is a function of (seed, frame index, pixel): output is identical
// for any number of threads.
//
// Pixel (u, v) is sampled at its centre (integer coordinates), as in
// PinholeCamera. Depth is the z coordinate in the optical frame, in metres.
//
// Threading: one Renderer per thread of callers; render() itself uses OpenMP.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_sim/scenario.h"
#include "groundfusion_sim/scene_mesh.h"
#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

class Renderer {
 public:
  struct Config {
    PinholeCamera camera;
    DepthNoiseConfig depth_noise;
    ColorNoiseConfig color_noise;
    Lighting lighting;
    std::uint64_t seed = 1;
    bool motion_blur = false;
    int motion_blur_samples = 9;
    double exposure_s = 0.02;
    ColourSensorConfig colour_sensor;  // default: ideal (colour = depth camera, constant gain)
    double frame_period_s = 1.0 / 30.0;  // time per frame index (auto exposure, white balance)
    double near_m = 0.05;
    Eigen::Vector3f background{0.0f, 0.0f, 0.0f};  // linear RGB where nothing is hit
  };

  /// Outputs of one render.
  struct Output {
    cv::Mat rgb;          // CV_8UC3 RGB (noisy)
    cv::Mat depth_m;      // CV_32FC1 (noisy, with dropouts), 0 = invalid
    cv::Mat clean_depth;  // CV_32FC1 exact z of the visible surface (0 = none)
    cv::Mat triangle_id;  // CV_32SC1 visible triangle (-1 = none)
  };

  /// The camera's true velocity at the render time, in the optical frame C:
  /// the body twist, so that its motion from t to t + tau is
  /// T_C(t)_C(t+tau) = SE3::exp(tau * (v_C_mps, omega_C_radps)).
  struct Motion {
    Eigen::Vector3d omega_C_radps = Eigen::Vector3d::Zero();  // angular velocity
    Eigen::Vector3d v_C_mps = Eigen::Vector3d::Zero();        // velocity of the optical centre
  };

  /// The colour sensor's per-frame state (auto exposure, white balance).
  struct ColourState {
    double exposure_gain = 1.0;  // auto-exposure gain used for the last frame
    double red_gain = 1.0;       // white balance relative to green, last frame
    double blue_gain = 1.0;
    double mean_brightness = 0.0;  // mean encoded value of the last frame's 8-bit colour, [0, 1]
  };

  /// Throws std::invalid_argument on an invalid camera or colour sensor.
  explicit Renderer(const Config& config);

  /// Renders `mesh` from T_W_C (optical frame) at the time of the depth image.
  /// `motion` (for motion blur, the colour time offset and the rolling
  /// shutter); `frame_index` keys the noise and, with auto exposure or white
  /// balance drift, advances their state by (index - last index) *
  /// frame_period_s: render a sequence in order (the output is deterministic
  /// for a given sequence of calls).
  void render(const SceneMesh& mesh, const SE3& T_W_C, long frame_index, const Motion& motion,
              Output* out);
  /// The same with only the angular velocity (v_C = 0).
  void render(const SceneMesh& mesh, const SE3& T_W_C, long frame_index,
              const Eigen::Vector3d& omega_C_radps, Output* out);

  const Config& config() const { return config_; }
  const ColourState& colourState() const { return colour_state_; }

  /// Wall time of the stages of the last render() (milliseconds).
  struct Timing {
    double setup_ms = 0, raster_ms = 0, shade_ms = 0, blur_ms = 0, depth_ms = 0;
    double colour_sensor_ms = 0;  // warp, exposure / white balance gains, colour noise
    int triangles_drawn = 0;
  };
  const Timing& lastTiming() const { return timing_; }

 private:
  struct ScreenTri {
    std::int64_t x[3], y[3];  // 24.8 fixed point
    int ymin, ymax, xmin, xmax;
    int tri;                  // index into the mesh's triangles
  };
  struct TriPlane {
    float a, b, c;           // inverse depth = a u + b v + c
    Eigen::Vector3f n_C;     // plane normal in the camera frame
    float d_C;               // n_C . p = d_C
    // Shading in the camera frame: s = z (r . u_C) + s0, t = z (r . v_C) + t0.
    Eigen::Vector3f u_C, v_C;
    float s0, t0;
    float direct;            // ambient + sun term (planar faces)
  };

  void setup(const SceneMesh& mesh, const SE3& T_W_C);
  void rasterize();
  void shade(const SceneMesh& mesh, const SE3& T_W_C, long frame_index, bool add_color_noise,
             Output* out);
  // With linear_out, writes the blurred linear colour there (no noise).
  void motionBlur(const Eigen::Vector3d& omega_C, long frame_index, cv::Mat* linear_out,
                  Output* out);
  // Stage 4b: advances the gains, warps `linear`, applies the gains and the
  // colour noise into out->rgb, measures its brightness.
  void colourSensor(const cv::Mat& linear, const Motion& motion, long frame_index, Output* out);
  void advanceColourState(long frame_index);
  void buildWarpMaps(const Motion& motion, const cv::Mat& clean_depth);
  void depthModel(long frame_index, Output* out);

  Config config_;
  std::vector<ScreenTri> screen_;
  std::vector<TriPlane> planes_;              // per mesh triangle (valid if visible)
  std::vector<std::vector<int>> bins_;        // screen triangles per band of rows
  cv::Mat inv_depth_;                         // CV_32FC1 z-buffer
  cv::Mat ids_;                               // CV_32SC1
  cv::Mat clean_rgb_;                         // CV_32FC3 linear, before noise (blur input)
  cv::Mat blurred_rgb_;                       // CV_32FC3 linear, motion-blurred (sensor input)
  cv::Mat warped_rgb_;                        // CV_32FC3 linear, after the colour sensor's warp
  cv::Mat map_x_, map_y_;                     // CV_32FC1 warp: where each colour pixel samples
  ColourState colour_state_;
  bool colour_started_ = false;               // a frame has been rendered (state is set)
  long colour_last_index_ = 0;
  double wb_dev_[2] = {0.0, 0.0};             // red, blue gain - 1
  cv::Mat cos_incidence_;                     // CV_32FC1 |cos| of the incidence angle
  Timing timing_;
  std::vector<float> ray_norm_;               // per pixel |(x', y', 1)| of its ray
  std::vector<float> sigma_lut_;              // encoded [0, 1] * 4095 -> colour noise sigma
  std::vector<float> angle_lut_;              // |cos| * 1023 -> theta^2 / (pi/2 - theta)^2
  std::vector<float> theta_lut_;              // |cos| * 1023 -> theta (rad)
  std::vector<std::uint8_t> gamma_lut_;       // linear [0, 1] * 4095 -> 8 bit
  std::vector<float> gamma_lut_f_;            // linear [0, 1] * 4095 -> encoded [0, 1]
};

}  // namespace sim
}  // namespace groundfusion
