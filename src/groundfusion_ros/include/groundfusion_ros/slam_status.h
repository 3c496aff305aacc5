// What the SLAM nodelet reports about itself, as messages: the per-frame
// ~health (groundfusion_msgs/TrackingHealth) and its text marker for rviz,
// the statuses its diagnostic_updater publishes on /diagnostics, and the
// input watchdog that names a silent input topic.
// Pure functions of the Mapper's state, except InputWatchdog (thread-safe).
#pragma once

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <groundfusion_msgs/TrackingHealth.h>
#include <ros/time.h>
#include <visualization_msgs/Marker.h>

#include <map>
#include <mutex>
#include <string>

#include "groundfusion_core/mapper/mapper.h"
#include "groundfusion_ros/ros_params.h"

namespace groundfusion_ros {

/// The last processed frame and the timings around it.
struct SlamStatus {
  groundfusion::SlamFrameResult last;  // of the last processed frame
  groundfusion::SE3 T_map_C;             // its pose
  double latency_s = 0.0;                // image stamp -> pose published (ROS time)
  double arrival_delay_s = 0.0;          // image stamp -> synchronised (ROS time)
  double queue_wait_s = 0.0;             // synchronised -> processing started (wall time)
  std::string last_problem;              // of the last skipped frame or a silent input
  groundfusion::MapFloorFit floor;       // of the last background export
  unsigned long frames_fused = 0;        // processed frames fused into the map
};

/// The process's allocator (glibc mallinfo2): bytes in use (including
/// mmapped blocks), mmapped, and freed but kept from the system.
struct HeapStats {
  bool valid = false;
  double in_use_bytes = 0.0, mmapped_bytes = 0.0, free_held_bytes = 0.0;
};
/// Re-reads the allocator's statistics if the last read is older than
/// period_s. mallinfo2 walks every free chunk under each arena's lock (tens of
/// ms on a fragmented heap, stalling other threads' malloc): call it without
/// holding the map's lock, and rarely.
void refreshHeapStats(double period_s);
/// The last statistics read (valid false before the first, or without glibc).
HeapStats heapStats();

/// The ~health message of a frame (`problem` empty: processed).
groundfusion_msgs::TrackingHealth healthMessage(const groundfusion::Mapper& mapper, const SlamStatus& status,
                                                const std::string& map_frame, const ros::Time& stamp,
                                                const std::string& problem);
/// The health as text above the camera, green while tracking, red otherwise.
visualization_msgs::Marker healthText(const groundfusion_msgs::TrackingHealth& health,
                                      const groundfusion::SE3& T_map_C);
// The statuses of /diagnostics (diagnostic_updater tasks; the nodelet names
// them "<nodelet>: configuration", ": tracking", ...). Levels and keys:
// docs/nodes/slam_nodelet.md.

/// OK with every parameter in effect; ERROR with why the nodelet did not
/// start (config null).
void configurationDiagnostics(const SlamNodeConfig* config, const std::string& config_error,
                              diagnostic_updater::DiagnosticStatusWrapper& s);
/// The tracking state (WARN while not tracking or a fault is active), the
/// fusion's last figures, failures, keyframes and memory.
void trackingDiagnostics(const groundfusion::Mapper& mapper, const SlamStatus& status,
                         diagnostic_updater::DiagnosticStatusWrapper& s);

/// The frame queue and what became of the frames.
struct FramesReport {
  size_t queue_depth = 0, queue_capacity = 0;
  unsigned long frames_fused = 0;
  unsigned long dropped_at_last_report = 0;  // WARN when frames_dropped grew since
  std::string rectification = "none";        // the last frame's lens distortion
};
void framesDiagnostics(const groundfusion::MapperStats& stats, const FramesReport& report,
                       diagnostic_updater::DiagnosticStatusWrapper& s);

/// The base odometry in TF (odom_frame -> base_frame), its newest sample.
struct OdometryReport {
  std::string transform;       // "odom -> base_footprint"
  bool available = false;      // in TF now
  double age_s = 0.0;          // now - its newest stamp
  std::string problem;         // TF's words when not available
  bool used = true;            // the fusion mode fuses it (all but visual)
  bool required = true;        // require_odometry: frames without it are skipped
  static constexpr double kStaleS = 0.5;  // older: WARN (a base publishes at 20-100 Hz)
};
void odometryDiagnostics(const OdometryReport& report, diagnostic_updater::DiagnosticStatusWrapper& s);

/// What the nodelet puts into and takes from TF: map -> odom as broadcast,
/// and the camera extrinsic.
struct TransformReport {
  std::string transform;            // "map -> odom"
  double period_s = 0.05;           // transform_publish_period (<= 0: once per processed frame)
  bool published = false;
  double age_s = 0.0;               // now - the last broadcast's stamp (< 0: stamped ahead)
  double since_last_s = 0.0;        // now - when it was broadcast
  std::string extrinsic_source;     // "tf" or a calibration YAML
  bool extrinsic_known = false;     // the Mapper has it (tf: looked up at the first frame)
};
void transformDiagnostics(const TransformReport& report, diagnostic_updater::DiagnosticStatusWrapper& s);

/// Says whether to log a problem now: at most once per kThrottleS for each
/// kind of problem (the text up to its first ':' or digit), so that different
/// problems in a row are all named. Not thread-safe.
class ProblemThrottle {
 public:
  bool shouldLog(const std::string& why);
  static constexpr double kThrottleS = 2.0;
  static constexpr size_t kMaxKinds = 64;  // kinds remembered at most
  size_t size() const { return logged_.size(); }

 private:
  std::map<std::string, ros::WallTime> logged_;
};

/// Which inputs arrive: one topic publishing while another is silent (no
/// camera_info, say) means no synchronised frame, silently.
class InputWatchdog {
 public:
  enum Input { kRgb, kDepth, kInfo, kSynced };
  void seen(Input input);
  /// What is missing, when inputs arrive but no frame synchronised for
  /// kSilentS; "" when all is well (or nothing arrives at all).
  std::string problem(const SlamRosConfig& config) const;
  static constexpr double kSilentS = 2.0;

 private:
  mutable std::mutex mutex_;
  ros::WallTime seen_[4];
};

}  // namespace groundfusion_ros
