// CommandLine: typed options, repeated and multi-value options, positionals,
// --help, usage errors that name the option and the value, and runTool()'s
// exit statuses.
#include "groundfusion_core/io/command_line.h"

#include <clocale>
#include <cmath>

#include "groundfusion_core/io/parse_number.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace groundfusion {
namespace {

constexpr char kUsage[] = "usage: tool IN OUT [options]\n";

struct Parsed {
  bool verbose = false, colour = true;
  std::string name;
  std::vector<std::string> outputs;
  double offset = 0.0, scale = 1.0, margin = 0.5;
  int threads = 2;
  long frames = -1;
  std::uint64_t seed = 0;
  std::string mode;
  std::vector<double> camera;
  std::vector<std::string> files;
};

// Parses `args` (after the program name) into a Parsed; throws UsageError.
Parsed parse(std::vector<std::string> args, CommandLine* out = nullptr) {
  Parsed p;
  CommandLine cli("tool", kUsage);
  cli.flag("--verbose", &p.verbose)
      .flag("--no-colour", &p.colour, false)
      .string("--name", &p.name)
      .strings("--output", &p.outputs)
      .number("--offset", &p.offset)
      .positive("--scale", &p.scale)
      .nonNegative("--margin", &p.margin)
      .integer("--threads", &p.threads, 1, 64)
      .count("--frames", &p.frames)
      .count("--seed", &p.seed)
      .option("--mode",
              [&](const std::string& v) {
                if (v != "fast" && v != "slow") throw std::invalid_argument("unknown mode '" + v + "'");
                p.mode = v;
              })
      .option("--camera", 2,
              [&](const std::vector<std::string>& v) {
                for (const auto& s : v) p.camera.push_back(CommandLine::parseNumber("--camera", s));
              })
      .positionals(&p.files, 2, 2, "IN and OUT");
  std::vector<const char*> argv = {"tool"};
  for (const auto& a : args) argv.push_back(a.c_str());
  cli.parse(static_cast<int>(argv.size()), argv.data());
  if (out) *out = cli;
  return p;
}

std::string usageError(const std::vector<std::string>& args) {
  try {
    parse(args);
  } catch (const UsageError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}

TEST(CommandLineTest, ReadsEveryKindOfOption) {
  CommandLine cli("x", "");
  const Parsed p = parse({"in", "--verbose", "--no-colour", "--name", "n", "--output", "a.md",
                          "--output", "b.json", "--offset", "-0.5", "--scale", "2", "--margin", "0",
                          "--threads", "4", "--frames", "10", "--seed", "18446744073709551615",
                          "--mode", "fast", "--camera", "640", "480", "out"},
                         &cli);
  EXPECT_TRUE(p.verbose);
  EXPECT_FALSE(p.colour);
  EXPECT_EQ(p.name, "n");
  EXPECT_EQ(p.outputs, (std::vector<std::string>{"a.md", "b.json"}));
  EXPECT_EQ(p.offset, -0.5);
  EXPECT_EQ(p.scale, 2.0);
  EXPECT_EQ(p.margin, 0.0);
  EXPECT_EQ(p.threads, 4);
  EXPECT_EQ(p.frames, 10);
  EXPECT_EQ(p.seed, 18446744073709551615ull);
  EXPECT_EQ(p.mode, "fast");
  EXPECT_EQ(p.camera, (std::vector<double>{640, 480}));
  EXPECT_EQ(p.files, (std::vector<std::string>{"in", "out"}));
  EXPECT_TRUE(cli.given("--seed"));
  EXPECT_FALSE(cli.given("--help"));
  // Defaults stay when an option is absent.
  const Parsed d = parse({"in", "out"});
  EXPECT_EQ(d.threads, 2);
  EXPECT_EQ(d.frames, -1);
  EXPECT_TRUE(d.colour);
}

TEST(CommandLineTest, UsageErrorsNameTheOptionAndTheValue) {
  EXPECT_EQ(usageError({"in", "out", "--offset", "abc"}), "--offset expects a number, got 'abc'");
  EXPECT_EQ(usageError({"in", "out", "--offset", "nan"}), "--offset expects a number, got 'nan'");
  EXPECT_EQ(usageError({"in", "out", "--scale", "0"}), "--scale expects a number > 0, got '0'");
  EXPECT_EQ(usageError({"in", "out", "--margin", "-1"}), "--margin expects a number >= 0, got '-1'");
  EXPECT_EQ(usageError({"in", "out", "--threads", "65"}),
            "--threads expects an integer in [1, 64], got '65'");
  // No silent 0 (atoi) or truncation.
  EXPECT_EQ(usageError({"in", "out", "--threads", "2x"}),
            "--threads expects an integer in [1, 64], got '2x'");
  EXPECT_EQ(usageError({"in", "out", "--frames", "1.5"}),
            "--frames expects a non-negative integer, got '1.5'");
  EXPECT_EQ(usageError({"in", "out", "--frames", "-3"}),
            "--frames expects a non-negative integer, got '-3'");
  EXPECT_EQ(usageError({"in", "out", "--seed", "-1"}), "--seed expects a non-negative integer, got '-1'");
  EXPECT_EQ(usageError({"in", "out", "--mode", "warp"}), "--mode: unknown mode 'warp'");
  EXPECT_EQ(usageError({"in", "out", "--camera", "1", "y"}), "--camera expects a number, got 'y'");
  EXPECT_EQ(usageError({"in", "out", "--camera", "1"}), "--camera needs 2 values");
  EXPECT_EQ(usageError({"in", "out", "--name"}), "--name needs a value");
  EXPECT_EQ(usageError({"in", "out", "--bogus"}), "unknown option --bogus");
  EXPECT_EQ(usageError({"in"}), "expected IN and OUT, got 1");
  EXPECT_EQ(usageError({"in", "out", "more"}), "expected IN and OUT, got 3 (unexpected 'more')");
}

TEST(CommandLineTest, WithoutPositionalsAnArgumentIsAnError) {
  CommandLine cli("tool", kUsage);
  int n = 0;
  cli.integer("--n", &n, 0, 9);
  const char* argv[] = {"tool", "--n", "3", "stray"};
  try {
    cli.parse(4, argv);
    ADD_FAILURE() << "accepted";
  } catch (const UsageError& e) {
    EXPECT_EQ(std::string(e.what()), "unexpected argument 'stray'");
  }
  EXPECT_EQ(n, 3);
  // A lone "-" is an argument, not an option.
  std::vector<std::string> files;
  CommandLine dash("tool", kUsage);
  dash.positionals(&files, 1, 1, "FILE");
  const char* argv2[] = {"tool", "-"};
  dash.parse(2, argv2);
  EXPECT_EQ(files, (std::vector<std::string>{"-"}));
}

TEST(CommandLineTest, HelpPrintsTheUsageAndExitsZero) {
  EXPECT_EXIT(parse({"--help"}), ::testing::ExitedWithCode(0), "");
  EXPECT_EXIT(parse({"in", "-h", "--bogus"}), ::testing::ExitedWithCode(0), "");
}

TEST(CommandLineTest, RunToolMapsErrorsToExitStatuses) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(runTool("tool", kUsage, [] { return 0; }), 0);
  EXPECT_EQ(runTool("tool", kUsage, [] { return 1; }), 1);
  EXPECT_EQ(runTool("tool", kUsage, []() -> int { throw UsageError("--x expects a number, got 'y'"); }), 2);
  EXPECT_EQ(runTool("tool", kUsage, []() -> int { throw std::runtime_error("data.txt: cannot open"); }), 1);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err,
            "tool: --x expects a number, got 'y'\n\nusage: tool IN OUT [options]\n"
            "tool: data.txt: cannot open\n");
}

}  // namespace
}  // namespace groundfusion

namespace groundfusion {
namespace {

bool parses(const std::string& s, double* v) { return parseDecimal(s.data(), s.data() + s.size(), v); }

// Numbers read without std::from_chars for doubles (GCC 9's libstdc++ lacks
// it): the whole text, the "C" decimal point, nothing before or after.
TEST(ParseDecimalTest, ReadsTheWholeTextAsADecimalNumber) {
  double v = -1.0;
  ASSERT_TRUE(parses("0.25", &v));
  EXPECT_EQ(v, 0.25);
  ASSERT_TRUE(parses("-1.5e-3", &v));
  EXPECT_EQ(v, -1.5e-3);
  ASSERT_TRUE(parses("+2", &v));
  EXPECT_EQ(v, 2.0);
  ASSERT_TRUE(parses("1798145301.666033", &v));
  EXPECT_NEAR(v, 1798145301.666033, 1e-6);
  ASSERT_TRUE(parses("inf", &v));
  EXPECT_TRUE(std::isinf(v));
  v = 7.0;
  for (const char* bad : {"", " 1", "1 ", "1,5", "abc", "1.2.3", "0x10", "1e999", "--1"}) {
    EXPECT_FALSE(parses(bad, &v)) << "'" << bad << "'";
  }
  EXPECT_EQ(v, 7.0);  // untouched by a failure
  // A process locale with a comma decimal point (when this machine has one)
  // changes nothing.
  if (std::setlocale(LC_NUMERIC, "de_DE.UTF-8") != nullptr) {
    EXPECT_TRUE(parses("0.5", &v));
    EXPECT_EQ(v, 0.5);
    EXPECT_FALSE(parses("0,5", &v));
    std::setlocale(LC_NUMERIC, "C");
  }
}

}  // namespace
}  // namespace groundfusion
