// The error thrown for a bad world or scenario file.
//
// The message names the file, the key (a dotted path such as
// "boxes[3].size_m") and what was expected there, e.g.
//   small_office.yaml: boxes[3].size_m: expected 3 positive numbers (metres), got [1, -2, 0.5]
#pragma once

#include <stdexcept>
#include <string>

namespace groundfusion {
namespace sim {

class ConfigError : public std::runtime_error {
 public:
  /// `file`: the YAML file; `key`: dotted path of the offending key; `expected`:
  /// what a valid value looks like; `got`: what was found (may be empty).
  ConfigError(const std::string& file, const std::string& key, const std::string& expected,
              const std::string& got = "");

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string file_;
  std::string key_;
  std::string expected_;
};

}  // namespace sim
}  // namespace groundfusion
