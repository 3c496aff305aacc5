// Procedural textures: the albedo of a material at surface coordinates
// (s, t) in metres. Each face of the scene carries a texture frame, so detail
// has a fixed physical size on the surface (wood grain a few mm, bricks 21.5 x
// 6.5 cm, poster text lines ~2 cm).
//
// Anti-aliasing: `footprint_m` is the size of one pixel on the surface. Detail
// finer than the footprint is faded to its mean (noise octaves) or box-filtered
// analytically (mortar, grout, plank gaps, checker squares), so far surfaces do
// not sparkle and brightness stays consistent as the camera moves (the
// photometric tracker's assumption).
//
// Pure functions, thread-safe.
#pragma once

#include <cstdint>

#include "groundfusion_sim/world.h"

namespace groundfusion {
namespace sim {

/// Linear RGB albedo in [0, 1] of `m` at (s, t), written to rgb[0..2].
void materialAlbedo(const Material& m, float s, float t, float footprint_m, float* rgb);

/// Value noise in [-0.5, 0.5] on a unit lattice (smooth, C1), seeded.
float valueNoise(float x, float y, std::uint32_t seed);

/// Sum of `octaves` value-noise octaves starting at cell size `cell_m`
/// (each octave halves the cell and the amplitude), faded below the footprint.
/// Range about [-0.5, 0.5].
float fbm(float s, float t, float cell_m, int octaves, float footprint_m, std::uint32_t seed);

/// Fraction of the interval [x - w/2, x + w/2] covered by lines of width `gap`
/// repeating with `period` (lines at [k * period, k * period + gap]).
float filteredLines(float x, float w, float period, float gap);

}  // namespace sim
}  // namespace groundfusion
