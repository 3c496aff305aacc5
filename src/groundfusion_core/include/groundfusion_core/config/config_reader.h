// The one strict reader of groundfusion's YAML files (tracking.yaml,
// fusion.yaml, calibration YAML, the simulator's worlds and scenarios).
//
// A ConfigReader stands for one YAML mapping. Each component reads its own
// block from it with a readXConfig(ConfigReader&, XConfig*) beside the
// component (cartographer's pattern), in one of two styles:
//   - struct filling: get("w_rgb", &cfg.w_rgb) keeps the struct's value (its
//     default) when the key is absent, so a default exists once;
//   - value returning (the simulator's): number("fx", def), positive(...),
//     inRange(...), integer(k, def, lo, hi), oneOf(...), vec3(...), ...
// Every key read is recorded; finish() reports a key nobody read (a misspelt
// one) for this mapping and every mapping reached from it. A key with a null
// value (`key:` or `key: ~`) counts as absent.
//
// Every error is a ConfigError whose message names the file, the line, the
// dotted key path (e.g. "boxes[3].size_m") and what was expected and found:
//   small_office.yaml:12: boxes[3].size_m: expected 3 positive numbers in a list, got a list [1, -2, 0.5]
//
// Copies of a reader share its state (the keys read), so a reader can be
// passed by value or reference alike. Not thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace groundfusion {

/// A bad configuration file: "<file>:<line>: <key>: <problem>" (the line is
/// left out when unknown, the key when the problem is the file's).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, int line, const std::string& key,
              const std::string& problem);

  const std::string& file() const { return file_; }
  int line() const { return line_; }  // 1-based; 0: unknown
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string problem_;
};

class ConfigReader {
 public:
  /// The top-level mapping of a YAML file. Throws ConfigError for a missing or
  /// unreadable file, a syntax error (with its line) or a top level that is
  /// not a mapping (an empty file is an empty mapping).
  static ConfigReader fromFile(const std::string& path);
  /// The same from YAML text; `source_name` names it in error messages.
  static ConfigReader fromText(const std::string& text, const std::string& source_name);

  ConfigReader(const ConfigReader&) = default;
  ConfigReader& operator=(const ConfigReader&) = default;
  ~ConfigReader();

  const std::string& file() const;
  /// Dotted path of this mapping ("" for the top level) and of one of its keys.
  const std::string& path() const;
  std::string path(const std::string& key) const;
  /// 1-based line of this mapping, and of a key's value (the mapping's when
  /// the key is absent); 0 when unknown.
  int line() const;
  int line(const std::string& key) const;
  /// Whether `key` is present with a non-null value (does not mark it read).
  bool has(const std::string& key) const;
  /// The keys of this mapping in file order.
  std::vector<std::string> keys() const;
  bool empty() const;

  /// The sub-mapping under `key`: an empty reader when absent; a ConfigError
  /// when the value is not a mapping (`expected` describes a valid one). The
  /// same key gives the same reader.
  ConfigReader section(const std::string& key, const std::string& expected = "a map of keys");
  /// The mappings of the list under `key` ("key[i]"): none when absent; a
  /// ConfigError when it is not a list or an entry not a mapping
  /// (`entry_expected` describes a valid entry).
  std::vector<ConfigReader> sections(const std::string& key,
                                     const std::string& entry_expected = "a map of keys");
  /// Accepts `key` without interpreting it (free-form documentation).
  void skip(const std::string& key);

  // ---- Struct filling: *out is left unchanged when the key is absent; the
  // ---- return value says whether it was present.
  bool get(const std::string& key, double* out);
  bool get(const std::string& key, float* out);
  bool get(const std::string& key, int* out);
  bool get(const std::string& key, bool* out);
  bool get(const std::string& key, std::string* out);
  bool get(const std::string& key, std::vector<int>* out);     // a list, any length
  bool get(const std::string& key, std::vector<double>* out);  // a list, any length
  /// An enum (or any value) given by name: `choices` pairs each name with its value.
  template <typename T>
  bool getChoice(const std::string& key, T* out,
                 const std::vector<std::pair<std::string, T>>& choices);
  /// A value parsed from the scalar by `parse(text)`, which throws
  /// std::invalid_argument (its message says what is accepted) on bad text.
  template <typename T, typename Parse>
  bool getParsed(const std::string& key, T* out, Parse parse);

  // ---- Value returning: `def` when absent; without `def` the key is required.
  double number(const std::string& key);
  double number(const std::string& key, double def);
  double positive(const std::string& key);
  double positive(const std::string& key, double def);
  double nonNegative(const std::string& key, double def);
  double inRange(const std::string& key, double def, double lo, double hi);  // [lo, hi]
  /// A whole number in [lo, hi] (written as 3 or 3.0).
  int integer(const std::string& key, int def, int lo, int hi);
  bool boolean(const std::string& key, bool def);
  std::string string(const std::string& key);
  std::string string(const std::string& key, const std::string& def);
  std::string oneOf(const std::string& key, const std::string& def,
                    const std::vector<std::string>& choices);
  /// A list of exactly n numbers; `positive`: every entry > 0.
  std::vector<double> numbers(const std::string& key, size_t n, bool positive = false);
  std::vector<double> numbers(const std::string& key, const std::vector<double>& def,
                              bool positive = false);
  Eigen::Vector2d vec2(const std::string& key);
  Eigen::Vector2d vec2(const std::string& key, const Eigen::Vector2d& def, bool positive = false);
  Eigen::Vector3d vec3(const std::string& key);
  Eigen::Vector3d vec3(const std::string& key, const Eigen::Vector3d& def, bool positive = false);
  /// [r, g, b] with entries in [0, 1].
  Eigen::Vector3f colour(const std::string& key, const Eigen::Vector3f& def);
  /// An angle written in degrees under `key` (e.g. "yaw_deg"), returned in radians.
  double degrees(const std::string& key, double def_rad);
  /// A list of points [x, y] ("key[i]"); absent is an empty list, which with
  /// min_points > 0 is an error like any shorter list.
  std::vector<Eigen::Vector2d> points2(const std::string& key, size_t min_points = 0);
  /// A list of strings; absent: empty.
  std::vector<std::string> strings(const std::string& key);
  /// The scalar's text, for values with their own syntax (e.g. "150 cm");
  /// `expected` describes them in the error when the key is absent or the
  /// value is not a scalar.
  std::string scalar(const std::string& key, const std::string& expected);

  // ---- Errors.
  /// The value under `key` as error messages quote it ("'abc'", "a list [1, 2]",
  /// "nothing"); an empty key quotes this mapping.
  std::string describe(const std::string& key) const;
  /// Throws "<file>:<line of key>: <path(key)>: expected <expected>[, got <got>]".
  /// An empty key names this mapping.
  [[noreturn]] void fail(const std::string& key, const std::string& expected,
                         const std::string& got = "") const;
  /// Throws "<file>:<line>: <path(key)>: <problem>" with a free-form problem.
  [[noreturn]] void failWith(const std::string& key, const std::string& problem) const;
  /// Runs `validate` (e.g. a config struct's validate()); a
  /// std::invalid_argument from it becomes a ConfigError at the key of this
  /// mapping that its message names first (its line and path), or at this
  /// mapping when it names none that the file sets.
  template <typename F>
  void check(F&& validate) const;
  /// The key of this mapping, set in the file, that `message` names first
  /// (as a whole word); "" for none.
  std::string keyNamedIn(const std::string& message) const;

  /// Throws for the first key of this mapping, or of any mapping reached from
  /// it (section(), sections()), that was neither read nor skipped.
  void finish() const;

  /// Dotted paths of the keys that get*() read with a value different from
  /// the one *out held before, over the whole file (read onto a default
  /// struct: the keys whose value is not the default), in reading order.
  std::vector<std::string> changed() const;

 private:
  struct Impl;
  explicit ConfigReader(std::shared_ptr<Impl> impl);
  void markRead(const std::string& key);
  void noteChanged(const std::string& key, bool changed);
  // Struct filling: marks `key` read; when present, *out = read() (which
  // throws for a bad value), noting whether that changed *out.
  template <typename T, typename Read>
  bool fill(const std::string& key, T* out, Read read);

  std::shared_ptr<Impl> impl_;
};

template <typename T, typename Read>
bool ConfigReader::fill(const std::string& key, T* out, Read read) {
  markRead(key);
  if (!has(key)) return false;
  const T v = read();
  noteChanged(key, !(v == *out));
  *out = v;
  return true;
}

template <typename T>
bool ConfigReader::getChoice(const std::string& key, T* out,
                             const std::vector<std::pair<std::string, T>>& choices) {
  return fill(key, out, [&] {
    std::vector<std::string> names;
    for (const auto& c : choices) names.push_back(c.first);
    const std::string name = oneOf(key, "", names);
    for (const auto& c : choices) {
      if (c.first == name) return c.second;
    }
    return *out;  // not reached: oneOf() accepts the names only
  });
}

template <typename T, typename Parse>
bool ConfigReader::getParsed(const std::string& key, T* out, Parse parse) {
  return fill(key, out, [&]() -> T {
    const std::string text = scalar(key, "a name");
    try {
      return parse(text);
    } catch (const std::invalid_argument& e) {
      failWith(key, e.what());
    }
  });
}

template <typename F>
void ConfigReader::check(F&& validate) const {
  try {
    validate();
  } catch (const std::invalid_argument& e) {
    failWith(keyNamedIn(e.what()), e.what());
  }
}

}  // namespace groundfusion
