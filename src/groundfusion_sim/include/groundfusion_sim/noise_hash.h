// Counter-based random numbers: every value is a pure function of a key
// (seed, stream, frame, pixel, ...), so per-pixel noise is identical for any
// thread count or evaluation order. The mixer is SplitMix64's finaliser.
// All functions are pure and thread-safe.
#pragma once

#include <cmath>
#include <cstdint>

namespace groundfusion {
namespace sim {

inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// Hash of up to four 64-bit counters.
inline std::uint64_t hashKey(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0,
                             std::uint64_t d = 0) {
  std::uint64_t h = mix64(a);
  h = mix64(h ^ b);
  h = mix64(h ^ c);
  return mix64(h ^ d);
}

/// One-round hash of a per-frame key and a pixel index (SplitMix64 step):
/// cheap enough for per-pixel noise, statistically independent across pixels.
inline std::uint64_t pixelHash(std::uint64_t key, std::uint64_t index) {
  return mix64(key + index * 0x9e3779b97f4a7c15ULL);
}

/// Uniform in [0, 1) from the top 53 bits.
inline double uniform01(std::uint64_t h) { return (h >> 11) * (1.0 / 9007199254740992.0); }
/// Uniform in (0, 1] from the low 32 bits.
inline float uniformOpen32(std::uint64_t h) {
  return (static_cast<std::uint32_t>(h) + 1.0f) * (1.0f / 4294967296.0f);
}

/// Standard normal (Box-Muller) from one 64-bit hash.
inline double gaussianFromHash(std::uint64_t h) {
  const double u1 = ((h >> 32) + 1.0) * (1.0 / 4294967296.0);  // (0, 1]
  const double u2 = (h & 0xffffffffULL) * (1.0 / 4294967296.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

/// Cheap approximately normal variate (unit variance, bounded at +-3.46):
/// the sum of four 16-bit uniforms (Irwin-Hall), scaled. Used for colour noise.
inline float approxGaussianFromHash(std::uint64_t h) {
  const float s = static_cast<float>((h & 0xffff) + ((h >> 16) & 0xffff) + ((h >> 32) & 0xffff) +
                                     ((h >> 48) & 0xffff));
  // Mean 4 * 32767.5, variance 4 * (65536^2 - 1) / 12.
  return (s - 131070.0f) * (1.0f / 37837.23f);
}

/// Table of standard-normal quantiles: kNormalTableSize entries at the bin
/// centres (i + 0.5) / kNormalTableSize (built once, thread-safe).
constexpr int kNormalTableSize = 8192;
const float* normalQuantileTable();

/// Standard normal variate by inverse-CDF table lookup with linear
/// interpolation (tails cut at +-3.9 sigma; variance within 0.3 % of 1).
/// Several times faster than Box-Muller; used for per-pixel noise.
inline float tableGaussian(std::uint64_t h) {
  static const float* table = normalQuantileTable();
  const float pos = static_cast<float>(h >> 40) * (kNormalTableSize / 16777216.0f) - 0.5f;
  int i = static_cast<int>(pos < 0.f ? -1.f : pos);
  if (i < 0) return table[0];
  if (i >= kNormalTableSize - 1) return table[kNormalTableSize - 1];
  const float f = pos - i;
  return table[i] + (table[i + 1] - table[i]) * f;
}

/// The same from a 21-bit uniform integer (three per 64-bit hash), without
/// interpolation: the quantile at the centre of one of 8192 equal-probability
/// bins (variance within 0.3 % of 1). The per-pixel path of the renderer.
inline float tableGaussian21(std::uint32_t bits21) {
  static const float* table = normalQuantileTable();
  return table[(bits21 >> 8) & (kNormalTableSize - 1)];
}

/// Stream ids keep independent uses of the same seed apart.
enum NoiseStream : std::uint64_t {
  kStreamDepthNoise = 1,
  kStreamDepthDropout = 2,
  kStreamColorNoise = 3,
  kStreamFrameDrop = 4,
  kStreamFrameDropRun = 5,
  kStreamRobot = 6,
  kStreamOdometry = 7,
  kStreamEdgeDropout = 8,
  kStreamWhiteBalance = 9,
};

}  // namespace sim
}  // namespace groundfusion
