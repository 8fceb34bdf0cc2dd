// Forward kinematics: body poses, marker positions, and analytic Jacobians of marker positions with respect to the
// coordinates, the body scales and the marker offsets. Free functions over (Model, Data), templated on the scalar.
#pragma once

#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/model.hpp>

#include <cmath>

namespace mmc::kinematics {

namespace detail {

/// M * Rot(unit axis k, angle) for an axis-aligned rotation: only two columns change.
template <typename S>
inline void multiplyByAxisRotation(const Mat3<S>& M, int k, const S& c, const S& s, Mat3<S>& out) {
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  out.col(k) = M.col(k);
  out.col(i) = c * M.col(i) + s * M.col(j);
  out.col(j) = c * M.col(j) - s * M.col(i);
}

template <typename S>
inline Mat3<S> axisRotation(const Vec3<S>& axis, int axis_index, const S& angle) {
  using std::cos;
  using std::sin;
  if (axis_index >= 0) {
    Mat3<S> R;
    multiplyByAxisRotation<S>(Mat3<S>::Identity(), axis_index, cos(angle), sin(angle), R);
    return R;
  }
  return axisAngleRotation<S>(axis, angle);
}

template <typename S>
inline bool isGeometric(const CustomAxis<S>& a) {
  return a.coordinate < 0 || a.function.kind != AxisFunction<S>::Kind::Linear;
}

}  // namespace detail

/// Poses of all bodies for coordinates q (model.numCoordinates() values) and per-group scale factors
/// `group_scales` (3 x model.numScaleGroups(), column-major: sx, sy, sz of group 0, then group 1...; nullptr for
/// all ones). Fills data.world_from_body, data.body_scale and data.joint_geometric_offset.
template <typename S>
void forwardKinematics(const Model<S>& model, Data<S>& data, const S* q, const S* group_scales = nullptr) {
  using std::cos;
  using std::sin;
  const int nb = model.numBodies();
  for (int b = 0; b < nb; ++b) {
    const int g = model.scaleGroup(b);
    if (group_scales && g >= 0)
      data.body_scale[b] = Vec3<S>(group_scales[3 * g], group_scales[3 * g + 1], group_scales[3 * g + 2]);
    else
      data.body_scale[b].setOnes();
  }
  const Transform<S> world;
  for (int b = 0; b < nb; ++b) {
    const Joint<S>& joint = model.joint(b);
    const Transform<S>& world_from_parent = joint.parent >= 0 ? data.world_from_body[joint.parent] : world;
    const bool scaled = joint.parent >= 0 && model.scaleGroup(joint.parent) >= 0;
    Transform<S>& out = data.world_from_body[b];
    Vec3<S>& geometric = data.joint_geometric_offset[b];
    geometric = joint.parent_from_joint.t;
    // Joint origin in the parent frame (scaled placement).
    Vec3<S> origin = scaled ? Vec3<S>(geometric.cwiseProduct(data.body_scale[joint.parent])) : geometric;
    switch (joint.type) {
      case JointType::Fixed: {
        out.R.noalias() = world_from_parent.R * joint.parent_from_joint.R;
        break;
      }
      case JointType::Revolute: {
        const S angle = joint.motion_function.evaluate(q[joint.coordinate]);
        const S c = cos(angle), s = sin(angle);
        if (joint.axis_index >= 0) {
          if (joint.placement_rotation_identity) {
            detail::multiplyByAxisRotation<S>(world_from_parent.R, joint.axis_index, c, s, out.R);
          } else {
            Mat3<S> world_from_joint;
            world_from_joint.noalias() = world_from_parent.R * joint.parent_from_joint.R;
            detail::multiplyByAxisRotation<S>(world_from_joint, joint.axis_index, c, s, out.R);
          }
        } else {
          out.R.noalias() = world_from_parent.R * (joint.parent_from_joint.R * axisAngleRotation<S>(joint.axis, angle));
        }
        break;
      }
      case JointType::Prismatic: {
        const S d = joint.motion_function.evaluate(q[joint.coordinate]);
        out.R.noalias() = world_from_parent.R * joint.parent_from_joint.R;
        origin.noalias() += joint.parent_from_joint.R * (joint.axis * d);
        break;
      }
      case JointType::Floating:
      case JointType::Custom: {
        Vec3<S> free_part = Vec3<S>::Zero(), geometric_part = Vec3<S>::Zero();
        for (const auto& a : joint.translations) {
          const S d = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0));
          (detail::isGeometric(a) ? geometric_part : free_part) += a.axis * d;
        }
        const Vec3<S> geometric_in_parent = joint.parent_from_joint.R * geometric_part;
        geometric += geometric_in_parent;
        origin += scaled ? Vec3<S>(geometric_in_parent.cwiseProduct(data.body_scale[joint.parent]))
                         : geometric_in_parent;
        origin.noalias() += joint.parent_from_joint.R * free_part;
        Mat3<S> R = world_from_parent.R * joint.parent_from_joint.R;
        for (const auto& a : joint.rotations) {
          if (a.coordinate < 0 && a.function.kind == AxisFunction<S>::Kind::Constant && a.function.offset == S(0))
            continue;
          const S angle = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0));
          R = R * axisAngleRotation<S>(a.axis, angle);
        }
        out.R = R;
        break;
      }
    }
    out.t.noalias() = world_from_parent.R * origin;
    out.t += world_from_parent.t;
  }
}

/// World positions of all model markers after forwardKinematics: p = world_from_body * (s_body .* offset).
/// `offsets` (3 x markers, column-major) replaces the model's marker offsets when not null.
template <typename S>
void computeMarkerPositions(const Model<S>& model, Data<S>& data, const S* offsets = nullptr) {
  const int nm = model.numMarkers();
  for (int m = 0; m < nm; ++m) {
    const Marker<S>& marker = model.marker(m);
    const Transform<S>& pose = data.world_from_body[marker.body];
    const Vec3<S> offset = offsets ? Vec3<S>(offsets[3 * m], offsets[3 * m + 1], offsets[3 * m + 2]) : marker.offset;
    data.marker_positions.col(m).noalias() = pose.R * offset.cwiseProduct(data.body_scale[marker.body]);
    data.marker_positions.col(m) += pose.t;
  }
}

/// forwardKinematics followed by computeMarkerPositions.
template <typename S>
void computeMarkers(const Model<S>& model, Data<S>& data, const S* q, const S* group_scales = nullptr,
                    const S* offsets = nullptr) {
  forwardKinematics(model, data, q, group_scales);
  computeMarkerPositions(model, data, offsets);
}

/// The spatial Jacobian columns of every dof (data.dof_angular, data.dof_linear) for the pose of the last
/// forwardKinematics call with the same q. A revolute dof about world axis w through world point o has columns
/// (f' w, -f' w x o); a translation along world axis a has (0, f' a) (f' the derivative of the axis function).
template <typename S>
void computeDofColumns(const Model<S>& model, Data<S>& data, const S* q) {
  using std::cos;
  using std::sin;
  const Transform<S> world;
  for (int b = 0; b < model.numBodies(); ++b) {
    const int first = model.firstDof(b), count = model.numJointDofs(b);
    if (count == 0) continue;
    const Joint<S>& joint = model.joint(b);
    const Transform<S>& pose = data.world_from_body[b];
    if (joint.type == JointType::Revolute || joint.type == JointType::Prismatic) {
      S derivative;
      joint.motion_function.evaluate(q[joint.coordinate], &derivative);
      // The axis is fixed in the child frame (a rotation leaves its own axis unchanged).
      const Vec3<S> axis_in_world = pose.R * (joint.axis * derivative);
      if (joint.type == JointType::Revolute) {
        data.dof_angular[first] = axis_in_world;
        data.dof_linear[first] = -axis_in_world.cross(pose.t);
      } else {
        data.dof_angular[first].setZero();
        data.dof_linear[first] = axis_in_world;
      }
      continue;
    }
    // Custom / floating: rotations happen about the child origin after the translations.
    const Transform<S>& world_from_parent = joint.parent >= 0 ? data.world_from_body[joint.parent] : world;
    const bool scaled = joint.parent >= 0 && model.scaleGroup(joint.parent) >= 0;
    const Mat3<S> world_from_joint = world_from_parent.R * joint.parent_from_joint.R;
    for (int k = 0; k < count; ++k) {
      data.dof_angular[first + k].setZero();
      data.dof_linear[first + k].setZero();
    }
    auto dofOf = [&](int coordinate) {
      for (int k = 0; k < count; ++k)
        if (model.dofs()[first + k].coordinate == coordinate) return first + k;
      return -1;
    };
    for (const auto& a : joint.translations) {
      if (a.coordinate < 0) continue;
      S derivative;
      a.function.evaluate(q[a.coordinate], &derivative);
      Vec3<S> direction = joint.parent_from_joint.R * a.axis;
      if (scaled && detail::isGeometric(a)) direction = direction.cwiseProduct(data.body_scale[joint.parent]);
      data.dof_linear[dofOf(a.coordinate)] += world_from_parent.R * (direction * derivative);
    }
    Mat3<S> R = world_from_joint;
    for (const auto& a : joint.rotations) {
      const S angle = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0));
      if (a.coordinate >= 0) {
        S derivative;
        a.function.evaluate(q[a.coordinate], &derivative);
        const Vec3<S> w = R * (a.axis * derivative);
        const int dof = dofOf(a.coordinate);
        data.dof_angular[dof] += w;
        data.dof_linear[dof] -= w.cross(pose.t);
      }
      R = R * axisAngleRotation<S>(a.axis, angle);
    }
  }
}

/// Compact Jacobians of all marker positions with respect to q, into data.marker_jacobian (see Data). Requires
/// forwardKinematics and computeMarkerPositions for the same q (and scales, offsets). Each column is
/// dof_linear + dof_angular x p summed over the dofs of that coordinate on the marker's path.
template <typename S>
void computeMarkerJacobians(const Model<S>& model, Data<S>& data, const S* q) {
  computeDofColumns(model, data, q);
  const int nm = model.numMarkers();
  for (int m = 0; m < nm; ++m) {
    const Vec3<S> p = data.marker_positions.col(m);
    const int offset = model.markerJacobianOffset(m);
    for (const SupportEntry& e : model.supportDofs(model.marker(m).body)) {
      const Vec3<S> column = data.dof_linear[e.dof] + data.dof_angular[e.dof].cross(p);
      if (e.first)
        data.marker_jacobian.col(offset + e.column) = column;
      else
        data.marker_jacobian.col(offset + e.column) += column;
    }
  }
}

/// Dense 3 x numCoordinates Jacobian of marker m from the compact one (zeros off the marker's support path).
template <typename S>
Eigen::Matrix<S, 3, Eigen::Dynamic> denseMarkerJacobian(const Model<S>& model, const Data<S>& data, int marker) {
  Eigen::Matrix<S, 3, Eigen::Dynamic> J = Eigen::Matrix<S, 3, Eigen::Dynamic>::Zero(3, model.numCoordinates());
  const auto& coords = model.supportCoordinates(model.marker(marker).body);
  const int offset = model.markerJacobianOffset(marker);
  for (std::size_t i = 0; i < coords.size(); ++i) J.col(coords[i]) = data.marker_jacobian.col(offset + i);
  return J;
}

/// d(marker m)/d(its offset) = R_body diag(s_body) (3 x 3), after forwardKinematics.
template <typename S>
Mat3<S> markerOffsetJacobian(const Model<S>& model, const Data<S>& data, int marker) {
  const int b = model.marker(marker).body;
  return data.world_from_body[b].R * data.body_scale[b].asDiagonal();
}

/// d(marker m)/d(group scales), 3 x (3 numScaleGroups) in the layout of forwardKinematics' `group_scales`, after
/// forwardKinematics (and the same offsets as computeMarkerPositions: `offsets` may be null for the model's).
/// A body's scale moves its markers (R_b diag(offset)) and the origins of its child joints on the path
/// (R_parent diag(joint_geometric_offset)), carrying everything below them along.
template <typename S>
void markerScaleJacobian(const Model<S>& model, const Data<S>& data, int marker,
                         Eigen::Matrix<S, 3, Eigen::Dynamic>& J, const S* offsets = nullptr) {
  J.resize(3, 3 * model.numScaleGroups());
  J.setZero();
  const Marker<S>& mk = model.marker(marker);
  const Vec3<S> offset =
      offsets ? Vec3<S>(offsets[3 * marker], offsets[3 * marker + 1], offsets[3 * marker + 2]) : mk.offset;
  int g = model.scaleGroup(mk.body);
  if (g >= 0) J.template middleCols<3>(3 * g) += data.world_from_body[mk.body].R * offset.asDiagonal();
  for (int b = mk.body; b >= 0; b = model.joint(b).parent) {
    const int parent = model.joint(b).parent;
    if (parent < 0) break;
    g = model.scaleGroup(parent);
    if (g < 0) continue;
    J.template middleCols<3>(3 * g) +=
        data.world_from_body[parent].R * data.joint_geometric_offset[b].asDiagonal();
  }
}

}  // namespace mmc::kinematics
