/**
 * \file random.h
 * \brief The scene generators' random numbers: seed streams and a generator that gives the same
 * numbers with every standard library (std::mt19937 with our own transforms).
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

namespace tabletop
{
namespace scene
{
namespace
{

constexpr float kRngPi = 3.14159265358979323846f;

/// Mixes a user seed and a stream id into an independent 32-bit seed (splitmix64 finalizer).
uint32_t mixSeed(uint32_t seed, uint32_t stream)
{
  uint64_t z = ((static_cast<uint64_t>(seed) << 32) | stream) + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<uint32_t>(z ^ (z >> 32));
}

/// std::mt19937 with our own transforms: the same numbers with every standard library.
class Rng
{
public:
  explicit Rng(uint32_t seed) : gen_(seed) {}

  /// Uniform in [0, 1).
  double uniform()
  {
    const uint64_t a = gen_() >> 5;  // 27 bits
    const uint64_t b = gen_() >> 6;  // 26 bits
    return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0;
  }
  float uniform(float lo, float hi) { return lo + (hi - lo) * static_cast<float>(uniform()); }
  /// Uniform integer in [lo, hi].
  int uniformInt(int lo, int hi)
  {
    if (hi <= lo) return lo;
    const int v = lo + static_cast<int>(uniform() * (hi - lo + 1));
    return std::min(v, hi);
  }
  /// Standard normal (Box-Muller).
  double normal()
  {
    if (has_spare_)
    {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 1e-300) u1 = uniform();
    const double u2 = uniform();
    const double rad = std::sqrt(-2.0 * std::log(u1));
    spare_ = rad * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return rad * std::cos(2.0 * M_PI * u2);
  }

  /// Standard normal in float precision (Box-Muller on 24-bit uniforms): the fast path for per-pixel noise.
  float normalFast()
  {
    if (has_spare_f_)
    {
      has_spare_f_ = false;
      return spare_f_;
    }
    const float u1 = (static_cast<float>(gen_() >> 8) + 0.5f) * (1.f / 16777216.f);  // (0, 1)
    const float u2 = static_cast<float>(gen_() >> 8) * (1.f / 16777216.f);
    const float rad = std::sqrt(-2.f * std::log(u1));
    const float a = 2.f * kRngPi * u2;
    spare_f_ = rad * std::sin(a);
    has_spare_f_ = true;
    return rad * std::cos(a);
  }
  /// Approximately standard normal from one 32-bit draw (sum of its four bytes, |value| < 3.5).
  float normalBytes()
  {
    const uint32_t x = gen_();
    const int sum = static_cast<int>((x & 0xFF) + ((x >> 8) & 0xFF) + ((x >> 16) & 0xFF) + (x >> 24));
    return static_cast<float>(sum - 510) * (1.f / 147.8f);  // variance of a byte: (256^2 - 1) / 12
  }

private:
  std::mt19937 gen_;
  bool has_spare_f_ = false;
  float spare_f_ = 0.f;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace
}  // namespace scene
}  // namespace tabletop
