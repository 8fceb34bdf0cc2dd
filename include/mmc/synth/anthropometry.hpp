// Body proportions conditioned on stature and mass: linear regressions of segment measurements on stature and
// weight fitted to the US Army ANSUR II survey (Gordon et al. 2014; public data), with the residuals' covariance so
// that sampled bodies vary as real ones do (a long thigh tends to come with a long shank).
#pragma once

#include <mmc/core/error.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/QR>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::synth {

enum class Sex { Male = 0, Female = 1 };
inline const char* toString(Sex sex) { return sex == Sex::Male ? "male" : "female"; }

/// The segment measurements (mm) derived from ANSUR II columns, in this order:
///   pelvis_height  = iliocristaleheight - trochanterionheight
///   pelvis_width   = bicristalbreadth
///   thigh          = trochanterionheight - tibialheight
///   shank          = tibialheight - lateralmalleolusheight
///   ankle_height   = lateralmalleolusheight
///   foot_length    = footlength
///   foot_breadth   = footbreadthhorizontal
///   trunk_height   = cervicaleheight - iliocristaleheight
///   shoulder_width = biacromialbreadth
///   chest_depth    = chestdepth
///   head_height    = stature - cervicaleheight
///   head_length    = headlength
///   head_breadth   = headbreadth
///   upper_arm      = shoulderelbowlength
///   forearm        = radialestylionlength
///   hand_length    = handlength
///   hand_breadth   = handbreadth
inline const std::vector<std::string>& anthropometricMeasurements() {
  static const std::vector<std::string> names = {
      "pelvis_height", "pelvis_width",   "thigh",       "shank",       "ankle_height", "foot_length",
      "foot_breadth",  "trunk_height",   "shoulder_width", "chest_depth", "head_height", "head_length",
      "head_breadth",  "upper_arm",      "forearm",     "hand_length", "hand_breadth"};
  return names;
}

/// One sex's regression: measurement_i = c(i, 0) + c(i, 1) stature_mm + c(i, 2) weight_kg + e, e ~ N(0, L L^T);
/// stature ~ N(stature_mean, stature_sd) (mm); weight = w0 + w1 stature_mm + N(0, weight_sd) (kg).
struct AnthropometricRegression {
  int samples = 0;
  double stature_mean = 0.0, stature_sd = 0.0;
  double weight_intercept = 0.0, weight_slope = 0.0, weight_sd = 0.0;
  Eigen::MatrixXd coefficients;       ///< measurements x 3
  Eigen::MatrixXd residual_cholesky;  ///< measurements x measurements, lower triangular

  /// The expected measurements (mm) for a stature (mm) and weight (kg).
  Eigen::VectorXd predict(double stature_mm, double weight_kg) const {
    return coefficients.col(0) + coefficients.col(1) * stature_mm + coefficients.col(2) * weight_kg;
  }
};

/// Reads an ANSUR II CSV file (the columns above plus `stature` and `weightkg` in tenths of a kg) and fits the
/// regression. Throws mmc::Error naming the file for a missing column or a non-numeric field.
inline AnthropometricRegression fitAnthropometricRegression(const std::string& csv_path) {
  std::ifstream in(csv_path, std::ios::binary);
  check(in.is_open(), csv_path, "cannot open the file");
  std::string line;
  check(static_cast<bool>(std::getline(in, line)), csv_path, "empty file (expected a header line)");
  auto split = [](const std::string& text) {
    std::vector<std::string> fields;
    std::stringstream s(text);
    std::string field;
    while (std::getline(s, field, ',')) {
      while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
      fields.push_back(field);
    }
    return fields;
  };
  const std::vector<std::string> header = split(line);
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    throw Error(csv_path, str("no column '", name, "'"));
  };
  const int stature = column("stature"), weight = column("weightkg");
  const int ilio = column("iliocristaleheight"), troch = column("trochanterionheight"), tibial = column("tibialheight"),
            malleolus = column("lateralmalleolusheight"), cervicale = column("cervicaleheight");
  const int direct[] = {column("bicristalbreadth"),  column("footlength"),   column("footbreadthhorizontal"),
                        column("biacromialbreadth"), column("chestdepth"),   column("headlength"),
                        column("headbreadth"),       column("shoulderelbowlength"), column("radialestylionlength"),
                        column("handlength"),        column("handbreadth")};
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> statures, weights;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> f = split(line);
    check(f.size() == header.size(), csv_path, str("line ", line_number, ": expected ", header.size(), " fields, got ", f.size()));
    auto number = [&](int c) {
      char* end = nullptr;
      const double v = std::strtod(f[c].c_str(), &end);
      check(end != f[c].c_str() && *end == '\0', csv_path,
            str("line ", line_number, ", column ", header[c], ": expected a number, got '", f[c], "'"));
      return v;
    };
    const double S = number(stature);
    Eigen::VectorXd m(17);
    m << number(ilio) - number(troch), number(direct[0]), number(troch) - number(tibial),
        number(tibial) - number(malleolus), number(malleolus), number(direct[1]), number(direct[2]),
        number(cervicale) - number(ilio), number(direct[3]), number(direct[4]), S - number(cervicale),
        number(direct[5]), number(direct[6]), number(direct[7]), number(direct[8]), number(direct[9]),
        number(direct[10]);
    rows.push_back(m);
    statures.push_back(S);
    weights.push_back(number(weight) / 10.0);
  }
  const int n = static_cast<int>(rows.size());
  check(n > 20, csv_path, "expected more than 20 subjects, got ", n);
  AnthropometricRegression r;
  r.samples = n;
  Eigen::MatrixXd X(n, 3), Y(n, 17);
  Eigen::MatrixXd Xs(n, 2);
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) {
    X.row(i) << 1.0, statures[i], weights[i];
    Xs.row(i) << 1.0, statures[i];
    w[i] = weights[i];
    Y.row(i) = rows[i].transpose();
  }
  r.stature_mean = X.col(1).mean();
  r.stature_sd = std::sqrt((X.col(1).array() - r.stature_mean).square().sum() / (n - 1));
  const Eigen::Vector2d wc = Xs.colPivHouseholderQr().solve(w);
  r.weight_intercept = wc[0];
  r.weight_slope = wc[1];
  r.weight_sd = std::sqrt((w - Xs * wc).squaredNorm() / (n - 2));
  r.coefficients = X.colPivHouseholderQr().solve(Y).transpose();  // 17 x 3
  const Eigen::MatrixXd residual = Y - X * r.coefficients.transpose();
  const Eigen::MatrixXd covariance = residual.transpose() * residual / (n - 3);
  r.residual_cholesky = covariance.llt().matrixL();
  return r;
}

}  // namespace mmc::synth
