// Side and Footfall: the gait vocabulary that synth (the walks it generates), metrics (the events it detects) and
// io (the walkway file) share.
#pragma once

#include <Eigen/Core>

#include <limits>

namespace mmc {

/// A side of the body. The values are the indices of per-side arrays (`x[2]`: right first, as in
/// `Walk::min_toe_clearance`); write sideIndex() and sideOfIndex() rather than casts.
enum class Side { Right = 0, Left = 1 };

/// "right" or "left", as the files spell it.
inline const char* toString(Side side) { return side == Side::Right ? "right" : "left"; }
inline Side otherSide(Side side) { return side == Side::Right ? Side::Left : Side::Right; }
/// 0 for the right side, 1 for the left: the index of a per-side array.
inline constexpr int sideIndex(Side side) { return side == Side::Right ? 0 : 1; }
/// The inverse of sideIndex(): index 0 is the right side, any other the left.
inline constexpr Side sideOfIndex(int index) { return index == 0 ? Side::Right : Side::Left; }

/// One footfall: a foot's stance from heel strike to toe off and where the foot was on the floor, as a pressure
/// walkway (GaitRite-like) records it. A walkway file gives one per footprint, the synthetic walk one per simulated
/// stance, metrics::footfallsFromEvents() one per detected stance. Times are seconds from the first frame; points
/// are on the floor, world (x, y) in metres (Z up). NaN where unknown.
struct Footfall {
  Side side = Side::Right;
  double heel_strike_time = std::numeric_limits<double>::quiet_NaN();  ///< s
  double toe_off_time = std::numeric_limits<double>::quiet_NaN();      ///< s
  /// The heel contact point (posterior heel, under the calcaneus). For a forefoot contact: where the heel comes
  /// down, or, if it never does, the heel point's floor projection at its lowest. metrics: the median heel over
  /// the stance.
  Eigen::Vector2d heel = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// The ball (toe) contact point; NaN where not measured (the metrics use the heel only).
  Eigen::Vector2d toe = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool heel_first = true;  ///< initial contact with the heel (false: forefoot or flat foot first)
  /// The walking direction at this footfall (unit, floor plane); NaN when unknown (then the lengths along it are
  /// undefined). Set from the pelvis by metrics::footfallsFromEvents(), from the footprints by
  /// metrics::setDirectionsFromHeels().
  Eigen::Vector2d direction = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
};

}  // namespace mmc
