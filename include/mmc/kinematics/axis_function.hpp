// Scalar functions of one coordinate that drive joint axes: constant, linear and natural cubic spline.
#pragma once

#include <mmc/core/error.hpp>

#include <cmath>
#include <cstddef>
#include <string>
#include <type_traits>
#include <vector>

namespace mmc::kinematics {

/// f(q) for one transform axis of a joint: the angle (rad) or displacement (m) along the axis as a function of a
/// coordinate q. OpenSim's CustomJoint uses these: the knee's translations are splines of the knee angle
/// (SimmSpline); a URDF <mimic> joint is a linear function of another joint's coordinate.
/// Splines are natural cubic splines (zero second derivative at both ends) through the knots, extended linearly
/// with the end slope outside [x.front(), x.back()].
template <typename S>
struct AxisFunction {
  enum class Kind { Constant, Linear, NaturalCubicSpline };

  Kind kind = Kind::Linear;
  S slope = S(1);      ///< Linear: f = slope q + offset.
  S offset = S(0);     ///< Linear offset; Constant: the value.
  std::vector<S> x;    ///< Spline knots (strictly increasing).
  std::vector<S> y;    ///< Spline values at the knots.
  std::vector<S> ypp;  ///< Spline second derivatives at the knots (from the natural end conditions).

  static AxisFunction identity() { return linear(S(1), S(0)); }
  static AxisFunction constant(const S& value) {
    AxisFunction f;
    f.kind = Kind::Constant;
    f.slope = S(0);
    f.offset = value;
    return f;
  }
  static AxisFunction linear(const S& slope, const S& offset) {
    AxisFunction f;
    f.kind = Kind::Linear;
    f.slope = slope;
    f.offset = offset;
    return f;
  }
  /// A natural cubic spline through (x_i, y_i); at least two knots, x strictly increasing, all finite.
  /// Second derivatives solve the tridiagonal system of the classic derivation (e.g. Numerical Recipes 3.3).
  static AxisFunction naturalCubicSpline(std::vector<S> knots_x, std::vector<S> knots_y) {
    using std::isfinite;
    check(knots_x.size() == knots_y.size(), "AxisFunction::naturalCubicSpline", "x has ", knots_x.size(),
          " knots but y has ", knots_y.size());
    check(knots_x.size() >= 2, "AxisFunction::naturalCubicSpline", "expected at least 2 knots, got ", knots_x.size());
    for (std::size_t i = 0; i < knots_x.size(); ++i) {
      check(isfinite(toDouble(knots_x[i])) && isfinite(toDouble(knots_y[i])), "AxisFunction::naturalCubicSpline",
            "knot ", i, " is not finite");
      if (i > 0)
        check(toDouble(knots_x[i]) > toDouble(knots_x[i - 1]), "AxisFunction::naturalCubicSpline",
              "knots must be strictly increasing (knot ", i, ")");
    }
    AxisFunction f;
    f.kind = Kind::NaturalCubicSpline;
    f.x = std::move(knots_x);
    f.y = std::move(knots_y);
    const std::size_t n = f.x.size();
    f.ypp.assign(n, S(0));
    std::vector<S> u(n, S(0));
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const S sig = (f.x[i] - f.x[i - 1]) / (f.x[i + 1] - f.x[i - 1]);
      const S p = sig * f.ypp[i - 1] + S(2);
      f.ypp[i] = (sig - S(1)) / p;
      const S d = (f.y[i + 1] - f.y[i]) / (f.x[i + 1] - f.x[i]) - (f.y[i] - f.y[i - 1]) / (f.x[i] - f.x[i - 1]);
      u[i] = (S(6) * d / (f.x[i + 1] - f.x[i - 1]) - sig * u[i - 1]) / p;
    }
    f.ypp[n - 1] = S(0);
    for (std::size_t k = n - 1; k-- > 0;) f.ypp[k] = f.ypp[k] * f.ypp[k + 1] + u[k];
    return f;
  }

  bool isIdentity() const { return kind == Kind::Linear && slope == S(1) && offset == S(0); }

  /// f(q) and, when `derivative` is not null, df/dq.
  template <typename T>
  T evaluate(const T& q, T* derivative = nullptr) const {
    switch (kind) {
      case Kind::Constant:
        if (derivative) *derivative = T(0);
        return T(offset);
      case Kind::Linear:
        if (derivative) *derivative = T(slope);
        return T(slope) * q + T(offset);
      case Kind::NaturalCubicSpline:
      default:
        return evaluateSpline(q, derivative);
    }
  }

  template <typename T>
  AxisFunction<T> cast() const {
    AxisFunction<T> f;
    f.kind = static_cast<typename AxisFunction<T>::Kind>(kind);
    f.slope = T(slope);
    f.offset = T(offset);
    for (const S& v : x) f.x.push_back(T(v));
    for (const S& v : y) f.y.push_back(T(v));
    for (const S& v : ypp) f.ypp.push_back(T(v));
    return f;
  }

 private:
  template <typename T>
  static double toDouble(const T& v) {
    if constexpr (std::is_arithmetic_v<T>) {
      return static_cast<double>(v);
    } else {
      return static_cast<double>(v.a);  // ceres::Jet
    }
  }

  template <typename T>
  T evaluateSpline(const T& q, T* derivative) const {
    const std::size_t n = x.size();
    const double qd = toDouble(q);
    if (qd <= toDouble(x[0]) || qd >= toDouble(x[n - 1])) {
      // Linear extension with the end slope (from the spline's derivative at the end knot).
      const std::size_t i = qd <= toDouble(x[0]) ? 0 : n - 1;
      const std::size_t lo = i == 0 ? 0 : n - 2;
      const T h = T(x[lo + 1] - x[lo]);
      T end_slope = T(y[lo + 1] - y[lo]) / h;
      if (i == 0)
        end_slope -= h * (T(2) * T(ypp[0]) + T(ypp[1])) / T(6);
      else
        end_slope += h * (T(ypp[n - 2]) + T(2) * T(ypp[n - 1])) / T(6);
      if (derivative) *derivative = end_slope;
      return T(y[i]) + end_slope * (q - T(x[i]));
    }
    std::size_t lo = 0, hi = n - 1;
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      if (toDouble(x[mid]) > qd)
        hi = mid;
      else
        lo = mid;
    }
    const T h = T(x[hi] - x[lo]);
    const T a = (T(x[hi]) - q) / h;
    const T b = (q - T(x[lo])) / h;
    if (derivative) {
      *derivative = T(y[hi] - y[lo]) / h - (T(3) * a * a - T(1)) / T(6) * h * T(ypp[lo]) +
                    (T(3) * b * b - T(1)) / T(6) * h * T(ypp[hi]);
    }
    return a * T(y[lo]) + b * T(y[hi]) +
           ((a * a * a - a) * T(ypp[lo]) + (b * b * b - b) * T(ypp[hi])) * (h * h) / T(6);
  }
};

}  // namespace mmc::kinematics
