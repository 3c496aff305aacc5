#include "groundfusion_camera/frame_source_factory.h"

#include <stdexcept>

#include "groundfusion_camera/freenect_source.h"
#include "groundfusion_camera/openni2_source.h"

namespace groundfusion_camera {

const std::vector<std::string>& frameSourceBackends() {
  static const std::vector<std::string> kBackends = {"openni2", "freenect", "synthetic"};
  return kBackends;
}

std::unique_ptr<FrameSource> makeFrameSource(const std::string& backend, const SyntheticConfig& synthetic,
                                             FrameSource::Clock clock) {
  if (backend == "openni2") return std::make_unique<OpenNI2Source>(std::move(clock));
  if (backend == "freenect") return std::make_unique<FreenectSource>(std::move(clock));
  if (backend == "synthetic") return std::make_unique<SyntheticSource>(synthetic, std::move(clock));
  throw std::invalid_argument("backend = '" + backend + "' is invalid: must be openni2, freenect or synthetic");
}

}  // namespace groundfusion_camera
