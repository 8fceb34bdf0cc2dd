// Reading and writing camera calibrations as anipose / Pose2Sim TOML, and reading caliscope's camera_array.toml.
//
// anipose / Pose2Sim layout (one table per camera, any table name; [metadata] is not a camera):
//   [cam_01]
//   name = "cam_01"
//   size = [1088.0, 1920.0]                        # [width, height] in pixels
//   matrix = [[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]
//   distortions = [k1, k2, p1, p2]                 # or [k1, k2, p1, p2, k3]; fisheye: [k1, k2, k3, k4]
//   rotation = [rx, ry, rz]                        # Rodrigues vector of camera_from_world (a 3x3 matrix is accepted)
//   translation = [tx, ty, tz]                     # metres, x_cam = R X_world + t
//   fisheye = false                                # optional, default false
// caliscope layout ([cameras.<id>] tables with cam_id, size, matrix, distortions, a 3x3 rotation matrix and the
// translation; its other keys, e.g. error, grid_count, rotation_count, ignore, are not read).
// Reading errors throw mmc::Error naming the file, the table, the key and what was expected, e.g.
// "Calib.toml: [cam_02] matrix: expected 3x3 numbers, got 2 rows (line 14)".
#pragma once

#include <mmc/camera/camera.hpp>
#include <mmc/core/error.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/toml.hpp>

#include <toml++/toml.h>

#include <Eigen/Core>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace mmc::io {

/// How to interpret the distortion coefficients of a calibration file.
struct CalibrationTomlOptions {
  /// Read pinhole (non-fisheye) cameras as BrownConradyK1 instead of BrownConrady. Every coefficient but k1 must then
  /// be exactly 0 in the file (otherwise mmc::Error: the camera would silently project differently).
  bool brown_conrady_k1 = false;
};

namespace detail {

inline const char* tomlTypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

/// Reads the keys of one camera table, with messages "<file>: [<table>] <key>: expected ..., got ... (line N)".
class TomlCameraTable {
 public:
  TomlCameraTable(std::string file, std::string table_name, const toml::table& table)
      : file_(std::move(file)), table_name_(std::move(table_name)), table_(table) {}

  const std::string& file() const { return file_; }
  const std::string& name() const { return table_name_; }
  bool has(const std::string& key) const { return table_.contains(key); }

  [[noreturn]] void fail(const std::string& key, const toml::node* at, const std::string& message) const {
    std::string text = str("[", table_name_, "]", key.empty() ? "" : " ", key, ": ", message);
    if (at && at->source().begin.line > 0) text += str(" (line ", at->source().begin.line, ")");
    throw Error(file_, text);
  }

  const toml::node& required(const std::string& key, const std::string& expected) const {
    const toml::node* node = table_.get(key);
    if (!node) fail(key, &table_, str("missing key (expected ", expected, ")"));
    return *node;
  }

  std::string string(const std::string& key, const std::string& fallback) const {
    const toml::node* node = table_.get(key);
    if (!node) return fallback;
    if (!node->is_string()) fail(key, node, str("expected a string, got ", tomlTypeName(*node)));
    return node->as_string()->get();
  }

  bool boolean(const std::string& key, bool fallback) const {
    const toml::node* node = table_.get(key);
    if (!node) return fallback;
    if (!node->is_boolean()) fail(key, node, str("expected true or false, got ", tomlTypeName(*node)));
    return node->as_boolean()->get();
  }

  /// A finite number (TOML integer or float); `label` names it in messages, e.g. "matrix[1][2]".
  double number(const toml::node& node, const std::string& label) const {
    double value = 0.0;
    if (const auto* floating = node.as_floating_point()) {
      value = floating->get();
    } else if (const auto* integer = node.as_integer()) {
      value = static_cast<double>(integer->get());
    } else {
      fail(label, &node, str("expected a number, got ", tomlTypeName(node)));
    }
    if (!std::isfinite(value)) fail(label, &node, str("expected a finite number, got ", value));
    return value;
  }

  /// An array of numbers; its size must be one of `allowed_sizes` (empty: any size but 0).
  std::vector<double> numbers(const std::string& key, const std::vector<std::size_t>& allowed_sizes,
                              const std::string& expected) const {
    return numbers(key, required(key, expected), allowed_sizes, expected);
  }

  std::vector<double> numbers(const std::string& key, const toml::node& node,
                              const std::vector<std::size_t>& allowed_sizes, const std::string& expected) const {
    const toml::array* array = node.as_array();
    if (!array) fail(key, &node, str("expected ", expected, ", got ", tomlTypeName(node)));
    const bool size_ok = allowed_sizes.empty() ? !array->empty()
                                               : std::find(allowed_sizes.begin(), allowed_sizes.end(),
                                                           array->size()) != allowed_sizes.end();
    if (!size_ok) fail(key, &node, str("expected ", expected, ", got ", array->size(), " values"));
    std::vector<double> values;
    for (std::size_t i = 0; i < array->size(); ++i) values.push_back(number((*array)[i], str(key, "[", i, "]")));
    return values;
  }

  /// A 3x3 array of numbers (row-major, an array of 3 rows).
  Eigen::Matrix3d matrix3(const std::string& key, const toml::node& node) const {
    const std::string expected = "3x3 numbers";
    const toml::array* rows = node.as_array();
    if (!rows) fail(key, &node, str("expected ", expected, ", got ", tomlTypeName(node)));
    if (rows->size() != 3) fail(key, &node, str("expected ", expected, ", got ", rows->size(), " rows"));
    Eigen::Matrix3d matrix;
    for (std::size_t r = 0; r < 3; ++r) {
      const toml::array* row = (*rows)[r].as_array();
      if (!row) fail(key, &node, str("expected ", expected, ", row ", r, " is ", tomlTypeName((*rows)[r])));
      if (row->size() != 3) fail(key, &node, str("expected ", expected, ", row ", r, " has ", row->size(), " values"));
      for (std::size_t c = 0; c < 3; ++c) {
        matrix(static_cast<int>(r), static_cast<int>(c)) = number((*row)[c], str(key, "[", r, "][", c, "]"));
      }
    }
    return matrix;
  }

  Eigen::Matrix3d matrix3(const std::string& key) const { return matrix3(key, required(key, "3x3 numbers")); }

  Eigen::Vector3d vector3(const std::string& key) const {
    const std::vector<double> v = numbers(key, {3}, "3 numbers");
    return {v[0], v[1], v[2]};
  }

  /// The translation of camera_from_world in metres. Its length is the camera's distance from the world origin;
  /// beyond kMaxCameraDistance it is refused as a calibration in millimetres (anipose writes whatever unit its
  /// board was given in), which would otherwise triangulate a subject a thousand times too large.
  static constexpr double kMaxCameraDistance = 100.0;  // m: larger than any capture room
  Eigen::Vector3d translation(const std::string& key) const {
    const Eigen::Vector3d t = vector3(key);
    if (t.norm() > kMaxCameraDistance) {
      fail(key, table_.get(key), str("the camera is ", t.norm(), " m from the world origin: a calibration in ",
                                     "millimetres? (expected metres, within ", kMaxCameraDistance, " m)"));
    }
    return t;
  }

  /// size = [width, height]: positive whole numbers (written as integers or floats).
  std::pair<int, int> imageSize(const std::string& key) const {
    const std::string expected = "[width, height] in pixels";
    const toml::node& node = required(key, expected);
    const std::vector<double> size = numbers(key, node, {2}, expected);
    for (double value : size) {
      if (!(value >= 1.0 && value <= std::numeric_limits<int>::max() && value == std::floor(value))) {
        fail(key, &node, str("expected ", expected, " as positive whole numbers, got [", size[0], ", ", size[1], "]"));
      }
    }
    return {static_cast<int>(size[0]), static_cast<int>(size[1])};
  }

  /// The camera_from_world rotation: a Rodrigues vector (3 numbers) or a 3x3 matrix.
  struct Rotation {
    bool is_matrix = false;
    Eigen::Vector3d rodrigues = Eigen::Vector3d::Zero();
    Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();
  };
  Rotation rotation(const std::string& key) const {
    const toml::node& node = required(key, "a Rodrigues vector (3 numbers) or a 3x3 matrix");
    const toml::array* array = node.as_array();
    Rotation rotation;
    if (array && !array->empty() && (*array)[0].is_array()) {
      rotation.is_matrix = true;
      rotation.matrix = matrix3(key, node);
    } else {
      const std::vector<double> v = numbers(key, node, {3}, "a Rodrigues vector (3 numbers) or a 3x3 matrix");
      rotation.rodrigues = {v[0], v[1], v[2]};
    }
    return rotation;
  }

  /// Builds the camera; errors of the Camera's own validation (e.g. a non-orthonormal rotation) get the file and
  /// table prefixed.
  Camera makeCamera(const std::string& camera_name, int width, int height, CameraModelKind kind,
                    const Eigen::Matrix3d& K, std::vector<double> distortion, const Rotation& rotation,
                    const Eigen::Vector3d& translation) const {
    try {
      const CameraIntrinsics intrinsics = CameraIntrinsics::fromMatrix(K, "");
      if (rotation.is_matrix) {
        return Camera(camera_name, width, height, kind, intrinsics, std::move(distortion), rotation.matrix,
                      translation);
      }
      return Camera::fromRodrigues(camera_name, width, height, kind, intrinsics, std::move(distortion),
                                   rotation.rodrigues, translation);
    } catch (const Error& error) {
      fail("", &table_, error.what());
    }
  }

  /// The distortion coefficients and model kind: fisheye = true -> Fisheye (k1..k4); otherwise 4 or 5 values
  /// (k1, k2, p1, p2[, k3], k3 = 0 when absent) -> BrownConrady, or BrownConradyK1 if the options say so.
  std::pair<CameraModelKind, std::vector<double>> distortionModel(const std::string& key,
                                                                  const CalibrationTomlOptions& options) const {
    const bool fisheye = boolean("fisheye", false);
    if (fisheye) {
      return {CameraModelKind::Fisheye, numbers(key, {4}, "4 numbers (fisheye k1, k2, k3, k4)")};
    }
    const std::string expected = "4 or 5 numbers (k1, k2, p1, p2[, k3])";
    const toml::node& node = required(key, expected);
    std::vector<double> distortion = numbers(key, node, {4, 5}, expected);
    if (distortion.size() == 4) distortion.push_back(0.0);
    if (!options.brown_conrady_k1) return {CameraModelKind::BrownConrady, distortion};
    static const char* const kNames[] = {"k1", "k2", "p1", "p2", "k3"};
    for (std::size_t i = 1; i < distortion.size(); ++i) {
      if (distortion[i] != 0.0) {
        fail(key, &node, str("reading as brown_conrady_k1 needs k2 = p1 = p2 = k3 = 0, got ", kNames[i], " = ",
                             distortion[i]));
      }
    }
    return {CameraModelKind::BrownConradyK1, {distortion[0]}};
  }

 private:
  std::string file_;
  std::string table_name_;
  const toml::table& table_;
};

// parseTomlFile, tomlNumber, tomlString, tomlKey: io/toml.hpp (one helper for every TOML file mmc reads or writes).
using io::parseTomlFile;
using io::tomlKey;
using io::tomlNumber;
using io::tomlString;

/// The source line a node starts at (0 when unknown): the order of tables in the file.
inline std::uint32_t lineOf(const toml::node& node) { return node.source().begin.line; }

}  // namespace detail

/// Reads a caliscope camera_array.toml ([cameras.<id>] tables). Cameras are named "cam_<cam_id>" (caliscope's own
/// naming) and ordered by cam_id. caliscope stores 5 Brown-Conrady coefficients and a 3x3 camera_from_world matrix.
inline CameraRig readCaliscopeCameraArray(const std::filesystem::path& file,
                                          const CalibrationTomlOptions& options = {}) {
  const std::string where = file.string();
  const toml::table root = detail::parseTomlFile(file);
  const toml::node* cameras_node = root.get("cameras");
  check(cameras_node && cameras_node->is_table(), where,
        "expected caliscope's [cameras.<id>] tables, found no [cameras] table");
  struct Entry {
    std::int64_t id;
    Camera camera;
  };
  std::vector<Entry> entries;
  for (const auto& [key, node] : *cameras_node->as_table()) {
    const std::string table_name = str("cameras.", key.str());
    const toml::table* table = node.as_table();
    if (!table) throw Error(where, str("[", table_name, "]: expected a camera table, got ", detail::tomlTypeName(node)));
    const detail::TomlCameraTable camera_table(where, table_name, *table);
    std::int64_t id = 0;
    if (const toml::node* id_node = table->get("cam_id")) {
      if (!id_node->is_integer()) {
        camera_table.fail("cam_id", id_node, str("expected an integer, got ", detail::tomlTypeName(*id_node)));
      }
      id = id_node->as_integer()->get();
    } else {
      try {
        id = std::stoll(std::string(key.str()));
      } catch (const std::exception&) {
        camera_table.fail("cam_id", table, "missing key (expected an integer camera id)");
      }
    }
    const auto [width, height] = camera_table.imageSize("size");
    const Eigen::Matrix3d K = camera_table.matrix3("matrix");
    auto [kind, distortion] = camera_table.distortionModel("distortions", options);
    const auto rotation = camera_table.rotation("rotation");
    const Eigen::Vector3d translation = camera_table.translation("translation");
    entries.push_back({id, camera_table.makeCamera(str("cam_", id), width, height, kind, K, std::move(distortion),
                                                   rotation, translation)});
  }
  check(!entries.empty(), where, "[cameras] has no camera tables");
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.id < b.id; });
  CameraRig rig;
  for (Entry& entry : entries) {
    check(!rig.indexOf(entry.camera.name()), where, "two cameras have cam_id ", entry.id);
    rig.add(std::move(entry.camera));
  }
  return rig;
}

/// Reads an anipose / Pose2Sim calibration TOML (see the top of this file); a file in caliscope's layout (a
/// [cameras] table of tables) is read with readCaliscopeCameraArray(). Every top-level table but [metadata] is a
/// camera, named by its `name` key (or the table name), in the order of the file. The [metadata] table is copied to
/// *metadata when given (an empty table when the file has none).
inline CameraRig readCalibrationToml(const std::filesystem::path& file, const CalibrationTomlOptions& options = {},
                                     toml::table* metadata = nullptr) {
  const std::string where = file.string();
  const toml::table root = detail::parseTomlFile(file);
  if (const toml::node* cameras = root.get("cameras"); cameras && cameras->is_table()) {
    if (metadata) *metadata = toml::table{};
    return readCaliscopeCameraArray(file, options);
  }
  if (metadata) *metadata = toml::table{};
  struct Entry {
    std::uint32_t line;
    std::string table;
    Camera camera;
  };
  std::vector<Entry> entries;
  for (const auto& [key, node] : root) {
    const std::string table_name(key.str());
    if (table_name == "metadata") {
      if (!node.is_table()) {
        throw Error(where, str("metadata: expected a table, got ", detail::tomlTypeName(node), " (line ",
                               detail::lineOf(node), ")"));
      }
      if (metadata) *metadata = *node.as_table();
      continue;
    }
    const toml::table* table = node.as_table();
    if (!table) {
      throw Error(where, str(table_name, ": expected a camera table [", table_name, "], got ",
                             detail::tomlTypeName(node), " (line ", detail::lineOf(node), ")"));
    }
    const detail::TomlCameraTable camera_table(where, table_name, *table);
    const std::string camera_name = camera_table.string("name", table_name);
    const auto [width, height] = camera_table.imageSize("size");
    const Eigen::Matrix3d K = camera_table.matrix3("matrix");
    auto [kind, distortion] = camera_table.distortionModel("distortions", options);
    const auto rotation = camera_table.rotation("rotation");
    const Eigen::Vector3d translation = camera_table.translation("translation");
    entries.push_back({detail::lineOf(*table), table_name,
                       camera_table.makeCamera(camera_name, width, height, kind, K, std::move(distortion), rotation,
                                               translation)});
  }
  check(!entries.empty(), where, "no camera tables (expected [cam_N] tables with name, size, matrix, distortions, ",
        "rotation, translation)");
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.line < b.line; });
  CameraRig rig;
  for (Entry& entry : entries) {
    const std::string name = entry.camera.name();
    check(!rig.indexOf(name), where, "[", entry.table, "] name: camera '", name, "' is already in the rig");
    rig.add(std::move(entry.camera));
  }
  return rig;
}

/// The anipose / Pose2Sim TOML text of a rig: one table per camera, named by the camera, in rig order, with the
/// keys in the order Pose2Sim writes them; numbers in the shortest form that reads back to the same double (exact
/// round trip). BrownConrady writes 5 coefficients, BrownConradyK1 writes [k1, 0, 0, 0, 0] (what OpenCV, anipose and
/// Pose2Sim read; read it back with brown_conrady_k1), Fisheye writes k1..k4 and fisheye = true. A non-empty
/// `metadata` is written as the [metadata] table.
inline std::string calibrationTomlString(const CameraRig& rig, const toml::table& metadata = {}) {
  using detail::tomlNumber;
  std::ostringstream out;
  auto numbers = [](const double* values, std::size_t count) {
    std::string text = "[";
    for (std::size_t i = 0; i < count; ++i) text += (i ? ", " : "") + tomlNumber(values[i]);
    return text + "]";
  };
  for (const Camera& camera : rig) {
    check(camera.name() != "metadata", "calibration TOML", "a camera cannot be named 'metadata' (the table name ",
          "is reserved)");
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> K = camera.K();
    std::vector<double> distortion = camera.distortion();
    if (camera.kind() == CameraModelKind::BrownConradyK1) distortion.resize(5, 0.0);
    out << "[" << detail::tomlKey(camera.name()) << "]\n"
        << "name = " << detail::tomlString(camera.name()) << "\n"
        << "size = [" << camera.width() << ", " << camera.height() << "]\n"
        << "matrix = [" << numbers(K.row(0).data(), 3) << ", " << numbers(K.row(1).data(), 3) << ", "
        << numbers(K.row(2).data(), 3) << "]\n"
        << "distortions = " << numbers(distortion.data(), distortion.size()) << "\n"
        << "rotation = " << numbers(camera.rodrigues().data(), 3) << "\n"
        << "translation = " << numbers(camera.translation().data(), 3) << "\n"
        << "fisheye = " << (camera.kind() == CameraModelKind::Fisheye ? "true" : "false") << "\n\n";
  }
  if (!metadata.empty()) {
    toml::table wrapper;
    wrapper.insert_or_assign("metadata", metadata);
    out << toml::toml_formatter{wrapper} << "\n";
  }
  return out.str();
}

/// Writes a rig as an anipose / Pose2Sim calibration TOML (see calibrationTomlString()), through a temporary file
/// in the same folder renamed over `file`. Throws mmc::Error naming the file.
inline void writeCalibrationToml(const std::filesystem::path& file, const CameraRig& rig,
                                 const toml::table& metadata = {}) {
  check(!rig.empty(), file.string(), "cannot write a calibration without cameras");
  std::string contents;
  try {
    contents = calibrationTomlString(rig, metadata);
  } catch (const Error& error) {
    throw Error(file.string(), error.what());
  }
  writeFileAtomically(file, contents);
}

/// Adds `camera` to the calibration TOML `file` and returns the rig written: the file's cameras (when it exists) but
/// a namesake of `camera`, in their order, then `camera`. Running it once per camera builds a rig's file, as
/// `mmc calibrate intrinsics --out` does. The file's [metadata] is not kept. Throws mmc::Error naming the file (an
/// existing file that does not read as a calibration is an error, not replaced).
inline CameraRig addCameraToCalibrationToml(const std::filesystem::path& file, const Camera& camera) {
  CameraRig rig;
  if (std::filesystem::exists(file)) {
    for (const Camera& existing : readCalibrationToml(file))
      if (existing.name() != camera.name()) rig.add(existing);
  }
  rig.add(camera);
  writeCalibrationToml(file, rig);
  return rig;
}

}  // namespace mmc::io
