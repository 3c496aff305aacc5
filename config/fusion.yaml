# groundfusion: fusion of the base odometry with the visual estimate
# (DESIGN.md 2.2 and 2.4). Loaded by groundfusion::loadFusionConfig (core,
# system/slam_system.h); every key is optional, unknown keys are errors.

fusion:
  mode: adaptive          # visual | odometry | fixed | adaptive | tight
  weight_function: linear # linear: a = s d; exponential: a = 1 - exp(-s d)
  balance_scale: 200.0    # s, per unit of ||T_vis - T_odo||_F (a = a_max from d = 4 mm)
  fixed_weight: 0.35      # a in the fixed mode (the best constant on the tuning seeds: bench/results/fusion_weight_retune.md)
  weight_min: 0.1         # a_min: agreeing motions take a small part of odometry, the ramp starts at d = 0.5 mm (0: the paper's weight alone)
  weight_max: 0.8         # a_max < 1 keeps part of the visual correction (d also measures the drift from the map)
  weak_weight: 1.0        # adaptive: a >= this in the weak directions while the visual system is degenerate (not capped by weight_max; 0: the paper's weight only)
  weak_eigenvalue_ratio: 1.0e-3  # degenerate: an eigenvalue of the visual H below this times the largest
  weak_directions_only: true     # adaptive: weak_weight for the weak eigen-directions only (false: the whole motion)
  # adaptive, beyond the paper: a frame whose odometry motion spans n camera
  # periods (dropped frames, frames tracked without a map update) takes
  # a = a_n / (a_n + n^p (1 - a_n)) with a_n from s d / n^(p/2): the odometry's
  # error grows over the interval, the visual estimate (against the map) does not
  interval_period_s: 0.0333333   # the camera's nominal period (0: the interval is ignored)
  interval_power: 1.0            # p: odometry variance ~ n^p (1: independent errors per period)
  # tight mode: odometry noise of one frame's base motion (1 sigma) and the
  # base's planar constraint; the prior is scaled by visual_sigma_m^2.
  odo_sigma_translation_m: 0.002
  odo_sigma_translation_per_m: 0.02
  odo_sigma_yaw_rad: 0.002
  odo_sigma_yaw_per_rad: 0.02
  planar_sigma_z_m: 0.002
  planar_sigma_roll_pitch_rad: 0.002
  visual_sigma_m: 0.01
  # Absolute planar-motion constraint (fixed, adaptive, tight): each tracked
  # pose is pulled onto the motions a flat floor allows (turns about the floor
  # normal, no height change), with the normal fitted in the depth images.
  planar_weight: 0.9             # b: 0 off, 1 hard; information b / (1 - b) x the visual system's
  planar_min_frames: 5           # floor fits averaged before the constraint applies
  planar_fit_every_frames: 10    # then the floor is fitted in every 10th frame only
  floor_max_range_m: 4.0         # floor points farther than this are not used
  floor_max_tilt_rad: 0.1        # the fitted floor may tilt this much from the extrinsic's
  floor_min_points: 400          # fewer floor points in an image: no fit
  floor_band_sigmas: 3.0         # refits take points within this many depth-noise sigmas

odometry:
  max_interpolation_gap_s: 0.1   # odometry at 50 Hz: a few lost samples are fine
  max_extrapolation_s: 0.05      # beyond the newest sample: stale
  max_speed_mps: 2.0             # faster implied motion is a jump (teleport / reset)
  max_yaw_rate_radps: 6.0
  time_jump_back_s: 1.0          # time going back more than this clears the buffer
  buffer_length_s: 30.0

recovery:
  recover_after_frames: 3        # good frames in a row to re-acquire tracking
  # While lost (pose carried on odometry), a frame that vision cannot track and
  # of whose view the map holds less than this fraction is fused at the carried
  # pose, so that the map extends under a robot that drove on and tracking can
  # re-acquire on it. 0: never (a robot that left the mapped area while lost
  # stayed lost).
  extend_below_coverage: 0.3
  extend_confidence: 0.25        # their measurements' weight: 4x as many views to become stable
  relocalise_every_frames: 3     # with loop closure on: while lost without odometry, every 3rd frame against the keyframes

# Which source is wrong (adaptive mode; fusion/source_monitor.h): vision's pose
# and the odometry's are both tried on the map's prediction the frame was
# tracked against; when the depth images convict the odometry (wheel slip, a
# base held while its wheels turn: more translation than the base made) it is
# not fused until the two agree again. A camera blind while the wheels stand still is a lift: the
# pose is uncertain and nothing is fused until vision re-acquires the map.
sources:
  enabled: true                  # false: the paper's rule alone (no odometry fault is declared)
  pixel_stride: 4                # every 4th pixel of the prediction, both directions
  depth_noise_a_m: 0.0012        # sigma(z) = a + b z^2 of the normalised residuals
  depth_noise_b_per_m: 0.0019
  truncation: 3.0                # |r| capped here (people, occlusions, edges)
  min_pixels: 200                # fewer pixels seen under both poses: no evidence
  min_disagreement_m: 0.002      # per frame, base frame: the odometry's translation beyond vision's by less agrees
  observable_eigenvalue_ratio: 3.0e-3  # the disagreement along eigen-directions of vision's H below this x the largest is vision's (0: judge all)
  evidence_z: 8.0                # the summed z-scores (less evidence_slack a frame) that convict the odometry
  evidence_slack: 1.5
  min_effect: 0.01               # a frame counts when the mean r^2 improves by this much
  min_inlier_ratio: 0.5          # vision votes only with this ICP inlier ratio, and not degenerate
  exit_frames: 10                # agreeing frames in a row to trust the odometry again
  stuck_speed_mps: 0.05          # vision's speed below which a convicted base is stuck (else slipping; 1.7 mm a frame)
  blind_valid_fraction: 0.05     # a depth image with fewer valid pixels is blind
  lift_blind_s: 0.3              # blind this long with the wheels moving less than frozen_m: lifted
  frozen_m: 0.01
  degenerate_frames: 5           # visual_degenerate after this many degenerate frames in a row
  reacquire_inlier_ratio: 0.7    # after a lift, a frame counts towards re-acquisition only with this inlier ratio

# Loop closure and relocalisation (loop/loop_closer.h): keyframes, place
# recognition gated by the pose, ORB + RANSAC then dense verification, a Ceres
# pose graph whose corrections move the map (surfels with the keyframe that
# created them). run_dataset --loop-closure turns it on whatever this says.
loop_closure:
  enabled: false
  background: true               # solve on a thread; false: between frames (deterministic)
  keyframe_distance_m: 0.3       # a new keyframe (graph node) after this much motion
  keyframe_angle_deg: 15.0       # or this much turn
  max_keyframes: 1000            # keyframes keeping their images (~0.3 MB each); beyond: nodes without images
  redundant_distance_m: 0.15     # a keyframe this close to an older one (a later pass) gives its images back
  redundant_angle_deg: 10.0
  min_travel_m: 2.0              # a keyframe is a loop candidate after this much travel since
  gate_radius_m: 0.3             # candidates within gate_radius_m + gate_drift * travel of the pose
  gate_drift: 0.05
  gate_angle_deg: 30.0           # and whose optical axis is within this angle
  max_candidates: 3              # most similar candidates verified per keyframe
  min_keyframes_between_loops: 3
  dense_max_rmse_m: 0.015        # dense verification: point-to-plane residual, at most
  dense_min_inlier_ratio: 0.4    # share of pixels in agreement, at least
  dense_max_shift_m: 0.05        # the dense estimate within this of RANSAC's
  dense_max_shift_deg: 3.0
  # Too few features with depth (a far wall beyond the depth range): verified
  # densely from the graph's estimate, twice (from it and from a start moved
  # 5 cm / 2 deg off); both must pass and end within 1 cm / 0.5 deg.
  dense_without_features: true
  dense_restart_m: 0.05
  dense_restart_deg: 2.0
  dense_agree_m: 0.01
  dense_agree_deg: 0.5
  edge_sigma_m: 0.002            # sequential edges: sigma_t = 2 mm + 2 % of the step
  edge_drift: 0.02
  edge_sigma_deg: 0.2            # sigma_r = 0.2 deg + 2 % of the turn + 1 deg per metre
  edge_drift_per_rad: 0.02
  edge_drift_deg_per_m: 1.0
  loop_sigma_m: 0.01             # loop edges
  loop_sigma_deg: 0.5
  planar_prior: true             # nodes kept on the floor plane (when the planar constraint found it)
  loop_loss_scale: 3.0           # Cauchy loss of loop edges: quadratic to ~3 sigma
  outlier_chi2: 16.0             # a loop edge the solution leaves beyond this chi^2 is rejected
  relocalise_candidates: 5
  relocalise_min_similarity: 0.2
  orb_features: 600
  min_inliers: 25
  min_inlier_ratio: 0.25
  ransac_inlier_m: 0.03
