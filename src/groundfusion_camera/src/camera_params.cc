#include "groundfusion_camera/camera_params.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "groundfusion_camera/frame_source_factory.h"
#include "groundfusion_ros_common/param_reader.h"

namespace groundfusion_camera {

using groundfusion_ros::ParamReader;

CameraNodeConfig loadCameraNodeConfig(const ros::NodeHandle& pnh) {
  CameraNodeConfig c;
  ParamReader r(pnh);
  CameraRosConfig& ros = c.ros;
  SourceConfig& s = c.source;
  r.get("backend", ros.backend);
  r.check({"backend"}, [&] {
    const std::vector<std::string>& all = frameSourceBackends();
    if (std::find(all.begin(), all.end(), ros.backend) == all.end()) {
      throw std::invalid_argument("backend must be openni2, freenect or synthetic");
    }
  });

  r.get("device", s.device);
  r.get("device_index", s.device_index);
  r.get("width", s.width);
  r.get("height", s.height);
  r.get("fps", s.fps);
  r.get("depth_registration", s.depth_registration);
  r.get("frame_sync", s.frame_sync);
  r.get("mirror", s.mirror);
  r.get("colour_format", s.colour_format);
  r.get("max_pair_dt_s", s.max_pair_dt_s);
  r.get("oni_loop", s.oni_loop);
  r.get("oni_speed", s.oni_speed);
  r.get("oni_depth_registered", s.oni_depth_registered);
  r.check({"device_index", "width", "height", "fps", "colour_format", "max_pair_dt_s", "oni_speed"},
          [&] { s.validate(); });

  PublisherConfig& p = c.publisher;
  p.width = s.width;
  p.height = s.height;
  p.fps = s.fps;
  r.get("stamp_source", p.stamp_source);
  r.get("stamp_window_s", p.stamp.window_s);
  r.get("stamp_reset_threshold_s", p.stamp.reset_threshold_s);
  r.get("stamp_reset_confirm_samples", p.stamp.reset_confirm_samples);
  r.get("fixed_latency_s", p.stamp.fixed_latency_s);
  r.get("debayer", p.debayer);
  r.get("camera_link_frame", p.frames.link);
  r.get("rgb_frame", p.frames.rgb);
  r.get("rgb_optical_frame", p.frames.rgb_optical);
  r.get("depth_frame", p.frames.depth);
  r.get("depth_optical_frame", p.frames.depth_optical);
  r.check({"stamp_source", "stamp_window_s", "stamp_reset_threshold_s", "stamp_reset_confirm_samples",
           "fixed_latency_s", "debayer", "camera_link_frame", "rgb_frame", "rgb_optical_frame", "depth_frame",
           "depth_optical_frame"},
          [&] { p.validate(); });

  SupervisorConfig& sup = c.supervisor;
  r.get("retry_period_s", sup.retry_period_s);
  r.get("grab_timeout_s", sup.grab_timeout_s);
  r.get("no_frame_timeout_s", sup.no_frame_timeout_s);
  r.check({"retry_period_s", "grab_timeout_s", "no_frame_timeout_s"}, [&] { sup.validate(); });

  SyntheticConfig& syn = c.synthetic;
  r.get("synthetic_realtime", syn.realtime);
  r.get("synthetic_bayer", syn.bayer);
  r.get("synthetic_registered", syn.registered);
  r.get("synthetic_with_frame_index", syn.with_frame_index);
  r.get("synthetic_device_start_s", syn.device_start_s);
  r.get("synthetic_clock_drift_ppm", syn.clock_drift_ppm);
  r.get("synthetic_colour_delay_s", syn.colour_delay_s);
  r.get("synthetic_latency_s", syn.latency_s);
  r.get("synthetic_drop_every", syn.drop_every);
  r.get("synthetic_fail_opens", syn.fail_opens);
  r.get("synthetic_disconnect_after_frames", syn.disconnect_after_frames);
  r.get("synthetic_hfov_rad", syn.hfov_rad);
  r.check({"synthetic_device_start_s", "synthetic_clock_drift_ppm", "synthetic_colour_delay_s", "synthetic_latency_s",
           "synthetic_drop_every", "synthetic_fail_opens", "synthetic_disconnect_after_frames", "synthetic_hfov_rad"},
          [&] { syn.validate(); });

  r.get("rgb_calibration_file", ros.rgb_calibration_file);
  r.get("depth_calibration_file", ros.depth_calibration_file);
  // Read now: a bad file stops the nodelet at start-up, not at the first frame.
  r.check({"rgb_calibration_file", "depth_calibration_file"}, [&] {
    resolveCameraModels(ros.rgb_calibration_file, ros.depth_calibration_file, DeviceInfo(), s.width, s.height);
  });
  r.get("publish_tf", ros.publish_tf);
  r.get("rgb_frame_y_m", ros.rgb_frame_y_m);
  r.get("depth_frame_y_m", ros.depth_frame_y_m);
  r.get("diagnostics_period_s", ros.diagnostics_period_s);
  r.get("queue_size", ros.queue_size);
  r.get("repeat_error_period_s", ros.repeat_error_period_s);
  if (!std::isfinite(ros.rgb_frame_y_m) || std::abs(ros.rgb_frame_y_m) > 1.0) {
    r.fail("rgb_frame_y_m", "must be within +-1 m");
  }
  if (!std::isfinite(ros.depth_frame_y_m) || std::abs(ros.depth_frame_y_m) > 1.0) {
    r.fail("depth_frame_y_m", "must be within +-1 m");
  }
  if (!std::isfinite(ros.diagnostics_period_s)) r.fail("diagnostics_period_s", "must be finite");
  if (ros.queue_size < 1) r.fail("queue_size", "must be >= 1");
  if (!std::isfinite(ros.repeat_error_period_s) || ros.repeat_error_period_s < 0.0) {
    r.fail("repeat_error_period_s", "must be >= 0");
  }
  c.effective = r.effective();
  c.unknown = r.unknown();
  return c;
}

}  // namespace groundfusion_camera
