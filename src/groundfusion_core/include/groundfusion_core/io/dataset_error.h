// The error thrown by every reader of the io module for bad input: a missing
// required file, a malformed line, non-increasing timestamps, a sequence with
// nothing in it. The message always names the file, and the 1-based line
// number when the problem is on one line ("path:12: expected ...").
#pragma once

#include <stdexcept>
#include <string>

namespace groundfusion {

class DatasetError : public std::runtime_error {
 public:
  /// A problem with a whole file or folder (no line number).
  DatasetError(const std::string& file, const std::string& what)
      : std::runtime_error(file + ": " + what), file_(file), line_(0) {}
  /// A problem on one line of `file` (1-based `line`).
  DatasetError(const std::string& file, int line, const std::string& what)
      : std::runtime_error(file + ":" + std::to_string(line) + ": " + what),
        file_(file),
        line_(line) {}

  const std::string& file() const { return file_; }
  /// 1-based line number, or 0 when the error is not about one line.
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

}  // namespace groundfusion
