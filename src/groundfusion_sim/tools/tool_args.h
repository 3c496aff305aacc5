// Command-line flags of the simulator's benchmark tools: `--flag VALUE` pairs,
// read in order. A flag without its value ends the program (status 2) with
// "<tool>: <flag> needs a value".
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace groundfusion {
namespace sim {

class ToolArgs {
 public:
  ToolArgs(const char* tool, int argc, char** argv) : tool_(tool), argc_(argc), argv_(argv) {}

  /// The next flag into *flag; false when all arguments are read.
  bool next(std::string* flag) {
    if (++i_ >= argc_) return false;
    flag_ = argv_[i_];
    *flag = flag_;
    return true;
  }

  /// The value after the current flag.
  std::string value() {
    if (i_ + 1 >= argc_) {
      std::fprintf(stderr, "%s: %s needs a value\n", tool_, flag_.c_str());
      std::exit(2);
    }
    return argv_[++i_];
  }
  int intValue() { return std::atoi(value().c_str()); }

 private:
  const char* tool_;
  int argc_;
  char** argv_;
  int i_ = 0;
  std::string flag_;
};

}  // namespace sim
}  // namespace groundfusion
