#include "groundfusion_core/io/json_writer.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace groundfusion {

std::string jsonString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

JsonObject& JsonObject::add(const std::string& key, double value) {
  if (!std::isfinite(value)) return addRaw(key, "null");
  std::ostringstream os;
  os.precision(9);
  os << value;
  return addRaw(key, os.str());
}

JsonObject& JsonObject::add(const std::string& key, long long value) {
  return addRaw(key, std::to_string(value));
}
JsonObject& JsonObject::add(const std::string& key, const std::string& value) {
  return addRaw(key, jsonString(value));
}
JsonObject& JsonObject::add(const std::string& key, bool value) { return addRaw(key, value ? "true" : "false"); }

JsonObject& JsonObject::addRaw(const std::string& key, const std::string& json) {
  fields_.emplace_back(key, json);
  return *this;
}

std::string JsonObject::str() const {
  std::string out = "{";
  for (size_t i = 0; i < fields_.size(); ++i) {
    out += (i ? ",\n  " : "\n  ") + jsonString(fields_[i].first) + ": " + fields_[i].second;
  }
  return out + "\n}\n";
}

}  // namespace groundfusion
