// C3D motion-capture files (read): the header, the parameter section, 3D points, analog channels and force
// platforms of type 2 and 4, as the C3D format's user guide (c3d.org, "The C3D File Format: A Technical User Guide")
// lays them out.
//
// A C3D file is a sequence of 512-byte blocks: the header (block 1; its first byte is the parameter section's block
// number, its second 0x50), the parameter section (groups and parameters: POINT, ANALOG, FORCE_PLATFORM, ...), then
// the data: per frame, every point as x y z and a residual word, then every analog sample of the frame (ANALOG
// channels x samples per frame). Values are int16 or, when the point scale factor is negative, 32-bit floats, in the
// byte order and float format of the processor type written in the parameter section: 84 Intel (little-endian IEEE),
// 85 DEC (little-endian integers, VAX F floats) or 86 MIPS (big-endian IEEE). All three are read.
//
// What this reader gives (C3dFile): the markers in metres in the lab frame of the file (converted from POINT:UNITS;
// not rotated: walking2.c3d of OpenSim's tests is Z-up), invalid samples (negative residual word) as NaN with
// confidence 0; the analog channels scaled to their ANALOG:UNITS; each force platform's corners, origin and channels
// and, per analog sample, the force, the moment about the centre of its working surface, the centre of pressure and
// the free moment, in newtons, newton metres and metres in the lab frame. The conventions are ezc3d's (what
// OpenSim's C3DFileAdapter uses), checked against OpenSim's expected files in tests/io/test_c3d.cpp.
// Every size is checked against the file's size before anything is allocated; every error is one mmc::Error naming
// the file and the byte offset or the parameter (GROUP:NAME and the byte of its record).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/trc.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace mmc::io {

/// The processor type of a C3D file's parameter section (byte 4): the byte order and float format of every number.
enum class C3dProcessor {
  kIntel = 84,  ///< little-endian, IEEE 754 floats
  kDec = 85,    ///< little-endian integers, VAX F floats (16-bit words swapped, exponent bias 128 + hidden 0.5)
  kMips = 86,   ///< big-endian, IEEE 754 floats (SGI / MIPS)
};

/// One parameter of the parameter section, as stored: its values are numbers (types 1, 2, 4) or strings (type -1).
struct C3dParameter {
  std::string group;        ///< the group's name (POINT, ANALOG, ...)
  std::string name;         ///< the parameter's name (USED, LABELS, ...)
  std::string description;
  int type = 0;             ///< -1 characters, 1 signed byte, 2 int16, 4 float
  std::vector<int> dimensions;  ///< empty for a scalar
  bool locked = false;      ///< a negative name length in the file
  std::size_t offset = 0;   ///< byte of the record in the file (for messages)
  std::vector<double> numbers;      ///< types 1, 2 and 4, in the file's order (first dimension fastest)
  /// type -1: one string per column (dimensions[0] characters each), trailing spaces and NULs removed; a scalar or
  /// one-dimensional character parameter is one string.
  std::vector<std::string> strings;
};

/// Points of a C3D file that are not markers (POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS: Vicon's model
/// outputs), in their own units as stored; invalid samples are NaN.
struct C3dOtherPoints {
  std::vector<std::string> labels;
  std::vector<std::string> kinds;  ///< the POINT parameter that names it: ANGLES, FORCES, MOMENTS, POWERS or SCALARS
  std::vector<double> xyz;         ///< frames x points x 3, row-major
};

/// The analog channels: values per analog sample (point frames x samples per frame), scaled as the C3D guide says,
/// value = (stored - ANALOG:OFFSET) x ANALOG:SCALE x ANALOG:GEN_SCALE, in the channel's ANALOG:UNITS.
struct C3dAnalog {
  std::vector<std::string> labels;        ///< ANALOG:LABELS (+ LABELS2, ...)
  std::vector<std::string> units;         ///< ANALOG:UNITS ("" where absent)
  std::vector<std::string> descriptions;  ///< ANALOG:DESCRIPTIONS ("" where absent)
  std::vector<double> scale;              ///< ANALOG:SCALE per channel
  std::vector<double> offset;             ///< ANALOG:OFFSET per channel
  double gen_scale = 1.0;                 ///< ANALOG:GEN_SCALE
  bool unsigned_integers = false;         ///< ANALOG:FORMAT "UNSIGNED" (integer files: stored words are uint16)
  double rate = 0.0;                      ///< Hz: the point rate x samples per frame (as ezc3d and OpenSim)
  int samples_per_frame = 0;
  int samples = 0;                        ///< frames x samples_per_frame
  std::vector<double> values;             ///< samples x channels, row-major

  int numChannels() const { return static_cast<int>(labels.size()); }
  double at(int sample, int channel) const {
    return values[static_cast<std::size_t>(sample) * labels.size() + static_cast<std::size_t>(channel)];
  }
  /// The channel named `label`, or -1.
  int find(const std::string& label) const {
    for (int i = 0; i < numChannels(); ++i)
      if (labels[i] == label) return i;
    return -1;
  }
};

/// A force platform (FORCE_PLATFORM group) and, for types 2 and 4, its wrench per analog sample in the lab frame.
///
/// Conventions (ezc3d's ForcePlatform, used by OpenSim's C3DFileAdapter): the plate frame's axes in the lab are
/// x = (c1 - c2) / |c1 - c2|, z along x cross (c1 - c4), y = z cross x, from the corners c1..c4 as stored, so
/// lab = lab_from_plate * plate. The channels give the force the plate measures (the load on the plate, not the
/// reaction on the foot) and the moment about the sensor's origin, in the plate frame; type 4 first multiplies the six
/// channels by FORCE_PLATFORM:CAL_MATRIX. `origin` is the vector from the sensor's origin to the centre of the working
/// surface, in the plate frame; writers disagree on its sign, so it is negated when its z is positive (the surface is
/// above the sensor and the plate's z points down), as ezc3d does. Then, in the plate frame,
///   moment about the surface centre  M_c = M + F x origin,
///   centre of pressure               r = (-M_c,y / F_z, M_c,x / F_z, 0) from the surface centre,
///   free moment                      T = M_c + F x r   (about the centre of pressure; only its z is non-zero),
/// and each is rotated into the lab (r also offset by `centre`). Where F_z is exactly 0 the centre of pressure and
/// the free moment are NaN.
struct C3dForcePlatform {
  int type = 0;                          ///< FORCE_PLATFORM:TYPE (1-4 AMTI / Kistler layouts; 2 is the common one)
  std::array<Eigen::Vector3d, 4> corners;  ///< m, lab frame, in FORCE_PLATFORM:CORNERS order
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< m, lab frame: the mean of the corners
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< m, plate frame (see above; z <= 0)
  Eigen::Matrix3d lab_from_plate = Eigen::Matrix3d::Identity();
  std::vector<int> channels;             ///< analog channel (0-based) of Fx Fy Fz Mx My Mz (+ more for type 3)
  Eigen::Matrix<double, 6, 6> calibration = Eigen::Matrix<double, 6, 6>::Identity();  ///< type 4's CAL_MATRIX
  /// Empty when the wrench below was computed; otherwise why not (an unsupported type, unknown channel units).
  std::string not_computed;
  std::vector<Eigen::Vector3d> force;        ///< N, lab frame, per analog sample
  std::vector<Eigen::Vector3d> moment;       ///< N m, lab frame, about `centre`
  std::vector<Eigen::Vector3d> cop;          ///< m, lab frame (NaN where F_z = 0)
  std::vector<Eigen::Vector3d> free_moment;  ///< N m, lab frame, about the centre of pressure (NaN where F_z = 0)
};

/// What readC3d() returns.
struct C3dFile {
  C3dProcessor processor = C3dProcessor::kIntel;
  int first_frame = 1;             ///< the header's first frame number (1-based, as the capture software counts)
  int frames = 0;
  double point_rate = 0.0;         ///< Hz (the header's frame rate)
  double point_scale = 0.0;        ///< POINT:SCALE (the header's when absent); negative: float storage
  bool float_storage = false;
  std::string point_units;         ///< POINT:UNITS as written ("mm")
  double metres_per_unit = 1e-3;   ///< of point_units
  std::size_t data_start = 0;      ///< byte where the frames start
  std::vector<C3dParameter> parameters;

  /// The marker points in metres, lab frame; confidence 1 for a valid sample, 0 (and NaN) for an invalid one (a
  /// negative residual word, or a coordinate that is not finite). fps = point_rate. Labels as in POINT:LABELS.
  MarkerTrajectories markers;
  /// frames x markers: the residual of each sample in metres (the residual word's low byte x |POINT:SCALE|), NaN
  /// where the sample is invalid.
  std::vector<double> residuals;
  /// For each marker, its index among all points of the file (POINT:LABELS order).
  std::vector<int> marker_points;
  C3dOtherPoints other_points;
  C3dAnalog analog;
  std::vector<C3dForcePlatform> platforms;

  /// The parameter GROUP:NAME (case-insensitive), or null.
  const C3dParameter* find(const std::string& group, const std::string& name) const;
  /// Number of marker samples that are invalid (NaN).
  std::size_t invalidMarkerSamples() const {
    std::size_t n = 0;
    for (double c : markers.confidence) n += c == 0.0;
    return n;
  }
};

namespace detail {

inline bool c3dSameName(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::toupper(static_cast<unsigned char>(a[i])) != std::toupper(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

/// The bytes of a C3D file with reads in its processor's format, each checked against the end of the file.
class C3dBytes {
 public:
  C3dBytes(const unsigned char* data, std::size_t size, std::string where)
      : data_(data), size_(size), where_(std::move(where)) {}

  const std::string& where() const { return where_; }
  std::size_t size() const { return size_; }
  C3dProcessor processor() const { return processor_; }
  void setProcessor(C3dProcessor p) { processor_ = p; }

  /// Throws unless [offset, offset + count) lies in the file.
  void require(std::size_t offset, std::size_t count, const char* what) const {
    check(offset <= size_ && count <= size_ - offset, where_, "byte ", offset, ": the file ends (", size_,
          " bytes) inside ", what, " (", count, " bytes from byte ", offset, "; a truncated file?)");
  }
  std::uint8_t u8(std::size_t offset, const char* what) const {
    require(offset, 1, what);
    return data_[offset];
  }
  std::int8_t i8(std::size_t offset, const char* what) const { return static_cast<std::int8_t>(u8(offset, what)); }
  std::uint16_t u16(std::size_t offset, const char* what) const {
    require(offset, 2, what);
    return u16Unchecked(offset);
  }
  std::int16_t i16(std::size_t offset, const char* what) const { return static_cast<std::int16_t>(u16(offset, what)); }
  float f32(std::size_t offset, const char* what) const {
    require(offset, 4, what);
    return f32Unchecked(offset);
  }

  /// The bytes from `offset` on (the caller has checked their extent).
  const char* chars(std::size_t offset) const { return reinterpret_cast<const char*>(data_ + offset); }

  std::uint16_t u16Unchecked(std::size_t offset) const {
    const unsigned char* b = data_ + offset;
    return processor_ == C3dProcessor::kMips ? static_cast<std::uint16_t>((b[0] << 8) | b[1])
                                             : static_cast<std::uint16_t>((b[1] << 8) | b[0]);
  }
  std::int16_t i16Unchecked(std::size_t offset) const { return static_cast<std::int16_t>(u16Unchecked(offset)); }
  float f32Unchecked(std::size_t offset) const {
    const unsigned char* b = data_ + offset;
    if (processor_ == C3dProcessor::kIntel) {
      const std::uint32_t bits = static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
                                 (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
      return fromBits(bits);
    }
    if (processor_ == C3dProcessor::kMips) {
      const std::uint32_t bits = (static_cast<std::uint32_t>(b[0]) << 24) | (static_cast<std::uint32_t>(b[1]) << 16) |
                                 (static_cast<std::uint32_t>(b[2]) << 8) | static_cast<std::uint32_t>(b[3]);
      return fromBits(bits);
    }
    return decToFloat(b);
  }

  /// A VAX F float as stored (two little-endian 16-bit words, the one holding sign and exponent first): sign s,
  /// exponent e (bias 128), fraction f (23 bits, hidden leading bit), value = (-1)^s x (0.5 + f / 2^24) x 2^(e - 128);
  /// e = 0 is zero (s = 1 there is VAX's "reserved operand", returned as NaN). Exact in double, rounded to float
  /// (the VAX range ends above IEEE's by a factor of 4; such values become infinities).
  static float decToFloat(const unsigned char* b) {
    const std::uint32_t bits = (static_cast<std::uint32_t>(b[1]) << 24) | (static_cast<std::uint32_t>(b[0]) << 16) |
                               (static_cast<std::uint32_t>(b[3]) << 8) | static_cast<std::uint32_t>(b[2]);
    const bool negative = (bits >> 31) != 0;
    const int exponent = static_cast<int>((bits >> 23) & 0xFF);
    const std::uint32_t fraction = bits & 0x7FFFFF;
    if (exponent == 0) return negative ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    const double value = std::ldexp(0.5 + static_cast<double>(fraction) / 16777216.0, exponent - 128);
    if (value > std::numeric_limits<float>::max())
      return negative ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    return static_cast<float>(negative ? -value : value);
  }

 private:
  static float fromBits(std::uint32_t bits) {
    float value;
    std::memcpy(&value, &bits, sizeof(value));
    return value;
  }

  const unsigned char* data_;
  std::size_t size_;
  std::string where_;
  C3dProcessor processor_ = C3dProcessor::kIntel;
};

inline std::string c3dParameterName(const C3dParameter& p) { return p.group + ":" + p.name; }

/// "parameter GROUP:NAME at byte N" for messages.
inline std::string c3dAt(const C3dParameter& p) { return str("parameter ", c3dParameterName(p), " at byte ", p.offset); }

/// Reads the parameter section that starts at byte `start` (its 4-byte header already checked).
inline std::vector<C3dParameter> readC3dParameters(const C3dBytes& bytes, std::size_t start, std::size_t end) {
  struct Group {
    int id;
    std::string name;
  };
  std::vector<Group> groups;
  std::vector<C3dParameter> parameters;
  std::vector<int> group_ids;
  std::size_t at = start + 4;
  while (at + 2 <= end) {
    const int name_length = bytes.i8(at, "a parameter record");
    const int id = bytes.i8(at + 1, "a parameter record");
    if (name_length == 0 || id == 0) break;  // the end of the records
    const std::size_t length = static_cast<std::size_t>(std::abs(name_length));
    const std::size_t offset_at = at + 2 + length;
    check(offset_at + 2 <= end, bytes.where(), "byte ", at, ": a parameter record (name of ", length,
          " characters) runs past the end of the parameter section at byte ", end);
    const std::string name(bytes.chars(at + 2), length);
    const int next_offset = bytes.i16(offset_at, "a parameter record");
    check(next_offset >= 0, bytes.where(), "byte ", offset_at, ": record '", name, "': the offset to the next record is ",
          next_offset, " (expected a positive number, or 0 for the last record)");
    const std::size_t next = offset_at + static_cast<std::size_t>(next_offset);
    auto read_description = [&](std::size_t from, std::string& description) {
      check(from < end, bytes.where(), "byte ", at, ": record '", name,
            "' runs past the end of the parameter section at byte ", end);
      const std::size_t n = bytes.u8(from, "a description length");
      check(from + 1 + n <= end, bytes.where(), "byte ", at, ": record '", name, "': its description (", n,
            " characters) runs past the end of the parameter section at byte ", end);
      description.assign(bytes.chars(from + 1), n);
      return from + 1 + n;
    };
    if (id < 0) {
      Group group{-id, name};
      std::string ignored;
      read_description(offset_at + 2, ignored);
      const bool known = std::any_of(groups.begin(), groups.end(), [&](const Group& g) { return g.id == group.id; });
      if (!known) groups.push_back(group);
    } else {
      C3dParameter p;
      p.name = name;
      p.locked = name_length < 0;
      p.offset = at;
      check(offset_at + 4 <= end, bytes.where(), "byte ", at, ": parameter '", name,
            "' runs past the end of the parameter section at byte ", end);
      p.type = bytes.i8(offset_at + 2, "a parameter type");
      check(p.type == -1 || p.type == 1 || p.type == 2 || p.type == 4, bytes.where(), "parameter '", name,
            "' at byte ", at, ": type ", p.type, " (expected -1 characters, 1 byte, 2 integer or 4 float)");
      const std::size_t num_dimensions = bytes.u8(offset_at + 3, "a parameter's dimensions");
      const std::size_t dims_at = offset_at + 4;
      check(dims_at + num_dimensions <= end, bytes.where(), "parameter '", name, "' at byte ", at, ": its ",
            num_dimensions, " dimensions run past the end of the parameter section at byte ", end);
      std::uint64_t count = 1;
      for (std::size_t d = 0; d < num_dimensions; ++d) {
        p.dimensions.push_back(bytes.u8(dims_at + d, "a dimension"));
        count *= static_cast<std::uint64_t>(p.dimensions.back());  // at most 255^255 would overflow: bounded below
        if (count > end) count = end + 1;                          // already too large for the section
      }
      const std::size_t element = static_cast<std::size_t>(std::abs(p.type));
      const std::size_t data_at = dims_at + num_dimensions;
      check(count <= (end - data_at) / element, bytes.where(), "parameter '", name, "' at byte ", at, ": ",
            count, " values of ", element, " bytes run past the end of the parameter section at byte ", end);
      const std::size_t data_bytes = static_cast<std::size_t>(count) * element;
      if (p.type == -1) {
        const char* chars = bytes.chars(data_at);
        auto trimmed = [](std::string s) {
          while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
          return s;
        };
        if (num_dimensions <= 1) {
          p.strings.push_back(trimmed(std::string(chars, data_bytes)));
        } else {
          const std::size_t width = static_cast<std::size_t>(p.dimensions[0]);
          const std::size_t n = width == 0 ? 0 : data_bytes / width;
          for (std::size_t i = 0; i < n; ++i) p.strings.push_back(trimmed(std::string(chars + i * width, width)));
        }
      } else {
        p.numbers.reserve(static_cast<std::size_t>(count));
        for (std::size_t i = 0; i < count; ++i) {
          const std::size_t o = data_at + i * element;
          if (p.type == 1)
            p.numbers.push_back(bytes.i8(o, "a value"));
          else if (p.type == 2)
            p.numbers.push_back(bytes.i16Unchecked(o));
          else
            p.numbers.push_back(bytes.f32Unchecked(o));
        }
      }
      read_description(data_at + data_bytes, p.description);
      group_ids.push_back(id);
      parameters.push_back(std::move(p));
    }
    if (next_offset == 0) break;
    at = next;
  }
  // Groups may be declared after their parameters: resolve the names at the end.
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const auto g = std::find_if(groups.begin(), groups.end(), [&](const Group& x) { return x.id == group_ids[i]; });
    check(g != groups.end(), bytes.where(), "parameter '", parameters[i].name, "' at byte ", parameters[i].offset,
          ": group id ", group_ids[i], " is not declared in the parameter section");
    parameters[i].group = g->name;
  }
  return parameters;
}

/// A count stored in an int16 parameter (USED): values above 32767 are stored as negative numbers.
inline std::size_t c3dCount(const C3dParameter& p, const std::string& where) {
  check(!p.numbers.empty(), where, c3dAt(p), ": expected a number, it has none");
  const double v = p.numbers[0];
  check(std::isfinite(v) && v == std::floor(v) && v > -32769.0 && v < 65536.0, where, c3dAt(p), ": ", v,
        " is not a count");
  return static_cast<std::size_t>(v < 0 ? v + 65536.0 : v);
}

inline double c3dMetresPerUnit(const std::string& units) {
  std::string lower;
  for (char c : units) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (lower == "mm") return 1e-3;
  if (lower == "cm") return 1e-2;
  if (lower == "m") return 1.0;
  return 0.0;
}

/// Newtons per unit of a force channel's ANALOG:UNITS ("N"; "" is taken as N), or 0 when unknown.
inline double c3dNewtonsPerUnit(const std::string& units) {
  if (units.empty() || units == "N" || units == "n") return 1.0;
  if (units == "kN") return 1e3;
  return 0.0;
}

/// Newton metres per unit of a moment channel's ANALOG:UNITS (Nmm, N.mm, N*mm, N mm, Nm, N.m, ...), or 0.
inline double c3dNewtonMetresPerUnit(const std::string& units) {
  std::string compact;
  for (char c : units)
    if (c != '.' && c != '*' && c != ' ' && c != '-' && c != '\xB7') compact.push_back(c);
  if (compact == "Nmm") return 1e-3;
  if (compact == "Nm") return 1.0;
  if (compact == "Ncm") return 1e-2;
  return 0.0;
}

}  // namespace detail

inline const C3dParameter* C3dFile::find(const std::string& group, const std::string& name) const {
  for (const C3dParameter& p : parameters)
    if (detail::c3dSameName(p.group, group) && detail::c3dSameName(p.name, name)) return &p;
  return nullptr;
}

namespace detail {

/// The wrench of a platform of type 2 or 4 per analog sample, from its six channels (forces x `newtons`, moments x
/// `newton_metres` into N and N m), as C3dForcePlatform describes.
inline void c3dPlatformWrenches(C3dForcePlatform& plate, const C3dAnalog& analog, double newtons, double newton_metres) {
  const std::size_t channels = analog.labels.size();
  const std::size_t n = static_cast<std::size_t>(analog.samples);
  plate.force.resize(n);
  plate.moment.resize(n);
  plate.cop.resize(n);
  plate.free_moment.resize(n);
  const Eigen::Matrix3d& R = plate.lab_from_plate;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t s = 0; s < n; ++s) {
    Eigen::Matrix<double, 6, 1> raw;
    for (int i = 0; i < 6; ++i) raw[i] = analog.values[s * channels + static_cast<std::size_t>(plate.channels[i])];
    if (plate.type == 4) raw = (plate.calibration * raw).eval();
    const Eigen::Vector3d F = raw.head<3>() * newtons;
    const Eigen::Vector3d M = raw.tail<3>() * newton_metres + F.cross(plate.origin);
    plate.force[s] = R * F;
    plate.moment[s] = R * M;
    if (F.z() != 0.0) {
      const Eigen::Vector3d r(-M.y() / F.z(), M.x() / F.z(), 0.0);
      plate.cop[s] = R * r + plate.centre;
      plate.free_moment[s] = R * (M + F.cross(r));
    } else {
      plate.cop[s] = plate.free_moment[s] = Eigen::Vector3d::Constant(nan);
    }
  }
}

/// The FORCE_PLATFORM group of `file` (its analog channels already read) into file.platforms: geometry, channels
/// and, for types 2 and 4, the wrench per analog sample (see C3dForcePlatform).
inline void readC3dForcePlatforms(C3dFile& file, const std::string& where) {
  const auto param = [&](const std::string& group, const std::string& name) { return file.find(group, name); };
  const C3dAnalog& analog = file.analog;
  const std::size_t channels = analog.labels.size();
  const double metres = file.metres_per_unit;
  const C3dParameter* fp_used = param("FORCE_PLATFORM", "USED");
  const std::size_t plates = fp_used == nullptr ? 0 : c3dCount(*fp_used, where);
  if (plates > 0) {
    const auto required = [&](const char* name, std::size_t per_plate) {
      const C3dParameter* p = param("FORCE_PLATFORM", name);
      check(p != nullptr, where, "no parameter FORCE_PLATFORM:", name, " for the ", plates,
            " force platforms (FORCE_PLATFORM:USED)");
      check(p->numbers.size() >= plates * per_plate, where, c3dAt(*p), ": ", p->numbers.size(), " values for ",
            plates, " platforms (expected ", per_plate, " each)");
      return p;
    };
    const C3dParameter* types = required("TYPE", 1);
    const C3dParameter* corners = required("CORNERS", 12);
    const C3dParameter* origins = required("ORIGIN", 3);
    const C3dParameter* channel = param("FORCE_PLATFORM", "CHANNEL");
    check(channel != nullptr && !channel->dimensions.empty(), where,
          "no parameter FORCE_PLATFORM:CHANNEL (with dimensions) for the ", plates, " force platforms");
    const std::size_t per_plate = static_cast<std::size_t>(channel->dimensions[0]);
    check(per_plate > 0 && channel->numbers.size() >= plates * per_plate, where, c3dAt(*channel), ": ",
          channel->numbers.size(), " channels for ", plates, " platforms of ", per_plate);
    check(file.metres_per_unit > 0.0, where, "the force platforms' corners need a POINT:UNITS of mm, cm or m (it is '",
          file.point_units, "')");
    std::vector<int> used_by(channels, 0);  // which platform (1-based) uses each analog channel
    for (std::size_t k = 0; k < plates; ++k) {
      C3dForcePlatform plate;
      const double type = types->numbers[k];
      check(type == std::floor(type) && type >= 0 && type < 1000, where, c3dAt(*types), ": platform ", k + 1,
            " type ", type, " (expected a type number such as 2)");
      plate.type = static_cast<int>(type);
      for (int c = 0; c < 4; ++c)
        for (int j = 0; j < 3; ++j) {
          const double v = corners->numbers[k * 12 + c * 3 + j];
          check(std::isfinite(v), where, c3dAt(*corners), ": platform ", k + 1, " corner ", c + 1, " is not finite");
          plate.corners[c][j] = v * metres;
        }
      for (int j = 0; j < 3; ++j) {
        const double v = origins->numbers[k * 3 + j];
        check(std::isfinite(v), where, c3dAt(*origins), ": platform ", k + 1, " origin is not finite");
        plate.origin[j] = v * metres;
      }
      if (plate.origin.z() > 0.0) plate.origin = -plate.origin;
      plate.centre = (plate.corners[0] + plate.corners[1] + plate.corners[2] + plate.corners[3]) / 4.0;
      for (std::size_t c = 0; c < per_plate; ++c) {
        const double v = channel->numbers[k * per_plate + c];
        check(v >= 1 && v <= static_cast<double>(channels), where, c3dAt(*channel), ": platform ", k + 1, " channel ",
              c + 1, " is analog channel ", v, " (expected 1 to ", channels, ", ANALOG:USED)");
        plate.channels.push_back(static_cast<int>(v) - 1);
        int& user = used_by[plate.channels.back()];
        check(user == 0 || user == static_cast<int>(k) + 1, where, c3dAt(*channel), ": platform ", k + 1,
              " channel ", c + 1, " is analog channel ", v, ", which platform ", user, " uses too");
        user = static_cast<int>(k) + 1;
      }
      Eigen::Vector3d x_axis = plate.corners[0] - plate.corners[1];
      const Eigen::Vector3d y_guess = plate.corners[0] - plate.corners[3];
      Eigen::Vector3d z_axis = x_axis.cross(y_guess);
      const bool degenerate = !(x_axis.norm() > 0.0) || !(z_axis.norm() > 0.0);
      if (!degenerate) {
        const Eigen::Vector3d y_axis = z_axis.cross(x_axis).normalized();
        x_axis.normalize();
        z_axis.normalize();
        plate.lab_from_plate.col(0) = x_axis;
        plate.lab_from_plate.col(1) = y_axis;
        plate.lab_from_plate.col(2) = z_axis;
      }
      if (plate.type != 2 && plate.type != 4) {
        plate.not_computed = str("type ", plate.type, " (only types 2 and 4 are computed)");
      } else if (per_plate < 6) {
        plate.not_computed = str("FORCE_PLATFORM:CHANNEL has ", per_plate, " channels per platform (expected 6)");
      } else if (degenerate) {
        plate.not_computed = "its corners do not span a plane";
      }
      if (plate.type == 4 && plate.not_computed.empty()) {
        const C3dParameter* cal = param("FORCE_PLATFORM", "CAL_MATRIX");
        if (cal == nullptr || cal->numbers.size() < (k + 1) * 36) {
          plate.not_computed = "type 4 without a 6 x 6 FORCE_PLATFORM:CAL_MATRIX";
        } else {
          for (int i = 0; i < 6; ++i)
            for (int j = 0; j < 6; ++j) plate.calibration(i, j) = cal->numbers[k * 36 + j * 6 + i];  // column-major
          if (!plate.calibration.allFinite()) plate.not_computed = "FORCE_PLATFORM:CAL_MATRIX is not finite";
        }
      }
      double newtons = 0.0, newton_metres = 0.0;
      if (plate.not_computed.empty()) {
        const std::string& force_units = analog.units[plate.channels[0]];
        const std::string& moment_units = analog.units[plate.channels[3]];
        newtons = detail::c3dNewtonsPerUnit(force_units);
        // A moment channel without units is in N x the point units (ezc3d's rule).
        newton_metres = moment_units.empty() ? newtons * metres : detail::c3dNewtonMetresPerUnit(moment_units);
        for (int i = 1; i < 3; ++i)
          if (analog.units[plate.channels[i]] != force_units) newtons = 0.0;
        for (int i = 4; i < 6; ++i)
          if (analog.units[plate.channels[i]] != moment_units) newton_metres = 0.0;
        if (newtons == 0.0 || newton_metres == 0.0)
          plate.not_computed = str("its channels are in '", force_units, "' and '", moment_units,
                                   "' (expected N, and N mm or N m)");
      }
      if (plate.not_computed.empty()) c3dPlatformWrenches(plate, analog, newtons, newton_metres);
      file.platforms.push_back(std::move(plate));
    }
  }
}

}  // namespace detail

/// Parses the bytes of a C3D file (see the top of this header); `where` names it in errors (the file's path).
/// Throws mmc::Error, one line naming `where` and the byte offset or the parameter, for: a file too short for its
/// header or parameter section (a truncated file), a header without the 0x50 key, a processor type other than 84,
/// 85 or 86, a parameter record that runs past its section or has an unknown type, a parameter of an undeclared
/// group, counts that disagree (the header's point or analog counts against POINT:USED / ANALOG:USED, fewer
/// POINT:LABELS, ANALOG:LABELS / SCALE / OFFSET than channels, a force platform channel beyond the analog channels),
/// a frame count whose data would run past the end of the file (checked before anything is allocated), a scale
/// factor of 0 or a sign that disagrees with the header's, a POINT:UNITS that is not mm, cm or m, a rate that is not
/// positive. A force platform of another type than 2 or 4, or whose channels are not in N and N mm / N m, is listed
/// with its geometry and `not_computed` saying why.
inline C3dFile parseC3d(const unsigned char* data, std::size_t size, const std::string& where) {
  using detail::c3dAt;
  detail::C3dBytes bytes(data, size, where);
  C3dFile file;
  check(size >= 512, where, "the file has ", size, " bytes, fewer than the 512 of a C3D header (a truncated file?)");
  const std::size_t parameter_block = bytes.u8(0, "the header");
  check(bytes.u8(1, "the header") == 0x50, where, "byte 1: ", static_cast<int>(bytes.u8(1, "the header")),
        " (expected 80, the key 0x50 of a C3D header; not a C3D file?)");
  check(parameter_block >= 2, where, "byte 0: the parameter section starts at block ", parameter_block,
        " (expected 2 or later: block 1 is the header)");
  const std::size_t parameter_start = (parameter_block - 1) * 512;
  bytes.require(parameter_start, 4, "the parameter section's header");
  const int processor = bytes.u8(parameter_start + 3, "");
  check(processor == 84 || processor == 85 || processor == 86, where, "byte ", parameter_start + 3,
        ": processor type ", processor, " (expected 84 Intel, 85 DEC or 86 MIPS)");
  file.processor = static_cast<C3dProcessor>(processor);
  bytes.setProcessor(file.processor);
  const std::size_t parameter_blocks = bytes.u8(parameter_start + 2, "");
  check(parameter_blocks >= 1, where, "byte ", parameter_start + 2, ": the parameter section has 0 blocks");
  const std::size_t parameter_end = parameter_start + parameter_blocks * 512;
  check(parameter_end <= size, where, "byte ", parameter_start, ": the parameter section of ", parameter_blocks,
        " blocks ends at byte ", parameter_end, ", after the end of the file (", size,
        " bytes): a truncated parameter section");
  file.parameters = detail::readC3dParameters(bytes, parameter_start, parameter_end);

  // --- the header (block 1), in the processor's format -------------------------------------------------------
  const std::size_t header_points = bytes.u16(2, "the header");
  const std::size_t header_analog_words = bytes.u16(4, "the header");
  const std::size_t first_frame = bytes.u16(6, "the header");
  const std::size_t last_frame = bytes.u16(8, "the header");
  const float header_scale = bytes.f32(12, "the header");
  const std::size_t data_block = bytes.u16(16, "the header");
  const std::size_t samples_per_frame = bytes.u16(18, "the header");
  const float header_rate = bytes.f32(20, "the header");

  const auto param = [&](const std::string& group, const std::string& name) { return file.find(group, name); };
  const auto count_of = [&](const C3dParameter* p) { return detail::c3dCount(*p, where); };

  // Frames: the header's 16-bit first and last frame; when the last is 65535 (saturated: more frames than a word
  // holds), TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (two 16-bit words each, low word first) hold the 32-bit
  // frame numbers, as Vicon and ezc3d write them.
  check(first_frame >= 1, where, "byte 6: first frame 0 (expected frame numbers from 1)");
  check(last_frame + 1 >= first_frame, where, "byte 8: the last frame ", last_frame, " is before the first frame ",
        first_frame, " (byte 6)");
  std::uint64_t frames = last_frame + 1 - first_frame;
  std::uint64_t first = first_frame;
  const C3dParameter* start_field = param("TRIAL", "ACTUAL_START_FIELD");
  const C3dParameter* end_field = param("TRIAL", "ACTUAL_END_FIELD");
  if (last_frame == 0xFFFF && start_field != nullptr && end_field != nullptr && start_field->numbers.size() >= 2 &&
      end_field->numbers.size() >= 2 && start_field->type == 2 && end_field->type == 2) {
    auto field = [](const C3dParameter& p) {
      const auto word = [](double v) { return static_cast<std::uint64_t>(static_cast<std::uint16_t>(static_cast<std::int16_t>(v))); };
      return word(p.numbers[0]) | (word(p.numbers[1]) << 16);
    };
    const std::uint64_t s = field(*start_field), e = field(*end_field);
    check(e + 1 >= s, where, c3dAt(*end_field), ": the last frame ", e, " is before the first frame ", s,
          " (TRIAL:ACTUAL_START_FIELD)");
    frames = e + 1 - s;
    first = s;
  }
  check(first <= static_cast<std::uint64_t>(std::numeric_limits<int>::max()), where, "first frame ", first,
        " is beyond an int");
  file.first_frame = static_cast<int>(first);

  // Points.
  std::size_t points = header_points;
  if (const C3dParameter* used = param("POINT", "USED")) {
    const std::size_t n = count_of(used);
    check(n == points, where, c3dAt(*used), ": ", n, " points, but the header (byte 2) says ", points);
  }
  double scale = header_scale;
  if (const C3dParameter* p = param("POINT", "SCALE")) {
    check(p->type == 4 && !p->numbers.empty(), where, c3dAt(*p), ": expected a float");
    scale = p->numbers[0];
    check(!(scale < 0) == !(header_scale < 0) || points == 0, where, c3dAt(*p), ": ", scale,
          " disagrees in sign with the header's scale factor ", header_scale,
          " (byte 12; negative means float storage)");
  }
  check(std::isfinite(scale) && (scale != 0.0 || points == 0), where,
        "the point scale factor is ", scale, " (POINT:SCALE or header byte 12; expected a finite non-zero number)");
  file.point_scale = scale;
  file.float_storage = scale < 0;
  const std::size_t word = file.float_storage ? 4 : 2;

  // Analog channels: the header holds channels x samples per frame (byte 4) and samples per frame (byte 18).
  std::size_t channels = 0;
  if (samples_per_frame > 0) {
    check(header_analog_words % samples_per_frame == 0, where, "byte 4: ", header_analog_words,
          " analog values per frame is not a multiple of the ", samples_per_frame,
          " samples per frame (byte 18)");
    channels = header_analog_words / samples_per_frame;
  } else {
    check(header_analog_words == 0, where, "byte 4: ", header_analog_words,
          " analog values per frame, but 0 samples per frame (byte 18)");
  }
  if (const C3dParameter* used = param("ANALOG", "USED")) {
    const std::size_t n = count_of(used);
    check(n == channels, where, c3dAt(*used), ": ", n, " channels, but the header says ", channels, " (",
          header_analog_words, " values per frame at byte 4, ", samples_per_frame, " samples per frame at byte 18)");
  }

  // The data: bounded by the file's size before anything is allocated.
  check(data_block >= 2, where, "byte 16: the data start at block ", data_block, " (expected 2 or later)");
  file.data_start = (data_block - 1) * 512;
  const std::uint64_t frame_bytes = static_cast<std::uint64_t>(points) * 4 * word +
                                    static_cast<std::uint64_t>(header_analog_words) * word;
  check(file.data_start <= size, where, "byte 16: the data start at block ", data_block, " (byte ", file.data_start,
        "), after the end of the file (", size, " bytes)");
  const std::uint64_t available = size - file.data_start;
  check(frame_bytes == 0 || frames <= available / frame_bytes, where, "byte ", file.data_start, ": ", frames,
        " frames of ", frame_bytes, " bytes need ", frames * frame_bytes, " bytes, the file has ", available,
        " after the data start (a truncated file, or a wrong frame count in the header, bytes 6-9, or "
        "TRIAL:ACTUAL_END_FIELD)");
  check(frame_bytes > 0 || frames <= 100000000ull, where, "byte 8: ", frames,
        " frames without points or analog channels (expected at most 10^8)");
  check(frames <= static_cast<std::uint64_t>(std::numeric_limits<int>::max()) &&
            frames * samples_per_frame <= static_cast<std::uint64_t>(std::numeric_limits<int>::max()),
        where, "byte 8: ", frames, " frames (of ", samples_per_frame, " analog samples) are more than this reader holds");
  file.frames = static_cast<int>(frames);

  check(std::isfinite(header_rate) && header_rate > 0.0f, where, "byte 20: the frame rate is ", header_rate,
        " (expected a positive number of frames per second)");
  file.point_rate = header_rate;

  // Point labels (POINT:LABELS, then LABELS2, LABELS3, ... for more than 255) and which are markers.
  const auto strings = [&](const char* group, const std::string& name, std::size_t needed) {
    std::vector<std::string> all;
    for (int k = 1; all.size() < needed; ++k) {
      const C3dParameter* p = param(group, k == 1 ? name : name + std::to_string(k));
      if (p == nullptr) break;
      for (const std::string& s : p->strings) all.push_back(s);
    }
    if (all.size() > needed) all.resize(needed);
    return all;
  };
  const auto numbers = [&](const char* group, const std::string& name, std::size_t needed) {
    std::vector<double> all;
    for (int k = 1; all.size() < needed; ++k) {
      const C3dParameter* p = param(group, k == 1 ? name : name + std::to_string(k));
      if (p == nullptr) break;
      all.insert(all.end(), p->numbers.begin(), p->numbers.end());
    }
    if (all.size() > needed) all.resize(needed);
    return all;
  };
  std::vector<std::string> point_labels = strings("POINT", "LABELS", points);
  if (points > 0) {
    const C3dParameter* labels = param("POINT", "LABELS");
    check(labels != nullptr, where, "no parameter POINT:LABELS for the ", points, " points");
    check(point_labels.size() == points, where, c3dAt(*labels), ": ", point_labels.size(), " labels (with LABELS2, ",
          "...) for ", points, " points (POINT:USED)");
  }
  const C3dParameter* units = param("POINT", "UNITS");
  file.point_units = units != nullptr && !units->strings.empty() ? units->strings[0] : "";
  file.metres_per_unit = detail::c3dMetresPerUnit(file.point_units);
  if (points > 0) {
    check(units != nullptr && !units->strings.empty(), where, "no parameter POINT:UNITS (expected mm, cm or m)");
    check(file.metres_per_unit > 0.0, where, c3dAt(*units), ": unknown units '", file.point_units,
          "' (expected mm, cm or m)");
  }
  std::vector<std::string> kind_of(points);
  for (const char* kind : {"ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS"}) {
    const C3dParameter* p = param("POINT", kind);
    if (p == nullptr) continue;
    for (const std::string& label : p->strings)
      for (std::size_t i = 0; i < points; ++i)
        if (!label.empty() && point_labels[i] == label) kind_of[i] = kind;
  }
  std::vector<std::string> marker_labels;
  for (std::size_t i = 0; i < points; ++i) {
    if (kind_of[i].empty()) {
      file.marker_points.push_back(static_cast<int>(i));
      marker_labels.push_back(point_labels[i]);
    } else {
      file.other_points.labels.push_back(point_labels[i]);
      file.other_points.kinds.push_back(kind_of[i]);
    }
  }

  // Analog parameters.
  C3dAnalog& analog = file.analog;
  analog.samples_per_frame = static_cast<int>(samples_per_frame);
  analog.samples = static_cast<int>(frames * samples_per_frame);
  analog.rate = header_rate * static_cast<double>(samples_per_frame);
  if (channels > 0) {
    const auto required = [&](const char* name) {
      const C3dParameter* p = param("ANALOG", name);
      check(p != nullptr, where, "no parameter ANALOG:", name, " for the ", channels, " analog channels");
      return p;
    };
    const C3dParameter* labels = required("LABELS");
    analog.labels = strings("ANALOG", "LABELS", channels);
    check(analog.labels.size() == channels, where, c3dAt(*labels), ": ", analog.labels.size(), " labels for ",
          channels, " channels (ANALOG:USED)");
    const C3dParameter* scales = required("SCALE");
    analog.scale = numbers("ANALOG", "SCALE", channels);
    check(analog.scale.size() == channels, where, c3dAt(*scales), ": ", analog.scale.size(), " scales for ",
          channels, " channels (ANALOG:USED)");
    const C3dParameter* offsets = required("OFFSET");
    analog.offset = numbers("ANALOG", "OFFSET", channels);
    check(analog.offset.size() == channels, where, c3dAt(*offsets), ": ", analog.offset.size(), " offsets for ",
          channels, " channels (ANALOG:USED)");
    const C3dParameter* gen_scale = required("GEN_SCALE");
    check(!gen_scale->numbers.empty() && std::isfinite(gen_scale->numbers[0]), where, c3dAt(*gen_scale),
          ": expected a finite number");
    analog.gen_scale = gen_scale->numbers[0];
    for (std::size_t c = 0; c < channels; ++c)
      check(std::isfinite(analog.scale[c]), where, c3dAt(*scales), ": channel ", c + 1, " scale ", analog.scale[c],
            " is not a finite number");
    analog.units = strings("ANALOG", "UNITS", channels);
    analog.units.resize(channels);
    analog.descriptions = strings("ANALOG", "DESCRIPTIONS", channels);
    analog.descriptions.resize(channels);
    if (const C3dParameter* format = param("ANALOG", "FORMAT"))
      analog.unsigned_integers = !format->strings.empty() && detail::c3dSameName(format->strings[0], "UNSIGNED");
  }

  // --- the frames -----------------------------------------------------------------------------------------------
  const std::size_t markers = file.marker_points.size();
  file.markers = MarkerTrajectories(file.frames, marker_labels, file.point_rate);
  file.residuals.assign(file.frames * markers, std::numeric_limits<double>::quiet_NaN());
  file.other_points.xyz.assign(file.frames * file.other_points.labels.size() * 3,
                               std::numeric_limits<double>::quiet_NaN());
  analog.values.assign(static_cast<std::size_t>(analog.samples) * channels, 0.0);
  std::vector<int> slot(points);  // >= 0: marker index; < 0: -(other index) - 1
  for (std::size_t i = 0, m = 0, o = 0; i < points; ++i) slot[i] = kind_of[i].empty() ? static_cast<int>(m++) : -static_cast<int>(++o);
  const double abs_scale = std::abs(scale);
  const double metres = file.metres_per_unit;
  std::vector<double> offset = analog.offset, factor(channels);
  for (std::size_t c = 0; c < channels; ++c) factor[c] = analog.scale[c] * analog.gen_scale;
  const bool unsigned_analog = analog.unsigned_integers;
  for (std::size_t f = 0; f < static_cast<std::size_t>(file.frames); ++f) {
    std::size_t at = file.data_start + f * frame_bytes;
    for (std::size_t i = 0; i < points; ++i, at += 4 * word) {
      double x, y, z, residual;
      bool valid;
      if (file.float_storage) {
        x = bytes.f32Unchecked(at);
        y = bytes.f32Unchecked(at + 4);
        z = bytes.f32Unchecked(at + 8);
        // The fourth value is a float holding a 16-bit word: camera mask (high byte), residual / |scale| (low
        // byte); negative: invalid.
        const float w = bytes.f32Unchecked(at + 12);
        valid = w >= 0.0f && w < 32768.0f;
        residual = valid ? static_cast<double>(static_cast<int>(w) & 0xFF) * abs_scale : 0.0;
      } else {
        x = bytes.i16Unchecked(at) * scale;
        y = bytes.i16Unchecked(at + 2) * scale;
        z = bytes.i16Unchecked(at + 4) * scale;
        const int w = bytes.i16Unchecked(at + 6);
        valid = w >= 0;
        residual = (w & 0xFF) * abs_scale;
      }
      valid = valid && std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
      if (!valid) continue;
      if (slot[i] >= 0) {
        const std::size_t m = static_cast<std::size_t>(slot[i]);
        double* p = file.markers.xyz.data() + (f * markers + m) * 3;
        p[0] = x * metres;
        p[1] = y * metres;
        p[2] = z * metres;
        file.markers.confidence[f * markers + m] = 1.0;
        file.residuals[f * markers + m] = residual * metres;
      } else {
        double* p = file.other_points.xyz.data() +
                    (f * file.other_points.labels.size() + static_cast<std::size_t>(-slot[i] - 1)) * 3;
        p[0] = x;
        p[1] = y;
        p[2] = z;
      }
    }
    for (std::size_t s = 0; s < samples_per_frame; ++s) {
      double* row = analog.values.data() + (f * samples_per_frame + s) * channels;
      for (std::size_t c = 0; c < channels; ++c, at += word) {
        double raw;
        if (file.float_storage)
          raw = bytes.f32Unchecked(at);
        else
          raw = unsigned_analog ? static_cast<double>(bytes.u16Unchecked(at)) : bytes.i16Unchecked(at);
        row[c] = (raw - offset[c]) * factor[c];
      }
    }
  }

  detail::readC3dForcePlatforms(file, where);
  return file;
}

/// parseC3d() of a string of bytes.
inline C3dFile parseC3d(const std::string& bytes, const std::string& where) {
  return parseC3d(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), where);
}

/// Reads a C3D file (see parseC3d() for what it checks). Throws mmc::Error naming the file.
inline C3dFile readC3d(const std::filesystem::path& path) {
  const std::string where = path.string();
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  check(in.is_open(), where, "cannot open the file");
  const std::streamoff size = in.tellg();
  check(size >= 0, where, "cannot read the file");
  std::string contents(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  in.read(contents.data(), size);
  check(!in.fail() && in.gcount() == size, where, "cannot read the file");
  return parseC3d(contents, where);
}

/// Which point a forces table gives each platform's wrench at (OpenSim's C3DFileAdapter::ForceLocation).
enum class C3dForcePoint {
  /// p = the centre of the plate's working surface, m = the moment about it (OriginOfForcePlate; OpenSim's
  /// std_walking2_grfs.sto)
  kPlateCentre,
  /// p = the centre of pressure, m = the free moment about it (CenterOfPressure; std_cop_walking2_grfs.sto)
  kCentreOfPressure,
};

/// Options of forcePlatformTable() and writeForcesMot().
struct C3dForcesOptions {
  C3dForcePoint point = C3dForcePoint::kPlateCentre;
  /// Lengths in millimetres (moments in N mm), as writeTrc() and as OpenSim's C3DFileAdapter writes walking2.c3d
  /// (whose POINT:UNITS is mm); or metres (N m), what an OpenSim model in metres needs for its external loads.
  TrcUnits units = TrcUnits::kMillimetres;
  TrcAxes axes = TrcAxes::kWorld;  ///< the lab frame as it is, or rotated to OpenSim's Y up as writeTrc() does
};

/// The force platforms' wrenches as a Storage table in the layout OpenSim's C3DFileAdapter and STOFileAdapter give
/// (std_walking2_grfs.sto): `time` (analog sample / analog rate, from 0), then for each platform k (1-based, in the
/// file's order) the columns fk_1 fk_2 fk_3 (force on the plate, N), pk_1 pk_2 pk_3 (the point, m or mm), mk_1 mk_2
/// mk_3 (the moment about it, N m or N mm), in the lab frame (or OpenSim's Y up). Platforms whose wrench was not
/// computed (C3dForcePlatform::not_computed) are left out; the centre of pressure is NaN where F_z = 0. Throws
/// mmc::Error naming `where` when no platform has a wrench.
inline StorageTable forcePlatformTable(const C3dFile& file, const C3dForcesOptions& options = {},
                                       const std::string& where = "forces") {
  StorageTable table;
  table.name = where;
  const double length = options.units == TrcUnits::kMillimetres ? 1000.0 : 1.0;
  std::vector<const C3dForcePlatform*> used;
  std::vector<int> numbers;
  for (std::size_t k = 0; k < file.platforms.size(); ++k) {
    if (!file.platforms[k].not_computed.empty()) continue;
    used.push_back(&file.platforms[k]);
    numbers.push_back(static_cast<int>(k) + 1);
    for (const char* quantity : {"f", "p", "m"})
      for (int i = 1; i <= 3; ++i) table.labels.push_back(str(quantity, k + 1, "_", i));
  }
  check(!used.empty(), where, "no force platform with forces (", file.platforms.size(),
        " platforms; only types 2 and 4 with channels in N and N mm or N m are computed)");
  const auto axes = [&](const Eigen::Vector3d& v) {
    return options.axes == TrcAxes::kOpenSimYUp ? Eigen::Vector3d(v.x(), v.z(), -v.y()) : v;
  };
  const std::size_t samples = static_cast<std::size_t>(file.analog.samples);
  table.time.reserve(samples);
  table.values.reserve(samples * table.labels.size());
  const bool at_cop = options.point == C3dForcePoint::kCentreOfPressure;
  for (std::size_t s = 0; s < samples; ++s) {
    table.time.push_back(static_cast<double>(s) / file.analog.rate);
    for (const C3dForcePlatform* plate : used) {
      const Eigen::Vector3d f = axes(plate->force[s]);
      const Eigen::Vector3d p = axes(at_cop ? plate->cop[s] : plate->centre) * length;
      const Eigen::Vector3d m = axes(at_cop ? plate->free_moment[s] : plate->moment[s]) * length;
      for (const Eigen::Vector3d* v : {&f, &p, &m}) table.values.insert(table.values.end(), v->data(), v->data() + 3);
    }
  }
  return table;
}

/// Writes forcePlatformTable(file, options) to `path` as a .mot / .sto file (writeStorage(): atomically, 10
/// decimals, inDegrees=no; an undefined centre of pressure is written as NaN). Throws mmc::Error naming `path`.
inline void writeForcesMot(const std::filesystem::path& path, const C3dFile& file, const C3dForcesOptions& options = {}) {
  StorageTable table = forcePlatformTable(file, options, path.string());
  table.name = path.filename().string();
  writeStorage(path, table, true);
}

}  // namespace mmc::io
