# groundfusion dense tracking + surfel map defaults.
# Loaded by groundfusion::loadVisualFrontEndConfig (core, pipeline/config_yaml.h) and
# by run_dataset --config. Every key is optional; unknown keys are errors.
# The camera intrinsics come from the dataset / camera_info, not from here.

pipeline:
  min_depth_m: 0.3              # depth outside [min, max] is invalid
  max_depth_m: 4.0
  bilateral_filter: true        # smooth depth for tracking vertices and normals
  bilateral_diameter_px: 5
  bilateral_sigma_depth_m: 0.03
  bilateral_sigma_space_px: 3.0
  min_valid_pixels: 2000        # frames with less valid depth are rejected
  normal_level: 1               # finer levels' normals from this pyramid level (0 = own)
  fusion_level: 1               # fuse this pyramid level (1: 2x2-averaged raw depth, 4x fewer surfels; 0: every pixel)
  prediction_level: 1           # render the prediction at this level (1: 320x240, ~3x cheaper; the index for fusion stays 640x480)

tracker:
  num_levels: 3                 # 640x480, 320x240, 160x120
  iterations_per_level: [4, 3, 8]   # finest level first (with level0_stride 3; see doc/run_dataset.md)
  level0_stride: 3              # finest level: every n-th pixel in x and y (system scaled by n^2)
  level0_final_full: false      # with a stride: the last finest-level iteration uses all pixels
  level1_stride: 2              # second level (320x240): every n-th pixel in x and y
  w_rgb: 1.0                    # photometric weight: x sigma_icp^2 / sigma_rgb^2 (rgb_weighting noise), or E_icp + w_rgb E_rgb (fixed)
  rgb_weighting: noise          # noise | fixed (bench/results/tracking_ablation.md)
  rgb_affine: true              # gain and bias of the current intensity, refitted every iteration (exposure, white balance)
  rgb_affine_max_gain: 2.0
  rgb_affine_max_bias: 0.3
  rgb_gradient_scale: 0.05      # per-pixel weight c^2 / (c^2 + |grad I|^2), intensity per pixel at 640x480 (0: off)
  rgb_edge_band_px: 4           # pixels this close to a depth discontinuity or hole: no photometric term (0: off)
  rgb_edge_jump_ratio: 0.03
  rgb_consistency_chi2: 1.0     # the photometric term pulling against the geometry beyond this: weighed down (0: off)
  rgb_consistency_pixels: 1000
  rgb_weak_direction_weight: 1.0  # the photometric weight along the directions ICP leaves free (a floor, a wall; 0: off)
  robust_kernel: huber          # huber | none
  huber_icp_m: 0.01
  huber_rgb: 0.02
  max_icp_distance_m: 0.1
  max_normal_angle_deg: 30.0
  max_rgb_residual: 0.15
  min_rgb_gradient: 0.005       # per pixel, intensity units
  rgb_max_depth_diff_m: 0.05
  icp_noise_weighting: true     # scale ICP residuals by sigma(1 m) / sigma(z)
  depth_noise_a_m: 0.0012       # sigma(z) = a + b (z - 0.4)^2
  depth_noise_b_per_m: 0.0019
  convergence_translation_m: 2.0e-5
  convergence_rotation_rad: 2.0e-5
  convergence_level_scale: 2.0   # level l converges at the thresholds above x this^l (a coarse level stops at its own pixel scale)
  weak_eigenvalue_ratio: 1.0e-3
  min_inliers: 500
  min_inlier_ratio: 0.15
  max_motion_translation_m: 0.3  # failure: a step this large from the initial guess (odometry motion, or the last pose)
  max_motion_rotation_rad: 0.5

map:
  max_surfels: 4000000          # active + inactive; ~64 B each
  confidence_stable: 4.0
  unstable_timeout_frames: 20
  active_window_frames: 200
  min_depth_m: 0.3
  max_depth_m: 4.0
  weight_sigma: 0.6
  radius_scale: 1.0
  max_radius_m: 0.05
  min_view_cosine: 0.3
  depth_noise_a_m: 0.0012
  depth_noise_b_per_m: 0.0019
  association_sigmas: 3.0
  association_min_distance_m: 0.01
  association_max_angle_deg: 30.0
  max_fuse_radius_ratio: 1.5
  association_second_round: true  # losers of a claim try untaken neighbours (off: fusion ~35 % cheaper)
  association_centre_accept_score: 0.5  # the index map's own surfel is taken without the 3x3 search below this score (0: off)
  noise_tail_sigmas: 6.0        # beyond the gate but within this of a surfel: noise, neither fused nor new
  free_space_sigmas: 6.0
  free_space_min_margin_m: 0.03
  free_space_penalty: 1.0
  max_splat_half_px: 1          # footprint cap (2h+1)^2 px; 1: office ATE 0.067 cm vs 0.072 cm at 2, prediction ~40 % cheaper
  hole_fill_half_px: 2          # predict: a pixel no disc covers takes the discs of centres up to this far (half-resolution fusion leaves 2 px gaps)
  render_unstable: true
  render_surface_sigmas: 6.0    # predict: surfels within 5 mm + this many sigmas behind the nearest are one surface (most confident wins)
  blend_colour: true            # predict: intensity = mean of the covering discs on the surface, weighted 1 - (d/r)^2 (false: the most confident disc's colour, which shifts the texture on turns)
  min_splat_radius_px: 1.5      # predict: disc radius floor (fills the gaps between centres)
  block_size_m: 0.5             # spatial index: block edge; predict and maintenance visit only the blocks in view, a block leaves the active window whole
  render_max_depth_m: 0.0       # predict: surfels beyond this depth are not rendered (0: no limit)
  inactive_correction_chunk: 250000  # a loop-closure correction moves this many inactive surfels per fused frame
