#include "groundfusion_core/mapper/map_snapshot.h"

#include <algorithm>
#include <cmath>

namespace groundfusion {

void SurfelCloud::reserve(size_t n) {
  positions_W.reserve(n);
  normals_W.reserve(n);
  colours.reserve(n);
  radii_m.reserve(n);
  confidences.reserve(n);
  first_seen_s.reserve(n);
}

SurfelCloud copySurfels(const SurfelMap& map, bool stable_only) {
  SurfelCloud out;
  const float stable = map.config().confidence_stable;
  out.reserve(map.active().size() + map.inactive().size());
  auto channel = [](float c) { return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0f, 255.0f))); };
  for (const SurfelArray* a : {&map.active(), &map.inactive()}) {
    const bool inactive = a == &map.inactive();
    for (size_t i = 0; i < a->size(); ++i) {
      if (stable_only && a->confidence[i] < stable) continue;
      if (inactive) {  // as corrected, a deferred correction included
        Eigen::Vector3f p, n;
        map.inactiveSurfel(i, &p, &n);
        out.positions_W.push_back(p);
        out.normals_W.push_back(n);
      } else {
        out.positions_W.emplace_back(a->px[i], a->py[i], a->pz[i]);
        out.normals_W.emplace_back(a->nx[i], a->ny[i], a->nz[i]);
      }
      out.colours.push_back({channel(a->red[i]), channel(a->green[i]), channel(a->blue[i])});
      out.radii_m.push_back(a->radius_m[i]);
      out.confidences.push_back(a->confidence[i]);
      out.first_seen_s.push_back(a->first_seen_s[i]);
    }
  }
  return out;
}

}  // namespace groundfusion
