// The error thrown for a bad world or scenario file: the core's ConfigError,
// whose message names the file, the line, the key (a dotted path such as
// "boxes[3].size_m") and what was expected there, e.g.
//   small_office.yaml:12: boxes[3].size_m: expected 3 positive numbers in a list, got a list [1, -2, 0.5]
#pragma once

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion {
namespace sim {

using groundfusion::ConfigError;

}  // namespace sim
}  // namespace groundfusion
