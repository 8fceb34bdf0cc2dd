// Scalar functions of one coordinate that drive joint axes: constant, linear, cubic splines (natural and OpenSim's
// SimmSpline), polynomials and piecewise-linear functions: the function types of OpenSim's TransformAxis.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/scalar.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace mmc::kinematics {

/// f(q) for one transform axis of a joint: the angle (rad) or displacement (m) along the axis as a function of a
/// coordinate q. OpenSim's CustomJoint uses these: the knee's rotations and translations are SimmSplines of the knee
/// angle; a URDF <mimic> joint is a linear function of another joint's coordinate.
/// Splines are interpolating cubic splines through the knots, with one of two end conditions:
///  - natural: zero second derivative at both ends;
///  - OpenSim's SimmSpline (Forsythe, Malcolm & Moler, "Computer Methods for Mathematical Computations", 1977,
///    routine SPLINE): the third derivative in the first (last) interval equals that of the cubic through the first
///    (last) four knots; with three knots the spline is one parabola; with two, a line.
/// Outside [x.front(), x.back()] both are extended linearly with the end slope, as OpenSim does.
/// Polynomial: c_0 q^n + c_1 q^(n-1) + ... + c_n (OpenSim's PolynomialFunction, coefficients highest order first).
/// PiecewiseLinear: straight segments between the knots, extended with the first and last segment's slope
/// (OpenSim's PiecewiseLinearFunction). OpenSim's MultiplierFunction (a scale times a function) is folded into the
/// function by affine().
template <typename S>
struct AxisFunction {
  enum class Kind { Constant, Linear, CubicSpline, Polynomial, PiecewiseLinear };
  enum class SplineEnd { Natural, SimmSpline };

  Kind kind = Kind::Linear;
  S slope = S(1);      ///< Linear: f = slope q + offset.
  S offset = S(0);     ///< Linear offset; Constant: the value.
  SplineEnd end = SplineEnd::Natural;
  std::vector<S> x;    ///< Spline knots (strictly increasing).
  std::vector<S> y;    ///< Spline values at the knots.
  std::vector<S> ypp;  ///< Spline second derivatives at the knots.
  std::vector<S> c;    ///< Polynomial coefficients, highest order first.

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
  static AxisFunction naturalCubicSpline(std::vector<S> knots_x, std::vector<S> knots_y) {
    return cubicSpline(std::move(knots_x), std::move(knots_y), SplineEnd::Natural);
  }
  /// OpenSim's SimmSpline through (x_i, y_i) (see above).
  static AxisFunction simmSpline(std::vector<S> knots_x, std::vector<S> knots_y) {
    return cubicSpline(std::move(knots_x), std::move(knots_y), SplineEnd::SimmSpline);
  }

  /// c_0 q^n + ... + c_n (at least one coefficient, all finite).
  static AxisFunction polynomial(std::vector<S> coefficients) {
    using std::isfinite;
    const char* where = "AxisFunction::polynomial";
    check(!coefficients.empty(), where, "expected at least one coefficient");
    for (std::size_t i = 0; i < coefficients.size(); ++i)
      check(isfinite(toDouble(coefficients[i])), where, "coefficient ", i, " is not finite");
    AxisFunction f;
    f.kind = Kind::Polynomial;
    f.slope = S(0);
    f.offset = S(0);
    f.c = std::move(coefficients);
    return f;
  }
  /// Straight segments through (x_i, y_i); at least two knots, x strictly increasing, all finite.
  static AxisFunction piecewiseLinear(std::vector<S> knots_x, std::vector<S> knots_y) {
    checkKnots(knots_x, knots_y, "AxisFunction::piecewiseLinear");
    AxisFunction f;
    f.kind = Kind::PiecewiseLinear;
    f.slope = S(0);
    f.offset = S(0);
    f.x = std::move(knots_x);
    f.y = std::move(knots_y);
    return f;
  }

  /// a f(q) + b, the same kind of function (OpenSim's MultiplierFunction is affine(scale, 0)).
  AxisFunction affine(const S& a, const S& b) const {
    AxisFunction f = *this;
    switch (kind) {
      case Kind::Constant: f.offset = a * offset + b; break;
      case Kind::Linear: f.slope = a * slope; f.offset = a * offset + b; break;
      case Kind::Polynomial:
        for (S& v : f.c) v = a * v;
        f.c.back() += b;
        break;
      case Kind::CubicSpline:
        for (S& v : f.ypp) v = a * v;
        for (S& v : f.y) v = a * v + b;
        break;
      case Kind::PiecewiseLinear:
        for (S& v : f.y) v = a * v + b;
        break;
    }
    return f;
  }

  /// f(alpha q + beta) as one function of q (alpha != 0). Splines are rebuilt on the mapped knots: both end
  /// conditions are invariant under an affine change of the variable, so the result is the same function.
  AxisFunction ofLinear(const S& alpha, const S& beta) const {
    check(toDouble(alpha) != 0.0, "AxisFunction::ofLinear", "the inner slope is 0 (a constant argument)");
    switch (kind) {
      case Kind::Constant: return *this;
      case Kind::Linear: return linear(slope * alpha, slope * beta + offset);
      case Kind::Polynomial: {
        // Horner in the ring of polynomials: p = (((c0) (alpha q + beta) + c1) (alpha q + beta) + ...).
        std::vector<S> p = {c.front()};  // highest order first
        for (std::size_t i = 1; i < c.size(); ++i) {
          std::vector<S> next(p.size() + 1, S(0));
          for (std::size_t k = 0; k < p.size(); ++k) {
            next[k] += alpha * p[k];
            next[k + 1] += beta * p[k];
          }
          next.back() += c[i];
          p = std::move(next);
        }
        return polynomial(std::move(p));
      }
      case Kind::CubicSpline:
      case Kind::PiecewiseLinear:
      default: {
        std::vector<S> nx, ny;
        for (std::size_t i = 0; i < x.size(); ++i) {
          nx.push_back((x[i] - beta) / alpha);
          ny.push_back(y[i]);
        }
        if (toDouble(alpha) < 0.0) {
          std::reverse(nx.begin(), nx.end());
          std::reverse(ny.begin(), ny.end());
        }
        return kind == Kind::CubicSpline ? cubicSpline(std::move(nx), std::move(ny), end)
                                         : piecewiseLinear(std::move(nx), std::move(ny));
      }
    }
  }

  /// outer(inner(q)) as one function, where one of the two is linear (or outer is constant): what a coordinate
  /// coupler (dependent = inner(independent)) makes of an axis driven by the dependent coordinate. Otherwise an
  /// mmc::Error (the composition of two curves is not one of these kinds).
  static AxisFunction compose(const AxisFunction& outer, const AxisFunction& inner) {
    if (outer.kind == Kind::Constant) return outer;
    if (outer.kind == Kind::Linear) return inner.affine(outer.slope, outer.offset);
    if (inner.kind == Kind::Linear) return outer.ofLinear(inner.slope, inner.offset);
    throw Error("AxisFunction::compose", str("cannot compose two non-linear functions (", kindName(outer.kind),
                                             " of ", kindName(inner.kind), ")"));
  }

  static const char* kindName(Kind k) {
    switch (k) {
      case Kind::Constant: return "constant";
      case Kind::Linear: return "linear";
      case Kind::CubicSpline: return "cubic spline";
      case Kind::Polynomial: return "polynomial";
      case Kind::PiecewiseLinear: return "piecewise linear";
    }
    return "?";
  }

  /// The second derivatives M_i solve the C2 continuity equations
  ///   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (D_i - D_{i-1}),  D_i = (y_{i+1} - y_i) / h_i,
  /// closed by the end condition, with the Thomas algorithm (no pivoting, as FMM's SPLINE).
  static AxisFunction cubicSpline(std::vector<S> knots_x, std::vector<S> knots_y, SplineEnd end) {
    checkKnots(knots_x, knots_y, "AxisFunction::cubicSpline");
    AxisFunction f;
    f.kind = Kind::CubicSpline;
    f.end = end;
    f.x = std::move(knots_x);
    f.y = std::move(knots_y);
    const std::size_t n = f.x.size();
    f.ypp.assign(n, S(0));
    if (n == 2) return f;
    std::vector<S> h(n - 1), D(n - 1), sub(n, S(0)), diag(n, S(1)), sup(n, S(0)), rhs(n, S(0));
    for (std::size_t i = 0; i + 1 < n; ++i) {
      h[i] = f.x[i + 1] - f.x[i];
      D[i] = (f.y[i + 1] - f.y[i]) / h[i];
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      sub[i] = h[i - 1];
      diag[i] = S(2) * (h[i - 1] + h[i]);
      sup[i] = h[i];
      rhs[i] = S(6) * (D[i] - D[i - 1]);
    }
    if (end == SplineEnd::SimmSpline) {
      // (M_1 - M_0) / h_0 = 6 f[x_0..x_3] and (M_{n-1} - M_{n-2}) / h_{n-2} = 6 f[x_{n-4}..x_{n-1}], scaled by h.
      S third_lo = S(0), third_hi = S(0);
      if (n >= 4) {
        third_lo = thirdDividedDifference(f.x, f.y, 0);
        third_hi = thirdDividedDifference(f.x, f.y, n - 4);
      }
      diag[0] = -h[0];
      sup[0] = h[0];
      rhs[0] = S(6) * h[0] * h[0] * third_lo;
      sub[n - 1] = h[n - 2];
      diag[n - 1] = -h[n - 2];
      rhs[n - 1] = S(-6) * h[n - 2] * h[n - 2] * third_hi;
    }
    for (std::size_t i = 1; i < n; ++i) {
      const S w = sub[i] / diag[i - 1];
      diag[i] -= w * sup[i - 1];
      rhs[i] -= w * rhs[i - 1];
    }
    f.ypp[n - 1] = rhs[n - 1] / diag[n - 1];
    for (std::size_t i = n - 1; i-- > 0;) f.ypp[i] = (rhs[i] - sup[i] * f.ypp[i + 1]) / diag[i];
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
      case Kind::Polynomial: {
        T value = T(c[0]), slope_value = T(0);
        for (std::size_t i = 1; i < c.size(); ++i) {
          slope_value = slope_value * q + value;
          value = value * q + T(c[i]);
        }
        if (derivative) *derivative = slope_value;
        return value;
      }
      case Kind::PiecewiseLinear:
        return evaluatePiecewiseLinear(q, derivative);
      case Kind::CubicSpline:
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
    f.end = static_cast<typename AxisFunction<T>::SplineEnd>(end);
    for (const S& v : x) f.x.push_back(T(v));
    for (const S& v : y) f.y.push_back(T(v));
    for (const S& v : ypp) f.ypp.push_back(T(v));
    for (const S& v : c) f.c.push_back(T(v));
    return f;
  }

 private:
  static void checkKnots(const std::vector<S>& knots_x, const std::vector<S>& knots_y, const char* where) {
    using std::isfinite;
    check(knots_x.size() == knots_y.size(), where, "x has ", knots_x.size(), " knots but y has ", knots_y.size());
    check(knots_x.size() >= 2, where, "expected at least 2 knots, got ", knots_x.size());
    for (std::size_t i = 0; i < knots_x.size(); ++i) {
      check(isfinite(toDouble(knots_x[i])) && isfinite(toDouble(knots_y[i])), where, "knot ", i, " is not finite");
      if (i > 0)
        check(toDouble(knots_x[i]) > toDouble(knots_x[i - 1]), where, "knots must be strictly increasing (knot ", i,
              ")");
    }
  }

  template <typename T>
  T evaluatePiecewiseLinear(const T& q, T* derivative) const {
    const std::size_t n = x.size();
    if (n < 2 || y.size() != n) {  // not built by piecewiseLinear(): no silent number
      if (derivative) *derivative = T(std::numeric_limits<double>::quiet_NaN());
      return T(std::numeric_limits<double>::quiet_NaN());
    }
    const double qd = toDouble(q);
    std::size_t lo = 0;
    if (qd >= toDouble(x[n - 1])) {
      lo = n - 2;
    } else if (qd > toDouble(x[0])) {
      std::size_t hi = n - 1;
      while (hi - lo > 1) {
        const std::size_t mid = (lo + hi) / 2;
        if (toDouble(x[mid]) > qd)
          hi = mid;
        else
          lo = mid;
      }
    }
    const T segment_slope = T(y[lo + 1] - y[lo]) / T(x[lo + 1] - x[lo]);
    if (derivative) *derivative = segment_slope;
    return T(y[lo]) + segment_slope * (q - T(x[lo]));
  }

  static S thirdDividedDifference(const std::vector<S>& x, const std::vector<S>& y, std::size_t i) {
    S d1[3], d2[2];
    for (int k = 0; k < 3; ++k) d1[k] = (y[i + k + 1] - y[i + k]) / (x[i + k + 1] - x[i + k]);
    for (int k = 0; k < 2; ++k) d2[k] = (d1[k + 1] - d1[k]) / (x[i + k + 2] - x[i + k]);
    return (d2[1] - d2[0]) / (x[i + 3] - x[i]);
  }

  template <typename T>
  T evaluateSpline(const T& q, T* derivative) const {
    const std::size_t n = x.size();
    if (n < 2 || ypp.size() != n || y.size() != n) {  // not built by cubicSpline(): no silent number
      if (derivative) *derivative = T(std::numeric_limits<double>::quiet_NaN());
      return T(std::numeric_limits<double>::quiet_NaN());
    }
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
