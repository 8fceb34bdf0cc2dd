// Pre-solve checks of a .trc trial before fitting: a wrong vertical axis (a Y-up OpenSim file read as Z-up, or the
// reverse) and left and right swapped for the whole trial (triangulation/input_checks.hpp has the rules and
// thresholds; docs/bad-input.md lists them with their tests).
#pragma once

#include <mmc/core/types.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/triangulation/input_checks.hpp>

#include <filesystem>

namespace mmc::io {

/// Refuses trajectories read from `file` (metres, mmc's world frame, Z up, as readTrc() returns them) whose body
/// is not Z up or whose left and right keypoints are swapped for the whole trial: one mmc::Error starting with the
/// file's path and saying what was found and expected (e.g. "<file>: the body's up direction (feet to head) is
/// (0.01, 1, 0.02), along +Y, not +Z: a Y-up (OpenSim) file read as Z-up? ..."). Trials it cannot decide on (no
/// foot or head names and no clear tallest axis, no heel/toe or ear/nose names for left/right) pass.
inline void checkTrcTrial(const MarkerTrajectories& trial, const std::filesystem::path& file) {
  triangulation::checkMarkerOrientation(trial, file.string());
}

/// readTrc() then checkTrcTrial(): what `mmc fit` and `mmc ik` read a trial with.
inline MarkerTrajectories readTrcChecked(const std::filesystem::path& file, const TrcReadOptions& options = {}) {
  MarkerTrajectories trial = readTrc(file, options);
  checkTrcTrial(trial, file);
  return trial;
}

}  // namespace mmc::io
