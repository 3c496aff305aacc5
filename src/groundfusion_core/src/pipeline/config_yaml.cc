#include "groundfusion_core/pipeline/config_yaml.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

namespace groundfusion {
namespace {

// Reads the keys of one YAML mapping into struct fields, rejecting unknown
// keys and values of the wrong type with the file, line and key in the error.
class Section {
 public:
  Section(const YAML::Node& node, const std::string& name, const std::string& source)
      : node_(node), name_(name), source_(source) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) {
      fail(node_, "section '" + name_ + "' must be a mapping of key: value");
    }
  }

  template <typename T>
  void read(const std::string& key, T* out, const char* expected) {
    known_[key] = true;
    if (!node_ || node_.IsNull()) return;
    const YAML::Node v = node_[key];
    if (!v) return;
    if (!v.IsScalar()) fail(v, "key '" + qualified(key) + "' expects " + expected);
    try {
      *out = v.as<T>();
    } catch (const YAML::Exception&) {
      fail(v, "key '" + qualified(key) + "' expects " + expected + ", got '" + v.Scalar() + "'");
    }
  }
  void readFloat(const std::string& key, float* out) { read(key, out, "a number"); }
  void readDouble(const std::string& key, double* out) { read(key, out, "a number"); }
  void readInt(const std::string& key, int* out) { read(key, out, "an integer"); }
  void readBool(const std::string& key, bool* out) { read(key, out, "true or false"); }
  void readIntList(const std::string& key, std::vector<int>* out) {
    known_[key] = true;
    if (!node_ || node_.IsNull()) return;
    const YAML::Node v = node_[key];
    if (!v) return;
    if (!v.IsSequence()) fail(v, "key '" + qualified(key) + "' expects a list of integers");
    std::vector<int> vals;
    for (const auto& e : v) {
      try {
        vals.push_back(e.as<int>());
      } catch (const YAML::Exception&) {
        fail(e, "key '" + qualified(key) + "' expects a list of integers, got '" +
                    (e.IsScalar() ? e.Scalar() : std::string("a non-scalar")) + "'");
      }
    }
    *out = vals;
  }
  void readKernel(const std::string& key, RobustKernel* out) {
    std::string s;
    bool had = node_ && !node_.IsNull() && node_[key];
    read(key, &s, "'huber' or 'none'");
    if (!had) return;
    if (s == "huber") {
      *out = RobustKernel::kHuber;
    } else if (s == "none") {
      *out = RobustKernel::kNone;
    } else {
      fail(node_[key], "key '" + qualified(key) + "' expects 'huber' or 'none', got '" + s + "'");
    }
  }
  // Call after all reads: any key not read is unknown.
  void checkUnknown() const {
    if (!node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!known_.count(k)) fail(kv.first, "unknown key '" + qualified(k) + "'");
    }
  }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& what) const {
    std::ostringstream os;
    os << source_;
    if (n.Mark().line >= 0) os << ":" << n.Mark().line + 1;
    os << ": " << what;
    throw std::runtime_error(os.str());
  }

 private:
  std::string qualified(const std::string& key) const { return name_ + "." + key; }
  YAML::Node node_;
  std::string name_, source_;
  std::map<std::string, bool> known_;
};

DenseSlamConfig parseNode(const YAML::Node& root, const std::string& source,
                          const DenseSlamConfig& defaults) {
  DenseSlamConfig c = defaults;
  if (root && !root.IsNull() && !root.IsMap()) {
    throw std::runtime_error(source + ": the top level must be a mapping with the sections "
                                      "pipeline, tracker and map");
  }
  if (root && root.IsMap()) {
    for (const auto& kv : root) {
      const std::string k = kv.first.as<std::string>();
      if (k != "pipeline" && k != "tracker" && k != "map") {
        Section(YAML::Node(), "", source)
            .fail(kv.first, "unknown section '" + k + "' (expected pipeline, tracker or map)");
      }
    }
  }
  {
    Section s(root ? root["pipeline"] : YAML::Node(), "pipeline", source);
    s.readFloat("min_depth_m", &c.min_depth_m);
    s.readFloat("max_depth_m", &c.max_depth_m);
    s.readBool("bilateral_filter", &c.bilateral_filter);
    s.readInt("bilateral_diameter_px", &c.bilateral_diameter_px);
    s.readFloat("bilateral_sigma_depth_m", &c.bilateral_sigma_depth_m);
    s.readFloat("bilateral_sigma_space_px", &c.bilateral_sigma_space_px);
    s.readInt("min_valid_pixels", &c.min_valid_pixels);
    s.readInt("normal_level", &c.normal_level);
    s.readInt("fusion_level", &c.fusion_level);
    s.checkUnknown();
  }
  {
    DenseTrackerConfig& t = c.tracker;
    Section s(root ? root["tracker"] : YAML::Node(), "tracker", source);
    s.readInt("num_levels", &t.num_levels);
    s.readIntList("iterations_per_level", &t.iterations_per_level);
    s.readInt("level0_stride", &t.level0_stride);
    s.readBool("level0_final_full", &t.level0_final_full);
    s.readInt("level1_stride", &t.level1_stride);
    s.readDouble("w_rgb", &t.w_rgb);
    s.readKernel("robust_kernel", &t.robust_kernel);
    s.readDouble("huber_icp_m", &t.huber_icp_m);
    s.readDouble("huber_rgb", &t.huber_rgb);
    s.readDouble("max_icp_distance_m", &t.max_icp_distance_m);
    s.readDouble("max_normal_angle_deg", &t.max_normal_angle_deg);
    s.readDouble("max_rgb_residual", &t.max_rgb_residual);
    s.readDouble("min_rgb_gradient", &t.min_rgb_gradient);
    s.readDouble("rgb_max_depth_diff_m", &t.rgb_max_depth_diff_m);
    s.readBool("icp_noise_weighting", &t.icp_noise_weighting);
    s.readDouble("depth_noise_a_m", &t.depth_noise_a_m);
    s.readDouble("depth_noise_b_per_m", &t.depth_noise_b_per_m);
    s.readDouble("convergence_translation_m", &t.convergence_translation_m);
    s.readDouble("convergence_rotation_rad", &t.convergence_rotation_rad);
    s.readDouble("weak_eigenvalue_ratio", &t.weak_eigenvalue_ratio);
    s.readInt("min_inliers", &t.min_inliers);
    s.readDouble("min_inlier_ratio", &t.min_inlier_ratio);
    s.readDouble("max_motion_translation_m", &t.max_motion_translation_m);
    s.readDouble("max_motion_rotation_rad", &t.max_motion_rotation_rad);
    s.checkUnknown();
  }
  {
    SurfelMapConfig& m = c.map;
    Section s(root ? root["map"] : YAML::Node(), "map", source);
    s.readInt("max_surfels", &m.max_surfels);
    s.readFloat("confidence_stable", &m.confidence_stable);
    s.readInt("unstable_timeout_frames", &m.unstable_timeout_frames);
    s.readInt("active_window_frames", &m.active_window_frames);
    s.readFloat("min_depth_m", &m.min_depth_m);
    s.readFloat("max_depth_m", &m.max_depth_m);
    s.readFloat("weight_sigma", &m.weight_sigma);
    s.readFloat("radius_scale", &m.radius_scale);
    s.readFloat("max_radius_m", &m.max_radius_m);
    s.readFloat("min_view_cosine", &m.min_view_cosine);
    s.readFloat("depth_noise_a_m", &m.depth_noise_a_m);
    s.readFloat("depth_noise_b_per_m", &m.depth_noise_b_per_m);
    s.readFloat("association_sigmas", &m.association_sigmas);
    s.readFloat("association_min_distance_m", &m.association_min_distance_m);
    s.readFloat("association_max_angle_deg", &m.association_max_angle_deg);
    s.readFloat("max_fuse_radius_ratio", &m.max_fuse_radius_ratio);
    s.readBool("association_second_round", &m.association_second_round);
    s.readFloat("association_centre_accept_score", &m.association_centre_accept_score);
    s.readFloat("noise_tail_sigmas", &m.noise_tail_sigmas);
    s.readFloat("free_space_sigmas", &m.free_space_sigmas);
    s.readFloat("free_space_min_margin_m", &m.free_space_min_margin_m);
    s.readFloat("free_space_penalty", &m.free_space_penalty);
    s.readInt("max_splat_half_px", &m.max_splat_half_px);
    s.readInt("hole_fill_half_px", &m.hole_fill_half_px);
    s.readBool("render_unstable", &m.render_unstable);
    s.readFloat("render_surface_sigmas", &m.render_surface_sigmas);
    s.readBool("blend_colour", &m.blend_colour);
    s.readFloat("min_splat_radius_px", &m.min_splat_radius_px);
    s.checkUnknown();
  }
  try {
    c.tracker.validate();
    c.map.validate();
    // The camera is validated when the pipeline is built with the real one.
    DenseSlamConfig check = c;
    check.camera = PinholeCamera();
    check.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  return c;
}

}  // namespace

DenseSlamConfig parseDenseSlamConfig(const std::string& yaml_text, const std::string& source_name,
                                     const DenseSlamConfig& defaults) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(source_name + ":" + std::to_string(e.mark.line + 1) +
                             ": YAML syntax error: " + e.msg);
  }
  return parseNode(root, source_name, defaults);
}

DenseSlamConfig loadDenseSlamConfig(const std::string& path, const DenseSlamConfig& defaults) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open the configuration file");
  std::stringstream ss;
  ss << f.rdbuf();
  return parseDenseSlamConfig(ss.str(), path, defaults);
}

}  // namespace groundfusion
