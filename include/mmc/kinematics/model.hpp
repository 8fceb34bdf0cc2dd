// kinematics::Model: the immutable description of an articulated body tree (bodies, joints, coordinates, markers,
// scale groups), templated on the scalar so it can be cast once to ceres::Jet for automatic differentiation.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/scalar.hpp>
#include <mmc/kinematics/axis_function.hpp>
#include <mmc/kinematics/transform.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace mmc::kinematics {

/// How a joint moves its child body relative to the joint frame.
/// Floating is a Custom joint with three linear translations (x, y, z) followed by three body-fixed rotations
/// (about x, then y, then z) on six consecutive coordinates.
enum class JointType { Fixed, Revolute, Prismatic, Floating, Custom };

inline const char* toString(JointType type) {
  switch (type) {
    case JointType::Fixed: return "fixed";
    case JointType::Revolute: return "revolute";
    case JointType::Prismatic: return "prismatic";
    case JointType::Floating: return "floating";
    case JointType::Custom: return "custom";
  }
  return "?";
}

/// One transform axis of a custom joint: a rotation about, or a translation along, `axis` (unit, in the joint
/// frame) by `function(q[coordinate])`; coordinate -1 means the function is a constant.
template <typename S>
struct CustomAxis {
  Vec3<S> axis = Vec3<S>::UnitX();
  int coordinate = -1;
  AxisFunction<S> function = AxisFunction<S>::constant(S(0));
  /// A translation that never scales although its function is not the identity (an OpenSim axis whose own function
  /// was LinearFunction(1, 0) of a coordinate that a coupler later expressed through another one).
  bool never_scaled = false;

  /// Whether a translation along this axis scales with the parent body: every function except the identity of a
  /// coordinate, which is a degree of freedom (OpenSim's SpatialTransform::scale).
  bool scales() const { return !never_scaled && (coordinate < 0 || !function.isIdentity()); }

  template <typename T>
  CustomAxis<T> cast() const {
    return {axis.template cast<T>(), coordinate, function.template cast<T>(), never_scaled};
  }
};

/// A joint connects body i (its child, same index) to its parent body. The child frame is
///   parent_from_child = parent_from_joint * motion(q) * inverse(child_from_joint),
/// where parent_from_joint is the joint's placement in the parent body (OpenSim's parent offset frame X_PF),
/// child_from_joint its placement in the child body (OpenSim's child offset frame X_BM; the identity for URDF, whose
/// child frame is the joint frame) and motion(q) is
///   fixed: identity; revolute: rotation about `axis` by motion_function(q[coordinate]);
///   prismatic: translation along `axis` by motion_function(q[coordinate]);
///   custom / floating: [R1 R2 R3, p] with R_k = rotation about rotations[k].axis by its function (body-fixed,
///   successive, as OpenSim's CustomJoint) and p = sum_k translations[k].function * translations[k].axis
///   (in the joint frame), i.e. translate first, then rotate.
/// Scaling, as OpenSim's ScaleTool: the parent body's scale s_p (per axis of the parent body frame) scales the
/// placement translation component-wise (OffsetFrame::scale); the child body's scale s_c scales the child
/// placement's translation component-wise in the child frame; a custom translation whose function is not the
/// identity of a coordinate (a constant, a spline, a polynomial of the knee angle: geometry) is multiplied by the
/// scalar |axis| . s_p (SpatialTransform::scale: the absolute axis components dotted with the parent's factors);
/// identity translations (pelvis_tx) are coordinates and prismatic joints are not scaled.
/// A mimic joint (URDF) is a revolute or prismatic joint whose motion_function is linear in another coordinate.
template <typename S>
struct Joint {
  std::string name;
  JointType type = JointType::Fixed;
  int parent = -1;  ///< parent body index, -1 for the world
  Transform<S> parent_from_joint;
  Transform<S> child_from_joint;  ///< identity unless the child frame is offset from the joint frame (OpenSim)
  Vec3<S> axis = Vec3<S>::UnitZ();  ///< revolute / prismatic axis (unit, joint frame)
  int coordinate = -1;              ///< revolute / prismatic: the driving coordinate
  AxisFunction<S> motion_function = AxisFunction<S>::identity();
  std::array<CustomAxis<S>, 3> rotations;     ///< custom / floating
  std::array<CustomAxis<S>, 3> translations;  ///< custom / floating

  // Derived, for fast paths.
  int axis_index = -1;                     ///< 0, 1, 2 when `axis` is +X, +Y, +Z; -1 otherwise
  bool placement_rotation_identity = false;
  bool child_placed = false;  ///< child_from_joint is not the identity
  /// Revolute about a general axis: parent_from_joint.R * Rot(axis, angle) = R + sin(angle) RK + (1 - cos) RKK
  /// (Rodrigues' formula with K = [axis]x), precomputed so that a joint costs two scaled matrix sums.
  Mat3<S> placement_times_K = Mat3<S>::Zero();
  Mat3<S> placement_times_KK = Mat3<S>::Zero();

  static Joint fixed(const Transform<S>& parent_from_joint) {
    Joint j;
    j.type = JointType::Fixed;
    j.parent_from_joint = parent_from_joint;
    return j;
  }
  static Joint revolute(const Transform<S>& parent_from_joint, const Vec3<S>& axis, int coordinate,
                        const AxisFunction<S>& motion = AxisFunction<S>::identity()) {
    Joint j;
    j.type = JointType::Revolute;
    j.parent_from_joint = parent_from_joint;
    j.axis = axis;
    j.coordinate = coordinate;
    j.motion_function = motion;
    return j;
  }
  static Joint prismatic(const Transform<S>& parent_from_joint, const Vec3<S>& axis, int coordinate,
                         const AxisFunction<S>& motion = AxisFunction<S>::identity()) {
    Joint j = revolute(parent_from_joint, axis, coordinate, motion);
    j.type = JointType::Prismatic;
    return j;
  }
  /// Six coordinates starting at `first_coordinate`: tx, ty, tz (joint frame), then rx, ry, rz (body-fixed X-Y-Z).
  static Joint floating(const Transform<S>& parent_from_joint, int first_coordinate) {
    Joint j;
    j.type = JointType::Floating;
    j.parent_from_joint = parent_from_joint;
    for (int k = 0; k < 3; ++k) {
      j.translations[k] = {Vec3<S>::Unit(k), first_coordinate + k, AxisFunction<S>::identity()};
      j.rotations[k] = {Vec3<S>::Unit(k), first_coordinate + 3 + k, AxisFunction<S>::identity()};
    }
    return j;
  }
  static Joint custom(const Transform<S>& parent_from_joint, const std::array<CustomAxis<S>, 3>& rotations,
                      const std::array<CustomAxis<S>, 3>& translations) {
    Joint j;
    j.type = JointType::Custom;
    j.parent_from_joint = parent_from_joint;
    j.rotations = rotations;
    j.translations = translations;
    return j;
  }

  bool isCustom() const { return type == JointType::Custom || type == JointType::Floating; }

  template <typename T>
  Joint<T> cast() const {
    Joint<T> j;
    j.name = name;
    j.type = type;
    j.parent = parent;
    j.parent_from_joint = parent_from_joint.template cast<T>();
    j.child_from_joint = child_from_joint.template cast<T>();
    j.axis = axis.template cast<T>();
    j.coordinate = coordinate;
    j.motion_function = motion_function.template cast<T>();
    for (int k = 0; k < 3; ++k) {
      j.rotations[k] = rotations[k].template cast<T>();
      j.translations[k] = translations[k].template cast<T>();
    }
    j.axis_index = axis_index;
    j.placement_rotation_identity = placement_rotation_identity;
    j.child_placed = child_placed;
    j.placement_times_K = placement_times_K.template cast<T>();
    j.placement_times_KK = placement_times_KK.template cast<T>();
    return j;
  }
};

/// A generalised coordinate: radians for rotations, metres for translations.
template <typename S>
struct Coordinate {
  std::string name;
  S default_value = S(0);
  S lower = S(-INFINITY);
  S upper = S(INFINITY);
  bool locked = false;
  bool rotational = true;
  bool clamped = false;  ///< OpenSim's <clamped>: the range is a hard bound (URDF limits: see the loader)

  template <typename T>
  Coordinate<T> cast() const {
    return {name, T(default_value), T(lower), T(upper), locked, rotational, clamped};
  }
};

/// Anatomical markers sit on bony landmarks or are joint centres; tracking markers sit on soft tissue.
enum class MarkerKind { Anatomical, Tracking };

inline const char* toString(MarkerKind kind) { return kind == MarkerKind::Anatomical ? "anatomical" : "tracking"; }

/// A point fixed on a body: `offset` is in the body frame (metres, before scaling).
template <typename S>
struct Marker {
  std::string name;
  int body = -1;
  Vec3<S> offset = Vec3<S>::Zero();
  MarkerKind kind = MarkerKind::Anatomical;
  S weight = S(1);

  template <typename T>
  Marker<T> cast() const {
    return {name, body, offset.template cast<T>(), kind, T(weight)};
  }
};

/// One (joint, coordinate) pair: a column of the joint Jacobian. A custom joint whose axes are all driven by one
/// coordinate (the knee) has one dof; a floating joint has six.
struct Dof {
  int joint = -1;
  int coordinate = -1;
};

/// Where a dof on a body's support path lands in that body's compact Jacobian.
struct SupportEntry {
  int dof = -1;
  int column = -1;     ///< index into Model::supportCoordinates(body)
  bool first = false;  ///< the first dof writing this column (assigns rather than accumulates)
};

/// The hot data of one joint for forward kinematics, flattened from Joint at model build (see Model::fkSteps()).
template <typename S>
struct FkStep {
  enum Kind : int {
    kFixed,
    kRevoluteAligned,        ///< axis +X/+Y/+Z, placement without rotation: two columns of the parent's rotation
    kRevoluteAlignedPlaced,  ///< axis +X/+Y/+Z with a placement rotation
    kRevoluteGeneral,        ///< any axis: Rodrigues with the precomputed placement_times_K / KK
    kPrismatic,
    kGeneral,                ///< custom and floating joints
  };
  int kind = kFixed;
  int axis = -1;
  int parent = -1;
  int coordinate = -1;
  bool parent_scaled = false;
  bool linear_motion = true;      ///< the joint value is slope q[coordinate] + offset (else Joint::motion_function)
  bool zero_translation = false;  ///< fixed or revolute with a placement without translation: child origin = parent's
  bool rotation_identity = false; ///< fixed or prismatic with a placement without rotation
  int trig_index = -1;            ///< revolute: index into Data::joint_sin / joint_cos
  bool child_placed = false;      ///< the child frame is offset from the joint frame (Joint::child_from_joint)
  bool child_rotation_identity = true;
  bool child_translation_zero = true;
  S slope = S(1), offset = S(0);
  Mat3<S> R = Mat3<S>::Identity();
  Vec3<S> t = Vec3<S>::Zero();
  Mat3<S> joint_from_child_R = Mat3<S>::Identity();  ///< R_MB = child_from_joint.R^T
  Vec3<S> child_offset = Vec3<S>::Zero();            ///< p_BM = child_from_joint.t (child frame, unscaled)
  Vec3<S> axis_vector = Vec3<S>::UnitZ();
  Mat3<S> RK = Mat3<S>::Zero(), RKK = Mat3<S>::Zero();

  template <typename T>
  FkStep<T> cast() const {
    FkStep<T> f;
    f.kind = kind;
    f.axis = axis;
    f.parent = parent;
    f.coordinate = coordinate;
    f.parent_scaled = parent_scaled;
    f.linear_motion = linear_motion;
    f.zero_translation = zero_translation;
    f.rotation_identity = rotation_identity;
    f.trig_index = trig_index;
    f.child_placed = child_placed;
    f.child_rotation_identity = child_rotation_identity;
    f.child_translation_zero = child_translation_zero;
    f.joint_from_child_R = joint_from_child_R.template cast<T>();
    f.child_offset = child_offset.template cast<T>();
    f.slope = T(slope);
    f.offset = T(offset);
    f.R = R.template cast<T>();
    f.t = t.template cast<T>();
    f.axis_vector = axis_vector.template cast<T>();
    f.RK = RK.template cast<T>();
    f.RKK = RKK.template cast<T>();
    return f;
  }
};

/// The body tree. Bodies are in topological order: body i is attached by joint i to joints[i].parent < i (or the
/// world). Build it with addCoordinate / addBody / addMarker / setScaleGroup, then treat it as immutable; evaluate it
/// with a Data and the free functions of forward_kinematics.hpp.
template <typename S>
class Model {
 public:
  using Scalar = S;

  int numBodies() const { return static_cast<int>(body_names_.size()); }
  int numCoordinates() const { return static_cast<int>(coordinates_.size()); }
  int numMarkers() const { return static_cast<int>(markers_.size()); }
  int numScaleGroups() const { return static_cast<int>(scale_group_names_.size()); }
  int numDofs() const { return static_cast<int>(dofs_.size()); }

  const std::string& bodyName(int body) const { return body_names_.at(body); }
  const Joint<S>& joint(int body) const { return joints_.at(body); }
  const std::vector<Joint<S>>& joints() const { return joints_; }
  const Coordinate<S>& coordinate(int index) const { return coordinates_.at(index); }
  const std::vector<Coordinate<S>>& coordinates() const { return coordinates_; }
  const Marker<S>& marker(int index) const { return markers_.at(index); }
  const std::vector<Marker<S>>& markers() const { return markers_; }
  const std::vector<Dof>& dofs() const { return dofs_; }
  int firstDof(int joint) const { return joint_first_dof_.at(joint); }
  int numJointDofs(int joint) const { return joint_num_dofs_.at(joint); }
  const std::string& scaleGroupName(int group) const { return scale_group_names_.at(group); }
  /// The scale group of a body, -1 when the body is not scaled (massless links, the world's children).
  int scaleGroup(int body) const { return body_scale_group_.at(body); }
  /// The distinct coordinates that move a body (those of the joints from the root to it), in path order.
  const std::vector<int>& supportCoordinates(int body) const { return support_coordinates_.at(body); }
  const std::vector<SupportEntry>& supportDofs(int body) const { return support_dofs_.at(body); }
  /// Offset of a marker's block in Data::marker_jacobian (3 x supportCoordinates(body).size() columns).
  int markerJacobianOffset(int marker) const { return marker_jacobian_offset_.at(marker); }
  int markerJacobianColumns() const { return marker_jacobian_columns_; }
  /// Per marker its body, and all marker offsets as one 3 x markers matrix (for the marker loops).
  const std::vector<int>& markerBodies() const { return marker_bodies_; }
  const Eigen::Matrix<S, 3, Eigen::Dynamic>& markerOffsets() const { return marker_offsets_; }
  /// The bodies that carry at least one marker, ascending.
  const std::vector<int>& bodiesWithMarkers() const { return bodies_with_markers_; }
  /// Flattened per-joint data that forwardKinematics loops over (rebuilt when bodies or scale groups change).
  const std::vector<FkStep<S>>& fkSteps() const { return fk_steps_; }
  /// Number of revolute joints (the size of the batched sines and cosines).
  int numRevoluteJoints() const { return num_revolute_; }
  /// The bodies by depth in the tree (a parent still comes before its child): forwardKinematics visits them in this
  /// order so that consecutive bodies are mostly siblings, not parent and child, and the processor overlaps them.
  const std::vector<int>& fkOrder() const { return fk_order_; }

  /// Index of a body / coordinate / marker / scale group by name, or -1.
  int findBody(const std::string& name) const { return find(body_names_, name); }
  int findCoordinate(const std::string& name) const {
    for (int i = 0; i < numCoordinates(); ++i)
      if (coordinates_[i].name == name) return i;
    return -1;
  }
  int findMarker(const std::string& name) const {
    for (int i = 0; i < numMarkers(); ++i)
      if (markers_[i].name == name) return i;
    return -1;
  }
  int findScaleGroup(const std::string& name) const { return find(scale_group_names_, name); }
  /// The body whose joint is named `name`, or -1.
  int findJoint(const std::string& name) const {
    for (int i = 0; i < numBodies(); ++i)
      if (joints_[i].name == name) return i;
    return -1;
  }

  /// Default coordinate values (the model's neutral pose).
  VecX<S> defaultCoordinates() const {
    VecX<S> q(numCoordinates());
    for (int i = 0; i < numCoordinates(); ++i) q[i] = coordinates_[i].default_value;
    return q;
  }

  Coordinate<S>& mutableCoordinate(int index) { return coordinates_.at(index); }

  int addCoordinate(const Coordinate<S>& coordinate) {
    using std::isnan;
    const char* where = "Model::addCoordinate";
    check(!coordinate.name.empty(), where, "a coordinate needs a name");
    check(findCoordinate(coordinate.name) < 0, where, "coordinate '", coordinate.name, "' already exists");
    check(!isnan(toDouble(coordinate.lower)) && !isnan(toDouble(coordinate.upper)), where, "coordinate '",
          coordinate.name, "': NaN limit (use -inf / +inf for none)");
    check(coordinate.lower <= coordinate.upper, where, "coordinate '", coordinate.name,
          "': lower limit above upper limit");
    check(isFiniteValue(coordinate.default_value), where, "coordinate '", coordinate.name,
          "': the default value is not finite");
    coordinates_.push_back(coordinate);
    return numCoordinates() - 1;
  }

  /// Adds body `name` attached by `joint` (whose `parent` must be an existing body or -1). Returns its index.
  int addBody(const std::string& name, Joint<S> joint) {
    const std::string where = "Model::addBody('" + name + "')";
    check(!name.empty(), "Model::addBody", "a body needs a name");
    check(findBody(name) < 0, where, "body already exists");
    check(joint.parent >= -1 && joint.parent < numBodies(), where, "parent body index ", joint.parent,
          " is not an existing body (bodies must be added parent first)");
    if (joint.name.empty()) joint.name = name + "_joint";
    auto checkCoordinate = [&](int c, bool allow_none) {
      check((allow_none && c == -1) || (c >= 0 && c < numCoordinates()), where, "joint '", joint.name,
            "' refers to coordinate ", c, " but the model has ", numCoordinates());
    };
    auto normalized = [&](Vec3<S> a) {
      using std::sqrt;
      const S n = sqrt(a.squaredNorm());
      check(n > S(1e-12), where, "joint '", joint.name, "' has a zero axis");
      return Vec3<S>(a / n);
    };
    if (joint.type == JointType::Revolute || joint.type == JointType::Prismatic) {
      checkCoordinate(joint.coordinate, false);
      joint.axis = normalized(joint.axis);
      joint.axis_index = -1;
      for (int k = 0; k < 3; ++k)
        if (joint.axis == Vec3<S>::Unit(k)) joint.axis_index = k;
      if (joint.type == JointType::Revolute && joint.motion_function.isIdentity())
        coordinates_[joint.coordinate].rotational = true;
      if (joint.type == JointType::Prismatic && joint.motion_function.isIdentity())
        coordinates_[joint.coordinate].rotational = false;
    } else if (joint.isCustom()) {
      for (auto& a : joint.rotations) {
        checkCoordinate(a.coordinate, true);
        a.axis = normalized(a.axis);
      }
      for (auto& a : joint.translations) {
        checkCoordinate(a.coordinate, true);
        a.axis = normalized(a.axis);
        if (a.coordinate >= 0 && a.function.kind == AxisFunction<S>::Kind::Linear && a.function.isIdentity())
          coordinates_[a.coordinate].rotational = false;
      }
    }
    auto checkTransform = [&](const Transform<S>& T, const char* which) {
      for (int r = 0; r < 3; ++r) {
        check(isFiniteValue(T.t[r]), where, "joint '", joint.name, "': the ", which, " translation is not finite");
        for (int c = 0; c < 3; ++c)
          check(isFiniteValue(T.R(r, c)), where, "joint '", joint.name, "': the ", which, " rotation is not finite");
      }
      const double orthonormality =
          toDouble((T.R.transpose() * T.R - Mat3<S>::Identity()).cwiseAbs().maxCoeff());
      check(orthonormality < 1e-6 && toDouble(T.R.determinant()) > 0, where, "joint '", joint.name, "': the ",
            which, " rotation is not a rotation (max |R'R - I| = ", orthonormality, ")");
    };
    checkTransform(joint.parent_from_joint, "placement");
    checkTransform(joint.child_from_joint, "child placement");
    joint.placement_rotation_identity = joint.parent_from_joint.R == Mat3<S>::Identity();
    joint.child_placed =
        !(joint.child_from_joint.R == Mat3<S>::Identity()) || !(joint.child_from_joint.t == Vec3<S>::Zero());
    if (joint.type == JointType::Revolute) {
      Mat3<S> K;
      K << S(0), -joint.axis.z(), joint.axis.y(), joint.axis.z(), S(0), -joint.axis.x(), -joint.axis.y(),
          joint.axis.x(), S(0);
      joint.placement_times_K = joint.parent_from_joint.R * K;
      joint.placement_times_KK = joint.placement_times_K * K;
    }
    body_names_.push_back(name);
    joints_.push_back(joint);
    body_scale_group_.push_back(-1);
    rebuildDerived();
    rebuildFkSteps();
    return numBodies() - 1;
  }

  int addMarker(const Marker<S>& marker) {
    const char* where = "Model::addMarker";
    check(!marker.name.empty(), where, "a marker needs a name");
    check(findMarker(marker.name) < 0, where, "marker '", marker.name, "' already exists");
    check(marker.body >= 0 && marker.body < numBodies(), where, "marker '", marker.name, "' is on body ",
          marker.body, " but the model has ", numBodies(), " bodies");
    check(isFiniteValue(marker.offset[0]) && isFiniteValue(marker.offset[1]) && isFiniteValue(marker.offset[2]),
          where, "marker '", marker.name, "': the offset is not finite");
    check(isFiniteValue(marker.weight) && marker.weight >= S(0), where, "marker '", marker.name,
          "': the weight must be finite and non-negative");
    markers_.push_back(marker);
    rebuildMarkerLayout();
    return numMarkers() - 1;
  }
  void clearMarkers() {
    markers_.clear();
    rebuildMarkerLayout();
  }

  /// Puts `bodies` (at least one) in scale group `name` (created when new). A body belongs to at most one group:
  /// a body already in another group is an error.
  int setScaleGroup(const std::string& name, const std::vector<int>& bodies) {
    const char* where = "Model::setScaleGroup";
    check(!name.empty(), where, "a scale group needs a name");
    check(!bodies.empty(), where, "scale group '", name, "' has no bodies");
    int g = findScaleGroup(name);
    for (int b : bodies) {
      check(b >= 0 && b < numBodies(), where, "scale group '", name, "': body index ", b, " does not exist");
      if (body_scale_group_[b] >= 0 && body_scale_group_[b] != g)
        throw Error(where, str("scale group '", name, "': body '", body_names_[b], "' is already in group '",
                               scale_group_names_[body_scale_group_[b]], "'"));
    }
    if (g < 0) {
      scale_group_names_.push_back(name);
      g = numScaleGroups() - 1;
    }
    for (int b : bodies) body_scale_group_[b] = g;
    rebuildFkSteps();
    return g;
  }
  /// Replaces the function of its coordinate that drives a revolute or prismatic joint (e.g. a URDF mimic joint's
  /// linear coupling by OpenSim's spline). The driving coordinate stays the same.
  void setMotionFunction(int body, const AxisFunction<S>& function) {
    const std::string where = "Model::setMotionFunction";
    check(body >= 0 && body < numBodies(), where, "body index ", body, " does not exist");
    Joint<S>& j = joints_[body];
    check(j.type == JointType::Revolute || j.type == JointType::Prismatic, where, "joint '", j.name,
          "' is ", toString(j.type), ", expected revolute or prismatic");
    check(function.kind != AxisFunction<S>::Kind::CubicSpline || function.x.size() >= 2, where, "joint '", j.name,
          "': a spline needs at least 2 knots");
    j.motion_function = function;
    rebuildFkSteps();
  }

  /// Removes all scale groups (no body is scaled).
  void clearScaleGroups() {
    scale_group_names_.clear();
    for (int& g : body_scale_group_) g = -1;
    rebuildFkSteps();
  }
  /// One scale group per body, named after it (the default for models without a scale-group file).
  void setOneScaleGroupPerBody(const std::vector<int>& bodies) {
    for (int b : bodies) {
      check(b >= 0 && b < numBodies(), "Model::setOneScaleGroupPerBody", "body index ", b, " does not exist");
      setScaleGroup(body_names_[b], {b});
    }
  }

  /// The same model with scalar type T (ceres::Jet for autodiff); cast once, not per evaluation.
  template <typename T>
  Model<T> cast() const {
    Model<T> m;
    m.body_names_ = body_names_;
    for (const auto& j : joints_) m.joints_.push_back(j.template cast<T>());
    for (const auto& c : coordinates_) m.coordinates_.push_back(c.template cast<T>());
    for (const auto& mk : markers_) m.markers_.push_back(mk.template cast<T>());
    m.scale_group_names_ = scale_group_names_;
    m.body_scale_group_ = body_scale_group_;
    m.dofs_ = dofs_;
    m.joint_first_dof_ = joint_first_dof_;
    m.joint_num_dofs_ = joint_num_dofs_;
    m.support_coordinates_ = support_coordinates_;
    m.support_dofs_ = support_dofs_;
    m.marker_jacobian_offset_ = marker_jacobian_offset_;
    m.marker_jacobian_columns_ = marker_jacobian_columns_;
    m.marker_bodies_ = marker_bodies_;
    m.marker_offsets_ = marker_offsets_.template cast<T>();
    m.bodies_with_markers_ = bodies_with_markers_;
    for (const auto& f : fk_steps_) m.fk_steps_.push_back(f.template cast<T>());
    m.num_revolute_ = num_revolute_;
    m.fk_order_ = fk_order_;
    return m;
  }

 private:
  template <typename T>
  friend class Model;

  template <typename T>
  static bool isFiniteValue(const T& v) {
    using std::isfinite;
    return isfinite(toDouble(v));
  }

  static int find(const std::vector<std::string>& names, const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int>(i);
    return -1;
  }

  // Dofs and support paths of the newest body (the others are unchanged by adding a leaf).
  void rebuildDerived() {
    const int b = numBodies() - 1;
    const Joint<S>& j = joints_[b];
    joint_first_dof_.push_back(numDofs());
    std::vector<int> coords;
    auto addCoordinate = [&](int c) {
      if (c < 0) return;
      for (int existing : coords)
        if (existing == c) return;
      coords.push_back(c);
    };
    if (j.type == JointType::Revolute || j.type == JointType::Prismatic) addCoordinate(j.coordinate);
    if (j.isCustom()) {
      for (const auto& a : j.translations) addCoordinate(a.coordinate);
      for (const auto& a : j.rotations) addCoordinate(a.coordinate);
    }
    for (int c : coords) dofs_.push_back({b, c});
    joint_num_dofs_.push_back(static_cast<int>(coords.size()));

    std::vector<int> support = j.parent >= 0 ? support_coordinates_[j.parent] : std::vector<int>();
    std::vector<SupportEntry> entries = j.parent >= 0 ? support_dofs_[j.parent] : std::vector<SupportEntry>();
    for (int k = 0; k < joint_num_dofs_[b]; ++k) {
      const int dof = joint_first_dof_[b] + k;
      const int c = dofs_[dof].coordinate;
      int column = -1;
      for (std::size_t i = 0; i < support.size(); ++i)
        if (support[i] == c) column = static_cast<int>(i);
      const bool first = column < 0;
      if (first) {
        support.push_back(c);
        column = static_cast<int>(support.size()) - 1;
      }
      entries.push_back({dof, column, first});
    }
    support_coordinates_.push_back(std::move(support));
    support_dofs_.push_back(std::move(entries));
  }

  void rebuildFkSteps() {
    fk_steps_.clear();
    num_revolute_ = 0;
    for (int b = 0; b < numBodies(); ++b) {
      const Joint<S>& j = joints_[b];
      FkStep<S> f;
      f.parent = j.parent;
      f.parent_scaled = j.parent >= 0 && body_scale_group_[j.parent] >= 0;
      f.coordinate = j.coordinate;
      f.R = j.parent_from_joint.R;
      f.t = j.parent_from_joint.t;
      f.axis = j.axis_index;
      f.axis_vector = j.axis;
      f.RK = j.placement_times_K;
      f.RKK = j.placement_times_KK;
      f.linear_motion = j.motion_function.kind == AxisFunction<S>::Kind::Linear;
      f.slope = j.motion_function.slope;
      f.offset = j.motion_function.offset;
      if (j.type == JointType::Fixed) {
        f.kind = FkStep<S>::kFixed;
      } else if (j.type == JointType::Revolute) {
        f.kind = j.axis_index < 0 ? FkStep<S>::kRevoluteGeneral
                 : j.placement_rotation_identity ? FkStep<S>::kRevoluteAligned
                                                 : FkStep<S>::kRevoluteAlignedPlaced;
      } else if (j.type == JointType::Prismatic) {
        f.kind = FkStep<S>::kPrismatic;
      } else {
        f.kind = FkStep<S>::kGeneral;
      }
      const bool revolute_or_fixed = f.kind != FkStep<S>::kPrismatic && f.kind != FkStep<S>::kGeneral;
      f.zero_translation = revolute_or_fixed && j.parent_from_joint.t == Vec3<S>::Zero();
      f.rotation_identity = (f.kind == FkStep<S>::kFixed || f.kind == FkStep<S>::kPrismatic) &&
                            j.parent_from_joint.R == Mat3<S>::Identity();
      if (j.type == JointType::Revolute) f.trig_index = num_revolute_++;
      f.child_placed = j.child_placed;
      f.child_rotation_identity = j.child_from_joint.R == Mat3<S>::Identity();
      f.child_translation_zero = j.child_from_joint.t == Vec3<S>::Zero();
      f.joint_from_child_R = j.child_from_joint.R.transpose();
      f.child_offset = j.child_from_joint.t;
      fk_steps_.push_back(f);
    }
    std::vector<int> depth(numBodies(), 0);
    for (int b = 0; b < numBodies(); ++b) depth[b] = joints_[b].parent >= 0 ? depth[joints_[b].parent] + 1 : 0;
    fk_order_.resize(numBodies());
    for (int b = 0; b < numBodies(); ++b) fk_order_[b] = b;
    std::stable_sort(fk_order_.begin(), fk_order_.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  }

  void rebuildMarkerLayout() {
    marker_jacobian_offset_.clear();
    marker_jacobian_columns_ = 0;
    marker_bodies_.clear();
    marker_offsets_.resize(3, numMarkers());
    bodies_with_markers_.clear();
    std::vector<bool> has(numBodies(), false);
    for (int i = 0; i < numMarkers(); ++i) {
      const auto& m = markers_[i];
      marker_jacobian_offset_.push_back(marker_jacobian_columns_);
      marker_jacobian_columns_ += static_cast<int>(support_coordinates_[m.body].size());
      marker_bodies_.push_back(m.body);
      marker_offsets_.col(i) = m.offset;
      has[m.body] = true;
    }
    for (int b = 0; b < numBodies(); ++b)
      if (has[b]) bodies_with_markers_.push_back(b);
  }

  std::vector<std::string> body_names_;
  std::vector<Joint<S>> joints_;
  std::vector<Coordinate<S>> coordinates_;
  std::vector<Marker<S>> markers_;
  std::vector<std::string> scale_group_names_;
  std::vector<int> body_scale_group_;
  std::vector<Dof> dofs_;
  std::vector<int> joint_first_dof_;
  std::vector<int> joint_num_dofs_;
  std::vector<std::vector<int>> support_coordinates_;
  std::vector<std::vector<SupportEntry>> support_dofs_;
  std::vector<int> marker_jacobian_offset_;
  int marker_jacobian_columns_ = 0;
  std::vector<FkStep<S>> fk_steps_;
  std::vector<int> fk_order_;
  int num_revolute_ = 0;
  std::vector<int> marker_bodies_;
  Eigen::Matrix<S, 3, Eigen::Dynamic> marker_offsets_;
  std::vector<int> bodies_with_markers_;
};

}  // namespace mmc::kinematics
