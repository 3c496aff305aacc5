#include "text_table.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "groundfusion_core/io/dataset_error.h"
#include "groundfusion_core/io/parse_number.h"

namespace groundfusion {
namespace io_internal {

std::vector<DataLine> readDataLines(const std::string& path, const std::string& role) {
  std::ifstream in(path);
  if (!in) throw DatasetError(path, "cannot open " + role + " (missing or unreadable)");
  std::vector<DataLine> lines;
  std::string text;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    const size_t first = text.find_first_not_of(" \t\r\v\f");
    if (first == std::string::npos || text[first] == '#') continue;
    DataLine line;
    line.line_number = number;
    std::istringstream fields(text);
    std::string field;
    while (fields >> field) line.fields.push_back(field);
    lines.push_back(std::move(line));
  }
  if (in.bad()) throw DatasetError(path, "read error after line " + std::to_string(number));
  return lines;
}

void checkFieldCount(const std::string& path, const DataLine& line, size_t min_fields,
                     size_t max_fields, const std::string& format) {
  const size_t n = line.fields.size();
  if (n >= min_fields && n <= max_fields) return;
  std::string expected = std::to_string(min_fields);
  if (max_fields != min_fields) {
    expected = max_fields == static_cast<size_t>(-1)
                   ? "at least " + expected
                   : expected + " to " + std::to_string(max_fields);
  }
  throw DatasetError(path, line.line_number,
                     "expected " + expected + " fields '" + format + "', got " + std::to_string(n));
}

double parseDouble(const std::string& path, const DataLine& line, size_t index,
                   const std::string& name) {
  const std::string& s = line.fields.at(index);
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  double value = 0.0;
  if (!parseDecimal(begin, end, &value)) {
    throw DatasetError(
        path, line.line_number,
        "field " + std::to_string(index + 1) + " (" + name + ") is '" + s + "', expected a number");
  }
  if (!std::isfinite(value)) {
    throw DatasetError(path, line.line_number,
                       "field " + std::to_string(index + 1) + " (" + name + ") is '" + s +
                           "', expected a finite number");
  }
  return value;
}

void checkIncreasing(const std::string& path, int previous_line, double previous_t, int line,
                     double t) {
  if (t > previous_t) return;
  throw DatasetError(path, line,
                     "timestamp " + formatDouble("%.6f", t) + " is not after " +
                         formatDouble("%.6f", previous_t) + " on line " +
                         std::to_string(previous_line) +
                         " (timestamps must be strictly increasing)");
}

std::string formatDouble(const char* format, double value) {
  char buffer[64];
  const int n = std::snprintf(buffer, sizeof(buffer), format, value);
  if (n < 0) return "?";
  if (static_cast<size_t>(n) < sizeof(buffer)) return std::string(buffer, n);
  std::string big(static_cast<size_t>(n) + 1, '\0');
  std::snprintf(big.data(), big.size(), format, value);
  big.resize(n);
  return big;
}

}  // namespace io_internal
}  // namespace groundfusion
