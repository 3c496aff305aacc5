#include "groundfusion_core/io/command_line.h"

#include "groundfusion_core/io/parse_number.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace groundfusion {
namespace {

std::string integerRange(long long lo, long long hi) {
  if (hi == std::numeric_limits<int>::max() || hi == std::numeric_limits<long long>::max()) {
    return lo == 0 ? "a non-negative integer" : "an integer >= " + std::to_string(lo);
  }
  return "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

UsageError badValue(const std::string& name, const std::string& expected, const std::string& text) {
  return UsageError(name + " expects " + expected + ", got '" + text + "'");
}

}  // namespace

CommandLine::CommandLine(std::string program, std::string usage)
    : program_(std::move(program)), usage_(std::move(usage)) {}

double CommandLine::parseNumber(const std::string& name, const std::string& text) {
  double v = 0.0;
  const char* end = text.data() + text.size();
  if (!parseDecimal(text.data(), end, &v) || !std::isfinite(v)) {
    throw badValue(name, "a number", text);
  }
  return v;
}

long long CommandLine::parseInteger(const std::string& name, const std::string& text, long long lo,
                                    long long hi) {
  long long v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end || v < lo || v > hi) {
    throw badValue(name, integerRange(lo, hi), text);
  }
  return v;
}

CommandLine& CommandLine::add(const std::string& name, size_t values,
                              std::function<void(const std::vector<std::string>&)> handle) {
  options_.push_back({name, values, std::move(handle)});
  return *this;
}

CommandLine& CommandLine::flag(const std::string& name, bool* out, bool value) {
  return add(name, 0, [out, value](const std::vector<std::string>&) { *out = value; });
}

CommandLine& CommandLine::string(const std::string& name, std::string* out) {
  return add(name, 1, [out](const std::vector<std::string>& v) { *out = v[0]; });
}

CommandLine& CommandLine::strings(const std::string& name, std::vector<std::string>* out) {
  return add(name, 1, [out](const std::vector<std::string>& v) { out->push_back(v[0]); });
}

CommandLine& CommandLine::number(const std::string& name, double* out) {
  return add(name, 1, [name, out](const std::vector<std::string>& v) {
    *out = parseNumber(name, v[0]);
  });
}

CommandLine& CommandLine::positive(const std::string& name, double* out) {
  return add(name, 1, [name, out](const std::vector<std::string>& v) {
    const double x = parseNumber(name, v[0]);
    if (!(x > 0.0)) throw badValue(name, "a number > 0", v[0]);
    *out = x;
  });
}

CommandLine& CommandLine::nonNegative(const std::string& name, double* out) {
  return add(name, 1, [name, out](const std::vector<std::string>& v) {
    const double x = parseNumber(name, v[0]);
    if (!(x >= 0.0)) throw badValue(name, "a number >= 0", v[0]);
    *out = x;
  });
}

CommandLine& CommandLine::integer(const std::string& name, int* out, int lo, int hi) {
  return add(name, 1, [name, out, lo, hi](const std::vector<std::string>& v) {
    *out = static_cast<int>(parseInteger(name, v[0], lo, hi));
  });
}

CommandLine& CommandLine::count(const std::string& name, long* out, long min) {
  return add(name, 1, [name, out, min](const std::vector<std::string>& v) {
    *out = static_cast<long>(parseInteger(name, v[0], min, std::numeric_limits<long>::max()));
  });
}

CommandLine& CommandLine::count(const std::string& name, std::uint64_t* out) {
  return add(name, 1, [name, out](const std::vector<std::string>& v) {
    std::uint64_t x = 0;
    const std::string& t = v[0];
    const auto r = std::from_chars(t.data(), t.data() + t.size(), x);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size()) {
      throw badValue(name, "a non-negative integer", t);
    }
    *out = x;
  });
}

CommandLine& CommandLine::option(const std::string& name,
                                 std::function<void(const std::string&)> parse) {
  return add(name, 1, [parse](const std::vector<std::string>& v) { parse(v[0]); });
}

CommandLine& CommandLine::option(const std::string& name, size_t n,
                                 std::function<void(const std::vector<std::string>&)> parse) {
  return add(name, n, std::move(parse));
}

CommandLine& CommandLine::positionals(std::vector<std::string>* out, size_t min, size_t max,
                                      const std::string& what) {
  positionals_ = out;
  min_positionals_ = min;
  max_positionals_ = max;
  positionals_what_ = what;
  return *this;
}

void CommandLine::parse(int argc, const char* const* argv) {
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(usage_.c_str(), stdout);
      std::exit(0);
    }
    const Option* opt = nullptr;
    for (const Option& o : options_) {
      if (o.name == a) opt = &o;
    }
    if (!opt) {
      if (a.size() > 1 && a[0] == '-') throw UsageError("unknown option " + a);
      positional.push_back(a);
      continue;
    }
    if (i + static_cast<int>(opt->values) >= argc) {
      throw UsageError(a + (opt->values == 1 ? " needs a value"
                                             : " needs " + std::to_string(opt->values) + " values"));
    }
    const std::vector<std::string> values(argv + i + 1, argv + i + 1 + opt->values);
    i += static_cast<int>(opt->values);
    try {
      opt->handle(values);
    } catch (const UsageError&) {
      throw;
    } catch (const std::exception& e) {
      throw UsageError(a + ": " + e.what());
    }
    given_.insert(a);
  }
  if (!positionals_ && !positional.empty()) {
    throw UsageError("unexpected argument '" + positional.front() + "'");
  }
  if (positional.size() < min_positionals_ || positional.size() > max_positionals_) {
    std::string m = "expected " + positionals_what_ + ", got " + std::to_string(positional.size());
    if (positional.size() > max_positionals_) m += " (unexpected '" + positional[max_positionals_] + "')";
    throw UsageError(m);
  }
  if (positionals_) *positionals_ = positional;
}

bool CommandLine::given(const std::string& name) const { return given_.count(name) > 0; }

int runTool(const std::string& program, const std::string& usage, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s\n\n%s", program.c_str(), e.what(), usage.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program.c_str(), e.what());
    return 1;
  }
}

}  // namespace groundfusion
