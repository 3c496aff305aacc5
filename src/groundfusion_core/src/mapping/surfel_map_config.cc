// The surfel map's block of a config file (the `map:` section of tracking.yaml).
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/mapping/surfel_map.h"

namespace groundfusion {

void readSurfelMapConfig(ConfigReader& r, SurfelMapConfig* c) {
  r.get("max_surfels", &c->max_surfels);
  r.get("confidence_stable", &c->confidence_stable);
  r.get("unstable_timeout_frames", &c->unstable_timeout_frames);
  r.get("active_window_frames", &c->active_window_frames);
  r.get("min_depth_m", &c->min_depth_m);
  r.get("max_depth_m", &c->max_depth_m);
  r.get("weight_sigma", &c->weight_sigma);
  r.get("radius_scale", &c->radius_scale);
  r.get("max_radius_m", &c->max_radius_m);
  r.get("min_view_cosine", &c->min_view_cosine);
  r.get("depth_noise_a_m", &c->depth_noise_a_m);
  r.get("depth_noise_b_per_m", &c->depth_noise_b_per_m);
  r.get("association_sigmas", &c->association_sigmas);
  r.get("association_min_distance_m", &c->association_min_distance_m);
  r.get("association_max_angle_deg", &c->association_max_angle_deg);
  r.get("max_fuse_radius_ratio", &c->max_fuse_radius_ratio);
  r.get("association_second_round", &c->association_second_round);
  r.get("association_centre_accept_score", &c->association_centre_accept_score);
  r.get("noise_tail_sigmas", &c->noise_tail_sigmas);
  r.get("free_space_sigmas", &c->free_space_sigmas);
  r.get("free_space_min_margin_m", &c->free_space_min_margin_m);
  r.get("free_space_penalty", &c->free_space_penalty);
  r.get("max_splat_half_px", &c->max_splat_half_px);
  r.get("hole_fill_half_px", &c->hole_fill_half_px);
  r.get("render_unstable", &c->render_unstable);
  r.get("render_surface_sigmas", &c->render_surface_sigmas);
  r.get("blend_colour", &c->blend_colour);
  r.get("min_splat_radius_px", &c->min_splat_radius_px);
  r.get("block_size_m", &c->block_size_m);
  r.get("render_max_depth_m", &c->render_max_depth_m);
  r.get("inactive_correction_chunk", &c->inactive_correction_chunk);
  r.check([&] { c->validate(); });
}

}  // namespace groundfusion
