#include <gtest/gtest.h>

#include <mmc/core/error.hpp>
#include <mmc/core/version.hpp>

#include <string>

TEST(Error, MessageNamesWhereAndWhat) {
  try {
    mmc::check(false, "model.urdf", "joint '", "knee", "': expected revolute, got ", 3);
    FAIL() << "check(false) did not throw";
  } catch (const mmc::Error& e) {
    EXPECT_EQ(std::string(e.what()), "model.urdf: joint 'knee': expected revolute, got 3");
    EXPECT_EQ(e.where(), "model.urdf");
  }
  EXPECT_NO_THROW(mmc::check(true, "x", "never"));
}

TEST(Version, MatchesCMakeProjectVersion) {
  EXPECT_EQ(std::string(mmc::kVersion), MMC_CMAKE_VERSION);
}
