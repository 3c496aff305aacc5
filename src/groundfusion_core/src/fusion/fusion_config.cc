// The fusion's block of a config file (the `fusion:` section of fusion.yaml).
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/fusion/odometry_fusion.h"

namespace groundfusion {

void readFusionConfig(ConfigReader& r, FusionConfig* c) {
  r.getParsed("mode", &c->mode, fusionModeFromString);
  r.getParsed("weight_function", &c->weight_function, weightFunctionFromString);
  r.get("balance_scale", &c->balance_scale);
  r.get("fixed_weight", &c->fixed_weight);
  r.get("weight_min", &c->weight_min);
  r.get("weight_max", &c->weight_max);
  r.get("weak_weight", &c->weak_weight);
  r.get("weak_eigenvalue_ratio", &c->weak_eigenvalue_ratio);
  r.get("weak_directions_only", &c->weak_directions_only);
  r.get("interval_period_s", &c->interval_period_s);
  r.get("interval_power", &c->interval_power);
  r.get("odo_sigma_translation_m", &c->odo_sigma_translation_m);
  r.get("odo_sigma_translation_per_m", &c->odo_sigma_translation_per_m);
  r.get("odo_sigma_yaw_rad", &c->odo_sigma_yaw_rad);
  r.get("odo_sigma_yaw_per_rad", &c->odo_sigma_yaw_per_rad);
  r.get("planar_sigma_z_m", &c->planar_sigma_z_m);
  r.get("planar_sigma_roll_pitch_rad", &c->planar_sigma_roll_pitch_rad);
  r.get("visual_sigma_m", &c->visual_sigma_m);
  r.get("planar_weight", &c->planar_weight);
  r.get("planar_min_frames", &c->planar_min_frames);
  r.get("planar_fit_every_frames", &c->planar_fit_every_frames);
  // The floor fit's settings, flat in the fusion block.
  r.get("floor_max_range_m", &c->floor.max_range_m);
  r.get("floor_max_tilt_rad", &c->floor.max_tilt_rad);
  r.get("floor_min_points", &c->floor.min_points);
  r.get("floor_band_sigmas", &c->floor.band_sigmas);
  r.check([&] { c->validate(); });
}

}  // namespace groundfusion
