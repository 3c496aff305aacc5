// The tracker's block of a config file (the `tracker:` section of tracking.yaml).
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/tracking/dense_tracker.h"

namespace groundfusion {

void readDenseTrackerConfig(ConfigReader& r, DenseTrackerConfig* c) {
  r.get("num_levels", &c->num_levels);
  r.get("iterations_per_level", &c->iterations_per_level);
  r.get("level0_stride", &c->level0_stride);
  r.get("level0_final_full", &c->level0_final_full);
  r.get("level1_stride", &c->level1_stride);
  r.get("w_rgb", &c->w_rgb);
  r.getChoice("rgb_weighting", &c->rgb_weighting,
              {{"fixed", RgbWeighting::kFixed}, {"noise", RgbWeighting::kNoise}});
  r.get("rgb_affine", &c->rgb_affine);
  r.get("rgb_affine_max_gain", &c->rgb_affine_max_gain);
  r.get("rgb_affine_max_bias", &c->rgb_affine_max_bias);
  r.get("rgb_gradient_scale", &c->rgb_gradient_scale);
  r.get("rgb_edge_band_px", &c->rgb_edge_band_px);
  r.get("rgb_edge_jump_ratio", &c->rgb_edge_jump_ratio);
  r.get("rgb_consistency_chi2", &c->rgb_consistency_chi2);
  r.get("rgb_consistency_pixels", &c->rgb_consistency_pixels);
  r.get("rgb_weak_direction_weight", &c->rgb_weak_direction_weight);
  r.getChoice("robust_kernel", &c->robust_kernel,
              {{"huber", RobustKernel::kHuber}, {"none", RobustKernel::kNone}});
  r.get("huber_icp_m", &c->huber_icp_m);
  r.get("huber_rgb", &c->huber_rgb);
  r.get("max_icp_distance_m", &c->max_icp_distance_m);
  r.get("max_normal_angle_deg", &c->max_normal_angle_deg);
  r.get("max_rgb_residual", &c->max_rgb_residual);
  r.get("min_rgb_gradient", &c->min_rgb_gradient);
  r.get("rgb_max_depth_diff_m", &c->rgb_max_depth_diff_m);
  r.get("icp_noise_weighting", &c->icp_noise_weighting);
  r.get("depth_noise_a_m", &c->depth_noise_a_m);
  r.get("depth_noise_b_per_m", &c->depth_noise_b_per_m);
  r.get("convergence_translation_m", &c->convergence_translation_m);
  r.get("convergence_rotation_rad", &c->convergence_rotation_rad);
  r.get("convergence_level_scale", &c->convergence_level_scale);
  r.get("weak_eigenvalue_ratio", &c->weak_eigenvalue_ratio);
  r.get("min_inliers", &c->min_inliers);
  r.get("min_inlier_ratio", &c->min_inlier_ratio);
  r.get("max_motion_translation_m", &c->max_motion_translation_m);
  r.get("max_motion_rotation_rad", &c->max_motion_rotation_rad);
  r.check([&] { c->validate(); });
}

}  // namespace groundfusion
