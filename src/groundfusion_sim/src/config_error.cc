#include "groundfusion_sim/config_error.h"

namespace groundfusion {
namespace sim {
namespace {

std::string message(const std::string& file, const std::string& key,
                    const std::string& expected, const std::string& got) {
  std::string m = file + ": " + (key.empty() ? std::string() : key + ": ") + "expected " + expected;
  if (!got.empty()) m += ", got " + got;
  return m;
}

}  // namespace

ConfigError::ConfigError(const std::string& file, const std::string& key,
                         const std::string& expected, const std::string& got)
    : std::runtime_error(message(file, key, expected, got)),
      file_(file),
      key_(key),
      expected_(expected) {}

}  // namespace sim
}  // namespace groundfusion
