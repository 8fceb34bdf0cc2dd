// Random numbers for the synthetic world that are the same on every compiler and standard library: std::mt19937_64
// (its output sequence is fixed by the C++ standard) with distributions written out here, because the std::
// distributions are implementation-defined and differ between libstdc++, libc++ and MSVC.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

namespace mmc::synth {

/// 64-bit FNV-1a hash of a string: stable across platforms, for deriving per-item seeds from names.
inline std::uint64_t fnv1a(const std::string& text, std::uint64_t hash = 14695981039346656037ull) {
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

/// SplitMix64 finaliser (Steele, Lea and Flood 2014): mixes a seed so that nearby seeds give unrelated streams.
inline std::uint64_t mixSeed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// The seed of an independent stream `name` derived from a master seed (e.g. "subject", "noise/cam03").
inline std::uint64_t streamSeed(std::uint64_t seed, const std::string& name) { return mixSeed(seed ^ fnv1a(name)); }

/// A reproducible random stream: std::mt19937_64 plus explicitly defined distributions. Every draw uses a fixed
/// number of engine outputs except gamma() and the distributions built on it (rejection sampling), which are still
/// deterministic for a seed.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}

  /// Raw 64 random bits.
  std::uint64_t bits() { return engine_(); }

  /// Uniform on [0, 1): the top 53 bits of one engine output times 2^-53.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform on (0, 1]: never 0 (for logarithms).
  double uniformPositive() { return (static_cast<double>(engine_() >> 11) + 1.0) * 0x1.0p-53; }
  /// Uniform on [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Uniform integer in [0, n) for n >= 1 (multiply-shift on 32 bits; the bias is below 2^-32 n).
  int index(int n) { return static_cast<int>(((engine_() >> 32) * static_cast<std::uint64_t>(n)) >> 32); }
  /// True with probability p.
  bool bernoulli(double p) { return uniform() < p; }

  /// Standard normal by the Box-Muller transform; both values of a pair are used.
  double normal() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    const double u1 = uniformPositive(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double angle = 6.283185307179586476925 * u2;
    spare_ = r * std::sin(angle);
    have_spare_ = true;
    return r * std::cos(angle);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  /// n standard normals into out[0..n), drawn in index order. (Never draw two values as arguments of one call:
  /// the order in which arguments are evaluated differs between compilers.)
  void normals(double* out, int n) {
    for (int i = 0; i < n; ++i) out[i] = normal();
  }
  /// Normal truncated to [lo, hi] by rejection (falls back to clamping after 64 tries).
  double truncatedNormal(double mean, double sigma, double lo, double hi) {
    for (int i = 0; i < 64; ++i) {
      const double x = normal(mean, sigma);
      if (x >= lo && x <= hi) return x;
    }
    const double x = normal(mean, sigma);
    return x < lo ? lo : (x > hi ? hi : x);
  }

  /// Gamma(shape, 1) by Marsaglia and Tsang (2000), "A simple method for generating gamma variables"; shapes below
  /// 1 through the boost Gamma(shape + 1) * U^(1 / shape).
  double gamma(double shape) {
    if (shape < 1.0) return gamma(shape + 1.0) * std::pow(uniformPositive(), 1.0 / shape);
    const double d = shape - 1.0 / 3.0, c = 1.0 / std::sqrt(9.0 * d);
    for (;;) {
      double x, v;
      do {
        x = normal();
        v = 1.0 + c * x;
      } while (v <= 0.0);
      v = v * v * v;
      const double u = uniformPositive();
      if (u < 1.0 - 0.0331 * x * x * x * x) return d * v;
      if (std::log(u) < 0.5 * x * x + d * (1.0 - v + std::log(v))) return d * v;
    }
  }
  /// Chi-squared with nu degrees of freedom (2 Gamma(nu / 2)).
  double chiSquared(double nu) { return 2.0 * gamma(0.5 * nu); }
  /// Student's t with nu degrees of freedom: Z / sqrt(V / nu).
  double studentT(double nu) { return normal() / std::sqrt(chiSquared(nu) / nu); }
  /// The scale factor of a bivariate (isotropic) Student-t: multiply a pair of standard normals by it.
  double studentTRadialScale(double nu) { return 1.0 / std::sqrt(chiSquared(nu) / nu); }
  /// Beta(a, b) from two gammas.
  double beta(double a, double b) {
    const double x = gamma(a), y = gamma(b);
    return x / (x + y);
  }
  /// Geometric number of trials until the first success (>= 1) with success probability p in (0, 1].
  int geometric(double p) {
    if (p >= 1.0) return 1;
    return 1 + static_cast<int>(std::floor(std::log(uniformPositive()) / std::log1p(-p)));
  }

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace mmc::synth
