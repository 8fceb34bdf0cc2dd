// The walkway file: mmc's GaitRite-like footfall export (CSV), written with every synthetic session and read by
// `mmc eval` as the reference of the gait parameters.
//
//   footfall,side,heel_strike_s,toe_off_s,heel_x_m,heel_y_m,toe_x_m,toe_y_m,initial_contact,step_length_m,
//   stride_length_m,step_width_m
//
// One row per footfall in heel-strike order: its number, side (left / right), heel-strike and toe-off times (s),
// the heel and ball (toe) contact points on the floor (world x, y, m), the initial contact (heel / forefoot), and the
// spatial parameters as the published pipeline defines them along the walking direction: step length to the previous
// contralateral heel, stride length to the previous ipsilateral heel, step width = distance of the heel to the line
// through the contralateral heels before and after it. Undefined parameters (at the ends) are empty fields.
// 6 decimals. Real GaitRite / Zeno exports need their own importer (and an alignment to the cameras' frame).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/footfall.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/metrics/gait.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::io {

/// The header line of a walkway file.
inline const char* kWalkwayCsvHeader =
    "footfall,side,heel_strike_s,toe_off_s,heel_x_m,heel_y_m,toe_x_m,toe_y_m,initial_contact,step_length_m,"
    "stride_length_m,step_width_m";

/// One footfall of a walkway file: the footfall (its direction is not in the file: NaN) and the spatial parameters
/// the file states (NaN where empty). The writer computes these parameters from the heels and ignores the fields.
struct WalkwayFootfall {
  Footfall footfall;
  double step_length = std::numeric_limits<double>::quiet_NaN();
  double stride_length = std::numeric_limits<double>::quiet_NaN();
  double step_width = std::numeric_limits<double>::quiet_NaN();
};

namespace detail {

inline std::string fixed6(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6f", value);
  std::string s = buffer;
  if (s == "-0.000000") s = "0.000000";
  return s;
}

}  // namespace detail

/// The walkway file's text for `footfalls` (in heel-strike order) walked along `direction` (unit, floor): the
/// spatial parameters computed from the heels (see the top of this file).
inline std::string walkwayCsvString(const std::vector<WalkwayFootfall>& footfalls, const Eigen::Vector2d& direction) {
  std::string out = std::string(kWalkwayCsvHeader) + "\n";
  const std::size_t n = footfalls.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto at = [&](std::size_t j) -> const Footfall& { return footfalls[j].footfall; };
    const Footfall& f = at(i);
    std::string step, stride, width;
    if (i >= 1 && at(i - 1).side != f.side) {
      step = detail::fixed6(std::abs((f.heel - at(i - 1).heel).dot(direction)));
      if (i >= 2 && at(i - 2).side == f.side)
        stride = detail::fixed6(std::abs((f.heel - at(i - 2).heel).dot(direction)));
    }
    if (i >= 1 && i + 1 < n && at(i - 1).side != f.side && at(i + 1).side != f.side) {
      const Eigen::Vector2d a = at(i - 1).heel, line = at(i + 1).heel - a;
      const Eigen::Vector2d to_heel = f.heel - a;
      if (line.norm() > 0.0)
        width = detail::fixed6(std::abs(line.x() * to_heel.y() - line.y() * to_heel.x()) / line.norm());
    }
    out += std::to_string(i + 1) + "," + toString(f.side) + "," + detail::fixed6(f.heel_strike_time) + "," +
           detail::fixed6(f.toe_off_time) + "," + detail::fixed6(f.heel.x()) + "," + detail::fixed6(f.heel.y()) + "," +
           detail::fixed6(f.toe.x()) + "," + detail::fixed6(f.toe.y()) + "," + (f.heel_first ? "heel" : "forefoot") +
           "," + step + "," + stride + "," + width + "\n";
  }
  return out;
}

/// Writes walkwayCsvString() to `file` atomically. Throws mmc::Error naming the file.
inline void writeWalkwayCsv(const std::filesystem::path& file, const std::vector<WalkwayFootfall>& footfalls,
                            const Eigen::Vector2d& direction) {
  writeFileAtomically(file, walkwayCsvString(footfalls, direction));
}

/// Reads a walkway file. Throws mmc::Error naming the file, the line and the field (a missing or extra field, a
/// field that is not a finite number, an unknown side or initial contact).
inline std::vector<WalkwayFootfall> readWalkwayCsv(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file, std::ios::binary);
  check(in.is_open(), where, "cannot open the file");
  std::string line;
  check(static_cast<bool>(std::getline(in, line)), where, "empty file");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  check(line == kWalkwayCsvHeader, where, "line 1: expected the header '", kWalkwayCsvHeader, "'");
  std::vector<WalkwayFootfall> rows;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream s(line);
    std::string field;
    while (std::getline(s, field, ',')) f.push_back(field);
    if (!line.empty() && line.back() == ',') f.push_back("");
    check(f.size() == 12, where, str("line ", number, ": expected 12 fields, got ", f.size()));
    auto value = [&](int i, bool optional) {
      if (f[i].empty()) {
        check(optional, where, str("line ", number, ", field ", i + 1, ": expected a number"));
        return std::numeric_limits<double>::quiet_NaN();
      }
      char* end = nullptr;
      const double v = std::strtod(f[i].c_str(), &end);
      check(end != f[i].c_str() && *end == '\0', where,
            str("line ", number, ", field ", i + 1, ": expected a number, got '", f[i], "'"));
      // NaN or infinite times and positions would poison the footfall order and every gait parameter.
      check(std::isfinite(v), where, str("line ", number, ", field ", i + 1, ": expected a finite number, got '", f[i],
                                         "' (leave an undefined parameter empty)"));
      return v;
    };
    WalkwayFootfall row;
    Footfall& footfall = row.footfall;
    check(f[1] == "left" || f[1] == "right", where,
          str("line ", number, ": side: expected left or right, got '", f[1], "'"));
    footfall.side = f[1] == "left" ? Side::Left : Side::Right;
    footfall.heel_strike_time = value(2, false);
    footfall.toe_off_time = value(3, false);
    footfall.heel = Eigen::Vector2d(value(4, false), value(5, false));
    footfall.toe = Eigen::Vector2d(value(6, false), value(7, false));
    check(f[8] == "heel" || f[8] == "forefoot", where,
          str("line ", number, ": initial_contact: expected heel or forefoot"));
    footfall.heel_first = f[8] == "heel";
    row.step_length = value(9, true);
    row.stride_length = value(10, true);
    row.step_width = value(11, true);
    rows.push_back(row);
  }
  return rows;
}

/// The footfalls of a walkway file as the metrics take them, sorted by heel strike, each with the footprints'
/// walking direction (metrics::setDirectionsFromHeels()), ready for metrics::compareWithWalkway(). The file's own
/// step lengths and widths are not used: the metrics recompute them the same way from the heels.
inline std::vector<Footfall> walkwayFootfalls(const std::vector<WalkwayFootfall>& rows) {
  std::vector<Footfall> out;
  for (const WalkwayFootfall& row : rows) out.push_back(row.footfall);
  std::stable_sort(out.begin(), out.end(),
                   [](const Footfall& a, const Footfall& b) { return a.heel_strike_time < b.heel_strike_time; });
  metrics::setDirectionsFromHeels(out);
  return out;
}

}  // namespace mmc::io
