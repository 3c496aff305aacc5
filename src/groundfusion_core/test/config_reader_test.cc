// ConfigReader: both reading styles, nested sections and lists, unknown keys,
// and errors that name the file, the line, the key path and the expectation.
#include "groundfusion_core/config/config_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <string>

namespace groundfusion {
namespace {

// The ConfigError `f` throws ("" and a test failure if none).
template <typename F>
ConfigError errorOf(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError("", 0, "", "");
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

enum class Colour { kRed, kGreen };

TEST(ConfigReaderTest, StructFillingKeepsDefaultsForAbsentKeys) {
  ConfigReader r = ConfigReader::fromText(
      "a: 1.5\nb: 2.25\nn: 7\nflag: false\nname: office\nints: [1, 2, 3]\n"
      "doubles: [0.5, -1]\ncolour: green\nempty:\n",
      "t.yaml");
  double a = 0.0, missing = 4.0;
  float b = 0.0f;
  int n = 0;
  bool flag = true;
  std::string name;
  std::vector<int> ints;
  std::vector<double> doubles;
  Colour colour = Colour::kRed;
  double empty = 9.0;
  EXPECT_TRUE(r.get("a", &a));
  EXPECT_TRUE(r.get("b", &b));
  EXPECT_TRUE(r.get("n", &n));
  EXPECT_TRUE(r.get("flag", &flag));
  EXPECT_TRUE(r.get("name", &name));
  EXPECT_TRUE(r.get("ints", &ints));
  EXPECT_TRUE(r.get("doubles", &doubles));
  EXPECT_TRUE(r.getChoice("colour", &colour, {{"red", Colour::kRed}, {"green", Colour::kGreen}}));
  EXPECT_FALSE(r.get("missing", &missing));
  EXPECT_FALSE(r.get("empty", &empty));  // a null value counts as absent
  EXPECT_NO_THROW(r.finish());
  EXPECT_EQ(a, 1.5);
  EXPECT_EQ(b, 2.25f);
  EXPECT_EQ(n, 7);
  EXPECT_FALSE(flag);
  EXPECT_EQ(name, "office");
  EXPECT_EQ(ints, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(doubles, (std::vector<double>{0.5, -1.0}));
  EXPECT_EQ(colour, Colour::kGreen);
  EXPECT_EQ(missing, 4.0);
  EXPECT_EQ(empty, 9.0);
  // Every key read with a value other than the one it replaced.
  EXPECT_EQ(r.changed(), (std::vector<std::string>{"a", "b", "n", "flag", "name", "ints",
                                                   "doubles", "colour"}));
}

TEST(ConfigReaderTest, ChangedListsOnlyValuesThatDifferFromTheDefault) {
  ConfigReader r = ConfigReader::fromText("s:\n  x: 0.1\n  y: 3\n  z: 0.03\n", "t.yaml");
  ConfigReader s = r.section("s");
  double x = 0.1;
  int y = 4;
  float z = 0.03f;  // the nearest float to 0.03, as read
  s.get("x", &x);
  s.get("y", &y);
  s.get("z", &z);
  EXPECT_EQ(r.changed(), (std::vector<std::string>{"s.y"}));
}

TEST(ConfigReaderTest, FloatsAreTheNearestFloatToTheText) {
  ConfigReader r = ConfigReader::fromText("f: 0.0019\n", "t.yaml");
  float f = 0.0f;
  r.get("f", &f);
  EXPECT_EQ(f, 0.0019f);
}

TEST(ConfigReaderTest, ParsedValuesUseTheComponentsParser) {
  auto parse = [](const std::string& s) {
    if (s == "fast") return 2;
    throw std::invalid_argument("unknown speed '" + s + "' (expected fast)");
  };
  int v = 0;
  ConfigReader ok = ConfigReader::fromText("speed: fast\n", "t.yaml");
  EXPECT_TRUE(ok.getParsed("speed", &v, parse));
  EXPECT_EQ(v, 2);
  const ConfigError e = errorOf([&] {
    ConfigReader r = ConfigReader::fromText("x: 1\nspeed: slow\n", "t.yaml");
    r.getParsed("speed", &v, parse);
  });
  EXPECT_EQ(std::string(e.what()), "t.yaml:2: speed: unknown speed 'slow' (expected fast)");
}

TEST(ConfigReaderTest, ValueReadingWithDefaultsRangesAndVectors) {
  ConfigReader r = ConfigReader::fromText(
      "x: 2\npos: 0.5\nfrac: 0.25\ncount: 3.0\non: yes\nkind: wood\n"
      "v2: [1, 2]\nv3: [1, 2, 3]\nrgb: [0.1, 0.2, 0.3]\nyaw_deg: 90\n"
      "path: [[0, 0], [1, 0], [1, 1]]\ntags: [a, b]\nlength: 150 cm\n",
      "t.yaml");
  EXPECT_EQ(r.number("x"), 2.0);
  EXPECT_EQ(r.number("nope", 5.0), 5.0);
  EXPECT_EQ(r.positive("pos"), 0.5);
  EXPECT_EQ(r.nonNegative("nope2", 1.0), 1.0);
  EXPECT_EQ(r.inRange("frac", 0.0, 0.0, 1.0), 0.25);
  EXPECT_EQ(r.integer("count", 1, 1, 10), 3);
  EXPECT_TRUE(r.boolean("on", false));
  EXPECT_EQ(r.oneOf("kind", "paint", {"paint", "wood"}), "wood");
  EXPECT_EQ(r.vec2("v2"), Eigen::Vector2d(1, 2));
  EXPECT_EQ(r.vec3("v3", Eigen::Vector3d::Zero()), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(r.vec3("v3_absent", Eigen::Vector3d(4, 5, 6)), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(r.colour("rgb", Eigen::Vector3f::Zero()), Eigen::Vector3f(0.1f, 0.2f, 0.3f));
  EXPECT_NEAR(r.degrees("yaw_deg", 0.0), M_PI / 2, 1e-15);
  EXPECT_EQ(r.points2("path", 2).size(), 3u);
  EXPECT_TRUE(r.points2("no_points").empty());
  EXPECT_EQ(r.strings("tags"), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(r.scalar("length", "a distance"), "150 cm");
  EXPECT_NO_THROW(r.finish());
}

TEST(ConfigReaderTest, BadTypesNameFileLineKeyAndExpectation) {
  const std::string text =
      "top: 1\nsec:\n  w: lots\n  n: 1.5\n  b: maybe\n  l: 5\n  k: cauchy\n  v: [1, x]\n"
      "  p: -1\n  r: 2\n  i: 11\n  c: [0.5, 2, 0]\n  s: [1, 2]\n";
  struct Case {
    std::function<void(ConfigReader&)> read;
    const char* message;
  };
  double d = 0;
  int n = 0;
  bool b = false;
  std::vector<int> l;
  std::string s;
  const std::vector<Case> cases = {
      {[&](ConfigReader& r) { r.get("w", &d); }, "t.yaml:3: sec.w: expected a number, got 'lots'"},
      {[&](ConfigReader& r) { r.get("n", &n); }, "t.yaml:4: sec.n: expected an integer, got '1.5'"},
      {[&](ConfigReader& r) { r.get("b", &b); }, "t.yaml:5: sec.b: expected true or false, got 'maybe'"},
      {[&](ConfigReader& r) { r.get("l", &l); }, "t.yaml:6: sec.l: expected a list of integers, got '5'"},
      {[&](ConfigReader& r) { r.oneOf("k", "huber", {"huber", "none"}); },
       "t.yaml:7: sec.k: expected one of huber, none, got 'cauchy'"},
      {[&](ConfigReader& r) { r.get("v", &l); }, "t.yaml:8: sec.v[1]: expected a list of integers, got 'x'"},
      {[&](ConfigReader& r) { r.positive("p", 1.0); }, "t.yaml:9: sec.p: expected a positive number, got '-1'"},
      {[&](ConfigReader& r) { r.inRange("r", 0.5, 0.0, 1.0); },
       "t.yaml:10: sec.r: expected a number in [0, 1], got '2'"},
      {[&](ConfigReader& r) { r.integer("i", 1, 1, 10); },
       "t.yaml:11: sec.i: expected an integer in [1, 10], got '11'"},
      {[&](ConfigReader& r) { r.colour("c", Eigen::Vector3f::Zero()); },
       "t.yaml:12: sec.c: expected an RGB colour [r, g, b] with entries in [0, 1], got a list [0.5, 2, 0]"},
      {[&](ConfigReader& r) { r.vec3("s"); }, "t.yaml:13: sec.s: expected 3 numbers in a list, got a list [1, 2]"},
      {[&](ConfigReader& r) { r.number("absent"); },
       "t.yaml:3: sec.absent: expected a number (required key is missing)"},
      {[&](ConfigReader& r) { s = r.string("absent"); },
       "t.yaml:3: sec.absent: expected a string (required key is missing)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.message);
    ConfigReader r = ConfigReader::fromText(text, "t.yaml");
    ConfigReader sec = r.section("sec");
    const ConfigError e = errorOf([&] { c.read(sec); });
    EXPECT_EQ(std::string(e.what()), c.message);
    EXPECT_EQ(e.file(), "t.yaml");
  }
}

TEST(ConfigReaderTest, UnknownKeysAreReportedByFinishAtAnyDepth) {
  ConfigReader r = ConfigReader::fromText(
      "name: x\nmap:\n  max_surfels: 10\n  max_surfel: 3\nlist:\n  - {a: 1}\n  - {a: 2, b: 3}\n",
      "t.yaml");
  r.string("name");
  ConfigReader map = r.section("map");
  int n = 0;
  map.get("max_surfels", &n);
  std::vector<ConfigReader> list = r.sections("list");
  for (ConfigReader item : list) item.number("a");
  ConfigError e = errorOf([&] { r.finish(); });
  EXPECT_EQ(e.line(), 4);
  EXPECT_EQ(e.key(), "map.max_surfel");
  EXPECT_TRUE(contains(e.what(), "expected a known key (max_surfels), got unknown key 'map.max_surfel'"))
      << e.what();
  map.skip("max_surfel");
  e = errorOf([&] { r.finish(); });
  EXPECT_EQ(e.key(), "list[1].b");
  EXPECT_EQ(e.line(), 7);
  // A misspelt section at the top level.
  ConfigReader top = ConfigReader::fromText("trackr:\n  w_rgb: 1\n", "t.yaml");
  top.section("tracker");
  e = errorOf([&] { top.finish(); });
  EXPECT_TRUE(contains(e.what(), "t.yaml:1: trackr: expected a known key (tracker)")) << e.what();
}

// A repeated key is an error naming both lines (fault: YAML keeps the first and
// the second, often the intended one, was dropped unseen), at any depth.
TEST(ConfigReaderTest, RepeatedKeysAreErrors) {
  ConfigError e = errorOf([] { ConfigReader::fromText("a: 1\nb: 2\na: 3\n", "t.yaml"); });
  EXPECT_EQ(e.line(), 3);
  EXPECT_EQ(e.key(), "a");
  EXPECT_TRUE(contains(e.what(), "t.yaml:3: a: the key is repeated (first at line 1)")) << e.what();
  ConfigReader r = ConfigReader::fromText("map:\n  w: 1\n  w: 2\n", "t.yaml");
  e = errorOf([&] { r.section("map"); });
  EXPECT_EQ(e.key(), "map.w");
  EXPECT_EQ(e.line(), 3);
}

TEST(ConfigReaderTest, NestedSectionsAndListsOfMappings) {
  ConfigReader r = ConfigReader::fromText(
      "camera:\n  mount:\n    xyz_m: [0, 0, 1.6]\nrooms:\n  - {min_m: [0, 0]}\n  - {min_m: [1, 1]}\n",
      "t.yaml");
  ConfigReader mount = r.section("camera").section("mount");
  EXPECT_EQ(mount.path(), "camera.mount");
  EXPECT_EQ(mount.path("xyz_m"), "camera.mount.xyz_m");
  EXPECT_EQ(mount.vec3("xyz_m").z(), 1.6);
  EXPECT_EQ(mount.line(), 3);
  std::vector<ConfigReader> rooms = r.sections("rooms");
  ASSERT_EQ(rooms.size(), 2u);
  EXPECT_EQ(rooms[1].path(), "rooms[1]");
  EXPECT_EQ(rooms[1].vec2("min_m"), Eigen::Vector2d(1, 1));
  rooms[0].vec2("min_m");
  // An absent section is empty; its keys keep their defaults.
  ConfigReader absent = r.section("lighting");
  EXPECT_TRUE(absent.empty());
  EXPECT_EQ(absent.number("ambient", 0.4), 0.4);
  EXPECT_NO_THROW(r.finish());
  // A section that is not a mapping, a list entry that is not one.
  ConfigReader bad = ConfigReader::fromText("camera: 3\nrooms: [1]\n", "t.yaml");
  EXPECT_EQ(std::string(errorOf([&] { bad.section("camera"); }).what()),
            "t.yaml:1: camera: expected a map of keys, got '3'");
  EXPECT_EQ(std::string(errorOf([&] { bad.sections("rooms", "a room"); }).what()),
            "t.yaml:2: rooms[0]: expected a room, got '1'");
}

TEST(ConfigReaderTest, ValidationErrorsNameTheMapping) {
  ConfigReader r = ConfigReader::fromText("a: 1\ntracker:\n  levels: 9\n", "t.yaml");
  ConfigReader t = r.section("tracker");
  const ConfigError e = errorOf([&] {
    t.check([] { throw std::invalid_argument("TrackerConfig: levels must be <= 5"); });
  });
  EXPECT_EQ(std::string(e.what()), "t.yaml:3: tracker.levels: TrackerConfig: levels must be <= 5");
  // The key the message names first, at its own line; the mapping when none.
  ConfigReader f = ConfigReader::fromText("fusion:\n  mode: adaptive\n  weight_min: 0.9\n  weight_max: 0.5\n", "f.yaml");
  ConfigReader s = f.section("fusion");
  ConfigError e2 = errorOf([&] {
    s.check([] { throw std::invalid_argument("weight_max (0.5) must not be below weight_min (0.9)"); });
  });
  EXPECT_EQ(e2.line(), 4);
  EXPECT_EQ(e2.key(), "fusion.weight_max");
  e2 = errorOf([&] { s.check([] { throw std::invalid_argument("the weights contradict each other"); }); });
  EXPECT_EQ(e2.line(), 2);  // the mapping's (its first key's line)
  EXPECT_EQ(e2.key(), "fusion");
  // A key named only inside a longer word is not named.
  e2 = errorOf([&] { s.check([] { throw std::invalid_argument("modes_x is bad"); }); });
  EXPECT_EQ(e2.key(), "fusion");
}

TEST(ConfigReaderTest, SyntaxErrorsAndMissingFiles) {
  ConfigError e = errorOf([] { ConfigReader::fromText("a: 1\nb: [1, 2\n", "t.yaml"); });
  EXPECT_EQ(e.file(), "t.yaml");
  EXPECT_GT(e.line(), 0);
  EXPECT_TRUE(contains(e.what(), "expected valid YAML, got a syntax error at line")) << e.what();

  e = errorOf([] { ConfigReader::fromFile("/nonexistent/x.yaml"); });
  EXPECT_EQ(std::string(e.what()), "/nonexistent/x.yaml: cannot open the file (missing or unreadable)");
  e = errorOf([] { ConfigReader::fromFile("/tmp"); });
  EXPECT_EQ(e.file(), "/tmp");

  e = errorOf([] { ConfigReader::fromText("- 1\n- 2\n", "t.yaml"); });
  EXPECT_TRUE(contains(e.what(), "t.yaml:1: expected a mapping of keys at the top level")) << e.what();
  // An empty file is an empty mapping.
  EXPECT_TRUE(ConfigReader::fromText("", "t.yaml").empty());

  const std::string path = "/tmp/gf_config_reader_test_" + std::to_string(getpid()) + ".yaml";
  std::ofstream(path) << "# comment\nx: 1\ny: oops\n";
  ConfigReader f = ConfigReader::fromFile(path);
  double x = 0;
  f.get("x", &x);
  EXPECT_EQ(x, 1.0);
  e = errorOf([&] { f.get("y", &x); });
  EXPECT_EQ(std::string(e.what()), path + ":3: y: expected a number, got 'oops'");
  std::remove(path.c_str());
}

}  // namespace
}  // namespace groundfusion
