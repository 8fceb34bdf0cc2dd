// Forward kinematics: body poses, marker positions, and analytic Jacobians of marker positions with respect to the
// coordinates, the body scales and the marker offsets. Free functions over (Model, Data), templated on the scalar.
#pragma once

#include <mmc/core/sincos.hpp>
#include <mmc/kinematics/data.hpp>
#include <mmc/kinematics/model.hpp>

#include <cmath>

namespace mmc::kinematics {

namespace detail {

/// M * Rot(unit axis k, angle) for an axis-aligned rotation: only two columns change.
/// out = A * B for 3x3 matrices, written out so that it inlines into the joint loop (Eigen's fixed-size product is
/// called out of line there) and the compiler schedules the 27 multiply-adds freely. `out` must not alias A or B.
template <typename S>
inline void multiply3(const Mat3<S>& A, const Mat3<S>& B, Mat3<S>& out) {
  for (int j = 0; j < 3; ++j) {
    const S b0 = B(0, j), b1 = B(1, j), b2 = B(2, j);
    out(0, j) = A(0, 0) * b0 + A(0, 1) * b1 + A(0, 2) * b2;
    out(1, j) = A(1, 0) * b0 + A(1, 1) * b1 + A(1, 2) * b2;
    out(2, j) = A(2, 0) * b0 + A(2, 1) * b1 + A(2, 2) * b2;
  }
}

/// out = A * v + t (3x3 times 3-vector plus 3-vector); `out` must not alias v or t.
template <typename S>
inline void multiplyAdd3(const Mat3<S>& A, const Vec3<S>& v, const Vec3<S>& t, Vec3<S>& out) {
  out(0) = A(0, 0) * v(0) + A(0, 1) * v(1) + A(0, 2) * v(2) + t(0);
  out(1) = A(1, 0) * v(0) + A(1, 1) * v(1) + A(1, 2) * v(2) + t(1);
  out(2) = A(2, 0) * v(0) + A(2, 1) * v(1) + A(2, 2) * v(2) + t(2);
}

/// M * Rot(unit axis K, angle) for an axis-aligned rotation: only two columns change.
template <int K, typename S>
inline void multiplyByAxisRotationFixed(const Mat3<S>& M, const S& c, const S& s, Mat3<S>& out) {
  constexpr int i = (K + 1) % 3, j = (K + 2) % 3;
  out.col(K) = M.col(K);
  out.col(i) = c * M.col(i) + s * M.col(j);
  out.col(j) = c * M.col(j) - s * M.col(i);
}

template <typename S>
inline void multiplyByAxisRotation(const Mat3<S>& M, int k, const S& c, const S& s, Mat3<S>& out) {
  if (k == 0)
    multiplyByAxisRotationFixed<0>(M, c, s, out);
  else if (k == 1)
    multiplyByAxisRotationFixed<1>(M, c, s, out);
  else
    multiplyByAxisRotationFixed<2>(M, c, s, out);
}

/// 0, 1 or 2 when the unit axis is +X, +Y or +Z exactly; -1 otherwise.
template <typename S>
inline int alignedAxis(const Vec3<S>& a) {
  for (int k = 0; k < 3; ++k)
    if (a == Vec3<S>::Unit(k)) return k;
  return -1;
}

/// The scalar factor |a| . s of a scaled custom translation along unit axis a (OpenSim's SpatialTransform::scale).
template <typename S>
inline S translationScale(const Vec3<S>& a, const Vec3<S>& s) {
  using std::abs;
  return abs(a.x()) * s.x() + abs(a.y()) * s.y() + abs(a.z()) * s.z();
}

/// Child placement: world_from_child = world_from_joint * inverse(child_from_joint) with the child offset scaled by
/// the child's factors: R_child = R_joint R_MB, t_child = t_joint - R_child (s_child .* p_BM). In place.
template <typename S>
inline void placeChild(const FkStep<S>& f, const Vec3<S>& child_scale, Transform<S>& pose) {
  if (!f.child_rotation_identity) {
    const Mat3<S> world_from_joint = pose.R;
    multiply3(world_from_joint, f.joint_from_child_R, pose.R);
  }
  if (!f.child_translation_zero) {
    const Vec3<S> offset = f.child_offset.cwiseProduct(child_scale);
    Vec3<S> rotated;
    const Vec3<S> zero = Vec3<S>::Zero();
    multiplyAdd3(pose.R, offset, zero, rotated);
    pose.t -= rotated;
  }
}

/// The joint frame's pose in the world from the child's (the inverse of placeChild).
template <typename S>
inline Transform<S> worldFromJoint(const Joint<S>& joint, const Transform<S>& child_pose, const Vec3<S>& child_scale) {
  if (!joint.child_placed) return child_pose;
  Transform<S> out;
  out.R = child_pose.R * joint.child_from_joint.R;
  out.t = child_pose.t + child_pose.R * joint.child_from_joint.t.cwiseProduct(child_scale);
  return out;
}

}  // namespace detail

/// Poses of all bodies for coordinates q (model.numCoordinates() values) and per-group scale factors
/// `group_scales` (3 x model.numScaleGroups(), column-major: sx, sy, sz of group 0, then group 1...; nullptr for
/// all ones). Fills data.world_from_body, data.body_scale and data.joint_geometric_offset. One flat loop over the
/// joints in topological order (world_from_child = world_from_parent * parent_from_child); revolute sines and
/// cosines are computed first in one vectorised batch.
template <typename S>
void forwardKinematics(const Model<S>& model, Data<S>& data, const S* q, const S* group_scales = nullptr) {
  check(data.fits(model), "forwardKinematics", "the Data was built for another model (", data.num_bodies,
        " bodies, ", data.num_markers, " markers; the model has ", model.numBodies(), ", ", model.numMarkers(), ")");
  const int nb = model.numBodies();
  const std::vector<FkStep<S>>& steps = model.fkSteps();
  for (int b = 0; b < nb; ++b) {
    const int g = model.scaleGroup(b);
    if (group_scales && g >= 0)
      data.body_scale[b] = Vec3<S>(group_scales[3 * g], group_scales[3 * g + 1], group_scales[3 * g + 2]);
    else
      data.body_scale[b].setOnes();
  }
  // Joint values (angles of revolute joints, displacements of prismatic ones) first, so that the sines and cosines
  // are computed in one vectorised batch.
  for (int b = 0; b < nb; ++b) {
    const FkStep<S>& f = steps[b];
    if (f.kind == FkStep<S>::kFixed || f.kind == FkStep<S>::kGeneral) continue;
    const S value = f.linear_motion ? S(f.slope * q[f.coordinate] + f.offset)
                                    : model.joint(b).motion_function.evaluate(q[f.coordinate]);
    data.joint_value[b] = value;
    if (f.trig_index >= 0) data.revolute_angle[f.trig_index] = value;
  }
  sinCosBatch(data.revolute_angle.data(), data.joint_sin.data(), data.joint_cos.data(), model.numRevoluteJoints());
  const Transform<S> world;
  const int* order = model.fkOrder().data();
  for (int i = 0; i < nb; ++i) {
    const int b = order[i];
    const FkStep<S>& f = steps[b];
    const Transform<S>& world_from_parent = f.parent >= 0 ? data.world_from_body[f.parent] : world;
    Transform<S>& out = data.world_from_body[b];
    data.joint_geometric_offset[b] = f.t;
    const int trig = f.trig_index;
    switch (f.kind) {
      case FkStep<S>::kFixed:
        if (f.rotation_identity)
          out.R = world_from_parent.R;
        else
          detail::multiply3(world_from_parent.R, f.R, out.R);
        break;
      case FkStep<S>::kRevoluteAligned:
        detail::multiplyByAxisRotation<S>(world_from_parent.R, f.axis, data.joint_cos[trig], data.joint_sin[trig],
                                          out.R);
        break;
      case FkStep<S>::kRevoluteAlignedPlaced: {
        Mat3<S> world_from_joint;
        detail::multiply3(world_from_parent.R, f.R, world_from_joint);
        detail::multiplyByAxisRotation<S>(world_from_joint, f.axis, data.joint_cos[trig], data.joint_sin[trig], out.R);
        break;
      }
      case FkStep<S>::kRevoluteGeneral: {
        const Mat3<S> parent_from_child = f.R + data.joint_sin[trig] * f.RK + (S(1) - data.joint_cos[trig]) * f.RKK;
        detail::multiply3(world_from_parent.R, parent_from_child, out.R);
        break;
      }
      default:
        break;
    }
    if (f.zero_translation) {  // revolute or fixed joint at the parent's origin
      out.t = world_from_parent.t;
      if (f.child_placed) detail::placeChild(f, data.body_scale[b], out);
      continue;
    }
    // Joint origin in the parent frame (scaled placement).
    Vec3<S> origin = f.parent_scaled ? Vec3<S>(f.t.cwiseProduct(data.body_scale[f.parent])) : f.t;
    switch (f.kind) {
      case FkStep<S>::kPrismatic:
        if (f.rotation_identity)
          out.R = world_from_parent.R;
        else
          detail::multiply3(world_from_parent.R, f.R, out.R);
        origin.noalias() += f.R * (f.axis_vector * data.joint_value[b]);
        break;
      case FkStep<S>::kGeneral: {
        const Joint<S>& joint = model.joint(b);
        Vec3<S> translation = Vec3<S>::Zero();
        Mat3<S> scale_jacobian = Mat3<S>::Zero();  // d(translation)/d(s_parent), joint frame
        for (const auto& a : joint.translations) {
          if (a.coordinate < 0 && a.function.kind == AxisFunction<S>::Kind::Constant && a.function.offset == S(0))
            continue;  // an unused axis (most of OpenSim's rotational joints)
          const S d = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0));
          if (f.parent_scaled && a.scales()) {
            const Vec3<S> along = a.axis * d;
            translation += along * detail::translationScale(a.axis, data.body_scale[f.parent]);
            scale_jacobian += along * a.axis.cwiseAbs().transpose();
          } else {
            translation += a.axis * d;
          }
        }
        if (f.parent_scaled) data.joint_translation_scale[b] = f.R * scale_jacobian;
        origin.noalias() += f.R * translation;
        Mat3<S> R;
        detail::multiply3(world_from_parent.R, f.R, R);
        for (const auto& a : joint.rotations) {
          if (a.coordinate < 0 && a.function.kind == AxisFunction<S>::Kind::Constant && a.function.offset == S(0))
            continue;
          const S angle = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0));
          const int k = detail::alignedAxis(a.axis);
          if (k >= 0) {  // OpenSim's axes are mostly +X, +Y or +Z: two columns change
            using std::cos;
            using std::sin;
            const Mat3<S> before = R;
            detail::multiplyByAxisRotation<S>(before, k, cos(angle), sin(angle), R);
          } else {
            R = R * axisAngleRotation<S>(a.axis, angle);
          }
        }
        out.R = R;
        break;
      }
      default:
        break;
    }
    detail::multiplyAdd3(world_from_parent.R, origin, world_from_parent.t, out.t);
    if (f.child_placed) detail::placeChild(f, data.body_scale[b], out);
  }
}

/// World positions of all model markers after forwardKinematics: p = world_from_body * (s_body .* offset).
/// `offsets` (3 x markers, column-major) replaces the model's marker offsets when not null.
template <typename S>
void computeMarkerPositions(const Model<S>& model, Data<S>& data, const S* offsets = nullptr) {
  check(data.fits(model), "computeMarkerPositions", "the Data was built for another model");
  const int nm = model.numMarkers();
  const int* bodies = model.markerBodies().data();
  const S* model_offsets = model.markerOffsets().data();
  const S* use = offsets ? offsets : model_offsets;
  for (int m = 0; m < nm; ++m) {
    const int b = bodies[m];
    const Transform<S>& pose = data.world_from_body[b];
    const Vec3<S>& s = data.body_scale[b];
    const Vec3<S> scaled(use[3 * m] * s.x(), use[3 * m + 1] * s.y(), use[3 * m + 2] * s.z());
    data.marker_positions.col(m).noalias() = pose.R * scaled;
    data.marker_positions.col(m) += pose.t;
  }
}

/// forwardKinematics followed by computeMarkerPositions. The raw pointers hold model.numCoordinates() coordinates,
/// 3 model.numScaleGroups() scales and 3 model.numMarkers() offsets; the Eigen overload checks these sizes.
template <typename S>
void computeMarkers(const Model<S>& model, Data<S>& data, const S* q, const S* group_scales = nullptr,
                    const S* offsets = nullptr) {
  forwardKinematics(model, data, q, group_scales);
  computeMarkerPositions(model, data, offsets);
}

/// computeMarkers with size-checked Eigen arguments; empty `group_scales` / `offsets` mean ones / the model's.
template <typename S>
void computeMarkers(const Model<S>& model, Data<S>& data, const VecX<S>& q, const VecX<S>& group_scales = VecX<S>(),
                    const Eigen::Matrix<S, 3, Eigen::Dynamic>& offsets = Eigen::Matrix<S, 3, Eigen::Dynamic>()) {
  check(q.size() == model.numCoordinates(), "computeMarkers", "expected ", model.numCoordinates(),
        " coordinates, got ", q.size());
  check(group_scales.size() == 0 || group_scales.size() == 3 * model.numScaleGroups(), "computeMarkers",
        "expected ", 3 * model.numScaleGroups(), " scale factors (3 per scale group), got ", group_scales.size());
  check(offsets.cols() == 0 || offsets.cols() == model.numMarkers(), "computeMarkers", "expected offsets for ",
        model.numMarkers(), " markers, got ", offsets.cols());
  computeMarkers(model, data, q.data(), group_scales.size() ? group_scales.data() : nullptr,
                 offsets.cols() ? offsets.data() : nullptr);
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
    // The joint frame's pose (the child's unless the child frame is offset from it; no copy then).
    Transform<S> placed;
    const Transform<S>* joint_pose = &data.world_from_body[b];
    if (joint.child_placed) {
      placed = detail::worldFromJoint(joint, data.world_from_body[b], data.body_scale[b]);
      joint_pose = &placed;
    }
    const Transform<S>& pose = *joint_pose;
    if (joint.type == JointType::Revolute || joint.type == JointType::Prismatic) {
      S derivative;
      joint.motion_function.evaluate(q[joint.coordinate], &derivative);
      // The axis is fixed in the moved joint frame (a rotation leaves its own axis unchanged).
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
      if (scaled && a.scales()) direction *= detail::translationScale(a.axis, data.body_scale[joint.parent]);
      data.dof_linear[dofOf(a.coordinate)] += world_from_parent.R * (direction * derivative);
    }
    Mat3<S> R = world_from_joint;
    for (std::size_t k = 0; k < joint.rotations.size(); ++k) {
      const auto& a = joint.rotations[k];
      if (a.coordinate < 0 && a.function.kind == AxisFunction<S>::Kind::Constant && a.function.offset == S(0))
        continue;  // an unused axis
      S derivative = S(0);
      const S angle = a.function.evaluate(a.coordinate >= 0 ? q[a.coordinate] : S(0), &derivative);
      if (a.coordinate >= 0) {
        const Vec3<S> w = R * (a.axis * derivative);
        const int dof = dofOf(a.coordinate);
        data.dof_angular[dof] += w;
        data.dof_linear[dof] -= w.cross(pose.t);
      }
      if (k + 1 == joint.rotations.size()) break;  // the last rotation moves no later axis
      const int aligned = detail::alignedAxis(a.axis);
      if (aligned >= 0) {
        using std::cos;
        using std::sin;
        const Mat3<S> before = R;
        detail::multiplyByAxisRotation<S>(before, aligned, cos(angle), sin(angle), R);
      } else {
        R = R * axisAngleRotation<S>(a.axis, angle);
      }
    }
  }
}

/// The spatial Jacobian columns of every body that carries markers (data.body_angular, data.body_linear: one column
/// per coordinate of Model::supportCoordinates(body)) for the pose of the last forwardKinematics call with the same
/// q. A point p fixed on body b moves by body_linear + body_angular x p per unit coordinate rate, so the Jacobian of
/// any point on the body follows without the per-marker blocks (what per-body sums of marker terms use).
template <typename S>
void computeBodyJacobians(const Model<S>& model, Data<S>& data, const S* q) {
  check(data.fits(model), "computeBodyJacobians", "the Data was built for another model");
  computeDofColumns(model, data, q);
  // Per body with markers, its support columns (angular W and linear V, one per coordinate on its path); then
  // each marker's block is V - [p]x W, one small dense product.
  for (int b : model.bodiesWithMarkers()) {
    auto& W = data.body_angular[b];
    auto& V = data.body_linear[b];
    for (const SupportEntry& e : model.supportDofs(b)) {
      if (e.first) {
        W.col(e.column) = data.dof_angular[e.dof];
        V.col(e.column) = data.dof_linear[e.dof];
      } else {
        W.col(e.column) += data.dof_angular[e.dof];
        V.col(e.column) += data.dof_linear[e.dof];
      }
    }
  }
}

/// Compact Jacobians of all marker positions with respect to q, into data.marker_jacobian (see Data). Requires
/// forwardKinematics and computeMarkerPositions for the same q (and scales, offsets): q is passed again for the
/// derivatives of the axis functions and must be the same array. Each column is
/// dof_linear + dof_angular x p summed over the dofs of that coordinate on the marker's path.
template <typename S>
void computeMarkerJacobians(const Model<S>& model, Data<S>& data, const S* q) {
  computeBodyJacobians(model, data, q);
  const int nm = model.numMarkers();
  for (int m = 0; m < nm; ++m) {
    const int b = model.markerBodies()[m];
    const S px = data.marker_positions(0, m), py = data.marker_positions(1, m), pz = data.marker_positions(2, m);
    const int k = static_cast<int>(data.body_angular[b].cols());
    const S* W = data.body_angular[b].data();
    const S* V = data.body_linear[b].data();
    S* J = data.marker_jacobian.data() + 3 * model.markerJacobianOffset(m);
    for (int c = 0; c < 3 * k; c += 3) {  // J = V + W x p, column by column
      J[c] = V[c] + W[c + 1] * pz - W[c + 2] * py;
      J[c + 1] = V[c + 1] + W[c + 2] * px - W[c] * pz;
      J[c + 2] = V[c + 2] + W[c] * py - W[c + 1] * px;
    }
  }
}

/// Dense 3 x numCoordinates Jacobian of marker m from the compact one (zeros off the marker's support path).
/// Allocates its result: for inspection and tests, not for hot loops.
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
/// A body's scale moves its markers (R_b diag(offset)), the origins of its child joints on the path
/// (R_parent (diag(joint_geometric_offset) + joint_translation_scale)) and, where the body's frame is offset from
/// its joint frame, its own origin (-R_b diag(p_BM)); each carries everything below it along.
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
  const std::vector<FkStep<S>>& steps = model.fkSteps();
  for (int b = mk.body; b >= 0; b = model.joint(b).parent) {
    const FkStep<S>& f = steps[b];
    if (f.child_placed && !f.child_translation_zero && (g = model.scaleGroup(b)) >= 0)
      J.template middleCols<3>(3 * g) -= data.world_from_body[b].R * f.child_offset.asDiagonal();
    const int parent = model.joint(b).parent;
    if (parent < 0) break;
    g = model.scaleGroup(parent);
    if (g < 0) continue;
    if (f.kind == FkStep<S>::kGeneral)
      J.template middleCols<3>(3 * g) +=
          data.world_from_body[parent].R *
          (Mat3<S>(data.joint_geometric_offset[b].asDiagonal()) + data.joint_translation_scale[b]);
    else
      J.template middleCols<3>(3 * g) +=
          data.world_from_body[parent].R * data.joint_geometric_offset[b].asDiagonal();
  }
}

}  // namespace mmc::kinematics
