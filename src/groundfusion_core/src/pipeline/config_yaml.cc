#include "groundfusion_core/pipeline/config_yaml.h"

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion {
namespace {

// The pipeline's own keys (the `pipeline:` block).
void readPipelineKeys(ConfigReader& r, VisualFrontEndConfig* c) {
  r.get("min_depth_m", &c->min_depth_m);
  r.get("max_depth_m", &c->max_depth_m);
  r.get("bilateral_filter", &c->bilateral_filter);
  r.get("bilateral_diameter_px", &c->bilateral_diameter_px);
  r.get("bilateral_sigma_depth_m", &c->bilateral_sigma_depth_m);
  r.get("bilateral_sigma_space_px", &c->bilateral_sigma_space_px);
  r.get("min_valid_pixels", &c->min_valid_pixels);
  r.get("normal_level", &c->normal_level);
  r.get("fusion_level", &c->fusion_level);
  r.get("prediction_level", &c->prediction_level);
}

VisualFrontEndConfig readAll(ConfigReader r, const VisualFrontEndConfig& defaults) {
  VisualFrontEndConfig c = defaults;
  readVisualFrontEndConfig(r, &c);
  r.finish();
  return c;
}

}  // namespace

void readVisualFrontEndConfig(ConfigReader& r, VisualFrontEndConfig* c) {
  ConfigReader pipeline = r.section("pipeline");
  readPipelineKeys(pipeline, c);
  ConfigReader tracker = r.section("tracker");
  readDenseTrackerConfig(tracker, &c->tracker);
  ConfigReader map = r.section("map");
  readSurfelMapConfig(map, &c->map);
  // The camera is validated when the pipeline is built with the real one.
  VisualFrontEndConfig check = *c;
  check.camera = PinholeCamera();
  pipeline.check([&] { check.validate(); });
}

VisualFrontEndConfig parseVisualFrontEndConfig(const std::string& yaml_text, const std::string& source_name,
                                     const VisualFrontEndConfig& defaults) {
  return readAll(ConfigReader::fromText(yaml_text, source_name), defaults);
}

VisualFrontEndConfig loadVisualFrontEndConfig(const std::string& path, const VisualFrontEndConfig& defaults) {
  return readAll(ConfigReader::fromFile(path), defaults);
}

}  // namespace groundfusion
