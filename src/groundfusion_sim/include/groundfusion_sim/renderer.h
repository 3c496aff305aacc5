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

  explicit Renderer(const Config& config);

  /// Renders `mesh` from T_W_C (optical frame). `omega_C_radps` is the camera's
  /// angular velocity in the optical frame (for motion blur); `frame_index`
  /// keys the noise. Throws std::invalid_argument on an invalid camera.
  void render(const SceneMesh& mesh, const SE3& T_W_C, long frame_index,
              const Eigen::Vector3d& omega_C_radps, Output* out);

  const Config& config() const { return config_; }

  /// Wall time of the stages of the last render() (milliseconds).
  struct Timing {
    double setup_ms = 0, raster_ms = 0, shade_ms = 0, blur_ms = 0, depth_ms = 0;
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
  void motionBlur(const Eigen::Vector3d& omega_C, long frame_index, Output* out);
  void depthModel(long frame_index, Output* out);

  Config config_;
  std::vector<ScreenTri> screen_;
  std::vector<TriPlane> planes_;              // per mesh triangle (valid if visible)
  std::vector<std::vector<int>> bins_;        // screen triangles per band of rows
  cv::Mat inv_depth_;                         // CV_32FC1 z-buffer
  cv::Mat ids_;                               // CV_32SC1
  cv::Mat clean_rgb_;                         // CV_32FC3 linear, before noise (blur input)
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
