// The frame source a `backend` name stands for.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "groundfusion_camera/frame_source.h"
#include "groundfusion_camera/synthetic_source.h"

namespace groundfusion_camera {

/// "openni2", "freenect", "synthetic".
const std::vector<std::string>& frameSourceBackends();

/// Throws std::invalid_argument naming `backend` and the choices when unknown.
/// `synthetic` configures the synthetic backend only.
std::unique_ptr<FrameSource> makeFrameSource(const std::string& backend,
                                             const SyntheticConfig& synthetic = SyntheticConfig(),
                                             FrameSource::Clock clock = systemClockSeconds);

}  // namespace groundfusion_camera
