# Per-frame tracking health of the groundfusion SLAM nodelet (published on
# ~health for every processed frame). Units: metres, seconds.
std_msgs/Header header           # stamp = the image stamp, frame_id = the map frame

string fusion_mode               # visual | odometry | fixed | adaptive | tight
string state                     # initializing | tracking | lost | recovering
float64 weight                   # fusion weight a of the last Gauss-Newton iteration
float64 distance                 # disagreement d = ||T_vis - T_odo||_F
float64 icp_inlier_ratio         # ICP inliers / valid pixels at the finest level
float64 icp_rmse_m               # RMS point-to-plane residual of the ICP inliers
bool odometry_used               # the odometry gave the initial guess / fusion target
bool fused                       # the frame went into the map
string problem                   # why the frame was skipped ("" when processed; map unchanged)
string faults                    # active source faults, '+'-joined: wheel_slip stuck lifted visual_degenerate visual_lost ("" none)
bool odometry_distrusted         # the odometry was not fused (a fault of the base; vision alone)
float64 processing_time_s        # pipeline time of this frame
float64 latency_s                # image stamp -> pose published (ROS time)
float64 arrival_delay_s          # of latency_s: image stamp -> synchronised frame received (ROS time)
float64 queue_wait_s             # of latency_s: waiting in the queue for the previous frames (wall time)

# Counters since start-up (or the last reset).
uint32 frames_in                 # synchronised frames taken for processing
uint32 frames_processed          # tracked (fused or track-only)
uint32 frames_track_only         # tracked but not fused: processing was behind real time
uint32 frames_dropped            # arrived while the previous frame was processed
uint32 frames_rejected           # bad input, skipped (map unchanged)
uint32 frames_waiting_for_odometry  # skipped at start-up until the base's odometry reached TF (not bad input)
uint32 failures                  # transitions into lost
uint32 recoveries                # transitions back to tracking
uint64 surfels                   # surfels in the map (active + inactive)
