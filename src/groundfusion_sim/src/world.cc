#include "groundfusion_sim/world.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion {
namespace sim {
namespace {

const std::vector<std::string> kMaterialTypes = {"paint",  "wood",  "brick", "carpet",
                                                 "tiles",  "poster", "noise", "checker"};

MaterialType materialType(const std::string& s) {
  static const MaterialType kTypes[] = {
      MaterialType::kPaint, MaterialType::kWood,   MaterialType::kBrick, MaterialType::kCarpet,
      MaterialType::kTiles, MaterialType::kPoster, MaterialType::kNoise, MaterialType::kChecker};
  for (size_t i = 0; i < kMaterialTypes.size(); ++i) {
    if (kMaterialTypes[i] == s) return kTypes[i];
  }
  throw std::logic_error("unreachable material type " + s);
}

Material parseMaterial(const std::string& name, ConfigReader r) {
  Material m;
  m.name = name;
  m.type = materialType(r.oneOf("type", "paint", kMaterialTypes));
  // Type-dependent defaults, so a one-line material looks sensible.
  switch (m.type) {
    case MaterialType::kPaint:
      m.contrast = 0.03;
      m.scale_m = 0.5;
      break;
    case MaterialType::kWood:
      m.color = {0.55f, 0.36f, 0.20f};
      m.color2 = {0.33f, 0.20f, 0.10f};
      m.scale_m = 0.006;
      m.element_size_m = {1.2, 0.14};
      m.gap_m = 0.002;
      m.contrast = 0.6;
      break;
    case MaterialType::kBrick:
      m.color = {0.58f, 0.26f, 0.18f};
      m.color2 = {0.78f, 0.76f, 0.72f};
      m.scale_m = 0.004;
      m.element_size_m = {0.215, 0.065};
      m.gap_m = 0.01;
      m.contrast = 0.35;
      break;
    case MaterialType::kCarpet:
      m.color = {0.35f, 0.37f, 0.42f};
      m.color2 = {0.18f, 0.19f, 0.24f};
      m.scale_m = 0.004;
      m.contrast = 0.6;
      break;
    case MaterialType::kTiles:
      m.color = {0.80f, 0.79f, 0.75f};
      m.color2 = {0.45f, 0.44f, 0.42f};
      m.scale_m = 0.01;
      m.element_size_m = {0.3, 0.3};
      m.gap_m = 0.004;
      m.contrast = 0.25;
      break;
    case MaterialType::kPoster:
      m.scale_m = 0.015;
      m.contrast = 1.0;
      break;
    case MaterialType::kNoise:
      m.color = {0.55f, 0.55f, 0.55f};
      m.color2 = {0.25f, 0.25f, 0.25f};
      m.scale_m = 0.05;
      m.contrast = 0.7;
      break;
    case MaterialType::kChecker:
      m.color = {0.95f, 0.95f, 0.95f};
      m.color2 = {0.05f, 0.05f, 0.05f};
      m.scale_m = 0.05;
      m.element_size_m = {0.45, 0.35};
      break;
  }
  m.color = r.colour("color", m.color);
  m.color2 = r.colour("color2", m.color2);
  m.scale_m = r.positive("scale_m", m.scale_m);
  m.element_size_m = r.vec2("element_size_m", m.element_size_m, true);
  m.gap_m = r.nonNegative("gap_m", m.gap_m);
  m.contrast = r.inRange("contrast", m.contrast, 0.0, 1.0);
  m.seed = static_cast<std::uint32_t>(r.integer("seed", 0, 0, 1 << 30));
  r.finish();
  return m;
}

class WorldParser {
 public:
  std::string materialRef(ConfigReader& r, const std::string& k, const World& w, bool required,
                          const std::string& def = "") {
    if (!r.has(k)) {
      r.skip(k);
      if (required && def.empty()) r.fail(k, "the name of a material (required key is missing)");
      return def;
    }
    const std::string name = r.string(k);
    if (!w.materials.count(name)) {
      std::string known;
      for (const auto& m : w.materials) known += (known.empty() ? "" : ", ") + m.first;
      r.fail(k, "a material defined under 'materials' (" + known + ")",
             "unknown material '" + name + "'");
    }
    return name;
  }

  Room room(ConfigReader r, const World& w) {
    Room room;
    room.name = r.string("name", "");
    room.min_m = r.vec2("min_m");
    room.max_m = r.vec2("max_m");
    if (!(room.max_m.x() > room.min_m.x() && room.max_m.y() > room.min_m.y())) {
      r.fail("max_m", "max_m greater than min_m in x and y", r.describe("max_m"));
    }
    room.height_m = r.positive("height_m", room.height_m);
    room.wall_thickness_m = r.positive("wall_thickness_m", room.wall_thickness_m);
    const std::string wall = materialRef(r, "wall_material", w, true);
    for (auto& m : room.wall_materials) m = wall;
    {  // absent: every side has wall_material
      ConfigReader wm = r.section("wall_materials");
      const char* kSides[4] = {"south", "east", "north", "west"};
      for (int i = 0; i < 4; ++i) room.wall_materials[i] = materialRef(wm, kSides[i], w, false, wall);
      wm.finish();
    }
    room.floor_material = materialRef(r, "floor_material", w, true);
    room.has_ceiling = r.boolean("ceiling", true);
    room.ceiling_material = materialRef(r, "ceiling_material", w, false, wall);
    for (ConfigReader d : r.sections("doorways")) {
      Doorway door;
      door.wall = d.oneOf("wall", "", {"south", "east", "north", "west"});
      door.center_m = d.number("center_m");
      door.width_m = d.positive("width_m", door.width_m);
      door.height_m = d.positive("height_m", door.height_m);
      d.finish();
      const bool along_x = door.wall == "south" || door.wall == "north";
      const double lo = along_x ? room.min_m.x() : room.min_m.y();
      const double hi = along_x ? room.max_m.x() : room.max_m.y();
      if (door.center_m - door.width_m / 2 < lo - 1e-9 || door.center_m + door.width_m / 2 > hi + 1e-9) {
        std::ostringstream e;
        e << "a doorway inside the wall (center_m +- width_m/2 within [" << lo << ", " << hi << "])";
        d.fail("center_m", e.str(), d.describe("center_m"));
      }
      if (door.height_m > room.height_m) {
        d.fail("height_m", "a doorway no higher than the room", d.describe("height_m"));
      }
      room.doorways.push_back(door);
    }
    r.finish();
    return room;
  }

  Wall wall(ConfigReader r, const World& w) {
    Wall wall;
    wall.name = r.string("name", "");
    wall.from_m = r.vec2("from_m");
    wall.to_m = r.vec2("to_m");
    const double length = (wall.to_m - wall.from_m).norm();
    if (!(length > 1e-6)) {
      r.fail("to_m", "a point different from from_m", r.describe("to_m"));
    }
    wall.thickness_m = r.positive("thickness_m", wall.thickness_m);
    wall.height_m = r.positive("height_m", wall.height_m);
    wall.base_z_m = r.nonNegative("base_z_m", 0.0);
    wall.material = materialRef(r, "material", w, true);
    for (ConfigReader o : r.sections("openings")) {
      WallOpening op;
      op.center_m = o.number("center_m");
      op.width_m = o.positive("width_m", op.width_m);
      op.height_m = o.positive("height_m", op.height_m);
      op.sill_m = o.nonNegative("sill_m", 0.0);
      o.finish();
      if (op.center_m - op.width_m / 2 < -1e-9 || op.center_m + op.width_m / 2 > length + 1e-9) {
        o.fail("center_m", "an opening within the wall's length", o.describe("center_m"));
      }
      if (op.sill_m >= op.height_m || op.height_m > wall.height_m + 1e-9) {
        o.fail("height_m", "sill_m < height_m <= the wall's height", o.describe(""));
      }
      wall.openings.push_back(op);
    }
    r.finish();
    return wall;
  }

  Box box(ConfigReader r, const World& w) {
    Box b;
    b.name = r.string("name", "");
    b.position_m = r.vec2("position_m");
    b.base_z_m = r.nonNegative("base_z_m", 0.0);
    const auto s = r.numbers("size_m", 3, true);
    b.size_m = Eigen::Vector3d(s[0], s[1], s[2]);
    b.yaw_rad = r.degrees("yaw_deg", 0.0);
    b.material = materialRef(r, "material", w, true);
    b.top_material = materialRef(r, "top_material", w, false, b.material);
    r.finish();
    return b;
  }

  Table table(ConfigReader r, const World& w) {
    Table t;
    t.name = r.string("name", "");
    t.position_m = r.vec2("position_m");
    const auto s = r.numbers("size_m", 2, true);
    t.size_m = Eigen::Vector2d(s[0], s[1]);
    t.yaw_rad = r.degrees("yaw_deg", 0.0);
    t.height_m = r.positive("height_m", t.height_m);
    t.top_thickness_m = r.positive("top_thickness_m", t.top_thickness_m);
    t.leg_width_m = r.positive("leg_width_m", t.leg_width_m);
    t.leg_inset_m = r.nonNegative("leg_inset_m", t.leg_inset_m);
    t.material = materialRef(r, "material", w, true);
    t.leg_material = materialRef(r, "leg_material", w, false, t.material);
    if (t.top_thickness_m >= t.height_m) {
      r.fail("top_thickness_m", "a top thinner than the table's height",
             r.describe("top_thickness_m"));
    }
    if (2 * (t.leg_inset_m + t.leg_width_m) > std::min(t.size_m.x(), t.size_m.y())) {
      r.fail("leg_width_m", "legs (2 * (leg_inset_m + leg_width_m)) that fit under the top",
             r.describe("leg_width_m"));
    }
    r.finish();
    return t;
  }

  Shelf shelf(ConfigReader r, const World& w) {
    Shelf s;
    s.name = r.string("name", "");
    s.position_m = r.vec2("position_m");
    const auto sz = r.numbers("size_m", 3, true);
    s.size_m = Eigen::Vector3d(sz[0], sz[1], sz[2]);
    s.yaw_rad = r.degrees("yaw_deg", 0.0);
    s.levels = r.integer("levels", s.levels, 1, 20);
    s.board_thickness_m = r.positive("board_thickness_m", s.board_thickness_m);
    s.material = materialRef(r, "material", w, true);
    s.books = r.boolean("books", true);
    s.seed = static_cast<std::uint32_t>(r.integer("seed", 0, 0, 1 << 30));
    if ((s.levels + 1) * s.board_thickness_m >= s.size_m.z() ||
        4 * s.board_thickness_m >= s.size_m.x()) {
      r.fail("board_thickness_m", "boards thin enough for the shelf's size and levels",
             r.describe("board_thickness_m"));
    }
    r.finish();
    return s;
  }

  Cylinder cylinder(ConfigReader r, const World& w) {
    Cylinder c;
    c.name = r.string("name", "");
    c.position_m = r.vec2("position_m");
    c.base_z_m = r.nonNegative("base_z_m", 0.0);
    c.radius_m = r.positive("radius_m");
    c.height_m = r.positive("height_m");
    c.material = materialRef(r, "material", w, true);
    c.segments = r.integer("segments", c.segments, 6, 256);
    r.finish();
    return c;
  }

  Poster poster(ConfigReader r, const World& w) {
    Poster p;
    p.name = r.string("name", "");
    p.center_m = r.vec3("center_m");
    const auto s = r.numbers("size_m", 2, true);
    p.size_m = Eigen::Vector2d(s[0], s[1]);
    p.yaw_rad = r.degrees("yaw_deg", 0.0);
    p.seed = static_cast<std::uint32_t>(r.integer("seed", 0, 0, 1 << 30));
    p.material = materialRef(r, "material", w, false, "");
    r.finish();
    return p;
  }

  Checkerboard checkerboard(ConfigReader r) {
    Checkerboard b;
    b.name = r.string("name", "");
    b.cols = r.integer("cols", b.cols, 2, 64);
    b.rows = r.integer("rows", b.rows, 2, 64);
    b.square_size_m = r.positive("square_size_m", b.square_size_m);
    b.margin_m = r.nonNegative("margin_m", b.margin_m);
    b.thickness_m = r.positive("thickness_m", b.thickness_m);
    const bool has_pose = r.has("pose");
    if (has_pose && (r.has("center_m") || r.has("yaw_deg") || r.has("tilt_deg"))) {
      r.fail("pose", "either pose or center_m/yaw_deg/tilt_deg, not both");
    }
    if (has_pose) {
      ConfigReader p = r.section("pose");
      const Eigen::Vector3d xyz = p.vec3("xyz_m");
      const Eigen::Vector3d rpy = p.vec3("rpy_deg", Eigen::Vector3d::Zero()) * M_PI / 180.0;
      p.finish();
      const Eigen::Matrix3d R = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
      b.T_W_board = SE3(R, xyz);
    } else {
      r.skip("pose");
      const Eigen::Vector3d c = r.vec3("center_m");
      const double yaw = r.degrees("yaw_deg", 0.0);
      const double tilt = r.degrees("tilt_deg", 0.0);
      if (std::abs(tilt) > M_PI / 2 - 0.01) {
        r.fail("tilt_deg", "a tilt in (-89.4, 89.4) degrees", r.describe("tilt_deg"));
      }
      // Front normal n; the board frame's z points into the board (-n).
      const Eigen::Vector3d normal(std::cos(yaw) * std::cos(tilt), std::sin(yaw) * std::cos(tilt),
                                   std::sin(tilt));
      const Eigen::Vector3d f = -normal;
      const Eigen::Vector3d x = f.cross(Eigen::Vector3d::UnitZ()).normalized();
      const Eigen::Vector3d y = f.cross(x).normalized();
      Eigen::Matrix3d R;
      R << x, y, f;
      const double s = b.square_size_m;
      const Eigen::Vector3d origin = c - x * (b.cols - 1) * s / 2 - y * (b.rows - 1) * s / 2;
      b.T_W_board = SE3(R, origin);
    }
    r.finish();
    return b;
  }
};

double pathLength(const Pedestrian& p) {
  double l = 0.0;
  for (size_t i = 1; i < p.path_m.size(); ++i) l += (p.path_m[i] - p.path_m[i - 1]).norm();
  if (p.loop) l += (p.path_m.front() - p.path_m.back()).norm();
  return l;
}

}  // namespace

Pedestrian parsePedestrian(ConfigReader& r) {
  Pedestrian p;
  p.name = r.string("name", "");
  p.path_m = r.points2("path_m", 2);
  p.speed_mps = r.positive("speed_mps", p.speed_mps);
  p.loop = r.boolean("loop", false);
  p.once = r.boolean("once", false);
  if (p.loop && p.once) r.fail("once", "either loop or once, not both");
  p.start_time_s = r.nonNegative("start_time_s", 0.0);
  p.height_m = r.inRange("height_m", p.height_m, 0.5, 2.5);
  p.material = r.string("material", "");
  p.seed = static_cast<std::uint32_t>(r.integer("seed", 0, 0, 1 << 30));
  r.finish();
  if (!(pathLength(p) > 1e-6)) {
    r.fail("path_m", "a path of non-zero length");
  }
  return p;
}

void pedestrianState(const Pedestrian& p, double t_s, Eigen::Vector2d* position_m,
                     double* heading_rad, double* walked_m) {
  const double length = pathLength(p);
  const double walked = std::max(0.0, (t_s - p.start_time_s) * p.speed_mps);
  // Once at the end of a one-way path the pedestrian stands still.
  if (walked_m) *walked_m = p.once ? std::min(walked, length) : walked;
  // Points along the path as a polyline (closed for loops, back and forth else).
  std::vector<Eigen::Vector2d> pts = p.path_m;
  if (p.loop) pts.push_back(p.path_m.front());
  double s = p.once ? std::min(walked, length) : std::fmod(walked, p.loop ? length : 2.0 * length);
  bool back = false;
  if (!p.loop && s > length) {
    s = 2.0 * length - s;
    back = true;
  }
  for (size_t i = 1; i < pts.size(); ++i) {
    const Eigen::Vector2d d = pts[i] - pts[i - 1];
    const double l = d.norm();
    if (s <= l || i + 1 == pts.size()) {
      const double a = l > 0 ? std::min(1.0, s / l) : 0.0;
      *position_m = pts[i - 1] + a * d;
      double h = std::atan2(d.y(), d.x());
      if (back) h += M_PI;
      *heading_rad = std::atan2(std::sin(h), std::cos(h));
      return;
    }
    s -= l;
  }
  *position_m = pts.back();
  *heading_rad = 0.0;
}

const Material& World::material(const std::string& name) const {
  const auto it = materials.find(name);
  if (it == materials.end()) throw std::out_of_range("world " + this->name + ": no material '" + name + "'");
  return it->second;
}

World parseWorld(ConfigReader& r) {
  World w;
  w.file = r.file();
  w.name = r.string("name");
  w.description = r.string("description", "");
  r.skip("frame");  // free-text documentation of the frame, not interpreted

  const std::string materials_expected = "a map of material name -> {type, color, ...}";
  ConfigReader mats = r.section("materials", materials_expected);
  if (mats.empty()) r.fail("materials", materials_expected, r.describe("materials"));
  for (const std::string& name : mats.keys()) w.materials[name] = parseMaterial(name, mats.section(name));

  WorldParser p;
  for (ConfigReader e : r.sections("rooms")) w.rooms.push_back(p.room(e, w));
  for (ConfigReader e : r.sections("walls")) w.walls.push_back(p.wall(e, w));
  for (ConfigReader e : r.sections("boxes")) w.boxes.push_back(p.box(e, w));
  for (ConfigReader e : r.sections("tables")) w.tables.push_back(p.table(e, w));
  for (ConfigReader e : r.sections("shelves")) w.shelves.push_back(p.shelf(e, w));
  for (ConfigReader e : r.sections("cylinders")) w.cylinders.push_back(p.cylinder(e, w));
  for (ConfigReader e : r.sections("posters")) w.posters.push_back(p.poster(e, w));
  for (ConfigReader e : r.sections("checkerboards")) w.checkerboards.push_back(p.checkerboard(e));
  for (ConfigReader e : r.sections("pedestrians")) {
    Pedestrian ped = parsePedestrian(e);
    if (!ped.material.empty() && !w.materials.count(ped.material)) {
      e.fail("material", "a material defined under 'materials'",
             "unknown material '" + ped.material + "'");
    }
    w.pedestrians.push_back(ped);
  }
  if (w.rooms.empty() && w.walls.empty()) r.fail("rooms", "at least one room (or wall)");

  ConfigReader l = r.section("lighting");
  w.lighting.ambient = l.inRange("ambient", w.lighting.ambient, 0.0, 2.0);
  w.lighting.sun_intensity = l.inRange("sun_intensity", w.lighting.sun_intensity, 0.0, 2.0);
  w.lighting.sun_direction = l.vec3("sun_direction", w.lighting.sun_direction);
  if (!(w.lighting.sun_direction.norm() > 1e-9)) {
    l.fail("sun_direction", "a non-zero direction vector");
  }
  w.lighting.sun_direction.normalize();
  for (ConfigReader lr : l.sections("lights")) {
    PointLight pl;
    pl.position_m = lr.vec3("position_m");
    pl.intensity = lr.inRange("intensity", pl.intensity, 0.0, 5.0);
    pl.falloff_m = lr.positive("falloff_m", pl.falloff_m);
    lr.finish();
    w.lighting.lights.push_back(pl);
  }
  l.finish();
  r.finish();
  return w;
}

World loadWorld(const std::string& path) {
  ConfigReader r = ConfigReader::fromFile(path);
  return parseWorld(r);
}

std::vector<Eigen::Vector3d> checkerboardCornersWorld(const Checkerboard& board) {
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(board.rows * board.cols);
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      corners.push_back(board.T_W_board *
                        Eigen::Vector3d(c * board.square_size_m, r * board.square_size_m, 0.0));
    }
  }
  return corners;
}

}  // namespace sim
}  // namespace groundfusion
