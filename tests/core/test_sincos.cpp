#include <gtest/gtest.h>

#include <mmc/core/sincos.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

TEST(SinCosBatch, AgreesWithStdWithinAnUlpOverJointRanges) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> small(-7.0, 7.0), large(-1e5, 1e5);
  std::vector<double> x = {0.0, -0.0, M_PI / 4, -M_PI / 4, M_PI / 2, M_PI, -M_PI, 1.5 * M_PI, 2 * M_PI, 1e-300, 1e-9};
  for (int i = 0; i < 200000; ++i) x.push_back(i % 4 ? small(rng) : large(rng));
  std::vector<double> s(x.size()), c(x.size());
  mmc::sinCosBatch(x.data(), s.data(), c.data(), static_cast<int>(x.size()));
  double worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    worst = std::max(worst, std::abs(s[i] - std::sin(x[i])));
    worst = std::max(worst, std::abs(c[i] - std::cos(x[i])));
  }
  EXPECT_LT(worst, 4.5e-16);
  EXPECT_EQ(s[0], 0.0);
  EXPECT_EQ(c[0], 1.0);
}

TEST(SinCosBatch, NonFiniteInputGivesNaN) {
  const double x[3] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()};
  double s[3], c[3];
  mmc::sinCosBatch(x, s, c, 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(std::isnan(s[i])) << i;
    EXPECT_TRUE(std::isnan(c[i])) << i;
  }
}

TEST(SinCosBatch, FloatUsesTheStandardFunctions) {
  const float x[2] = {0.3f, -2.0f};
  float s[2], c[2];
  mmc::sinCosBatch(x, s, c, 2);
  EXPECT_EQ(s[1], std::sin(-2.0f));
  EXPECT_EQ(c[0], std::cos(0.3f));
}
