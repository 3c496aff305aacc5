#include "groundfusion_camera/raw_frame.h"

namespace groundfusion_camera {

const char* toString(ColourFormat format) {
  switch (format) {
    case ColourFormat::kRgb8: return "rgb8";
    case ColourFormat::kBayerGrbg8: return "bayer_grbg8";
  }
  return "unknown";
}

}  // namespace groundfusion_camera
