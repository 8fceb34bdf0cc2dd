// mmc::Subject: what is fixed about one person across trials: body scale factors and marker placements.
#pragma once

#include <mmc/core/error.hpp>

#include <Eigen/Core>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace mmc {

/// One person's body: per scale group three scale factors (sx, sy, sz along the axes of the group's body frames,
/// dimensionless, 1 = the unscaled model) and per marker its offset, the marker's position in its body frame before
/// scaling (metres; the model's default placement plus what fitting found), as kinematics::Marker::offset.
/// Columns follow the names, so `group_scales.data()` and `marker_offsets.data()` are the column-major blocks that
/// kinematics::computeMarkers takes when the names are in the model's order.
struct Subject {
  std::vector<std::string> scale_group_names;
  std::vector<std::string> marker_names;
  Eigen::Matrix3Xd group_scales;    ///< 3 x scale groups
  Eigen::Matrix3Xd marker_offsets;  ///< 3 x markers (m, body frame, unscaled)

  Subject() = default;
  /// A subject with all scales 1 and all offsets 0 (set the offsets to the model's placement before use).
  Subject(std::vector<std::string> groups, std::vector<std::string> markers)
      : scale_group_names(std::move(groups)),
        marker_names(std::move(markers)),
        group_scales(Eigen::Matrix3Xd::Ones(3, static_cast<Eigen::Index>(scale_group_names.size()))),
        marker_offsets(Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(marker_names.size()))) {}

  int numScaleGroups() const { return static_cast<int>(scale_group_names.size()); }
  int numMarkers() const { return static_cast<int>(marker_names.size()); }

  /// Index of a scale group / marker by name, or -1.
  int findScaleGroup(const std::string& name) const { return find(scale_group_names, name); }
  int findMarker(const std::string& name) const { return find(marker_names, name); }

  /// Throws mmc::Error unless the matrices match the names and hold finite numbers, with positive scales.
  void validate() const {
    check(group_scales.cols() == numScaleGroups(), "Subject", "group_scales has ", group_scales.cols(),
          " columns for ", numScaleGroups(), " scale groups");
    check(marker_offsets.cols() == numMarkers(), "Subject", "marker_offsets has ", marker_offsets.cols(),
          " columns for ", numMarkers(), " markers");
    for (int g = 0; g < numScaleGroups(); ++g) {
      check(group_scales.col(g).allFinite() && (group_scales.col(g).array() > 0.0).all(), "Subject",
            "scale group '", scale_group_names[g], "': expected positive finite scales, got [",
            group_scales.col(g).transpose(), "]");
    }
    for (int m = 0; m < numMarkers(); ++m) {
      check(marker_offsets.col(m).allFinite(), "Subject", "marker '", marker_names[m],
            "': expected a finite offset, got [", marker_offsets.col(m).transpose(), "]");
    }
  }

 private:
  static int find(const std::vector<std::string>& names, const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int>(i);
    return -1;
  }
};

}  // namespace mmc
