// Whether a projected pixel is a true image of the point: in front of the camera and inside the region where the
// lens distortion is one-to-one. A strongly negative k1 folds the distortion map back on itself beyond some radius,
// so far-off points (outside the field of view) land inside the image at a pixel that is not where they are seen;
// every consumer of projections (synthetic observations, GC, the triangulation reprojection gate) rejects those.
#pragma once

#include <mmc/camera/camera.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

namespace mmc {

/// Whether the pinhole-normalised point (x, y) = (X / Z, Y / Z) lies in the distortion's one-to-one region of a
/// `kind` model with coefficients `distortion` (the camera's order):
/// - Brown-Conrady (and k1 only): the radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) increases on [0, r], i.e.
///   g(s) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 > 0 for s in [0, r^2] (checked at s = r^2 and at the roots of g' in
///   between, exactly), and the Jacobian of the full map (with p1, p2) has a positive determinant at the point (as
///   the undistortion requires);
/// - fisheye: theta -> theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8) increases on [0, theta] (theta =
///   atan(r); checked at 32 points and the end, the derivative being a quartic in theta^2).
/// For k1 only this is the synthetic rig's former test 3 k1 r^2 > -1.
inline bool inDistortionDomain(CameraModelKind kind, const std::vector<double>& distortion, double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return false;
  const double s = x * x + y * y;
  auto coefficient = [&](std::size_t i) { return i < distortion.size() ? distortion[i] : 0.0; };
  if (kind == CameraModelKind::Fisheye) {
    const double theta = std::atan(std::sqrt(s));
    const double k1 = coefficient(0), k2 = coefficient(1), k3 = coefficient(2), k4 = coefficient(3);
    for (int i = 1; i <= 32; ++i) {
      const double t2 = (theta * i / 32.0) * (theta * i / 32.0);
      if (!(1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4))) > 0.0)) return false;
    }
    return true;
  }
  // Brown-Conrady: coefficients k1, k2, p1, p2, k3 (k1 only: k2 = k3 = 0).
  const double k1 = coefficient(0);
  const double k2 = kind == CameraModelKind::BrownConrady ? coefficient(1) : 0.0;
  const double k3 = kind == CameraModelKind::BrownConrady ? coefficient(4) : 0.0;
  const auto g = [&](double u) { return 1.0 + u * (3.0 * k1 + u * (5.0 * k2 + u * 7.0 * k3)); };
  if (!(g(s) > 0.0)) return false;
  // g'(u) = 3 k1 + 10 k2 u + 21 k3 u^2: g's minima inside (0, s) are at its roots.
  const double a = 21.0 * k3, b = 10.0 * k2, c = 3.0 * k1;
  std::vector<double> roots;
  if (a != 0.0) {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      roots.push_back((-b - std::sqrt(disc)) / (2.0 * a));
      roots.push_back((-b + std::sqrt(disc)) / (2.0 * a));
    }
  } else if (b != 0.0) {
    roots.push_back(-c / b);
  }
  for (double u : roots)
    if (u > 0.0 && u < s && !(g(u) > 0.0)) return false;
  if (kind == CameraModelKind::BrownConrady) {
    const double xy[2] = {x, y};
    double distorted[2], J[4];
    BrownConrady::distortWithJacobian(distortion.data(), xy, distorted, J, nullptr);
    if (!(J[0] * J[3] - J[1] * J[2] > 0.0)) return false;
  }
  return true;
}

/// Camera::project() that also rejects a point outside the distortion's one-to-one region (inDistortionDomain()):
/// true with the pixel only when the point is in front of the camera (z > kMinDepth) and seen where it projects.
/// Whether the pixel is inside the image is not checked (see synth::projectIntoImage for that).
inline bool projectValid(const Camera& camera, const Eigen::Vector3d& p_in_world, Eigen::Vector2d& uv) {
  const Eigen::Vector3d p = camera.rotation() * p_in_world + camera.translation();
  if (!(p.z() > kMinDepth)) return false;
  if (!inDistortionDomain(camera.kind(), camera.distortion(), p.x() / p.z(), p.y() / p.z())) return false;
  return camera.project(p_in_world, uv);
}

}  // namespace mmc
