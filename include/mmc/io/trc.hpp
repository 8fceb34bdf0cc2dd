// OpenSim's .trc marker files (read and write) and the CSV of per-point confidence that goes with them.
//
// The .trc layout (Motion Analysis' "PathFileType 4", as OpenSim's TRCFileAdapter reads and writes it), tab separated:
//   PathFileType  4  (X/Y/Z)  <file name>
//   DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
//   100       100         238        41          mm     100           1                   238
//   Frame#  Time  <marker 1>  ""  ""  <marker 2>  ""  ""  ...
//   ""      ""    X1  Y1  Z1  X2  Y2  Z2  ...
//   <blank line>
//   1  0  x y z  x y z  ...          (Frame# counts from 1; Time in seconds)
// A missing point is written as three empty fields, the convention of Motion Analysis / Vicon exports that OpenSim's
// reader turns into NaN (it also reads "NaN", which its own writer prints: e.g. std_walking2_markers.trc).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/atomic_file.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <map>
#include <ostream>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace mmc::io {

/// Length unit of the coordinates in a .trc file.
enum class TrcUnits { kMillimetres, kMetres };

/// How the axes of a .trc file relate to mmc's world frame (Z up).
enum class TrcAxes {
  /// The file holds mmc world coordinates as they are (Z up).
  kWorld,
  /// The file is in OpenSim's Y-up ground frame with the same forward (X) axis. mmc's models define
  /// world_from_opensim_ground = Rx(+90 deg), so opensim = Rx(-90 deg) * world: (x, y, z)_world -> (x, z, -y)_opensim
  /// on writing and (x, y, z)_opensim -> (x, -z, y)_world on reading.
  kOpenSimYUp,
};

/// Options of writeTrc().
struct TrcWriteOptions {
  TrcUnits units = TrcUnits::kMillimetres;
  TrcAxes axes = TrcAxes::kWorld;
  double start_time = 0.0;  ///< Time of the first frame, seconds; frame f is at start_time + f / fps
};

/// Options of readTrc().
struct TrcReadOptions {
  TrcAxes axes = TrcAxes::kWorld;  ///< the frame the file's coordinates are in (converted to mmc's world)
};

namespace detail {

/// The shortest decimal text that reads back to exactly `value` (finite).
inline std::string shortestNumber(double value) {
#if defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
  char buffer[64];
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
#else
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(17);
  out << value;
  return out.str();
#endif
}

inline std::string trim(const std::string& text) {
  std::size_t begin = 0, end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
  return text.substr(begin, end - begin);
}

/// Splits on `separator`, keeping empty fields, each field trimmed of spaces (and of a CR at the end of the line).
inline std::vector<std::string> splitFields(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(separator, start);
    fields.push_back(trim(line.substr(start, end == std::string::npos ? std::string::npos : end - start)));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return fields;
}

inline std::vector<std::string> nonEmpty(std::vector<std::string> fields) {
  fields.erase(std::remove(fields.begin(), fields.end(), std::string()), fields.end());
  return fields;
}

/// Parses a whole field as a number ("NaN", "nan", "-nan(ind)" and the like give NaN); false if it is not one.
inline bool parseNumber(const std::string& text, double& value) {
  if (text.empty()) return false;
  std::string lower;
  for (char c : text) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (lower.find("nan") != std::string::npos && lower.find_first_of("0123456789") == std::string::npos) {
    value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (*begin == '+') ++begin;
#if defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
  const std::from_chars_result result = std::from_chars(begin, end, value);
  return result.ec == std::errc() && result.ptr == end;
#else
  std::istringstream in(std::string(begin, end));
  in.imbue(std::locale::classic());
  in >> value;
  return !in.fail() && in.peek() == std::char_traits<char>::eof();
#endif
}

/// Metres per unit of a .trc Units field (mm, cm, m), or 0 when unknown.
inline double metresPerUnit(const std::string& units) {
  std::string lower;
  for (char c : units) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (lower == "mm") return 1e-3;
  if (lower == "cm") return 1e-2;
  if (lower == "m") return 1.0;
  return 0.0;
}

/// A text file read line by line, with the line number for errors.
class LineReader {
 public:
  explicit LineReader(const std::filesystem::path& file) : where_(file.string()), in_(file, std::ios::binary) {
    check(in_.is_open(), where_, "cannot open the file");
  }
  bool next(std::string& line) {
    if (!std::getline(in_, line)) return false;
    ++number_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  }
  std::string nextRequired(const char* what) {
    std::string line;
    check(next(line), where_, "ends before the ", what, " (line ", number_ + 1, ")");
    return line;
  }
  int number() const { return number_; }
  std::string at() const { return str(where_, ":", number_); }
  const std::string& where() const { return where_; }

 private:
  std::string where_;
  std::ifstream in_;
  int number_ = 0;
};

inline void checkCsvName(const std::string& name, const std::string& where) {
  check(name.find_first_of(",\"\r\n") == std::string::npos, where, "marker name '", name,
        "' contains a comma, quote or line break, which the confidence CSV does not quote");
}

}  // namespace detail

/// Writes marker trajectories (metres, mmc world frame) as an OpenSim .trc file, atomically: DataRate, CameraRate
/// and OrigDataRate = fps, OrigDataStartFrame 1, the chosen units and axes (see TrcAxes), Frame# from 1, Time =
/// start_time + f / fps, numbers in the shortest form that reads back exactly. A point with a non-finite coordinate
/// is written as three empty fields (missing); confidence is not part of a .trc (see writeConfidenceCsv()).
/// Throws mmc::Error naming the file (names with tabs or line breaks, fps not positive, inconsistent sizes).
inline void writeTrc(const std::filesystem::path& file, const MarkerTrajectories& trajectories,
                     const TrcWriteOptions& options = {}) {
  const std::string where = file.string();
  const int markers = trajectories.numMarkers();
  check(trajectories.xyz.size() == static_cast<std::size_t>(trajectories.frames) * markers * 3, where,
        "MarkerTrajectories hold ", trajectories.xyz.size(), " coordinates, expected ", trajectories.frames, " x ",
        markers, " x 3");
  check(std::isfinite(trajectories.fps) && trajectories.fps > 0.0, where, "fps must be positive, got ",
        trajectories.fps);
  check(std::isfinite(options.start_time), where, "start_time must be finite");
  for (const auto& name : trajectories.marker_names) {
    check(!name.empty() && name.find_first_of("\t\r\n") == std::string::npos, where, "marker name '", name,
          "' is empty or contains a tab or line break");
  }
  const double scale = options.units == TrcUnits::kMillimetres ? 1000.0 : 1.0;
  const std::string rate = detail::shortestNumber(trajectories.fps);
  writeFileAtomically(file, [&](std::ostream& out) {
    out << "PathFileType\t4\t(X/Y/Z)\t" << file.filename().string() << "\n";
    out << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
    out << rate << "\t" << rate << "\t" << trajectories.frames << "\t" << markers << "\t"
        << (options.units == TrcUnits::kMillimetres ? "mm" : "m") << "\t" << rate << "\t1\t" << trajectories.frames
        << "\n";
    out << "Frame#\tTime";
    for (const auto& name : trajectories.marker_names) out << "\t" << name << "\t\t";
    out << "\n\t";
    for (int m = 1; m <= markers; ++m) out << "\tX" << m << "\tY" << m << "\tZ" << m;
    out << "\n\n";
    std::string row;
    for (int f = 0; f < trajectories.frames; ++f) {
      row = std::to_string(f + 1);
      row += '\t';
      row += detail::shortestNumber(options.start_time + f / trajectories.fps);
      for (int m = 0; m < markers; ++m) {
        const Eigen::Vector3d p = trajectories.point(f, m);
        if (!p.allFinite()) {
          row += "\t\t\t";
          continue;
        }
        const Eigen::Vector3d q = options.axes == TrcAxes::kOpenSimYUp ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p;
        for (int i = 0; i < 3; ++i) {
          row += '\t';
          row += detail::shortestNumber(q[i] * scale);
        }
      }
      row += '\n';
      out << row;
    }
  });
}

/// Reads an OpenSim / Motion Analysis .trc file into marker trajectories in metres in mmc's world frame (converting
/// the header's Units: mm, cm or m, and the axes given in `options`). Robust to extra tabs and spaces in the header
/// (e.g. the double tabs of OpenSim's markers_walk.trc, the shifted name row of std_walking2_markers.trc), CRLF line
/// ends, blank lines and a trailing tab. Empty fields and "NaN" read as a missing point (NaN, confidence 0; a point
/// with any missing coordinate is missing as a whole, as in OpenSim); other points get confidence 1.
/// fps is the header's DataRate, unless the Time column's median step disagrees with it by more than 1 % (OpenSim
/// reads times from that column: std_walking2_markers.trc says 250 Hz but holds every 10th frame), in which case it
/// is 1 / that step. `times`, when given, receives the Time column (seconds).
/// Throws mmc::Error naming the file and line for a bad header, an unknown unit, a name count other than
/// NumMarkers, a row with too few or too many fields, a field that is not a number, or a NumFrames that does not
/// match the rows.
inline MarkerTrajectories readTrc(const std::filesystem::path& file, const TrcReadOptions& options = {},
                                  std::vector<double>* times = nullptr) {
  detail::LineReader reader(file);
  const std::string& where = reader.where();

  const std::vector<std::string> first = detail::nonEmpty(detail::splitFields(reader.nextRequired("header"), '\t'));
  check(!first.empty() && first[0].rfind("PathFileType", 0) == 0, reader.at(),
        "expected a .trc file starting with 'PathFileType'");

  const std::vector<std::string> keys = detail::nonEmpty(detail::splitFields(reader.nextRequired("header keys"), '\t'));
  const std::string keys_at = reader.at();
  const std::vector<std::string> values =
      detail::nonEmpty(detail::splitFields(reader.nextRequired("header values"), '\t'));
  check(keys.size() == values.size(), reader.at(), keys.size(), " header keys (line ", reader.number() - 1, ") but ",
        values.size(), " values");
  std::map<std::string, std::string> header;
  for (std::size_t i = 0; i < keys.size(); ++i) header[keys[i]] = values[i];
  const auto require = [&](const std::string& key) -> const std::string& {
    const auto it = header.find(key);
    check(it != header.end(), keys_at, "the header has no ", key);
    return it->second;
  };
  const auto number = [&](const std::string& key) {
    double value = 0.0;
    check(detail::parseNumber(require(key), value) && std::isfinite(value), reader.at(), key, " '", require(key),
          "' is not a number");
    return value;
  };
  const double data_rate = number("DataRate");
  check(data_rate > 0.0, reader.at(), "DataRate must be positive, got ", data_rate);
  const double num_markers_value = number("NumMarkers");
  const double num_frames_value = number("NumFrames");
  check(num_markers_value >= 0 && num_markers_value == std::floor(num_markers_value) && num_markers_value < 1e7,
        reader.at(), "NumMarkers '", require("NumMarkers"), "' is not a count");
  check(num_frames_value >= 0 && num_frames_value == std::floor(num_frames_value) && num_frames_value < 2e9,
        reader.at(), "NumFrames '", require("NumFrames"), "' is not a count");
  const int num_markers = static_cast<int>(num_markers_value);
  const int num_frames = static_cast<int>(num_frames_value);
  const double metres = detail::metresPerUnit(require("Units"));
  check(metres > 0.0, reader.at(), "unknown Units '", require("Units"), "' (expected mm, cm or m)");

  std::vector<std::string> names = detail::nonEmpty(detail::splitFields(reader.nextRequired("marker names"), '\t'));
  check(names.size() >= 2 && names[0] == "Frame#" && names[1] == "Time", reader.at(),
        "expected the column names 'Frame#', 'Time' and the marker names");
  names.erase(names.begin(), names.begin() + 2);
  std::map<std::string, std::size_t> column_of;  // markers are found by name downstream: one column per name
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto [it, inserted] = column_of.emplace(names[i], i);
    check(inserted, reader.at(), "marker '", names[i], "' is named twice (markers ", it->second + 1, " and ", i + 1,
          ")");
  }
  check(static_cast<int>(names.size()) == num_markers, reader.at(), names.size(), " marker names, but NumMarkers is ",
        num_markers);
  const std::vector<std::string> axes =
      detail::nonEmpty(detail::splitFields(reader.nextRequired("coordinate names"), '\t'));
  check(static_cast<int>(axes.size()) == 3 * num_markers, reader.at(), axes.size(),
        " coordinate names (X1 Y1 Z1 ...), expected ", 3 * num_markers);

  MarkerTrajectories trajectories(0, names, data_rate);
  std::vector<double> time;
  const std::size_t expected = 2 + 3 * static_cast<std::size_t>(num_markers);
  std::string line;
  while (reader.next(line)) {
    if (detail::trim(line).empty()) continue;
    std::vector<std::string> fields = detail::splitFields(line, '\t');
    while (fields.size() > expected && fields.back().empty()) fields.pop_back();  // trailing tabs
    check(fields.size() == expected, reader.at(), fields.size(), " fields, expected ", expected, " (Frame#, Time and ",
          num_markers, " x 3 coordinates)");
    double t = 0.0;
    check(detail::parseNumber(fields[1], t) && std::isfinite(t), reader.at(), "Time '", fields[1],
          "' is not a number");
    time.push_back(t);
    for (int m = 0; m < num_markers; ++m) {
      Eigen::Vector3d p;
      bool present = true;
      for (int i = 0; i < 3; ++i) {
        const std::string& field = fields[2 + 3 * static_cast<std::size_t>(m) + i];
        if (field.empty()) {
          present = false;
          continue;
        }
        check(detail::parseNumber(field, p[i]), reader.at(), "marker ", names[static_cast<std::size_t>(m)], " ",
              "XYZ"[i], ": '", field, "' is not a number");
        if (!std::isfinite(p[i])) present = false;
      }
      if (present) {
        p *= metres;
        if (options.axes == TrcAxes::kOpenSimYUp) p = Eigen::Vector3d(p.x(), -p.z(), p.y());
        trajectories.xyz.insert(trajectories.xyz.end(), p.data(), p.data() + 3);
        trajectories.confidence.push_back(1.0);
      } else {
        trajectories.xyz.insert(trajectories.xyz.end(), 3, std::numeric_limits<double>::quiet_NaN());
        trajectories.confidence.push_back(0.0);
      }
    }
    check(time.size() < static_cast<std::size_t>(std::numeric_limits<int>::max()), reader.at(), "too many rows");
  }
  trajectories.frames = static_cast<int>(time.size());
  check(trajectories.frames == num_frames, where, "the header says NumFrames ", num_frames, " but the file has ",
        trajectories.frames, " data rows");
  if (trajectories.frames >= 2) {
    std::vector<double> steps(time.size() - 1);
    for (std::size_t i = 0; i + 1 < time.size(); ++i) steps[i] = time[i + 1] - time[i];
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    const double step = steps[steps.size() / 2];
    if (step > 0.0 && std::abs(step * data_rate - 1.0) > 0.01) trajectories.fps = 1.0 / step;
  }
  if (times != nullptr) *times = std::move(time);
  return trajectories;
}

/// Writes the per-point confidence of marker trajectories as CSV, atomically: a header `frame,time,<marker>...`,
/// then one row per frame with the frame number (from 1, as Frame# in the .trc), the time (start_time + f / fps,
/// seconds) and one confidence per marker, in the shortest form that reads back exactly; a non-finite confidence is
/// written as an empty field. Throws mmc::Error naming the file (marker names may not hold commas or quotes).
inline void writeConfidenceCsv(const std::filesystem::path& file, const MarkerTrajectories& trajectories,
                               double start_time = 0.0) {
  const std::string where = file.string();
  const int markers = trajectories.numMarkers();
  check(trajectories.confidence.size() == static_cast<std::size_t>(trajectories.frames) * markers, where,
        "MarkerTrajectories hold ", trajectories.confidence.size(), " confidences, expected ", trajectories.frames,
        " x ", markers);
  check(std::isfinite(trajectories.fps) && trajectories.fps > 0.0, where, "fps must be positive, got ",
        trajectories.fps);
  for (const auto& name : trajectories.marker_names) detail::checkCsvName(name, where);
  writeFileAtomically(file, [&](std::ostream& out) {
    out << "frame,time";
    for (const auto& name : trajectories.marker_names) out << ',' << name;
    out << '\n';
    std::string row;
    for (int f = 0; f < trajectories.frames; ++f) {
      row = std::to_string(f + 1) + ',' + detail::shortestNumber(start_time + f / trajectories.fps);
      for (int m = 0; m < markers; ++m) {
        const double c = trajectories.pointConfidence(f, m);
        row += ',';
        if (std::isfinite(c)) row += detail::shortestNumber(c);
      }
      row += '\n';
      out << row;
    }
  });
}

/// Reads a confidence CSV written by writeConfidenceCsv() into `trajectories.confidence`: the marker names must be
/// those of `trajectories` in the same order and the rows as many as its frames. Empty fields read as NaN. Throws
/// mmc::Error naming the file and line.
inline void readConfidenceCsv(const std::filesystem::path& file, MarkerTrajectories& trajectories) {
  detail::LineReader reader(file);
  std::vector<std::string> header = detail::splitFields(reader.nextRequired("header"), ',');
  check(header.size() >= 2 && header[0] == "frame" && header[1] == "time", reader.at(),
        "expected the columns frame, time and one per marker");
  header.erase(header.begin(), header.begin() + 2);
  check(header == trajectories.marker_names, reader.at(), "the marker names differ from the trajectories' (",
        header.size(), " columns for ", trajectories.numMarkers(), " markers)");
  const std::size_t expected = 2 + header.size();
  std::vector<double> confidence;
  confidence.reserve(static_cast<std::size_t>(trajectories.frames) * header.size());
  std::string line;
  int rows = 0;
  while (reader.next(line)) {
    if (detail::trim(line).empty()) continue;
    const std::vector<std::string> fields = detail::splitFields(line, ',');
    check(fields.size() == expected, reader.at(), fields.size(), " fields, expected ", expected);
    for (std::size_t i = 2; i < fields.size(); ++i) {
      double c = std::numeric_limits<double>::quiet_NaN();
      check(fields[i].empty() || detail::parseNumber(fields[i], c), reader.at(), "column ", header[i - 2], ": '",
            fields[i], "' is not a number");
      confidence.push_back(c);
    }
    ++rows;
  }
  check(rows == trajectories.frames, reader.where(), rows, " rows, but the trajectories have ", trajectories.frames,
        " frames");
  trajectories.confidence = std::move(confidence);
}

}  // namespace mmc::io
