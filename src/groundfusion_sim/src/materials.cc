#include "groundfusion_sim/materials.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace groundfusion {
namespace sim {
namespace {

// floor() without a libm call (baseline x86-64 has no SSE4.1 round); valid
// for |x| < 2^31, which holds for surface coordinates in metres / cell sizes.
inline float ffloor(float x) {
  const float t = static_cast<float>(static_cast<std::int32_t>(x));
  return t > x ? t - 1.0f : t;
}
inline std::int32_t ifloor(float x) {
  const std::int32_t i = static_cast<std::int32_t>(x);
  return static_cast<float>(i) > x ? i - 1 : i;
}

inline std::uint32_t hash32(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 0x8da6b343u ^
                    static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  h ^= h >> 15;
  return h;
}
inline float hashUnit(std::int32_t x, std::int32_t y, std::uint32_t seed) {
  return (hash32(x, y, seed) >> 8) * (1.0f / 16777216.0f);  // [0, 1)
}
// Lattice values: a 256 x 256 table of uniform [0, 1) values (256 KB, built
// once from a hash). The seed shifts the lattice, so different seeds and
// octaves read different, uncorrelated parts; the pattern repeats every 256
// cells (e.g. 1 m for 4 mm carpet fibres, 12 m for 5 cm mottling).
const float* latticeTable() {
  static const std::vector<float> table = [] {
    std::vector<float> t(256 * 256);
    for (std::uint32_t i = 0; i < t.size(); ++i) {
      std::uint32_t h = i * 0x9E3779B1u + 0x7f4a7c15u;
      h ^= h >> 16;
      h *= 0x7feb352du;
      h ^= h >> 15;
      h *= 0x846ca68bu;
      h ^= h >> 16;
      t[i] = (h >> 8) * (1.0f / 16777216.0f);
    }
    return t;
  }();
  return table.data();
}

const float* const kLattice = latticeTable();  // built when the library loads

inline float valueNoiseImpl(float x, float y, std::uint32_t seed) {
  const float* lattice = kLattice;
  const float fx = ffloor(x), fy = ffloor(y);
  const std::uint32_t ix = static_cast<std::uint32_t>(static_cast<std::int32_t>(fx)) + seed * 0x9E3779B1u;
  const std::uint32_t iy = static_cast<std::uint32_t>(static_cast<std::int32_t>(fy)) + seed * 0x85EBCA77u;
  const float tx = x - fx, ty = y - fy;
  const float sx = tx * tx * (3.f - 2.f * tx), sy = ty * ty * (3.f - 2.f * ty);
  const std::uint32_t x0 = ix & 255u, x1 = (ix + 1u) & 255u;
  const std::uint32_t y0 = (iy & 255u) << 8, y1 = ((iy + 1u) & 255u) << 8;
  const float a = lattice[y0 | x0], b = lattice[y0 | x1], c = lattice[y1 | x0], d = lattice[y1 | x1];
  const float ab = a + (b - a) * sx, cd = c + (d - c) * sx;
  return ab + (cd - ab) * sy - 0.5f;
}

inline float fbmImpl(float s, float t, float cell_m, int octaves, float footprint_m,
                     std::uint32_t seed) {
  // Octave i has cell cell_m / 2^i; its weight fades from 1 to 0 as the cell
  // shrinks from 2 to 1 pixel footprints.
  float ratio = cell_m / std::max(footprint_m, 1e-6f);
  if (ratio <= 1.0f) return 0.f;
  float sum = 0.f, amp = 1.f;
  float inv_cell = 1.0f / cell_m;
  for (int i = 0; i < octaves && ratio > 1.0f; ++i) {
    const float w = ratio >= 2.0f ? 1.0f : (ratio - 1.0f) * (ratio - 1.0f) * (5.0f - 2.0f * ratio);
    sum += amp * w * valueNoiseImpl(s * inv_cell, t * inv_cell, seed + 101u * i);
    amp *= 0.5f;
    inv_cell *= 2.0f;
    ratio *= 0.5f;
  }
  return sum;
}

inline float clamp01(float v) { return v < 0.f ? 0.f : (v > 1.f ? 1.f : v); }
inline float smooth(float a, float b, float x) {
  const float t = clamp01((x - a) / (b - a));
  return t * t * (3.f - 2.f * t);
}
inline void mix3(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float w, float* out) {
  out[0] = a[0] + (b[0] - a[0]) * w;
  out[1] = a[1] + (b[1] - a[1]) * w;
  out[2] = a[2] + (b[2] - a[2]) * w;
}
inline void scale3(float* c, float k) {
  c[0] *= k;
  c[1] *= k;
  c[2] *= k;
}
// Fade factor of a feature of size `size` seen with pixel footprint `fp`:
// 1 when the feature spans >= 2 pixels, 0 when it is below one pixel.
inline float lod(float size, float fp) { return smooth(1.0f, 2.0f, size / std::max(fp, 1e-6f)); }

// Filtered "ink" of a periodic pulse: coverage of [k P, k P + g] over the pixel.
inline float lineInk(float x, float fp, float period, float gap) {
  return filteredLines(x, fp, period, gap);
}

// Filtered square wave in [-1, 1] of half-period `s` (+1 on [0, s)).
inline float filteredSquare(float x, float fp, float s) {
  return 1.0f - 2.0f * filteredLines(x - s, fp, 2.0f * s, s);
}

void paint(const Material& m, float s, float t, float fp, float* c) {
  const float n = fbmImpl(s, t, m.scale_m, 1, fp, m.seed);
  const float k = 1.0f + 2.0f * m.contrast * n;
  c[0] = m.color[0] * k;
  c[1] = m.color[1] * k;
  c[2] = m.color[2] * k;
}

void noise(const Material& m, float s, float t, float fp, float* c) {
  const float n = fbmImpl(s, t, m.scale_m, 3, fp, m.seed);
  mix3(m.color, m.color2, clamp01(0.5f + 1.6f * m.contrast * n), c);
}

void carpet(const Material& m, float s, float t, float fp, float* c) {
  // Fibre-level noise over a coarser mottling.
  const float fine = fbmImpl(s, t, m.scale_m, 2, fp, m.seed + 17u);
  const float coarse = fbmImpl(s, t, m.scale_m * 12.f, 2, fp, m.seed + 5u);
  mix3(m.color, m.color2, clamp01(0.5f + m.contrast * (1.3f * fine + 0.9f * coarse)), c);
}

void wood(const Material& m, float s, float t, float fp, float* c) {
  // Planks of element_size (length along s, width along t), running bond.
  const float L = m.element_size_m[0], W = m.element_size_m[1];
  const std::int32_t row = ifloor(t / W);
  const float offset = hashUnit(row, 7, m.seed) * L;
  const float sp = s + offset;
  const std::int32_t col = ifloor(sp / L);
  const float lt = t - row * W;
  const float plank = hashUnit(col, row, m.seed + 3u);
  // Grain: rings along the plank, warped at two scales.
  const float warp = 0.7f * valueNoiseImpl(sp * 2.5f, row * 3.1f + lt * 8.f, m.seed + 11u);
  const float ring = (lt + warp * W * 0.5f) / m.scale_m + plank * 13.f;
  const float f = ring - ffloor(ring);
  float grain = smooth(0.55f, 0.95f, f) * (1.f - smooth(0.95f, 1.0f, f));
  grain = 0.225f + (grain - 0.225f) * lod(m.scale_m * 0.4f, fp);  // 0.225: mean of the ring profile
  const float fibre = fbmImpl(sp * 0.15f, lt * 4.f, 0.004f, 1, fp, m.seed + 19u);
  mix3(m.color, m.color2, clamp01(m.contrast * (grain + 0.6f * fibre)), c);
  scale3(c, 0.88f + 0.24f * plank);
  // Dark gaps between planks.
  const float gap = std::max(lineInk(sp, fp, L, m.gap_m), lineInk(t, fp, W, m.gap_m));
  if (gap > 0.f) {
    const float k = 1.f - 0.65f * gap;
    scale3(c, k);
  }
}

void brick(const Material& m, float s, float t, float fp, float* c) {
  const float bw = m.element_size_m[0], bh = m.element_size_m[1], g = m.gap_m;
  const float pw = bw + g, ph = bh + g;
  const std::int32_t row = ifloor(t / ph);
  const float sp = s + ((row & 1) ? 0.5f * pw : 0.f);
  const std::int32_t col = ifloor(sp / pw);
  const float var = hashUnit(col, row, m.seed) - 0.5f;
  const float speck = fbmImpl(s, t, m.scale_m, 2, fp, m.seed + 29u);
  const float blot = fbmImpl(s, t, 0.05f, 1, fp, m.seed + 31u);
  float k = 1.f + m.contrast * (0.8f * var + 0.9f * speck + 0.5f * blot);
  float b[3] = {m.color[0] * k, m.color[1] * k, m.color[2] * k};
  const float mortar = 1.f - (1.f - lineInk(sp, fp, pw, g)) * (1.f - lineInk(t, fp, ph, g));
  const float mk = 1.f + 0.4f * speck;
  c[0] = b[0] + (m.color2[0] * mk - b[0]) * mortar;
  c[1] = b[1] + (m.color2[1] * mk - b[1]) * mortar;
  c[2] = b[2] + (m.color2[2] * mk - b[2]) * mortar;
}

void tiles(const Material& m, float s, float t, float fp, float* c) {
  const float tw = m.element_size_m[0], th = m.element_size_m[1], g = m.gap_m;
  const std::int32_t col = ifloor(s / tw);
  const std::int32_t row = ifloor(t / th);
  const float var = hashUnit(col, row, m.seed) - 0.5f;
  const float speck = fbmImpl(s, t, m.scale_m, 2, fp, m.seed + 37u);
  const float k = 1.f + m.contrast * (0.6f * var + speck);
  float b[3] = {m.color[0] * k, m.color[1] * k, m.color[2] * k};
  const float grout = 1.f - (1.f - lineInk(s, fp, tw, g)) * (1.f - lineInk(t, fp, th, g));
  c[0] = b[0] + (m.color2[0] - b[0]) * grout;
  c[1] = b[1] + (m.color2[1] - b[1]) * grout;
  c[2] = b[2] + (m.color2[2] - b[2]) * grout;
}

void checker(const Material& m, float s, float t, float fp, float* c) {
  // Squares of scale_m inside [0, element_size_m], color (white) outside.
  const float sq = m.scale_m;
  if (s < 0.f || t < 0.f || s > m.element_size_m[0] || t > m.element_size_m[1]) {
    c[0] = m.color[0];
    c[1] = m.color[1];
    c[2] = m.color[2];
    return;
  }
  const float v = 0.5f + 0.5f * filteredSquare(s, fp, sq) * filteredSquare(t, fp, sq);
  mix3(m.color2, m.color, v, c);
}

// A palette for posters and books (linear RGB).
const float kPalette[12][3] = {
    {0.80f, 0.12f, 0.10f}, {0.95f, 0.70f, 0.10f}, {0.10f, 0.35f, 0.75f}, {0.10f, 0.55f, 0.25f},
    {0.92f, 0.90f, 0.85f}, {0.15f, 0.15f, 0.18f}, {0.60f, 0.20f, 0.55f}, {0.95f, 0.45f, 0.15f},
    {0.35f, 0.70f, 0.85f}, {0.55f, 0.40f, 0.25f}, {0.85f, 0.85f, 0.30f}, {0.40f, 0.45f, 0.50f}};

inline void paletteColor(std::uint32_t h, float* c) {
  const float* p = kPalette[h % 12];
  c[0] = p[0];
  c[1] = p[1];
  c[2] = p[2];
}

void poster(const Material& m, float s, float t, float fp, float* c) {
  const float W = m.element_size_m[0], H = m.element_size_m[1];
  s -= ffloor(s / W) * W;
  t -= ffloor(t / H) * H;
  const float u = s / W, v = t / H;  // v = 0 at the bottom
  const std::uint32_t seed = m.seed * 7919u + 1u;
  // Background.
  paletteColor(hash32(1, 0, seed), c);
  if (c[0] + c[1] + c[2] < 1.2f) {  // keep text readable: light background
    c[0] = 0.5f + 0.5f * c[0];
    c[1] = 0.5f + 0.5f * c[1];
    c[2] = 0.5f + 0.5f * c[2];
  }
  // Picture in the upper part: noise "photo", rectangles and discs.
  const float pic_bottom = 0.45f;
  const float margin = 0.06f;
  if (v > pic_bottom && v < 1.f - margin && u > margin && u < 1.f - margin) {
    float a[3], b[3];
    paletteColor(hash32(2, 0, seed), a);
    paletteColor(hash32(3, 0, seed), b);
    const float n = fbmImpl(s, t, 0.08f, 4, fp, seed);
    mix3(Eigen::Vector3f(a[0], a[1], a[2]), Eigen::Vector3f(b[0], b[1], b[2]),
         clamp01(0.5f + 1.8f * n), c);
    for (int i = 0; i < 4; ++i) {
      const float x0 = margin + hashUnit(10 + i, 1, seed) * 0.7f;
      const float y0 = pic_bottom + hashUnit(10 + i, 2, seed) * 0.4f;
      const float w = 0.08f + 0.3f * hashUnit(10 + i, 3, seed);
      const float h = 0.05f + 0.2f * hashUnit(10 + i, 4, seed);
      if (u > x0 && u < x0 + w && v > y0 && v < y0 + h) paletteColor(hash32(10 + i, 5, seed), c);
    }
    for (int i = 0; i < 2; ++i) {
      const float cx = (margin + 0.1f + hashUnit(20 + i, 1, seed) * 0.68f) * W;
      const float cy = (pic_bottom + 0.08f + hashUnit(20 + i, 2, seed) * 0.35f) * H;
      const float r = (0.04f + 0.12f * hashUnit(20 + i, 3, seed)) * W;
      const float d2 = (s - cx) * (s - cx) + (t - cy) * (t - cy);
      if (d2 < r * r) paletteColor(hash32(20 + i, 4, seed), c);
    }
    return;
  }
  // Title: big blocky letters.
  const float title_h = 2.2f * m.scale_m;
  const float title_y = pic_bottom * H - 1.6f * title_h;
  if (t > title_y && t < title_y + title_h && u > margin && u < 1.f - margin) {
    const float letter = title_h * 0.7f;
    const std::int32_t li = ifloor(s / letter);
    const bool space = hashUnit(li, 40, seed) < 0.18f;
    if (!space) {
      const float ls = s - li * letter, lt = t - title_y;
      // Each letter: a few strokes from a 3x3 grid pattern.
      const std::uint32_t pat = hash32(li, 41, seed);
      const int gx = std::min(2, static_cast<int>(ls / letter * 3.f));
      const int gy = std::min(2, static_cast<int>(lt / title_h * 3.f));
      float ink = ((pat >> (gx + 3 * gy)) & 1u) ? 1.f : 0.f;
      if (ls > letter * 0.85f) ink = 0.f;
      ink = 0.45f + (ink - 0.45f) * lod(letter / 3.f, fp);
      float ic[3];
      paletteColor(hash32(42, 0, seed) | 5u, ic);
      ic[0] *= 0.4f;
      ic[1] *= 0.4f;
      ic[2] *= 0.4f;
      c[0] += (ic[0] - c[0]) * ink;
      c[1] += (ic[1] - c[1]) * ink;
      c[2] += (ic[2] - c[2]) * ink;
    }
    return;
  }
  // Body text: lines of words made of thin strokes.
  const float line_pitch = 1.6f * m.scale_m;
  const float top = title_y - 0.8f * line_pitch;
  if (t < top && t > margin * H && u > margin && u < 1.f - margin) {
    const float dl = top - t;
    const std::int32_t line = ifloor(dl / line_pitch);
    const float in_line = dl - line * line_pitch;
    const float x_height = 0.6f * m.scale_m;
    float ink = 0.f;
    const float coverage_mean = 0.25f;
    if (in_line < x_height) {
      const float word_unit = 2.5f * m.scale_m;
      const float ws = s - margin * W + hashUnit(line, 50, seed) * word_unit;
      const std::int32_t wi = ifloor(ws / word_unit);
      const float within = ws - wi * word_unit;
      const float word_len = word_unit * (0.45f + 0.5f * hashUnit(wi, line, seed));
      const bool last_short = (u > 1.f - margin - 0.25f * hashUnit(line, 51, seed));
      if (within < word_len && !last_short) {
        const float stroke = 0.28f * m.scale_m;
        const float f = within / stroke - ffloor(within / stroke);
        const std::uint32_t h = hash32(ifloor(within / stroke), wi * 131 + line, seed);
        ink = (f < 0.45f && (h & 3u) != 0u) ? 1.f : ((h & 7u) == 1u ? 0.6f : 0.f);
        ink = 0.5f + (ink - 0.5f) * lod(stroke * 0.5f, fp);
      }
    } else {
      ink = 0.f;
    }
    // Far away, a line fades to its mean grey density.
    const float far = 1.f - lod(x_height, fp);
    ink = ink + (coverage_mean - ink) * far;
    const float k = 1.f - 0.85f * ink;
    scale3(c, k);
  }
}

}  // namespace

float valueNoise(float x, float y, std::uint32_t seed) { return valueNoiseImpl(x, y, seed); }

float fbm(float s, float t, float cell_m, int octaves, float footprint_m, std::uint32_t seed) {
  return fbmImpl(s, t, cell_m, octaves, footprint_m, seed);
}

float filteredLines(float x, float w, float period, float gap) {
  if (gap <= 0.f) return 0.f;
  if (gap >= period) return 1.f;
  auto integral = [&](float v) {
    const float k = ffloor(v / period);
    return k * gap + std::min(v - k * period, gap);
  };
  if (w < 1e-6f) {
    const float f = x - ffloor(x / period) * period;
    return f < gap ? 1.f : 0.f;
  }
  if (w > 4.f * period) return gap / period;
  return clamp01((integral(x + 0.5f * w) - integral(x - 0.5f * w)) / w);
}

void materialAlbedo(const Material& m, float s, float t, float fp, float* rgb) {
  switch (m.type) {
    case MaterialType::kPaint:
      paint(m, s, t, fp, rgb);
      break;
    case MaterialType::kWood:
      wood(m, s, t, fp, rgb);
      break;
    case MaterialType::kBrick:
      brick(m, s, t, fp, rgb);
      break;
    case MaterialType::kCarpet:
      carpet(m, s, t, fp, rgb);
      break;
    case MaterialType::kTiles:
      tiles(m, s, t, fp, rgb);
      break;
    case MaterialType::kPoster:
      poster(m, s, t, fp, rgb);
      break;
    case MaterialType::kNoise:
      noise(m, s, t, fp, rgb);
      break;
    case MaterialType::kChecker:
      checker(m, s, t, fp, rgb);
      break;
  }
  rgb[0] = clamp01(rgb[0]);
  rgb[1] = clamp01(rgb[1]);
  rgb[2] = clamp01(rgb[2]);
}

}  // namespace sim
}  // namespace groundfusion
