// A flat JSON object written field by field, in insertion order (the
// summaries of run_dataset and of a saved map). Numbers keep 9 significant
// digits; NaN and infinities become null; strings are escaped.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace groundfusion {

class JsonObject {
 public:
  JsonObject& add(const std::string& key, double value);
  JsonObject& add(const std::string& key, long long value);
  JsonObject& add(const std::string& key, int value) { return add(key, static_cast<long long>(value)); }
  JsonObject& add(const std::string& key, long value) { return add(key, static_cast<long long>(value)); }
  JsonObject& add(const std::string& key, unsigned value) { return add(key, static_cast<long long>(value)); }
  JsonObject& add(const std::string& key, unsigned long value) {
    return add(key, static_cast<long long>(value));
  }
  JsonObject& add(const std::string& key, const std::string& value);
  JsonObject& add(const std::string& key, const char* value) { return add(key, std::string(value)); }
  JsonObject& add(const std::string& key, bool value);
  /// A field whose value is already JSON (an object or a list).
  JsonObject& addRaw(const std::string& key, const std::string& json);

  /// "{\n  \"key\": value,\n ...\n}\n".
  std::string str() const;

 private:
  std::vector<std::pair<std::string, std::string>> fields_;
};

/// `text` as a JSON string literal, quotes included.
std::string jsonString(const std::string& text);

}  // namespace groundfusion
