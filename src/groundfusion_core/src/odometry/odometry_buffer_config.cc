// The odometry buffer's block of a config file (the `odometry:` section of
// fusion.yaml).
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/odometry/odometry_buffer.h"

namespace groundfusion {

void readOdometryBufferConfig(ConfigReader& r, OdometryBufferConfig* c) {
  r.get("max_interpolation_gap_s", &c->max_interpolation_gap_s);
  r.get("max_extrapolation_s", &c->max_extrapolation_s);
  r.get("max_speed_mps", &c->max_speed_mps);
  r.get("max_yaw_rate_radps", &c->max_yaw_rate_radps);
  r.get("time_jump_back_s", &c->time_jump_back_s);
  r.get("buffer_length_s", &c->buffer_length_s);
  r.check([&] { c->validate(); });
}

}  // namespace groundfusion
