// The normative gait cycle of the synthetic world: joint-angle curves over the gait phase as Fourier series, fitted
// to a measured walking cycle of the Rajagopal model (OpenSim's example3DWalking coordinates.sto), symmetrised.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>

#include <Eigen/Core>
#include <Eigen/QR>

#include <cmath>
#include <string>
#include <vector>

namespace mmc::synth {

inline constexpr double kTwoPi = 6.283185307179586476925;

/// cos(2 pi k phi) and sin(2 pi k phi) for k = 1..n (n <= 16), by the angle-addition recurrence from one cosine and
/// one sine: one basis serves every curve evaluated at the same phase.
struct FourierBasis {
  int n = 0;
  double c[16] = {}, s[16] = {};
  FourierBasis(double phase, int harmonics) : n(harmonics) {
    const double angle = kTwoPi * (phase - std::floor(phase));
    const double c1 = std::cos(angle), s1 = std::sin(angle);
    double ck = c1, sk = s1;
    for (int k = 0; k < n; ++k) {
      c[k] = ck;
      s[k] = sk;
      const double next_c = ck * c1 - sk * s1;
      sk = sk * c1 + ck * s1;
      ck = next_c;
    }
  }
};

/// A periodic function of the gait phase phi (cycles; one gait cycle = 1):
///   f(phi) = mean + sum_k a[k-1] cos(2 pi k phi) + b[k-1] sin(2 pi k phi),  k = 1..a.size().
/// Units are those of the coordinate (radians).
struct FourierCurve {
  double mean = 0.0;
  std::vector<double> a, b;

  int harmonics() const { return static_cast<int>(a.size()); }
  double evaluate(double phase) const {
    double value = mean;
    for (int k = 1; k <= harmonics(); ++k) {
      const double angle = kTwoPi * k * phase;
      value += a[k - 1] * std::cos(angle) + b[k - 1] * std::sin(angle);
    }
    return value;
  }
  /// f at the phase of `basis` (which must have at least harmonics() terms).
  double evaluate(const FourierBasis& basis) const {
    double value = mean;
    for (int k = 0; k < harmonics(); ++k) value += a[k] * basis.c[k] + b[k] * basis.s[k];
    return value;
  }
  /// d f / d phi (per cycle).
  double derivative(double phase) const {
    double value = 0.0;
    for (int k = 1; k <= harmonics(); ++k) {
      const double angle = kTwoPi * k * phase, w = kTwoPi * k;
      value += w * (-a[k - 1] * std::sin(angle) + b[k - 1] * std::cos(angle));
    }
    return value;
  }
  /// The curve half a cycle later, g(phi) = f(phi + 1/2): harmonic k changes sign when k is odd (the other side's
  /// curve of a symmetric gait).
  FourierCurve shiftedHalfCycle() const {
    FourierCurve g = *this;
    for (int k = 1; k <= harmonics(); ++k)
      if (k % 2 == 1) {
        g.a[k - 1] = -g.a[k - 1];
        g.b[k - 1] = -g.b[k - 1];
      }
    return g;
  }
  /// Keeps only the even (period 1/2: sagittal trunk motion, identical at both steps) or only the odd harmonics
  /// (antisymmetric between the steps: pelvic list and rotation; the mean is dropped as well).
  FourierCurve evenPart() const {
    FourierCurve g = *this;
    for (int k = 1; k <= harmonics(); k += 2) g.a[k - 1] = g.b[k - 1] = 0.0;
    return g;
  }
  FourierCurve oddPart() const {
    FourierCurve g = *this;
    g.mean = 0.0;
    for (int k = 2; k <= harmonics(); k += 2) g.a[k - 1] = g.b[k - 1] = 0.0;
    return g;
  }
  /// (f + g) / 2, harmonic by harmonic (both must have the same number of harmonics).
  static FourierCurve average(const FourierCurve& f, const FourierCurve& g) {
    check(f.harmonics() == g.harmonics(), "FourierCurve::average", "different numbers of harmonics");
    FourierCurve h = f;
    h.mean = 0.5 * (f.mean + g.mean);
    for (int k = 0; k < f.harmonics(); ++k) {
      h.a[k] = 0.5 * (f.a[k] + g.a[k]);
      h.b[k] = 0.5 * (f.b[k] + g.b[k]);
    }
    return h;
  }
};

/// Least-squares Fourier series with `harmonics` harmonics through samples (phase[i], value[i]) (phases in cycles,
/// any range; only their fractional part matters). Needs at least 2 harmonics + 1 samples.
inline FourierCurve fitFourierCurve(const std::vector<double>& phase, const std::vector<double>& value, int harmonics) {
  const int n = static_cast<int>(phase.size());
  check(static_cast<int>(value.size()) == n && n >= 2 * harmonics + 1 && harmonics >= 0, "fitFourierCurve",
        "expected as many values as phases and at least 2 harmonics + 1 samples, got ", n, " samples for ", harmonics,
        " harmonics");
  Eigen::MatrixXd A(n, 2 * harmonics + 1);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    A(i, 0) = 1.0;
    for (int k = 1; k <= harmonics; ++k) {
      A(i, 2 * k - 1) = std::cos(kTwoPi * k * phase[i]);
      A(i, 2 * k) = std::sin(kTwoPi * k * phase[i]);
    }
    y[i] = value[i];
  }
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(y);
  FourierCurve f;
  f.mean = x[0];
  for (int k = 1; k <= harmonics; ++k) {
    f.a.push_back(x[2 * k - 1]);
    f.b.push_back(x[2 * k]);
  }
  return f;
}

/// One gait cycle of a symmetric walker, phase 0 = right heel strike. `right` holds the right side's curves of the
/// bilateral coordinates by their right-side names (hip_flexion_r...); the left side's are the same curves half a
/// cycle later (FourierCurve::shiftedHalfCycle). `axial` holds pelvis and lumbar rotations (list, rotation and
/// lumbar bending and rotation are antisymmetric between the steps, tilt and extension repeat at each step).
struct GaitCycle {
  std::vector<std::string> right_names;
  std::vector<FourierCurve> right;
  std::vector<std::string> axial_names;
  std::vector<FourierCurve> axial;
  double period = 0.0;         ///< s, of the source walk
  double speed = 0.0;          ///< m/s, of the source walk
  double toe_off_phase = 0.0;  ///< of the right foot, in cycles after right heel strike
  std::string source;          ///< where the curves come from

  const FourierCurve* findRight(const std::string& name) const {
    for (std::size_t i = 0; i < right_names.size(); ++i)
      if (right_names[i] == name) return &right[i];
    return nullptr;
  }
  const FourierCurve* findAxial(const std::string& name) const {
    for (std::size_t i = 0; i < axial_names.size(); ++i)
      if (axial_names[i] == name) return &axial[i];
    return nullptr;
  }
};

/// The bilateral coordinates taken from the measured walk (right-side names) and the axial ones.
inline const std::vector<std::string>& measuredBilateralCoordinates() {
  static const std::vector<std::string> names = {"hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r",
                                                 "ankle_angle_r", "arm_flex_r",      "arm_add_r",      "arm_rot_r",
                                                 "elbow_flex_r",  "pro_sup_r"};
  return names;
}
inline const std::vector<std::string>& measuredAxialCoordinates() {
  static const std::vector<std::string> names = {"pelvis_tilt",      "pelvis_list",    "pelvis_rotation",
                                                 "lumbar_extension", "lumbar_bending", "lumbar_rotation"};
  return names;
}

/// Fits the cycle to a measured walk: `motion` (radians) sampled at `time` (s), with gait period `period` (s) and a
/// right heel strike at `right_heel_strike_time` (s). Every sample enters the least-squares fit at its phase
/// (t - t_hs) / period, so a recording of more than one cycle averages the overlap. Then symmetrises: the right
/// curve of a bilateral coordinate is the mean of the right curve and the left curve half a cycle earlier; tilt
/// and lumbar extension keep their even harmonics, list, rotation, lumbar bending and rotation their odd ones (and
/// lose their mean, the heading of the walk). `speed` (m/s) and `toe_off_phase` are recorded as given.
inline GaitCycle fitGaitCycle(const Motion& motion, const std::vector<double>& time, double period,
                              double right_heel_strike_time, double speed, double toe_off_phase, int harmonics,
                              const std::string& source) {
  const std::string where = "fitGaitCycle";
  check(static_cast<int>(time.size()) == motion.frames, where, "expected one time per frame");
  check(period > 0.0, where, "expected a positive period, got ", period);
  std::vector<double> phase(time.size());
  for (std::size_t i = 0; i < time.size(); ++i) phase[i] = (time[i] - right_heel_strike_time) / period;
  auto column = [&](const std::string& name) {
    const int c = motion.find(name);
    check(c >= 0, where, "the walk has no coordinate '", name, "'");
    std::vector<double> v(motion.frames);
    for (int f = 0; f < motion.frames; ++f) v[f] = motion.at(f, c);
    return fitFourierCurve(phase, v, harmonics);
  };
  GaitCycle cycle;
  cycle.period = period;
  cycle.speed = speed;
  cycle.toe_off_phase = toe_off_phase;
  cycle.source = source;
  for (const std::string& right_name : measuredBilateralCoordinates()) {
    const std::string left_name = right_name.substr(0, right_name.size() - 1) + "l";
    const FourierCurve right = column(right_name);
    const FourierCurve left_shifted = column(left_name).shiftedHalfCycle();  // left at phi + 1/2 = right at phi
    cycle.right_names.push_back(right_name);
    cycle.right.push_back(FourierCurve::average(right, left_shifted));
  }
  for (const std::string& name : measuredAxialCoordinates()) {
    const FourierCurve f = column(name);
    const bool repeats_each_step = name == "pelvis_tilt" || name == "lumbar_extension";
    cycle.axial_names.push_back(name);
    cycle.axial.push_back(repeats_each_step ? f.evenPart() : f.oddPart());
  }
  return cycle;
}

}  // namespace mmc::synth
