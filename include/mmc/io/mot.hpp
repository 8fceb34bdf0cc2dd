// OpenSim .mot / .sto joint-angle files: a writer (version 1, inDegrees=yes) and a tolerant reader.
//
// The format (OpenSim's Storage): a name line, `key=value` header lines (version, nRows, nColumns, inDegrees,
// DataType, ...), `endheader`, a tab-separated line of column labels starting with `time`, then one row per sample.
// In memory mmc uses radians and metres (mmc::Motion); a file with inDegrees=yes holds degrees for rotational
// coordinates and metres for translations, so the conversion happens here, at the io boundary.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/atomic_file.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::io {

namespace detail {
inline constexpr double kMotPi = 3.14159265358979323846;
}  // namespace detail

/// OpenSim's rule for its own models' coordinates, as a default for files without a model: a coordinate is a
/// translation when its name ends in `_tx`, `_ty` or `_tz` (pelvis_tx...), a rotation otherwise.
inline bool isTranslationalCoordinateName(const std::string& name) {
  if (name.size() < 3) return false;
  const std::string tail = name.substr(name.size() - 3);
  return tail == "_tx" || tail == "_ty" || tail == "_tz";
}

/// The coordinate name of an OpenSim 4 state path: "/jointset/hip_r/hip_flexion_r/value" -> "hip_flexion_r";
/// other labels are returned unchanged.
inline std::string coordinateNameFromLabel(const std::string& label) {
  const std::string suffix = "/value";
  if (label.empty() || label[0] != '/') return label;
  std::string path = label;
  if (path.size() > suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0)
    path.erase(path.size() - suffix.size());
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

/// What readMot() returns: the motion (radians, metres), the time of every row (s) and the header facts.
struct MotFile {
  std::string name;           ///< the first line of the file
  Motion motion;              ///< fps = 1 / median time step (0 for fewer than two rows)
  std::vector<double> time;   ///< one per row (s)
  bool in_degrees = false;    ///< what the file's header said
  int header_rows = -1;       ///< nRows as the header says (-1 when absent); the data decide
  int header_columns = -1;    ///< nColumns as the header says (-1 when absent); the labels decide
  std::vector<std::string> labels;  ///< the column labels as written (without `time`)
};

/// Options of readMot().
struct MotReadOptions {
  /// Reduce OpenSim 4 state paths ("/jointset/hip_r/hip_flexion_r/value") to coordinate names.
  bool coordinate_names_from_paths = true;
  /// Which columns are translations (not converted from degrees); default: isTranslationalCoordinateName.
  std::function<bool(const std::string& coordinate_name)> is_translational = isTranslationalCoordinateName;
};

/// Reads an OpenSim .mot or .sto file. Tolerant where real files differ from their headers: nRows and nColumns are
/// recorded but the column labels and the rows decide (OpenSim's own example files say 40 columns and hold 32);
/// fields are separated by tabs or spaces; a trailing separator is allowed. Throws mmc::Error naming the file and
/// line for a missing `endheader`, a missing `time` column, a row with a different number of fields, or a field
/// that is not a finite number (NaN and infinities included: writeMot() cannot write them either).
inline MotFile readMot(const std::filesystem::path& file, const MotReadOptions& options = {}) {
  const std::string where = file.string();
  std::ifstream in(file, std::ios::binary);
  check(in.is_open(), where, "cannot open the file");
  MotFile result;
  std::string line;
  int line_number = 0;
  auto trim = [](std::string s) {
    while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
    std::size_t first = 0;
    while (first < s.size() && (s[first] == ' ' || s[first] == '\t')) ++first;
    return s.substr(first);
  };
  auto lower = [](std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  bool have_end = false;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string text = trim(line);
    if (line_number == 1 && text.find('=') == std::string::npos && lower(text) != "endheader") {
      result.name = text;
      continue;
    }
    if (lower(text) == "endheader") {
      have_end = true;
      break;
    }
    const std::size_t eq = text.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = lower(trim(text.substr(0, eq)));
    const std::string value = trim(text.substr(eq + 1));
    if (key == "indegrees") {
      check(lower(value) == "yes" || lower(value) == "no", where,
            str("line ", line_number, ": inDegrees: expected yes or no, got '", value, "'"));
      result.in_degrees = lower(value) == "yes";
    } else if (key == "nrows" || key == "ncolumns") {
      char* end = nullptr;
      const long n = std::strtol(value.c_str(), &end, 10);
      check(end != value.c_str() && *end == '\0' && n >= 0 && n <= std::numeric_limits<int>::max(), where,
            str("line ", line_number, ": ", key, ": expected a non-negative integer, got '", value, "'"));
      (key == "nrows" ? result.header_rows : result.header_columns) = static_cast<int>(n);
    }
  }
  check(have_end, where, "no 'endheader' line (expected an OpenSim .mot/.sto header)");

  auto split = [](const std::string& text) {
    std::vector<std::string> fields;
    std::string current;
    bool tabs = text.find('\t') != std::string::npos;
    for (char c : text) {
      const bool separator = tabs ? c == '\t' : (c == ' ');
      if (separator) {
        if (!tabs && current.empty()) continue;
        fields.push_back(current);
        current.clear();
      } else {
        current += c;
      }
    }
    if (!current.empty()) fields.push_back(current);
    for (std::string& f : fields) {
      while (!f.empty() && (f.back() == ' ' || f.back() == '\r')) f.pop_back();
      std::size_t first = 0;
      while (first < f.size() && f[first] == ' ') ++first;
      f = f.substr(first);
    }
    while (!fields.empty() && fields.back().empty()) fields.pop_back();
    return fields;
  };

  // Column labels: the first non-empty line after endheader.
  std::vector<std::string> labels;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string text = trim(line);
    if (text.empty()) continue;
    labels = split(text);
    break;
  }
  check(!labels.empty() && lower(labels[0]) == "time", where,
        str("line ", line_number, ": expected the column labels starting with 'time'"));
  result.labels.assign(labels.begin() + 1, labels.end());
  std::vector<std::string> names;
  for (const std::string& label : result.labels)
    names.push_back(options.coordinate_names_from_paths ? coordinateNameFromLabel(label) : label);
  const std::size_t num_columns = names.size();

  std::vector<double> values;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string text = trim(line);
    if (text.empty()) continue;
    const std::vector<std::string> fields = split(text);
    check(fields.size() == num_columns + 1, where,
          str("line ", line_number, ": expected ", num_columns + 1, " fields (time and ", num_columns,
              " columns, as the labels say), got ", fields.size()));
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const char* begin = fields[i].c_str();
      char* end = nullptr;
      const double v = std::strtod(begin, &end);
      check(end != begin && *end == '\0', where,
            str("line ", line_number, ", column ", i + 1, ": expected a number, got '", fields[i], "'"));
      // writeMot() refuses NaN and infinities, and a NaN time would make the rate meaningless: refuse them here too.
      check(std::isfinite(v), where,
            str("line ", line_number, ", column ", i + 1, " (", labels[i], "): expected a finite number, got '", fields[i],
                "'"));
      if (i == 0)
        result.time.push_back(v);
      else
        values.push_back(v);
    }
  }
  const int rows = static_cast<int>(result.time.size());
  result.motion = Motion(rows, names, 0.0);
  result.motion.values = std::move(values);
  if (result.in_degrees) {
    const double to_radians = detail::kMotPi / 180.0;
    for (std::size_t c = 0; c < num_columns; ++c) {
      if (options.is_translational && options.is_translational(names[c])) continue;
      for (int r = 0; r < rows; ++r) result.motion.at(r, static_cast<int>(c)) *= to_radians;
    }
  }
  if (rows >= 2) {
    std::vector<double> steps;
    for (int r = 1; r < rows; ++r) steps.push_back(result.time[r] - result.time[r - 1]);
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    const double dt = steps[steps.size() / 2];
    result.motion.fps = dt > 0.0 ? 1.0 / dt : 0.0;
  }
  return result;
}

/// A table in the layout of OpenSim's Storage files (.mot / .sto), to write: a time column and named columns. The
/// one writer of such files in mmc (joint angles: motString(); force platforms: io/c3d.hpp).
struct StorageTable {
  std::string name = "table";       ///< the first line of the file
  std::vector<std::string> labels;  ///< the column labels, without `time`
  std::vector<double> time;         ///< seconds, one per row
  std::vector<double> values;       ///< rows x labels, row-major, as they are to be written
  bool in_degrees = false;          ///< what the header's inDegrees says
};

/// The text of a Storage file: the name line, version=1, nRows, nColumns (time included), inDegrees=yes|no,
/// endheader, the tab-separated labels starting with `time`, then one row per time, every number with 10 decimals.
/// A NaN is written as "NaN" (which OpenSim reads) when `allow_nan`, otherwise it is an error, as is an infinite
/// value, a label with a tab or line break, or sizes that disagree. Errors name "writeStorage".
inline std::string storageString(const StorageTable& table, bool allow_nan = false) {
  const std::size_t columns = table.labels.size();
  check(table.values.size() == table.time.size() * columns, "writeStorage",
        str("values do not hold rows x columns numbers (", table.values.size(), " for ", table.time.size(), " x ",
            columns, ")"));
  for (const std::string& label : table.labels)
    check(!label.empty() && label.find_first_of("\t\r\n") == std::string::npos, "writeStorage",
          str("column label '", label, "' is empty or contains a tab or line break"));
  std::string out;
  out.reserve((table.time.size() + 8) * (columns + 1) * 16);
  out += table.name + "\nversion=1\nnRows=" + std::to_string(table.time.size()) + "\nnColumns=" +
         std::to_string(columns + 1) + "\ninDegrees=" + (table.in_degrees ? "yes" : "no") + "\nendheader\ntime";
  for (const std::string& c : table.labels) out += "\t" + c;
  out += "\n";
  char buffer[64];
  for (std::size_t r = 0; r < table.time.size(); ++r) {
    check(std::isfinite(table.time[r]), "writeStorage", str("row ", r, ": time ", table.time[r], " is not finite"));
    std::snprintf(buffer, sizeof(buffer), "%.10f", table.time[r]);
    out += buffer;
    for (std::size_t c = 0; c < columns; ++c) {
      const double v = table.values[r * columns + c];
      if (std::isnan(v) && allow_nan) {
        out += "\tNaN";
        continue;
      }
      check(std::isfinite(v), "writeStorage",
            str("column '", table.labels[c], "' row ", r, " is ", v, " (the file cannot hold it)"));
      std::snprintf(buffer, sizeof(buffer), "\t%.10f", v);
      out += buffer;
    }
    out += "\n";
  }
  return out;
}

/// Writes storageString(table, allow_nan) to `file` atomically (a temporary file renamed over it). Throws
/// mmc::Error naming the file.
inline void writeStorage(const std::filesystem::path& file, const StorageTable& table, bool allow_nan = false) {
  std::string contents;
  try {
    contents = storageString(table, allow_nan);
  } catch (const Error& error) {
    throw Error(file.string(), error.what());
  }
  writeFileAtomically(file, contents);
}

/// The text of a .mot file (version=1, inDegrees=yes): a `time` column (start_time + i / fps, s) and one column
/// per coordinate, degrees for rotational ones and metres for translations; 10 decimals. `rotational` holds one flag
/// per coordinate (the model's Coordinate::rotational). Throws mmc::Error for a NaN or infinite value (OpenSim
/// cannot represent a missing angle), a non-positive fps, or a size mismatch.
inline std::string motString(const Motion& motion, const std::vector<bool>& rotational, const std::string& name = "motion",
                             double start_time = 0.0) {
  const int columns = motion.numCoordinates();
  check(static_cast<int>(rotational.size()) == columns, "writeMot",
        str("expected one rotational flag per coordinate (", columns, "), got ", rotational.size()));
  check(motion.fps > 0.0, "writeMot", str("expected a positive fps, got ", motion.fps));
  check(motion.values.size() == static_cast<std::size_t>(motion.frames) * columns, "writeMot",
        "values do not hold frames x coordinates numbers");
  StorageTable table;
  table.name = name;
  table.labels = motion.coordinate_names;
  table.in_degrees = true;
  table.time.reserve(static_cast<std::size_t>(motion.frames));
  table.values.reserve(motion.values.size());
  const double to_degrees = 180.0 / detail::kMotPi;
  for (int f = 0; f < motion.frames; ++f) {
    table.time.push_back(start_time + f / motion.fps);
    for (int c = 0; c < columns; ++c) {
      const double v = motion.at(f, c);
      check(std::isfinite(v), "writeMot",
            str("coordinate '", motion.coordinate_names[c], "' frame ", f, " is ", v, " (a .mot file cannot hold it)"));
      table.values.push_back(rotational[c] ? v * to_degrees : v);
    }
  }
  try {
    return storageString(table);
  } catch (const Error& error) {
    throw Error("writeMot", error.what());
  }
}

/// Writes motString(...) to `file` atomically (a temporary file renamed over it). Throws mmc::Error naming the file.
inline void writeMot(const std::filesystem::path& file, const Motion& motion, const std::vector<bool>& rotational,
                     const std::string& name = "motion", double start_time = 0.0) {
  std::string contents;
  try {
    contents = motString(motion, rotational, name, start_time);
  } catch (const Error& error) {
    throw Error(file.string(), error.what());
  }
  writeFileAtomically(file, contents);
}

}  // namespace mmc::io
