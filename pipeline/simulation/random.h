#pragma once
// Random numbers that are the same on every platform and thread count: SplitMix64
// streams for sequential generation (towns, routes) and counter-based draws keyed on
// (seed, frame, ray, stream) for the sensor, so a ray's noise does not depend on which
// thread casts it or in what order. (std:: distributions differ between standard
// libraries, so none are used.)
#include <cmath>
#include <cstdint>

namespace lidarloc::sim {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::uint64_t hashKey(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0, std::uint64_t d = 0) {
  return splitmix64(a ^ splitmix64(b ^ splitmix64(c ^ splitmix64(d))));
}

// Uniform in [0, 1) from the top 53 bits.
inline double unitFromBits(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(splitmix64(seed)) {}
  Rng(std::uint64_t seed, std::uint64_t stream) : state_(hashKey(seed, stream)) {}

  std::uint64_t next() {
    state_ += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return unitFromBits(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Integer in [0, n).
  int below(int n) { return static_cast<int>(uniform() * n); }
  bool chance(double p) { return uniform() < p; }

 private:
  std::uint64_t state_;
};

// A standard normal from two independent uniforms in [0, 1) (Box-Muller).
inline double standardNormal(double u1, double u2) {
  return std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * M_PI * u2);
}

}  // namespace lidarloc::sim
