// Private helpers of the io module: reading whitespace-separated text tables
// with '#' comments, and parsing their fields with error messages that name
// the file and the 1-based line. Not installed; thread-safe.
#pragma once

#include <string>
#include <vector>

namespace groundfusion {
namespace io_internal {

/// One non-blank, non-comment line split on whitespace.
struct DataLine {
  int line_number = 0;  // 1-based
  std::vector<std::string> fields;
};

/// Reads all data lines of `path`. Throws DatasetError if it cannot be opened
/// (`role` describes the file in that message, e.g. "required rgb index").
std::vector<DataLine> readDataLines(const std::string& path, const std::string& role);

/// Throws DatasetError unless the line has between min and max fields
/// (`format` is the expected layout, quoted in the message).
void checkFieldCount(const std::string& path, const DataLine& line, size_t min_fields,
                     size_t max_fields, const std::string& format);

/// Parses field `index` as a finite double (locale-independent). `name` is the
/// field's name in the message ("timestamp", "qx", ...).
double parseDouble(const std::string& path, const DataLine& line, size_t index,
                   const std::string& name);

/// Throws DatasetError naming both lines unless t > previous_t.
void checkIncreasing(const std::string& path, int previous_line, double previous_t, int line,
                     double t);

/// "%.6f"-style formatting into a std::string.
std::string formatDouble(const char* format, double value);

}  // namespace io_internal
}  // namespace groundfusion
