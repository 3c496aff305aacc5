// Runs a command-line tool of the package from a test: its exit status and
// everything it printed (stdout and stderr).
#pragma once

#include <stdlib.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace groundfusion {
namespace test {

struct ToolResult {
  int status = -1;     // exit status; -1 if it could not run or did not exit
  std::string output;  // stdout and stderr
};

/// `binary args 2>&1` through the shell (args are not quoted: pass paths
/// without spaces).
inline ToolResult runTool(const std::string& binary, const std::string& args) {
  ToolResult r;
  const std::string cmd = "'" + binary + "' " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace test
}  // namespace groundfusion
