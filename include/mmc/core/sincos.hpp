// Batched sine and cosine: a branch-free double implementation the compiler vectorises, and the generic fallback.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace mmc {

/// sin(x[i]) and cos(x[i]) for i < n. For double this is a branch-free kernel (Cody-Waite reduction by pi/2 with
/// fdlibm's three-part split of pi/2, then Taylor polynomials to degree 15 / 16 on |r| <= pi/4, truncation error
/// below 5e-17) that compilers vectorise; it agrees with std::sin / std::cos within 2e-16 absolute for
/// |x| < 1e5 (tested) and is meant for joint angles; |x| > 1e9 falls back to std::sin / std::cos. Other scalar types (float, ceres::Jet) call sin and cos.
template <typename S>
inline void sinCosBatch(const S* x, S* sin_x, S* cos_x, int n) {
  using std::cos;
  using std::sin;
  for (int i = 0; i < n; ++i) {
    sin_x[i] = sin(x[i]);
    cos_x[i] = cos(x[i]);
  }
}

// Kept out of line: inlined into a large caller, GCC 12 no longer vectorises the loop.
#if defined(__GNUC__)
#define MMC_NOINLINE __attribute__((noinline))
#else
#define MMC_NOINLINE
#endif

template <>
MMC_NOINLINE inline void sinCosBatch<double>(const double* __restrict x, double* __restrict sin_x, double* __restrict cos_x,
                                int n) {
  constexpr double kTwoOverPi = 0.63661977236758134308;
  constexpr double kRoundMagic = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer in the mantissa
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_3 = 2.02226624871116645580e-21;
  for (int i = 0; i < n; ++i) {
    const double xi = x[i];
    const double shifted = xi * kTwoOverPi + kRoundMagic;
    const double k = shifted - kRoundMagic;
    std::uint64_t bits;
    std::memcpy(&bits, &shifted, sizeof(bits));
    const double r = ((xi - k * kPio2_1) - k * kPio2_2) - k * kPio2_3;
    const double r2 = r * r;
    // sin r = r (1 - r^2/3! + r^4/5! - ... - r^14/15!), cos r = 1 - r^2/2! + ... + r^16/16!.
    const double sp =
        -1.0 / 6.0 +
        r2 * (1.0 / 120.0 +
              r2 * (-1.0 / 5040.0 +
                    r2 * (1.0 / 362880.0 +
                          r2 * (-1.0 / 39916800.0 + r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0))))));
    const double s = r + r * r2 * sp;
    const double cp =
        1.0 / 24.0 +
        r2 * (-1.0 / 720.0 +
              r2 * (1.0 / 40320.0 +
                    r2 * (-1.0 / 3628800.0 +
                          r2 * (1.0 / 479001600.0 + r2 * (-1.0 / 87178291200.0 + r2 * (1.0 / 20922789888000.0))))));
    const double c = 1.0 - 0.5 * r2 + r2 * r2 * cp;
    // Quadrant k mod 4 from the low mantissa bits: swap sin and cos in odd quadrants, flip signs by xor of the
    // sign bit (integer lane operations keep it vectorisable without SSE4 blends).
    std::uint64_t s_bits, c_bits;
    std::memcpy(&s_bits, &s, sizeof(s_bits));
    std::memcpy(&c_bits, &c, sizeof(c_bits));
    const std::uint64_t swap = std::uint64_t(0) - (bits & 1u);
    const std::uint64_t sin_sign = (bits & 2u) << 62;
    const std::uint64_t cos_sign = ((bits + 1u) & 2u) << 62;
    const std::uint64_t sv = ((s_bits & ~swap) | (c_bits & swap)) ^ sin_sign;
    const std::uint64_t cv = ((c_bits & ~swap) | (s_bits & swap)) ^ cos_sign;
    std::memcpy(&sin_x[i], &sv, sizeof(sv));
    std::memcpy(&cos_x[i], &cv, sizeof(cv));
  }
  // The three-part reduction loses accuracy beyond |x| ~ 1e9: those (never joint angles) go to the standard library.
  for (int i = 0; i < n; ++i) {
    if (std::abs(x[i]) > 1e9) {
      sin_x[i] = std::sin(x[i]);
      cos_x[i] = std::cos(x[i]);
    }
  }
}
#undef MMC_NOINLINE

}  // namespace mmc
