// Loads the tracker, map and pipeline parameters from YAML.
//
// File layout (config/tracking.yaml is the shipped default):
//   pipeline: {min_depth_m, max_depth_m, bilateral_filter, ...}
//   tracker:  {num_levels, iterations_per_level: [finest, ..., coarsest],
//              w_rgb, robust_kernel: huber|none, ...}   (readDenseTrackerConfig)
//   map:      {max_surfels, confidence_stable, ...}     (readSurfelMapConfig)
// Every key is optional (missing keys keep the struct defaults); unknown keys,
// values of the wrong type and values rejected by validate() raise a
// ConfigError (a std::runtime_error) naming the file, the line, the key and
// what was expected. The camera is not read here: it comes from the dataset
// or camera_info.
#pragma once

#include <string>

#include "groundfusion_core/pipeline/visual_front_end.h"

namespace groundfusion {

/// Loads `path` on top of `defaults` and validates the result.
VisualFrontEndConfig loadVisualFrontEndConfig(const std::string& path,
                                    const VisualFrontEndConfig& defaults = VisualFrontEndConfig());

/// The same, from YAML text; `source_name` names it in error messages.
VisualFrontEndConfig parseVisualFrontEndConfig(const std::string& yaml_text, const std::string& source_name,
                                     const VisualFrontEndConfig& defaults = VisualFrontEndConfig());

class ConfigReader;
/// Reads the sections of tracking.yaml (pipeline, tracker, map) from the
/// file's top-level `reader` onto *config and validates it (with a
/// placeholder camera); unknown keys are reported by reader.finish().
void readVisualFrontEndConfig(ConfigReader& reader, VisualFrontEndConfig* config);

}  // namespace groundfusion
