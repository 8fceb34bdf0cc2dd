// KeypointSet: the names a 2D/3D pose estimator outputs, with the pairs the losses and metrics use.
#pragma once

#include <mmc/core/error.hpp>

#include <string>
#include <utility>
#include <vector>

namespace mmc {

/// A pose estimator's keypoint definition: names in output order, `limbs` (pairs of keypoints whose distance is a
/// bone length, for skeleton-consistency losses) and `left_right` mirror pairs, all as indices into `names`.
/// Keypoint i corresponds to the model marker of the same name unless the marker set says otherwise.
struct KeypointSet {
  std::string name;
  std::vector<std::string> names;
  std::vector<std::pair<int, int>> limbs;
  std::vector<std::pair<int, int>> left_right;

  int size() const { return static_cast<int>(names.size()); }
  /// Index of a keypoint by name, or -1.
  int find(const std::string& keypoint) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == keypoint) return static_cast<int>(i);
    return -1;
  }
  /// Index of a keypoint by name; throws mmc::Error naming the set when absent.
  int index(const std::string& keypoint) const {
    const int i = find(keypoint);
    check(i >= 0, "keypoint set " + name, "no keypoint named '", keypoint, "'");
    return i;
  }
};

}  // namespace mmc
