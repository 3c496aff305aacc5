#include "groundfusion_camera/camera_calibration.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion_camera {

namespace {

[[noreturn]] void bad(const std::string& field, const std::string& why) {
  throw std::invalid_argument(field + " is invalid: " + why);
}

size_t coefficientsFor(const std::string& model) {
  if (model == "plumb_bob") return 5;
  if (model == "rational_polynomial") return 8;
  if (model == "equidistant") return 4;
  return 0;  // another model: any count
}

std::string list(const double* v, size_t n) {
  std::ostringstream os;
  os << "[";
  for (size_t i = 0; i < n; ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.10g", v[i]);
    os << (i ? ", " : "") << buf;
  }
  os << "]";
  return os.str();
}

// A {rows, cols, data} block; cols < 0: any (the distortion coefficients).
std::vector<double> readMatrix(groundfusion::ConfigReader& r, const std::string& key, int rows, int cols) {
  if (!r.has(key)) r.fail(key, "a matrix {rows, cols, data}", "nothing");
  groundfusion::ConfigReader m = r.section(key, "a matrix {rows, cols, data}");
  if (!m.has("rows") || !m.has("cols") || !m.has("data")) {
    r.fail(key, "a matrix with rows, cols and data", m.describe(""));
  }
  const int nr = m.integer("rows", 0, 0, 1000);
  const int nc = m.integer("cols", 0, 0, 1000);
  if (nr != rows) m.fail("rows", std::to_string(rows), std::to_string(nr));
  if (cols >= 0 && nc != cols) m.fail("cols", std::to_string(cols), std::to_string(nc));
  std::vector<double> data;
  m.get("data", &data);
  if (data.size() != static_cast<size_t>(nr * nc)) {
    m.fail("data", std::to_string(nr * nc) + " numbers (rows x cols)", std::to_string(data.size()) + " numbers");
  }
  return data;
}

}  // namespace

void CameraCalibration::validate() const {
  if (width <= 0) bad("image_width", std::to_string(width) + " (must be > 0)");
  if (height <= 0) bad("image_height", std::to_string(height) + " (must be > 0)");
  for (double v : K) {
    if (!std::isfinite(v)) bad("camera_matrix", "has a non-finite entry");
  }
  for (double v : R) {
    if (!std::isfinite(v)) bad("rectification_matrix", "has a non-finite entry");
  }
  for (double v : P) {
    if (!std::isfinite(v)) bad("projection_matrix", "has a non-finite entry");
  }
  for (double v : D) {
    if (!std::isfinite(v)) bad("distortion_coefficients", "has a non-finite entry");
  }
  if (fx() <= 0.0 || fy() <= 0.0) {
    bad("camera_matrix", "fx = " + std::to_string(fx()) + ", fy = " + std::to_string(fy()) + " (both must be > 0)");
  }
  if (cx() < 0.0 || cx() > width || cy() < 0.0 || cy() > height) {
    bad("camera_matrix", "principal point (" + std::to_string(cx()) + ", " + std::to_string(cy()) +
                             ") outside the " + std::to_string(width) + "x" + std::to_string(height) + " image");
  }
  if (P[0] <= 0.0 || P[5] <= 0.0) bad("projection_matrix", "its focal lengths must be > 0");
  if (distortion_model.empty()) bad("distortion_model", "is empty");
  const size_t n = coefficientsFor(distortion_model);
  if (n != 0 && D.size() != n) {
    bad("distortion_coefficients", std::to_string(D.size()) + " coefficients for the " + distortion_model +
                                       " model, which has " + std::to_string(n));
  }
}

std::string CameraCalibration::describe() const {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%dx%d fx %.1f fy %.1f cx %.1f cy %.1f %s ", width, height, fx(), fy(), cx(),
                cy(), distortion_model.c_str());
  return buf + list(D.data(), D.size());
}

CameraCalibration readCameraCalibrationYaml(const std::string& path_or_url) {
  std::string path = path_or_url;
  if (path.rfind("file://", 0) == 0) path = path.substr(7);
  groundfusion::ConfigReader r = groundfusion::ConfigReader::fromFile(path);
  CameraCalibration c;
  for (const char* key : {"image_width", "image_height"}) {
    if (!r.has(key)) r.fail(key, "the image size in pixels", "nothing");
  }
  c.width = r.integer("image_width", 0, 1, 100000);
  c.height = r.integer("image_height", 0, 1, 100000);
  c.camera_name = r.string("camera_name", "");
  if (!r.has("distortion_model")) r.fail("distortion_model", "a model name (plumb_bob, ...)", "nothing");
  c.distortion_model = r.string("distortion_model");
  const std::vector<double> K = readMatrix(r, "camera_matrix", 3, 3);
  const std::vector<double> D = readMatrix(r, "distortion_coefficients", 1, -1);
  const std::vector<double> R = readMatrix(r, "rectification_matrix", 3, 3);
  const std::vector<double> P = readMatrix(r, "projection_matrix", 3, 4);
  std::copy(K.begin(), K.end(), c.K.begin());
  std::copy(R.begin(), R.end(), c.R.begin());
  std::copy(P.begin(), P.end(), c.P.begin());
  c.D = D;
  r.check([&] { c.validate(); });
  r.finish();
  return c;
}

void writeCameraCalibrationYaml(const CameraCalibration& c, const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  auto matrix = [&](const char* key, int rows, int cols, const double* v) {
    f << key << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: " << list(v, rows * cols) << "\n";
  };
  f << "image_width: " << c.width << "\nimage_height: " << c.height << "\ncamera_name: "
    << (c.camera_name.empty() ? "camera" : c.camera_name) << "\n";
  matrix("camera_matrix", 3, 3, c.K.data());
  f << "distortion_model: " << c.distortion_model << "\n";
  matrix("distortion_coefficients", 1, static_cast<int>(c.D.size()), c.D.data());
  matrix("rectification_matrix", 3, 3, c.R.data());
  matrix("projection_matrix", 3, 4, c.P.data());
  if (!f) throw std::runtime_error("cannot write " + path);
}

CameraCalibration calibrationFromFieldOfView(int width, int height, double hfov_rad,
                                             const std::string& camera_name) {
  CameraCalibration c;
  c.width = width;
  c.height = height;
  c.camera_name = camera_name;
  const double f = hfov_rad > 0.0 ? 0.5 * width / std::tan(0.5 * hfov_rad) : 525.0 * width / 640.0;
  const double cx = 0.5 * width - 0.5, cy = 0.5 * height - 0.5;
  c.K = {f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0};
  c.P = {f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return c;
}

}  // namespace groundfusion_camera
