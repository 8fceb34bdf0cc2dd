// kinematics::Data: the per-evaluation results and scratch of one Model (body poses, marker positions, Jacobians).
#pragma once

#include <mmc/kinematics/model.hpp>

#include <vector>

namespace mmc::kinematics {

/// Everything forward kinematics computes for one pose. Sized once from the model; the algorithms never allocate.
/// One Data per thread.
template <typename S>
struct Data {
  using Matrix3X = Eigen::Matrix<S, 3, Eigen::Dynamic>;

  explicit Data(const Model<S>& model)
      : num_bodies(model.numBodies()),
        num_markers(model.numMarkers()),
        num_jacobian_columns(model.markerJacobianColumns()),
        world_from_body(model.numBodies()),
        body_scale(model.numBodies(), Vec3<S>::Ones()),
        joint_geometric_offset(model.numBodies(), Vec3<S>::Zero()),
        joint_translation_scale(model.numBodies(), Mat3<S>::Zero()),
        joint_value(model.numBodies(), S(0)),
        revolute_angle(model.numRevoluteJoints(), S(0)),
        joint_sin(model.numRevoluteJoints(), S(0)),
        joint_cos(model.numRevoluteJoints(), S(1)),
        dof_angular(model.numDofs(), Vec3<S>::Zero()),
        dof_linear(model.numDofs(), Vec3<S>::Zero()),
        marker_positions(3, model.numMarkers()),
        marker_jacobian(3, model.markerJacobianColumns()) {
    marker_positions.setZero();
    marker_jacobian.setZero();
    for (int b = 0; b < model.numBodies(); ++b) {
      const int k = static_cast<int>(model.supportCoordinates(b).size());
      body_angular.emplace_back(Matrix3X::Zero(3, k));
      body_linear.emplace_back(Matrix3X::Zero(3, k));
    }
  }

  /// The sizes of the model this Data was built for; the algorithms throw mmc::Error on a mismatch (a model whose
  /// markers changed after the Data was built needs a new Data).
  int num_bodies = 0, num_markers = 0, num_jacobian_columns = 0;

  /// True when this Data fits `model` (same numbers of bodies, markers and Jacobian columns).
  bool fits(const Model<S>& model) const {
    return num_bodies == model.numBodies() && num_markers == model.numMarkers() &&
           num_jacobian_columns == model.markerJacobianColumns();
  }

  std::vector<Transform<S>> world_from_body;  ///< pose of each body frame in the world (Z-up)
  std::vector<Vec3<S>> body_scale;            ///< per-body scale factors used by the last evaluation
  /// Per joint, its placement translation in the parent frame before scaling: d(origin)/d(s_parent) = diag() from
  /// the placement.
  std::vector<Vec3<S>> joint_geometric_offset;
  /// Per custom joint with a scaled parent, d(origin in the parent frame)/d(s_parent) of its scaled translations,
  /// sum_k R_PF a_k f_k(q) |a_k|^T (3 x 3; see Joint). Zero for other joints.
  std::vector<Mat3<S>> joint_translation_scale;
  /// Per joint, the value of a revolute or prismatic joint (rad or m); 0 for other joints.
  std::vector<S> joint_value;
  /// Per revolute joint (FkStep::trig_index), its angle and their sines and cosines, computed in one batch.
  std::vector<S> revolute_angle, joint_sin, joint_cos;
  /// Per dof, its spatial Jacobian column in the world frame: the angular velocity of the moved bodies per unit
  /// coordinate rate and the linear velocity of the (moving) point at the world origin. A point p on a moved body
  /// moves by dof_linear + dof_angular x p.
  std::vector<Vec3<S>> dof_angular;
  std::vector<Vec3<S>> dof_linear;
  /// Per body, the spatial Jacobian columns of its support coordinates (Model::supportCoordinates), angular and
  /// linear as above (filled by computeMarkerJacobians for the bodies that carry markers).
  std::vector<Matrix3X> body_angular, body_linear;
  Matrix3X marker_positions;  ///< world positions of the model's markers (3 x markers)
  /// Compact marker Jacobians d(marker)/dq: marker m owns columns [markerJacobianOffset(m), + supportCoordinates
  /// (body).size()), one per coordinate on its body's support path (all other columns of its full Jacobian are 0).
  Matrix3X marker_jacobian;
};

}  // namespace mmc::kinematics
