// The model's marker trajectories for a motion and a subject: what the metrics compare keypoints and detections to.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/core/types.hpp>
#include <mmc/kinematics.hpp>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mmc::metrics {

/// World positions (m) of every model marker in every frame of `motion`, for the subject's scales and marker
/// offsets (nullptr: the unscaled model with its default offsets). Names are matched, not positions: motion
/// coordinates by name to the model's (model coordinates the motion lacks keep their default value; a motion
/// coordinate the model does not have is an mmc::Error), subject scale groups and markers by name (groups or
/// markers the subject lacks keep scale 1 / the model's offset; names the model does not have are an mmc::Error).
/// Frames with a non-finite coordinate give NaN markers with confidence 0; the others have confidence 1.
inline MarkerTrajectories modelMarkerTrajectories(const kinematics::Model<double>& model, const Motion& motion,
                                                  const Subject* subject = nullptr) {
  const std::string where = "metrics::modelMarkerTrajectories";
  std::vector<int> model_coordinate(motion.numCoordinates());
  for (int j = 0; j < motion.numCoordinates(); ++j) {
    model_coordinate[j] = model.findCoordinate(motion.coordinate_names[j]);
    check(model_coordinate[j] >= 0, where, "the motion's coordinate '", motion.coordinate_names[j],
          "' is not in the model");
  }
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Ones(3, model.numScaleGroups());
  Eigen::Matrix3Xd offsets = model.markerOffsets();
  if (subject) {
    subject->validate();
    for (int g = 0; g < subject->numScaleGroups(); ++g) {
      const int mg = model.findScaleGroup(subject->scale_group_names[g]);
      check(mg >= 0, where, "the subject's scale group '", subject->scale_group_names[g], "' is not in the model");
      scales.col(mg) = subject->group_scales.col(g);
    }
    for (int m = 0; m < subject->numMarkers(); ++m) {
      const int mm = model.findMarker(subject->marker_names[m]);
      check(mm >= 0, where, "the subject's marker '", subject->marker_names[m], "' is not in the model");
      offsets.col(mm) = subject->marker_offsets.col(m);
    }
  }
  std::vector<std::string> names;
  for (const auto& marker : model.markers()) names.push_back(marker.name);
  MarkerTrajectories out(motion.frames, names, motion.fps);
  kinematics::Data<double> data(model);
  Eigen::VectorXd q = model.defaultCoordinates();
  for (int f = 0; f < motion.frames; ++f) {
    bool finite = true;
    for (int j = 0; j < motion.numCoordinates(); ++j) {
      q[model_coordinate[j]] = motion.at(f, j);
      finite = finite && std::isfinite(motion.at(f, j));
    }
    if (!finite) continue;  // NaN markers, confidence 0, as constructed
    kinematics::computeMarkers(model, data, q.data(), scales.data(), offsets.data());
    for (int m = 0; m < model.numMarkers(); ++m) {
      out.point(f, m) = data.marker_positions.col(m);
      out.pointConfidence(f, m) = 1.0;
    }
  }
  return out;
}

}  // namespace mmc::metrics
