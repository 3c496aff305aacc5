// A time-ordered buffer of planar base poses T_O_B (wheel encoders + gyro, in
// the odom frame) that answers "where was the base at time t" by geodesic
// interpolation on SE(3), and checks the stream for what real odometry does:
//  - samples arrive at 50 Hz while images come at 30 Hz, with jitter and gaps;
//  - samples may arrive out of order (inserted in place if within the buffer);
//  - time may jump backwards (a rosbag looping, a clock reset): the buffer is
//    cleared and the jump reported;
//  - the pose may jump (a teleport, an odometry reset): a motion faster than
//    the configured speed limits is reported and starts a new segment, so no
//    interpolation crosses the jump;
//  - the stream may stop: queries beyond the newest sample by more than the
//    allowed extrapolation are answered kStale.
// Units: seconds, metres, radians. Not thread-safe: one writer/reader thread
// (or a lock held by the caller).
#pragma once

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/io/trajectory_io.h"

namespace groundfusion {

struct OdometryBufferConfig {
  double max_interpolation_gap_s = 0.1;  // largest gap between bracketing samples
  double max_extrapolation_s = 0.05;     // constant-velocity extrapolation past the newest
  double max_speed_mps = 2.0;            // faster implied motion = a jump
  double max_yaw_rate_radps = 6.0;
  double time_jump_back_s = 1.0;         // older than newest by this much = time reset
  double buffer_length_s = 30.0;         // samples older than newest - this are dropped

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

class ConfigReader;
/// Reads the odometry buffer's keys (the `odometry:` block of
/// config/fusion.yaml) from `reader` onto *config (absent keys keep its
/// values) and validates it. Throws ConfigError naming the file, line and key.
void readOdometryBufferConfig(ConfigReader& reader, OdometryBufferConfig* config);

enum class OdometryEvent {
  kNone,
  kDuplicate,       // same stamp as a stored sample: ignored
  kOutOfOrder,      // older than the newest: inserted in place
  kTooOld,          // older than the buffer: dropped
  kTimeJumpBack,    // time went backwards beyond time_jump_back_s: buffer cleared
  kPoseJump,        // implied speed beyond the limits: a new segment starts
  kInvalid,         // non-finite values: dropped
};
const char* toString(OdometryEvent event);

enum class OdometryQueryStatus {
  kOk,
  kEmpty,        // no sample yet
  kBeforeStart,  // before the oldest sample of the current segment
  kGap,          // the bracketing samples are too far apart
  kStale,        // beyond the newest sample by more than max_extrapolation_s
  kAcrossJump,   // the bracketing samples lie on both sides of a pose jump
};
const char* toString(OdometryQueryStatus status);

struct OdometryQuery {
  OdometryQueryStatus status = OdometryQueryStatus::kEmpty;
  SE3 T_O_B;
  /// The segment the pose is on (when ok): poses of different segments are
  /// on either side of a jump, and no motion may be taken between them.
  int segment = -1;
  std::string message;
  bool ok() const { return status == OdometryQueryStatus::kOk; }
};

struct OdometryInsertResult {
  OdometryEvent event = OdometryEvent::kNone;
  std::string message;  // empty for kNone
};

class OdometryBuffer {
 public:
  explicit OdometryBuffer(const OdometryBufferConfig& config = OdometryBufferConfig());

  OdometryInsertResult insert(const OdometrySample& sample);
  /// T_O_B at time t (see the class comment for the failure cases).
  OdometryQuery poseAt(double t_s) const;

  size_t size() const { return samples_.size(); }
  /// The stored samples, oldest first.
  std::vector<OdometrySample> samples() const;
  bool empty() const { return samples_.empty(); }
  double newestTime() const;
  double oldestTime() const;
  /// Number of pose jumps seen since construction / clear().
  int jumpCount() const { return jump_count_; }
  /// Segment id of the newest sample (increments at every pose jump and time reset).
  int currentSegment() const { return segment_; }
  void clear();

 private:
  struct Entry {
    OdometrySample s;
    int segment;
  };
  OdometryBufferConfig config_;
  std::deque<Entry> samples_;
  int segment_ = 0;
  int jump_count_ = 0;
};

}  // namespace groundfusion
