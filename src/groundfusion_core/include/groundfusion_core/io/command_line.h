// The command line of groundfusion's tools: declared options, positionals,
// --help, and one convention for main().
//
//   int main(int argc, char** argv) {
//     return groundfusion::runTool("evaluate_map", kUsage, [&] {
//       Options o;
//       groundfusion::CommandLine cli("evaluate_map", kUsage);
//       cli.string("--gt", &o.gt_path).positive("--max-distance", &o.max_distance_m)
//           .positionals(&files, 2, 2, "MAP.ply and TRUTH.ply");
//       cli.parse(argc, argv);
//       return run(o);
//     });
//   }
//
// Options are `--name VALUE` (a value may start with '-', e.g. --offset -0.5),
// read in order; a repeated option overwrites the value, except strings().
// -h / --help prints the usage on stdout and exits 0. Every other problem (an
// unknown option, a missing or malformed value, the wrong number of
// positionals) throws UsageError, whose message names the option and the bad
// value, e.g. "--frames expects an integer >= 1, got 'x'".
#pragma once

#include <cstdint>
#include <functional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace groundfusion {

/// A bad command line (the tools exit with status 2 on it).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class CommandLine {
 public:
  /// `usage`: the text --help prints (and runTool() after a usage error).
  CommandLine(std::string program, std::string usage);

  /// A flag without a value: *out = value when given.
  CommandLine& flag(const std::string& name, bool* out, bool value = true);
  CommandLine& string(const std::string& name, std::string* out);
  /// Repeatable: each occurrence appends its value.
  CommandLine& strings(const std::string& name, std::vector<std::string>* out);
  /// Finite numbers: any, > 0, >= 0.
  CommandLine& number(const std::string& name, double* out);
  CommandLine& positive(const std::string& name, double* out);
  CommandLine& nonNegative(const std::string& name, double* out);
  /// An integer in [lo, hi].
  CommandLine& integer(const std::string& name, int* out, int lo, int hi);
  /// A non-negative integer (a count, a frame index, a seed); at least `min`.
  CommandLine& count(const std::string& name, long* out, long min = 0);
  CommandLine& count(const std::string& name, std::uint64_t* out);
  /// A value with its own syntax: `parse(value)` stores it. A std::exception
  /// it throws becomes a UsageError "<name>: <its message>".
  CommandLine& option(const std::string& name, std::function<void(const std::string&)> parse);
  /// The same for an option followed by `n` values (e.g. --camera W H FX FY CX CY).
  CommandLine& option(const std::string& name, size_t n,
                      std::function<void(const std::vector<std::string>&)> parse);
  /// The arguments that are not options: between min and max of them
  /// (`what` names them in the error, e.g. "DATASET and OUT.yaml"). Without
  /// this declaration any such argument is an error.
  CommandLine& positionals(std::vector<std::string>* out, size_t min, size_t max,
                           const std::string& what);

  /// Reads argv[1..argc-1] into the declared targets.
  void parse(int argc, const char* const* argv);
  /// Whether the option was on the command line (after parse()).
  bool given(const std::string& name) const;

  const std::string& program() const { return program_; }
  const std::string& usage() const { return usage_; }

  /// Value parsers for option() handlers; throw UsageError
  /// "<name> expects <what>, got '<text>'".
  static double parseNumber(const std::string& name, const std::string& text);
  static long long parseInteger(const std::string& name, const std::string& text, long long lo,
                                long long hi);

 private:
  struct Option {
    std::string name;
    size_t values;  // 0 for a flag
    std::function<void(const std::vector<std::string>&)> handle;
  };
  CommandLine& add(const std::string& name, size_t values,
                   std::function<void(const std::vector<std::string>&)> handle);

  std::string program_, usage_;
  std::vector<Option> options_;
  std::vector<std::string>* positionals_ = nullptr;
  size_t min_positionals_ = 0, max_positionals_ = 0;
  std::string positionals_what_;
  std::set<std::string> given_;
};

/// main() of a tool: returns body()'s exit status. A UsageError prints
/// "<program>: <message>", a blank line and the usage on stderr and returns
/// 2; any other std::exception prints "<program>: <message>" on stderr and
/// returns 1.
int runTool(const std::string& program, const std::string& usage, const std::function<int()>& body);

}  // namespace groundfusion
