// Rigid transforms `a_from_b` (x_a = R x_b + t) and the elementary rotations used by the kinematics.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace mmc::kinematics {

template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;

/// A rigid transform named by the frames it maps: `a_from_b` maps coordinates in b to coordinates in a,
/// x_a = R x_b + t (R orthonormal, t in metres).
template <typename S>
struct Transform {
  Mat3<S> R = Mat3<S>::Identity();
  Vec3<S> t = Vec3<S>::Zero();

  static Transform Identity() { return Transform(); }

  /// (a_from_b * b_from_c) = a_from_c.
  Transform operator*(const Transform& b_from_c) const {
    Transform a_from_c;
    a_from_c.R.noalias() = R * b_from_c.R;
    a_from_c.t.noalias() = R * b_from_c.t;
    a_from_c.t += t;
    return a_from_c;
  }
  /// Maps a point in b to a.
  Vec3<S> operator*(const Vec3<S>& p_in_b) const { return R * p_in_b + t; }

  Transform inverse() const {
    Transform b_from_a;
    b_from_a.R = R.transpose();
    b_from_a.t.noalias() = -(b_from_a.R * t);
    return b_from_a;
  }

  template <typename T>
  Transform<T> cast() const {
    Transform<T> out;
    out.R = R.template cast<T>();
    out.t = t.template cast<T>();
    return out;
  }
};

/// Rotation matrix of angle `angle` (radians) about unit axis `axis` (Rodrigues' formula).
template <typename S>
Mat3<S> axisAngleRotation(const Vec3<S>& axis, const S& angle) {
  using std::cos;
  using std::sin;
  const S c = cos(angle), s = sin(angle), v = S(1) - c;
  const S x = axis.x(), y = axis.y(), z = axis.z();
  Mat3<S> R;
  R << c + x * x * v, x * y * v - z * s, x * z * v + y * s,  //
      y * x * v + z * s, c + y * y * v, y * z * v - x * s,   //
      z * x * v - y * s, z * y * v + x * s, c + z * z * v;
  return R;
}

/// URDF's roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes X, then Y, then Z).
template <typename S>
Mat3<S> rpyRotation(const S& roll, const S& pitch, const S& yaw) {
  const Vec3<S> ex(S(1), S(0), S(0)), ey(S(0), S(1), S(0)), ez(S(0), S(0), S(1));
  return axisAngleRotation<S>(ez, yaw) * axisAngleRotation<S>(ey, pitch) * axisAngleRotation<S>(ex, roll);
}

}  // namespace mmc::kinematics
