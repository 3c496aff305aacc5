#include "groundfusion_sim/scene_mesh.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "groundfusion_sim/noise_hash.h"

namespace groundfusion {
namespace sim {
namespace {

Eigen::Matrix3d yawMatrix(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// World-anchored texture frame for a face with outward normal n.
void worldFrame(Face* f) {
  const Eigen::Vector3f n = f->normal;
  f->origin.setZero();
  if (std::abs(n.z()) > 0.7f) {
    f->u_axis = Eigen::Vector3f::UnitX();
    f->v_axis = Eigen::Vector3f::UnitY();
  } else {
    Eigen::Vector3f u = Eigen::Vector3f::UnitZ().cross(n);
    u.normalize();
    f->u_axis = u;
    f->v_axis = n.cross(u).normalized();  // ~ up
  }
}

void addQuad(SceneMesh* mesh, const Eigen::Vector3f c[4], int face_index) {
  const Face& f = mesh->faces[face_index];
  MeshTriangle t1, t2;
  t1.v[0] = c[0];
  t1.v[1] = c[1];
  t1.v[2] = c[2];
  t2.v[0] = c[0];
  t2.v[1] = c[2];
  t2.v[2] = c[3];
  t1.normal = t2.normal = f.normal;
  t1.face = t2.face = face_index;
  mesh->triangles.push_back(t1);
  mesh->triangles.push_back(t2);
}

// A palette for books and clothes (linear RGB).
const float kColors[12][3] = {
    {0.70f, 0.12f, 0.10f}, {0.90f, 0.65f, 0.12f}, {0.12f, 0.30f, 0.65f}, {0.12f, 0.45f, 0.22f},
    {0.85f, 0.82f, 0.75f}, {0.12f, 0.12f, 0.14f}, {0.50f, 0.18f, 0.45f}, {0.85f, 0.40f, 0.15f},
    {0.30f, 0.60f, 0.75f}, {0.45f, 0.32f, 0.20f}, {0.75f, 0.75f, 0.28f}, {0.35f, 0.40f, 0.45f}};
constexpr int kBookMaterials = 12;

int autoMaterial(SceneMesh* mesh, const std::string& name, MaterialType type,
                 const Eigen::Vector3f& color, const Eigen::Vector3f& color2, double scale_m,
                 double contrast, std::uint32_t seed) {
  const auto it = mesh->material_index.find(name);
  if (it != mesh->material_index.end()) return it->second;
  Material m;
  m.name = name;
  m.type = type;
  m.color = color;
  m.color2 = color2;
  m.scale_m = scale_m;
  m.contrast = contrast;
  m.seed = seed;
  return mesh->addMaterial(m);
}

void addRoom(const Room& room, SceneMesh* mesh) {
  const double x0 = room.min_m.x(), x1 = room.max_m.x(), y0 = room.min_m.y(), y1 = room.max_m.y();
  const double h = room.height_m, T = room.wall_thickness_m;
  const Eigen::Vector3d interior_lo(x0, y0, 0.0), interior_hi(x1, y1, h);
  const int first_face = static_cast<int>(mesh->faces.size());

  // side: 0 south, 1 east, 2 north, 3 west. Wall axis a in [lo, hi].
  struct Side {
    const char* name;
    bool along_x;
    double lo, hi, c0, c1;  // along-axis extent; across-axis extent
  };
  const Side sides[4] = {{"south", true, x0 - T, x1 + T, y0 - T, y0},
                         {"east", false, y0, y1, x1, x1 + T},
                         {"north", true, x0 - T, x1 + T, y1, y1 + T},
                         {"west", false, y0, y1, x0 - T, x0}};
  for (int s = 0; s < 4; ++s) {
    const Side& sd = sides[s];
    const int mat = mesh->materialId(room.wall_materials[s]);
    const int mats[6] = {mat, mat, mat, mat, mat, mat};
    std::vector<const Doorway*> doors;
    for (const auto& d : room.doorways) {
      if (d.wall == sd.name) doors.push_back(&d);
    }
    std::sort(doors.begin(), doors.end(),
              [](const Doorway* a, const Doorway* b) { return a->center_m < b->center_m; });
    auto box = [&](double a0, double a1, double z0, double z1) {
      if (a1 - a0 < 1e-6 || z1 - z0 < 1e-6) return;
      Eigen::Vector3d center, half;
      if (sd.along_x) {
        center = Eigen::Vector3d((a0 + a1) / 2, (sd.c0 + sd.c1) / 2, (z0 + z1) / 2);
        half = Eigen::Vector3d((a1 - a0) / 2, (sd.c1 - sd.c0) / 2, (z1 - z0) / 2);
      } else {
        center = Eigen::Vector3d((sd.c0 + sd.c1) / 2, (a0 + a1) / 2, (z0 + z1) / 2);
        half = Eigen::Vector3d((sd.c1 - sd.c0) / 2, (a1 - a0) / 2, (z1 - z0) / 2);
      }
      addBox(mesh, center, Eigen::Matrix3d::Identity(), half, mats, true, false,
             room.name + "_" + sd.name + "_wall");
    };
    double a = sd.lo;
    for (const Doorway* d : doors) {
      const double d0 = d->center_m - d->width_m / 2, d1 = d->center_m + d->width_m / 2;
      box(a, d0, 0.0, h);
      box(d0, d1, d->height_m, h);  // lintel
      // Floor under the doorway.
      Face f;
      f.material = mesh->materialId(room.floor_material);
      f.normal = Eigen::Vector3f::UnitZ();
      worldFrame(&f);
      mesh->faces.push_back(f);
      Eigen::Vector3f c[4];
      if (sd.along_x) {
        c[0] = Eigen::Vector3f(d0, sd.c0, 0);
        c[1] = Eigen::Vector3f(d1, sd.c0, 0);
        c[2] = Eigen::Vector3f(d1, sd.c1, 0);
        c[3] = Eigen::Vector3f(d0, sd.c1, 0);
      } else {
        c[0] = Eigen::Vector3f(sd.c0, d0, 0);
        c[1] = Eigen::Vector3f(sd.c1, d0, 0);
        c[2] = Eigen::Vector3f(sd.c1, d1, 0);
        c[3] = Eigen::Vector3f(sd.c0, d1, 0);
      }
      addQuad(mesh, c, static_cast<int>(mesh->faces.size()) - 1);
      a = d1;
    }
    box(a, sd.hi, 0.0, h);
  }
  // Faces of the walls that face away from the room are not ground truth.
  for (size_t i = first_face; i < mesh->faces.size(); ++i) {
    Face& f = mesh->faces[i];
    // Any point of the face: the first triangle's first vertex.
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (const auto& t : mesh->triangles) {
      if (t.face == static_cast<int>(i)) {
        p = t.v[0].cast<double>();
        break;
      }
    }
    // The room's interior box entirely behind the face's plane: exterior face.
    const Eigen::Vector3d n = f.normal.cast<double>();
    double best = -1e9;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d q((k & 1) ? interior_hi.x() : interior_lo.x(),
                              (k & 2) ? interior_hi.y() : interior_lo.y(),
                              (k & 4) ? interior_hi.z() : interior_lo.z());
      best = std::max(best, n.dot(q - p));
    }
    if (best <= 1e-6) f.truth_visible = false;
  }

  // Floor and ceiling of the interior.
  {
    Face f;
    f.material = mesh->materialId(room.floor_material);
    f.normal = Eigen::Vector3f::UnitZ();
    worldFrame(&f);
    mesh->faces.push_back(f);
    const Eigen::Vector3f c[4] = {Eigen::Vector3f(x0, y0, 0), Eigen::Vector3f(x1, y0, 0),
                                  Eigen::Vector3f(x1, y1, 0), Eigen::Vector3f(x0, y1, 0)};
    addQuad(mesh, c, static_cast<int>(mesh->faces.size()) - 1);
    Solid slab;
    slab.center = Eigen::Vector3d((x0 + x1) / 2, (y0 + y1) / 2, -0.1);
    slab.half = Eigen::Vector3d((x1 - x0) / 2 + T, (y1 - y0) / 2 + T, 0.1);
    slab.obstacle = false;
    slab.name = room.name + "_floor";
    mesh->solids.push_back(slab);
  }
  if (room.has_ceiling) {
    Face f;
    f.material = mesh->materialId(room.ceiling_material);
    f.normal = -Eigen::Vector3f::UnitZ();
    worldFrame(&f);
    mesh->faces.push_back(f);
    const Eigen::Vector3f c[4] = {Eigen::Vector3f(x0, y0, h), Eigen::Vector3f(x0, y1, h),
                                  Eigen::Vector3f(x1, y1, h), Eigen::Vector3f(x1, y0, h)};
    addQuad(mesh, c, static_cast<int>(mesh->faces.size()) - 1);
    Solid slab;
    slab.center = Eigen::Vector3d((x0 + x1) / 2, (y0 + y1) / 2, h + 0.1);
    slab.half = Eigen::Vector3d((x1 - x0) / 2 + T, (y1 - y0) / 2 + T, 0.1);
    slab.obstacle = false;
    slab.name = room.name + "_ceiling";
    mesh->solids.push_back(slab);
  }
}

void addWall(const Wall& w, SceneMesh* mesh) {
  const Eigen::Vector2d d = w.to_m - w.from_m;
  const double length = d.norm();
  const Eigen::Vector2d dir = d / length;
  const Eigen::Matrix3d R = yawMatrix(std::atan2(dir.y(), dir.x()));
  const int mat = mesh->materialId(w.material);
  const int mats[6] = {mat, mat, mat, mat, mat, mat};
  auto box = [&](double a0, double a1, double z0, double z1) {
    if (a1 - a0 < 1e-6 || z1 - z0 < 1e-6) return;
    const Eigen::Vector2d c = w.from_m + dir * (a0 + a1) / 2;
    addBox(mesh, Eigen::Vector3d(c.x(), c.y(), w.base_z_m + (z0 + z1) / 2), R,
           Eigen::Vector3d((a1 - a0) / 2, w.thickness_m / 2, (z1 - z0) / 2), mats, true, false,
           w.name);
  };
  std::vector<WallOpening> ops = w.openings;
  std::sort(ops.begin(), ops.end(),
            [](const WallOpening& a, const WallOpening& b) { return a.center_m < b.center_m; });
  double a = 0.0;
  for (const auto& o : ops) {
    const double o0 = o.center_m - o.width_m / 2, o1 = o.center_m + o.width_m / 2;
    box(a, o0, 0.0, w.height_m);
    box(o0, o1, 0.0, o.sill_m);
    box(o0, o1, o.height_m, w.height_m);
    a = o1;
  }
  box(a, length, 0.0, w.height_m);
}

void addShelf(const Shelf& s, SceneMesh* mesh) {
  const Eigen::Matrix3d R = yawMatrix(s.yaw_rad);
  const Eigen::Vector3d o(s.position_m.x(), s.position_m.y(), 0.0);
  const int mat = mesh->materialId(s.material);
  const int mats[6] = {mat, mat, mat, mat, mat, mat};
  const double W = s.size_m.x(), D = s.size_m.y(), H = s.size_m.z(), b = s.board_thickness_m;
  // Each part is a solid for the ground truth's hidden-face test (a book's
  // bottom on its board is hidden, its spine is not), not an obstacle.
  auto local = [&](const Eigen::Vector3d& c, const Eigen::Vector3d& half, const int* m,
                   bool solid) {
    addBox(mesh, o + R * c, R, half, m, solid, false, s.name);
    if (solid) mesh->solids.back().obstacle = false;
  };
  // The whole shelf is one obstacle for the robot; it hides nothing (open front).
  Solid whole;
  whole.hides_surfaces = false;
  whole.center = o + R * Eigen::Vector3d(0, 0, H / 2);
  whole.R = R;
  whole.half = Eigen::Vector3d(W / 2, D / 2, H / 2);
  whole.name = s.name;
  // Sides, back, boards.
  local(Eigen::Vector3d(-W / 2 + b / 2, 0, H / 2), Eigen::Vector3d(b / 2, D / 2, H / 2), mats, true);
  local(Eigen::Vector3d(W / 2 - b / 2, 0, H / 2), Eigen::Vector3d(b / 2, D / 2, H / 2), mats, true);
  local(Eigen::Vector3d(0, D / 2 - 0.005, H / 2), Eigen::Vector3d(W / 2 - b, 0.005, H / 2), mats, true);
  const double pitch = (H - b) / s.levels;
  for (int i = 0; i <= s.levels; ++i) {
    local(Eigen::Vector3d(0, -0.005, i * pitch + b / 2), Eigen::Vector3d(W / 2 - b, D / 2 - 0.005, b / 2),
          mats, true);
  }
  if (s.books) {
    std::uint64_t h = hashKey(s.seed, 0xb00c5, static_cast<std::uint64_t>(W * 1000));
    auto next = [&h]() {
      h = mix64(h);
      return uniform01(h);
    };
    for (int i = 0; i < s.levels; ++i) {
      const double z0 = i * pitch + b, clear = pitch - b;
      double x = -W / 2 + b + 0.01;
      while (true) {
        const double bw = 0.018 + 0.035 * next();
        if (x + bw > W / 2 - b - 0.005) break;
        const double r = next();
        if (r < 0.08) {  // a gap
          x += 0.03 + 0.08 * next();
          continue;
        }
        const double bh = std::min(clear - 0.01, 0.17 + 0.15 * next());
        const double bd = std::min(D - 0.03, 0.15 + 0.1 * next());
        const int bm = mesh->materialId("_book_" + std::to_string(static_cast<int>(next() * kBookMaterials) % kBookMaterials));
        const int bmats[6] = {bm, bm, bm, bm, bm, bm};
        // Book spine at the shelf's front (-y).
        local(Eigen::Vector3d(x + bw / 2, -D / 2 + 0.015 + bd / 2, z0 + bh / 2),
              Eigen::Vector3d(bw / 2, bd / 2, bh / 2), bmats, true);
        x += bw + 0.002;
      }
    }
  }
  mesh->solids.push_back(whole);
}

void addCylinder(const Cylinder& c, SceneMesh* mesh) {
  const int mat = mesh->materialId(c.material);
  const float r = c.radius_m, z0 = c.base_z_m, z1 = c.base_z_m + c.height_m;
  const Eigen::Vector2f ctr = c.position_m.cast<float>();
  Face side;
  side.material = mat;
  side.cylinder = true;
  side.axis_xy = ctr;
  side.radius = r;
  side.normal = Eigen::Vector3f::UnitX();
  mesh->faces.push_back(side);
  const int side_id = static_cast<int>(mesh->faces.size()) - 1;
  Face top;
  top.material = mat;
  top.normal = Eigen::Vector3f::UnitZ();
  worldFrame(&top);
  mesh->faces.push_back(top);
  const int top_id = side_id + 1;
  Face bottom = top;
  bottom.normal = -Eigen::Vector3f::UnitZ();
  mesh->faces.push_back(bottom);
  const int bottom_id = side_id + 2;
  const int n = c.segments;
  for (int i = 0; i < n; ++i) {
    const float a0 = 2.f * M_PI * i / n, a1 = 2.f * M_PI * (i + 1) / n;
    const Eigen::Vector3f p0(ctr.x() + r * std::cos(a0), ctr.y() + r * std::sin(a0), 0);
    const Eigen::Vector3f p1(ctr.x() + r * std::cos(a1), ctr.y() + r * std::sin(a1), 0);
    const Eigen::Vector3f q[4] = {Eigen::Vector3f(p0.x(), p0.y(), z0), Eigen::Vector3f(p1.x(), p1.y(), z0),
                                  Eigen::Vector3f(p1.x(), p1.y(), z1), Eigen::Vector3f(p0.x(), p0.y(), z1)};
    const float am = 0.5f * (a0 + a1);
    MeshTriangle t1, t2;
    t1.v[0] = q[0];
    t1.v[1] = q[1];
    t1.v[2] = q[2];
    t2.v[0] = q[0];
    t2.v[1] = q[2];
    t2.v[2] = q[3];
    t1.normal = t2.normal = Eigen::Vector3f(std::cos(am), std::sin(am), 0.f);
    t1.face = t2.face = side_id;
    mesh->triangles.push_back(t1);
    mesh->triangles.push_back(t2);
    MeshTriangle tt, tb;
    tt.v[0] = Eigen::Vector3f(ctr.x(), ctr.y(), z1);
    tt.v[1] = q[3];
    tt.v[2] = q[2];
    tt.normal = Eigen::Vector3f::UnitZ();
    tt.face = top_id;
    tb.v[0] = Eigen::Vector3f(ctr.x(), ctr.y(), z0);
    tb.v[1] = q[0];
    tb.v[2] = q[1];
    tb.normal = -Eigen::Vector3f::UnitZ();
    tb.face = bottom_id;
    mesh->triangles.push_back(tt);
    mesh->triangles.push_back(tb);
  }
  Solid s;
  s.cylinder = true;
  s.center = Eigen::Vector3d(ctr.x(), ctr.y(), (z0 + z1) / 2.0);
  s.radius = r;
  s.half = Eigen::Vector3d(r, r, (z1 - z0) / 2.0);
  s.name = c.name;
  mesh->solids.push_back(s);
}

void addPoster(const Poster& p, SceneMesh* mesh) {
  Material m;
  if (p.material.empty()) {
    m.name = "_poster_" + std::to_string(mesh->faces.size());
    m.type = MaterialType::kPoster;
    m.scale_m = 0.015;
    m.contrast = 1.0;
    m.seed = p.seed;
  } else {
    m = mesh->materials[mesh->materialId(p.material)];
    m.name = "_poster_" + std::to_string(mesh->faces.size()) + "_" + p.material;
    if (p.seed) m.seed = p.seed;
  }
  m.element_size_m = p.size_m;
  const int front = mesh->addMaterial(m);
  const int edge = autoMaterial(mesh, "_poster_edge", MaterialType::kPaint, {0.9f, 0.9f, 0.9f},
                                {0.9f, 0.9f, 0.9f}, 0.5, 0.0, 0);
  const double thick = 0.003;
  const Eigen::Matrix3d R = yawMatrix(p.yaw_rad);  // box x = front normal
  const int mats[6] = {front, edge, edge, edge, edge, edge};
  const int f0 = addBox(mesh, p.center_m + R.col(0) * thick / 2, R,
                        Eigen::Vector3d(thick / 2, p.size_m.x() / 2, p.size_m.y() / 2), mats,
                        false, false, p.name);
  // Front face (+x): origin at its bottom-left as seen from the front.
  Face& f = mesh->faces[f0];
  const Eigen::Vector3d right = -R.col(1);  // up x n
  const Eigen::Vector3d bl = p.center_m + R.col(0) * thick - right * p.size_m.x() / 2 -
                             Eigen::Vector3d::UnitZ() * p.size_m.y() / 2;
  f.origin = bl.cast<float>();
  f.u_axis = right.cast<float>();
  f.v_axis = Eigen::Vector3f::UnitZ();
}

void addCheckerboard(const Checkerboard& b, SceneMesh* mesh) {
  const double s = b.square_size_m;
  Material m;
  m.name = "_checker_" + std::to_string(mesh->faces.size());
  m.type = MaterialType::kChecker;
  m.color = {0.92f, 0.92f, 0.92f};
  m.color2 = {0.04f, 0.04f, 0.04f};
  m.scale_m = s;
  m.element_size_m = Eigen::Vector2d((b.cols + 1) * s, (b.rows + 1) * s);
  const int front = mesh->addMaterial(m);
  const int white = autoMaterial(mesh, "_board_white", MaterialType::kPaint, {0.92f, 0.92f, 0.92f},
                                 {0.92f, 0.92f, 0.92f}, 0.5, 0.0, 0);
  const Eigen::Matrix3d R = b.T_W_board.rotation();
  const double x0 = -s - b.margin_m, x1 = b.cols * s + b.margin_m;
  const double y0 = -s - b.margin_m, y1 = b.rows * s + b.margin_m;
  const Eigen::Vector3d c_board((x0 + x1) / 2, (y0 + y1) / 2, b.thickness_m / 2);
  // Face order +x, -x, +y, -y, +z, -z; the front is -z (faces out of the board).
  const int mats[6] = {white, white, white, white, white, front};
  const int f0 = addBox(mesh, b.T_W_board * c_board, R,
                        Eigen::Vector3d((x1 - x0) / 2, (y1 - y0) / 2, b.thickness_m / 2), mats,
                        true, false, b.name);
  Face& f = mesh->faces[f0 + 5];
  f.origin = (b.T_W_board * Eigen::Vector3d(-s, -s, 0.0)).cast<float>();
  f.u_axis = R.col(0).cast<float>();
  f.v_axis = R.col(1).cast<float>();
}

}  // namespace

bool Solid::contains(const Eigen::Vector3d& p, double margin) const {
  if (cylinder) {
    const Eigen::Vector2d d = p.head<2>() - center.head<2>();
    return d.norm() < radius - margin && std::abs(p.z() - center.z()) < half.z() - margin;
  }
  const Eigen::Vector3d q = R.transpose() * (p - center);
  return std::abs(q.x()) < half.x() - margin && std::abs(q.y()) < half.y() - margin &&
         std::abs(q.z()) < half.z() - margin;
}

double Solid::zMin() const {
  if (cylinder) return center.z() - half.z();
  return center.z() - R.row(2).cwiseAbs().dot(half);
}
double Solid::zMax() const {
  if (cylinder) return center.z() + half.z();
  return center.z() + R.row(2).cwiseAbs().dot(half);
}

std::vector<Eigen::Vector2d> Solid::footprint() const {
  std::vector<Eigen::Vector2d> pts;
  if (cylinder) return pts;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d c((k & 1) ? half.x() : -half.x(), (k & 2) ? half.y() : -half.y(),
                            (k & 4) ? half.z() : -half.z());
    pts.push_back((center + R * c).head<2>());
  }
  // Convex hull (monotone chain), CCW.
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 1e-12) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 1e-12) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k > 1 ? k - 1 : k);
  return hull;
}

int SceneMesh::addMaterial(const Material& m) {
  const auto it = material_index.find(m.name);
  if (it != material_index.end()) {
    materials[it->second] = m;
    return it->second;
  }
  materials.push_back(m);
  const int id = static_cast<int>(materials.size()) - 1;
  material_index[m.name] = id;
  return id;
}

int SceneMesh::materialId(const std::string& name) const {
  const auto it = material_index.find(name);
  if (it == material_index.end()) throw std::out_of_range("scene: no material '" + name + "'");
  return it->second;
}

int addBox(SceneMesh* mesh, const Eigen::Vector3d& center, const Eigen::Matrix3d& R,
           const Eigen::Vector3d& half, const int materials[6], bool solid, bool dynamic,
           const std::string& name) {
  const int first = static_cast<int>(mesh->faces.size());
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2;
    const double sign = (f % 2 == 0) ? 1.0 : -1.0;
    const Eigen::Vector3d n = sign * R.col(axis);
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const Eigen::Vector3d e1 = R.col(a1) * half[a1], e2 = R.col(a2) * half[a2];
    const Eigen::Vector3d c = center + n * half[axis];
    Face face;
    face.material = materials[f];
    face.normal = n.cast<float>();
    face.dynamic = dynamic;
    face.truth_visible = !dynamic;
    worldFrame(&face);
    mesh->faces.push_back(face);
    const Eigen::Vector3f q[4] = {(c - e1 - e2).cast<float>(), (c + e1 - e2).cast<float>(),
                                  (c + e1 + e2).cast<float>(), (c - e1 + e2).cast<float>()};
    addQuad(mesh, q, first + f);
  }
  if (solid) {
    Solid s;
    s.center = center;
    s.R = R;
    s.half = half;
    s.name = name;
    mesh->solids.push_back(s);
  }
  return first;
}

SceneMesh buildStaticScene(const World& world) {
  SceneMesh mesh;
  for (const auto& kv : world.materials) mesh.addMaterial(kv.second);
  for (int i = 0; i < kBookMaterials; ++i) {
    const Eigen::Vector3f c(kColors[i][0], kColors[i][1], kColors[i][2]);
    autoMaterial(&mesh, "_book_" + std::to_string(i), MaterialType::kNoise, c, c * 0.6f, 0.006,
                 0.45, 500 + i);
  }
  autoMaterial(&mesh, "_skin", MaterialType::kNoise, {0.80f, 0.60f, 0.48f}, {0.65f, 0.45f, 0.35f},
               0.02, 0.3, 77);
  autoMaterial(&mesh, "_hair", MaterialType::kNoise, {0.20f, 0.14f, 0.10f}, {0.08f, 0.06f, 0.05f},
               0.005, 0.6, 78);
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector3f c(kColors[i][0], kColors[i][1], kColors[i][2]);
    autoMaterial(&mesh, "_clothes_" + std::to_string(i), MaterialType::kNoise, c, c * 0.45f, 0.01,
                 0.7, 600 + i);
  }
  for (const auto& r : world.rooms) addRoom(r, &mesh);
  for (const auto& w : world.walls) addWall(w, &mesh);
  for (const auto& b : world.boxes) {
    const int m = mesh.materialId(b.material), t = mesh.materialId(b.top_material);
    const int mats[6] = {m, m, m, m, t, m};
    addBox(&mesh, Eigen::Vector3d(b.position_m.x(), b.position_m.y(), b.base_z_m + b.size_m.z() / 2),
           yawMatrix(b.yaw_rad), b.size_m / 2, mats, true, false, b.name);
  }
  for (const auto& t : world.tables) {
    const Eigen::Matrix3d R = yawMatrix(t.yaw_rad);
    const Eigen::Vector3d o(t.position_m.x(), t.position_m.y(), 0.0);
    const int m = mesh.materialId(t.material), lm = mesh.materialId(t.leg_material);
    const int mats[6] = {m, m, m, m, m, m};
    const int lmats[6] = {lm, lm, lm, lm, lm, lm};
    addBox(&mesh, o + Eigen::Vector3d(0, 0, t.height_m - t.top_thickness_m / 2), R,
           Eigen::Vector3d(t.size_m.x() / 2, t.size_m.y() / 2, t.top_thickness_m / 2), mats, true,
           false, t.name + "_top");
    const double leg_h = t.height_m - t.top_thickness_m;
    const double lx = t.size_m.x() / 2 - t.leg_inset_m - t.leg_width_m / 2;
    const double ly = t.size_m.y() / 2 - t.leg_inset_m - t.leg_width_m / 2;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d c((k & 1) ? lx : -lx, (k & 2) ? ly : -ly, leg_h / 2);
      addBox(&mesh, o + R * c, R, Eigen::Vector3d(t.leg_width_m / 2, t.leg_width_m / 2, leg_h / 2),
             lmats, true, false, t.name + "_leg");
    }
  }
  for (const auto& s : world.shelves) addShelf(s, &mesh);
  for (const auto& c : world.cylinders) addCylinder(c, &mesh);
  for (const auto& p : world.posters) addPoster(p, &mesh);
  for (const auto& b : world.checkerboards) addCheckerboard(b, &mesh);
  mesh.static_triangles = static_cast<int>(mesh.triangles.size());
  return mesh;
}

void addPedestrians(const World& world, double t_s, SceneMesh* mesh) {
  for (size_t i = 0; i < world.pedestrians.size(); ++i) {
    const Pedestrian& p = world.pedestrians[i];
    Eigen::Vector2d pos;
    double heading, walked;
    pedestrianState(p, t_s, &pos, &heading, &walked);
    const Eigen::Matrix3d R = yawMatrix(heading);
    const Eigen::Vector3d o(pos.x(), pos.y(), 0.0);
    const double H = p.height_m, k = H / 1.75;
    const std::uint32_t look = p.seed + static_cast<std::uint32_t>(i) * 7u;
    const int shirt = p.material.empty() ? mesh->materialId("_clothes_" + std::to_string(look % 12))
                                         : mesh->materialId(p.material);
    const int trousers = mesh->materialId("_clothes_" + std::to_string((look / 12 + 5) % 12));
    const int skin = mesh->materialId("_skin"), hair = mesh->materialId("_hair");
    const double phase = walked > 0.0 ? walked / (1.3 * k) * 2.0 * M_PI : 0.0;
    const double swing = walked > 0.0 ? 0.16 * k * std::sin(phase) : 0.0;
    const double leg_h = 0.82 * k, torso_h = 0.58 * k;
    const int tm[6] = {trousers, trousers, trousers, trousers, trousers, trousers};
    const int sm[6] = {shirt, shirt, shirt, shirt, shirt, shirt};
    const int hm[6] = {skin, skin, skin, skin, hair, skin};
    const int am[6] = {shirt, shirt, shirt, shirt, shirt, skin};
    const std::string name = p.name;
    for (int side = -1; side <= 1; side += 2) {
      addBox(mesh, o + R * Eigen::Vector3d(side * swing, side * 0.1 * k, leg_h / 2), R,
             Eigen::Vector3d(0.07 * k, 0.07 * k, leg_h / 2), tm, false, true, name);
      addBox(mesh, o + R * Eigen::Vector3d(-side * swing * 0.8, side * 0.27 * k, leg_h + torso_h - 0.3 * k),
             R, Eigen::Vector3d(0.05 * k, 0.05 * k, 0.3 * k), am, false, true, name);
    }
    addBox(mesh, o + R * Eigen::Vector3d(0, 0, leg_h + torso_h / 2), R,
           Eigen::Vector3d(0.12 * k, 0.21 * k, torso_h / 2), sm, false, true, name);
    const double head_h = H - leg_h - torso_h - 0.05 * k;
    addBox(mesh, o + R * Eigen::Vector3d(0, 0, H - head_h / 2), R,
           Eigen::Vector3d(0.1 * k, 0.085 * k, head_h / 2), hm, false, true, name);
  }
}

}  // namespace sim
}  // namespace groundfusion
