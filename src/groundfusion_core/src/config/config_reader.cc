#include "groundfusion_core/config/config_reader.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace groundfusion {
namespace {

std::string errorMessage(const std::string& file, int line, const std::string& key,
                         const std::string& problem) {
  std::string m = file;
  if (line > 0) m += ":" + std::to_string(line);
  m += ": ";
  if (!key.empty()) m += key + ": ";
  return m + problem;
}

std::string expectedGot(const std::string& expected, const std::string& got) {
  return "expected " + expected + (got.empty() ? std::string() : ", got " + got);
}

bool present(const YAML::Node& n) { return n.IsDefined() && !n.IsNull(); }

// 1-based line of a node; 0 for none (an absent key's node has no mark).
int lineOf(const YAML::Node& n) {
  return n.IsDefined() && n.Mark().line >= 0 ? n.Mark().line + 1 : 0;
}

// The node rendered compactly for "got ..." in error messages.
std::string describeNode(const YAML::Node& node) {
  if (!present(node)) return "nothing";
  YAML::Emitter out;
  out << YAML::Flow << node;
  std::string s = out.c_str();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  if (node.IsMap()) return "a map " + s;
  if (node.IsSequence()) return "a list " + s;
  return "'" + s + "'";
}

std::string indexed(const std::string& key, size_t i) {
  return key + "[" + std::to_string(i) + "]";
}

}  // namespace

ConfigError::ConfigError(const std::string& file, int line, const std::string& key,
                         const std::string& problem)
    : std::runtime_error(errorMessage(file, line, key, problem)),
      file_(file),
      line_(line),
      key_(key),
      problem_(problem) {}

struct ConfigReader::Impl {
  // What all readers of one file share.
  struct Document {
    std::string file;
    std::vector<std::string> changed;
  };

  YAML::Node node;  // a mapping (an empty one stands for an absent key)
  std::string path;
  int line = 0;     // of the mapping, or of where it would be when absent
  std::shared_ptr<Document> doc;
  std::set<std::string> read;
  std::map<std::string, std::shared_ptr<Impl>> sections;
  std::map<std::string, std::vector<std::shared_ptr<Impl>>> lists;
  std::vector<std::shared_ptr<Impl>> children;  // sections and list entries, in order

  [[noreturn]] void fail(int at_line, const std::string& key_path,
                         const std::string& problem) const {
    throw ConfigError(doc->file, at_line, key_path, problem);
  }

  std::string keyPath(const std::string& key) const {
    if (key.empty()) return path;
    return path.empty() ? key : path + "." + key;
  }

  // A reader of `n` (a mapping, or null / undefined for an empty one).
  static std::shared_ptr<Impl> make(const YAML::Node& n, const std::string& path, int line,
                                    const std::shared_ptr<Document>& doc,
                                    const std::string& expected = "a map of keys") {
    auto impl = std::make_shared<Impl>();
    impl->path = path;
    impl->doc = doc;
    impl->line = lineOf(n) > 0 ? lineOf(n) : line;
    if (!present(n)) {
      impl->node = YAML::Node(YAML::NodeType::Map);
    } else if (!n.IsMap()) {
      impl->fail(impl->line, path, expectedGot(expected, describeNode(n)));
    } else {
      impl->node = n;
      // YAML takes the first of a repeated key and drops the others unseen.
      std::map<std::string, int> first_line;
      for (const auto& kv : n) {
        const std::string k = kv.first.Scalar();
        const auto [it, inserted] = first_line.emplace(k, lineOf(kv.first));
        if (!inserted) {
          impl->fail(lineOf(kv.first) > 0 ? lineOf(kv.first) : impl->line, impl->keyPath(k),
                     "the key is repeated (first at line " + std::to_string(it->second) + ")");
        }
      }
    }
    return impl;
  }

  // The value under `key` (undefined when absent).
  YAML::Node value(const std::string& key) const {
    const YAML::Node& n = node;
    return n[key];
  }
  // The entries of the list under a present `key`; throws `expected` for a non-list.
  std::vector<YAML::Node> list(const std::string& key, const std::string& expected) const {
    const YAML::Node l = value(key);
    if (!l.IsSequence()) fail(at(l), keyPath(key), expectedGot(expected, describeNode(l)));
    return std::vector<YAML::Node>(l.begin(), l.end());
  }

  // The line of `n`, or of this mapping when `n` has none.
  int at(const YAML::Node& n) const { return lineOf(n) > 0 ? lineOf(n) : line; }

  // A number in a scalar node (at `key_path` in errors).
  double number(const YAML::Node& n, const std::string& key_path,
                const std::string& expected = "a number") const {
    if (!present(n) || !n.IsScalar()) fail(at(n), key_path, expectedGot(expected, describeNode(n)));
    const std::string& s = n.Scalar();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v)) {
      fail(at(n), key_path, expectedGot(expected, describeNode(n)));
    }
    return v;
  }
  // The same parsed directly as a float: the nearest float to the decimal text.
  float floatNumber(const YAML::Node& n, const std::string& key_path) const {
    number(n, key_path);  // the checks
    return std::strtof(n.Scalar().c_str(), nullptr);
  }
  // A whole number (3 or 3.0) in [lo, hi].
  long long integer(const YAML::Node& n, const std::string& key_path, long long lo, long long hi,
                    const std::string& expected) const {
    const double v = number(n, key_path, expected);
    if (v != std::floor(v) || v < static_cast<double>(lo) || v > static_cast<double>(hi)) {
      fail(at(n), key_path, expectedGot(expected, describeNode(n)));
    }
    return static_cast<long long>(v);
  }
};

ConfigReader::ConfigReader(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigReader::~ConfigReader() = default;

ConfigReader ConfigReader::fromText(const std::string& text, const std::string& source_name) {
  auto doc = std::make_shared<Impl::Document>();
  doc->file = source_name;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    throw ConfigError(source_name, line, "",
                      "expected valid YAML, got a syntax error at line " + std::to_string(line) +
                          ", column " + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  return ConfigReader(Impl::make(root, "", 1, doc, "a mapping of keys at the top level"));
}

ConfigReader ConfigReader::fromFile(const std::string& path) {
  // A directory opens as a stream that reads nothing: refused explicitly.
  std::error_code ec;
  std::ifstream f;
  if (!std::filesystem::is_directory(path, ec)) f.open(path);
  std::stringstream text;
  if (f) text << f.rdbuf();
  if (!f.is_open() || f.bad()) {
    throw ConfigError(path, 0, "", "cannot open the file (missing or unreadable)");
  }
  return fromText(text.str(), path);
}

const std::string& ConfigReader::file() const { return impl_->doc->file; }
const std::string& ConfigReader::path() const { return impl_->path; }
std::string ConfigReader::path(const std::string& key) const { return impl_->keyPath(key); }
int ConfigReader::line() const { return impl_->line; }

int ConfigReader::line(const std::string& key) const {
  const int l = lineOf(impl_->value(key));
  return l > 0 ? l : impl_->line;
}

bool ConfigReader::has(const std::string& key) const {
  return present(impl_->value(key));
}

std::vector<std::string> ConfigReader::keys() const {
  std::vector<std::string> k;
  for (const auto& kv : impl_->node) k.push_back(kv.first.as<std::string>());
  return k;
}

bool ConfigReader::empty() const { return impl_->node.size() == 0; }

void ConfigReader::markRead(const std::string& key) { impl_->read.insert(key); }
void ConfigReader::skip(const std::string& key) { markRead(key); }

void ConfigReader::noteChanged(const std::string& key, bool changed) {
  if (changed) impl_->doc->changed.push_back(path(key));
}
std::vector<std::string> ConfigReader::changed() const { return impl_->doc->changed; }

ConfigReader ConfigReader::section(const std::string& key, const std::string& expected) {
  markRead(key);
  auto it = impl_->sections.find(key);
  if (it == impl_->sections.end()) {
    auto child = Impl::make(impl_->value(key), path(key), line(key), impl_->doc, expected);
    impl_->children.push_back(child);
    it = impl_->sections.emplace(key, child).first;
  }
  return ConfigReader(it->second);
}

std::vector<ConfigReader> ConfigReader::sections(const std::string& key,
                                                 const std::string& entry_expected) {
  markRead(key);
  auto it = impl_->lists.find(key);
  if (it == impl_->lists.end()) {
    const YAML::Node list = impl_->value(key);
    std::vector<std::shared_ptr<Impl>> entries;
    if (present(list)) {
      if (!list.IsSequence()) fail(key, "a list", describeNode(list));
      for (size_t i = 0; i < list.size(); ++i) {
        const YAML::Node e = list[i];
        if (!e.IsMap()) {
          impl_->fail(lineOf(e) > 0 ? lineOf(e) : line(key), indexed(path(key), i),
                      expectedGot(entry_expected, describeNode(e)));
        }
        entries.push_back(Impl::make(e, indexed(path(key), i), line(key), impl_->doc));
        impl_->children.push_back(entries.back());
      }
    }
    it = impl_->lists.emplace(key, entries).first;
  }
  std::vector<ConfigReader> readers;
  for (const auto& e : it->second) readers.push_back(ConfigReader(e));
  return readers;
}

std::string ConfigReader::scalar(const std::string& key, const std::string& expected) {
  markRead(key);
  const YAML::Node n = impl_->value(key);
  if (!present(n)) fail(key, expected + " (required key is missing)");
  if (!n.IsScalar()) fail(key, expected, describeNode(n));
  return n.Scalar();
}

// ---- Struct filling.

bool ConfigReader::get(const std::string& key, double* out) {
  return fill(key, out, [&] { return impl_->number(impl_->value(key), path(key)); });
}

bool ConfigReader::get(const std::string& key, float* out) {
  return fill(key, out, [&] { return impl_->floatNumber(impl_->value(key), path(key)); });
}

bool ConfigReader::get(const std::string& key, int* out) {
  return fill(key, out, [&] {
    return static_cast<int>(impl_->integer(impl_->value(key), path(key), INT_MIN, INT_MAX, "an integer"));
  });
}

bool ConfigReader::get(const std::string& key, bool* out) {
  return fill(key, out, [&] { return boolean(key, *out); });
}

bool ConfigReader::get(const std::string& key, std::string* out) {
  return fill(key, out, [&] { return scalar(key, "a string"); });
}

bool ConfigReader::get(const std::string& key, std::vector<int>* out) {
  return fill(key, out, [&] {
    std::vector<int> v;
    for (const YAML::Node& e : impl_->list(key, "a list of integers")) {
      v.push_back(static_cast<int>(
          impl_->integer(e, indexed(path(key), v.size()), INT_MIN, INT_MAX, "a list of integers")));
    }
    return v;
  });
}

bool ConfigReader::get(const std::string& key, std::vector<double>* out) {
  return fill(key, out, [&] {
    std::vector<double> v;
    for (const YAML::Node& e : impl_->list(key, "a list of numbers")) {
      v.push_back(impl_->number(e, indexed(path(key), v.size()), "a list of numbers"));
    }
    return v;
  });
}

// ---- Value returning.

double ConfigReader::number(const std::string& key) {
  markRead(key);
  if (!has(key)) fail(key, "a number (required key is missing)");
  return impl_->number(impl_->value(key), path(key));
}

double ConfigReader::number(const std::string& key, double def) {
  markRead(key);
  return has(key) ? number(key) : def;
}

double ConfigReader::positive(const std::string& key) {
  markRead(key);
  if (!has(key)) fail(key, "a positive number (required key is missing)");
  const double v = number(key);
  if (!(v > 0.0)) fail(key, "a positive number", describe(key));
  return v;
}

double ConfigReader::positive(const std::string& key, double def) {
  markRead(key);
  return has(key) ? positive(key) : def;
}

double ConfigReader::nonNegative(const std::string& key, double def) {
  const double v = number(key, def);
  if (v < 0.0) fail(key, "a number >= 0", describe(key));
  return v;
}

double ConfigReader::inRange(const std::string& key, double def, double lo, double hi) {
  const double v = number(key, def);
  if (v < lo || v > hi) {
    std::ostringstream e;
    e << "a number in [" << lo << ", " << hi << "]";
    fail(key, e.str(), describe(key));
  }
  return v;
}

int ConfigReader::integer(const std::string& key, int def, int lo, int hi) {
  markRead(key);
  if (!has(key)) return def;
  std::ostringstream e;
  e << "an integer in [" << lo << ", " << hi << "]";
  return static_cast<int>(impl_->integer(impl_->value(key), path(key), lo, hi, e.str()));
}

bool ConfigReader::boolean(const std::string& key, bool def) {
  markRead(key);
  if (!has(key)) return def;
  const YAML::Node n = impl_->value(key);
  if (n.IsScalar()) {
    static const std::set<std::string> kTrue = {"true", "True", "TRUE", "yes", "Yes",
                                                "YES",  "on",   "On",   "ON"};
    static const std::set<std::string> kFalse = {"false", "False", "FALSE", "no", "No",
                                                 "NO",    "off",   "Off",   "OFF"};
    if (kTrue.count(n.Scalar())) return true;
    if (kFalse.count(n.Scalar())) return false;
  }
  fail(key, "true or false", describeNode(n));
}

std::string ConfigReader::string(const std::string& key) { return scalar(key, "a string"); }

std::string ConfigReader::string(const std::string& key, const std::string& def) {
  markRead(key);
  return has(key) ? string(key) : def;
}

std::string ConfigReader::oneOf(const std::string& key, const std::string& def,
                                const std::vector<std::string>& choices) {
  const std::string v = string(key, def);
  for (const auto& c : choices) {
    if (c == v) return v;
  }
  std::string e = "one of";
  for (size_t i = 0; i < choices.size(); ++i) e += (i ? ", " : " ") + choices[i];
  fail(key, e, "'" + v + "'");
}

std::vector<double> ConfigReader::numbers(const std::string& key, size_t n, bool positive) {
  std::ostringstream e;
  e << n << (positive ? " positive numbers" : " numbers") << " in a list";
  markRead(key);
  if (!has(key)) fail(key, e.str() + " (required key is missing)");
  const YAML::Node l = impl_->value(key);
  if (!l.IsSequence() || l.size() != n) fail(key, e.str(), describeNode(l));
  std::vector<double> v(n);
  for (size_t i = 0; i < n; ++i) {
    if (!l[i].IsScalar()) fail(key, e.str(), describeNode(l));
    v[i] = impl_->number(l[i], indexed(path(key), i));
    if (positive && !(v[i] > 0.0)) fail(key, e.str(), describeNode(l));
  }
  return v;
}

std::vector<double> ConfigReader::numbers(const std::string& key, const std::vector<double>& def,
                                          bool positive) {
  markRead(key);
  return has(key) ? numbers(key, def.size(), positive) : def;
}

Eigen::Vector2d ConfigReader::vec2(const std::string& key) {
  const auto v = numbers(key, 2);
  return Eigen::Vector2d(v[0], v[1]);
}
Eigen::Vector2d ConfigReader::vec2(const std::string& key, const Eigen::Vector2d& def,
                                   bool positive) {
  const auto v = numbers(key, {def.x(), def.y()}, positive);
  return Eigen::Vector2d(v[0], v[1]);
}
Eigen::Vector3d ConfigReader::vec3(const std::string& key) {
  const auto v = numbers(key, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}
Eigen::Vector3d ConfigReader::vec3(const std::string& key, const Eigen::Vector3d& def,
                                   bool positive) {
  const auto v = numbers(key, {def.x(), def.y(), def.z()}, positive);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3f ConfigReader::colour(const std::string& key, const Eigen::Vector3f& def) {
  const auto v = numbers(key, {def.x(), def.y(), def.z()});
  for (double c : v) {
    if (c < 0.0 || c > 1.0) {
      fail(key, "an RGB colour [r, g, b] with entries in [0, 1]", describe(key));
    }
  }
  return Eigen::Vector3f(v[0], v[1], v[2]);
}

double ConfigReader::degrees(const std::string& key, double def_rad) {
  return number(key, def_rad * 180.0 / M_PI) * M_PI / 180.0;
}

std::vector<Eigen::Vector2d> ConfigReader::points2(const std::string& key, size_t min_points) {
  markRead(key);
  const std::string expected =
      min_points > 0 ? "a list of at least " + std::to_string(min_points) + " points [x, y]"
                     : "a list of points [x, y]";
  const YAML::Node l = impl_->value(key);
  std::vector<Eigen::Vector2d> points;
  if (!present(l) && min_points == 0) return points;
  if (!present(l) || !l.IsSequence() || l.size() < min_points) fail(key, expected, describeNode(l));
  for (size_t i = 0; i < l.size(); ++i) {
    const std::string pk = indexed(path(key), i);
    if (!l[i].IsSequence() || l[i].size() != 2) {
      impl_->fail(impl_->at(l[i]), pk, expectedGot("a point [x, y]", describeNode(l[i])));
    }
    points.emplace_back(impl_->number(l[i][0], pk), impl_->number(l[i][1], pk));
  }
  return points;
}

std::vector<std::string> ConfigReader::strings(const std::string& key) {
  markRead(key);
  const YAML::Node l = impl_->value(key);
  std::vector<std::string> v;
  if (!present(l)) return v;
  if (!l.IsSequence()) fail(key, "a list of strings", describeNode(l));
  for (size_t i = 0; i < l.size(); ++i) {
    if (!l[i].IsScalar()) {
      impl_->fail(impl_->at(l[i]), indexed(path(key), i),
                  expectedGot("a string", describeNode(l[i])));
    }
    v.push_back(l[i].Scalar());
  }
  return v;
}

// ---- Errors.

std::string ConfigReader::describe(const std::string& key) const {
  return key.empty() ? describeNode(impl_->node) : describeNode(impl_->value(key));
}

void ConfigReader::fail(const std::string& key, const std::string& expected,
                        const std::string& got) const {
  failWith(key, expectedGot(expected, got));
}

std::string ConfigReader::keyNamedIn(const std::string& message) const {
  auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::string best;
  size_t best_at = std::string::npos;
  for (const auto& kv : impl_->node) {
    const std::string k = kv.first.Scalar();
    for (size_t at = message.find(k); at != std::string::npos; at = message.find(k, at + 1)) {
      const bool starts = at == 0 || !word(message[at - 1]);
      const bool ends = at + k.size() == message.size() || !word(message[at + k.size()]);
      if (starts && ends) {
        if (at < best_at) best_at = at, best = k;
        break;
      }
    }
  }
  return best;
}

void ConfigReader::failWith(const std::string& key, const std::string& problem) const {
  impl_->fail(key.empty() ? impl_->line : line(key), path(key), problem);
}

void ConfigReader::finish() const {
  for (const auto& kv : impl_->node) {
    const std::string k = kv.first.as<std::string>();
    if (!impl_->read.count(k)) {
      std::string known;
      for (const auto& r : impl_->read) known += (known.empty() ? "" : ", ") + r;
      impl_->fail(lineOf(kv.first) > 0 ? lineOf(kv.first) : impl_->line, path(k),
                  expectedGot("a known key (" + known + ")", "unknown key '" + path(k) + "'"));
    }
  }
  for (const auto& c : impl_->children) ConfigReader(c).finish();
}

}  // namespace groundfusion
