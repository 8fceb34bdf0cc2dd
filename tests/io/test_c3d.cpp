// The C3D reader (io/c3d.hpp) against OpenSim's expected files for walking2.c3d (markers, analog channels, force
// platforms at the plate centre and at the centre of pressure), on synthetic files in every processor format and
// storage (built here byte by byte), and on malformed copies of walking2.c3d: each one mmc::Error naming the file
// and the byte or the parameter.
#include <mmc/io/c3d.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/trc.hpp>

#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using mmc::test::TemporaryFolder;

const std::string kOpenSim = std::string(MMC_SOURCE_DIR) + "/../shared/data/c3d-walking/OpenSim/";
const std::string kWalking2 = kOpenSim + "Tests/shared/walking2.c3d";
const std::string kStd = kOpenSim + "Common/Test/";

const mmc::io::C3dFile& walking2() {
  static const mmc::io::C3dFile file = mmc::io::readC3d(kWalking2);
  return file;
}

int markerIndex(const mmc::MarkerTrajectories& t, const std::string& name) {
  const auto it = std::find(t.marker_names.begin(), t.marker_names.end(), name);
  return it == t.marker_names.end() ? -1 : static_cast<int>(it - t.marker_names.begin());
}

// --- walking2.c3d against OpenSim ------------------------------------------------------------------------------

TEST(C3dWalking2, HeaderParametersAndCounts) {
  const mmc::io::C3dFile& f = walking2();
  EXPECT_EQ(f.processor, mmc::io::C3dProcessor::kIntel);
  EXPECT_TRUE(f.float_storage);
  EXPECT_FLOAT_EQ(f.point_scale, -0.01f);
  EXPECT_EQ(f.first_frame, 1);
  EXPECT_EQ(f.frames, 1249);
  EXPECT_EQ(f.point_rate, 250.0);
  EXPECT_EQ(f.point_units, "mm");
  EXPECT_EQ(f.data_start, 13u * 512u);
  ASSERT_EQ(f.markers.numMarkers(), 44);
  EXPECT_EQ(f.markers.marker_names.front(), "RTH1");
  EXPECT_EQ(f.markers.marker_names.back(), "RKJC");
  EXPECT_EQ(f.markers.fps, 250.0);
  EXPECT_TRUE(f.other_points.labels.empty());
  EXPECT_EQ(f.invalidMarkerSamples(), 27567u);  // of 54956: about half, as the data README says
  // Parameters as stored: groups, types, dimensions, strings.
  const mmc::io::C3dParameter* labels = f.find("POINT", "LABELS");
  ASSERT_NE(labels, nullptr);
  EXPECT_EQ(labels->type, -1);
  EXPECT_EQ(labels->dimensions, (std::vector<int>{30, 44}));
  EXPECT_EQ(labels->offset, 1005u);
  const mmc::io::C3dParameter* corners = f.find("force_platform", "corners");  // case-insensitive
  ASSERT_NE(corners, nullptr);
  EXPECT_EQ(corners->dimensions, (std::vector<int>{3, 4, 2}));
  EXPECT_EQ(corners->numbers.size(), 24u);
  const mmc::io::C3dParameter* software = f.find("MANUFACTURER", "SOFTWARE");
  ASSERT_NE(software, nullptr);
  EXPECT_EQ(software->strings, (std::vector<std::string>{"Vicon Nexus"}));
  // Analog channels.
  ASSERT_EQ(f.analog.numChannels(), 12);
  EXPECT_EQ(f.analog.labels[0], "Fx1");
  EXPECT_EQ(f.analog.units[3], "Nmm");
  EXPECT_EQ(f.analog.rate, 2000.0);
  EXPECT_EQ(f.analog.samples_per_frame, 8);
  EXPECT_EQ(f.analog.samples, 1249 * 8);
  EXPECT_EQ(f.analog.values.size(), 9992u * 12u);
  // Force platforms: two AMTI type 2, channels 1-6 and 7-12.
  ASSERT_EQ(f.platforms.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const mmc::io::C3dForcePlatform& p = f.platforms[k];
    EXPECT_EQ(p.type, 2);
    EXPECT_TRUE(p.not_computed.empty()) << p.not_computed;
    ASSERT_EQ(p.channels.size(), 6u);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(p.channels[i], static_cast<int>(6 * k) + i);
    EXPECT_EQ(p.force.size(), 9992u);
    // ORIGIN is stored with z > 0 (37.84 and 57.15 mm); it is negated (the surface is above the sensor).
    EXPECT_NEAR(p.origin.z(), k == 0 ? -0.03784 : -0.05715, 1e-8);  // float parameters
    // The plate frames from the corners, z down: plate 1 x = -Y_lab, y = -X_lab; plate 2 x = -X_lab, y = Y_lab.
    const Eigen::Matrix3d expected = k == 0 ? (Eigen::Matrix3d() << 0, -1, 0, -1, 0, 0, 0, 0, -1).finished()
                                            : (Eigen::Matrix3d() << -1, 0, 0, 0, 1, 0, 0, 0, -1).finished();
    EXPECT_LT((p.lab_from_plate - expected).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  EXPECT_NEAR(f.platforms[0].centre.x(), 0.9186, 1e-7);
  EXPECT_NEAR(f.platforms[0].centre.y(), 0.611095, 1e-7);
  EXPECT_NEAR(f.platforms[1].centre.x(), 0.3048, 1e-7);
}

/// OpenSim's std_walking2_markers.trc holds every 10th frame (and the last) in mm, in the C3D lab frame, with 5
/// significant digits (exported from Mokka, says OpenSim's test). Every sample must match within 0.05 mm and within
/// the rounding of the std file's 5th digit, and the invalid samples must be the same.
TEST(C3dWalking2, MarkersMatchOpenSimsStdTrc) {
  const mmc::io::C3dFile& f = walking2();
  std::vector<double> times;
  const mmc::MarkerTrajectories std_markers = mmc::io::readTrc(kStd + "std_walking2_markers.trc", {}, &times);
  ASSERT_EQ(std_markers.frames, 126);
  ASSERT_EQ(std_markers.numMarkers(), 44);
  double worst_mm = 0.0, worst_beyond_rounding_mm = 0.0;
  int compared = 0, missing = 0;
  for (int r = 0; r < std_markers.frames; ++r) {
    const int frame = static_cast<int>(std::lround(times[r] * 250.0));
    EXPECT_EQ(frame, r == 125 ? 1248 : 10 * r);
    for (int m = 0; m < std_markers.numMarkers(); ++m) {
      const int k = markerIndex(f.markers, std_markers.marker_names[m]);
      ASSERT_GE(k, 0) << std_markers.marker_names[m];
      const Eigen::Vector3d ours = f.markers.point(frame, k) * 1000.0, theirs = std_markers.point(r, m) * 1000.0;
      ASSERT_EQ(ours.allFinite(), theirs.allFinite()) << "frame " << frame << " " << std_markers.marker_names[m];
      EXPECT_EQ(f.markers.pointConfidence(frame, k), ours.allFinite() ? 1.0 : 0.0);
      EXPECT_EQ(std::isnan(f.residuals[static_cast<std::size_t>(frame) * 44 + k]), !ours.allFinite());
      if (!ours.allFinite()) {
        ++missing;
        continue;
      }
      ++compared;
      for (int i = 0; i < 3; ++i) {
        const double d = std::abs(ours[i] - theirs[i]);
        worst_mm = std::max(worst_mm, d);
        // half a unit of the 5th significant digit of the std value
        const double half_unit = 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(theirs[i]))) - 4);
        worst_beyond_rounding_mm = std::max(worst_beyond_rounding_mm, d - half_unit);
      }
    }
  }
  EXPECT_EQ(compared + missing, 126 * 44);
  EXPECT_GT(compared, 2000);
  EXPECT_GT(missing, 2000);
  EXPECT_LE(worst_mm, 0.05 + 1e-9);
  EXPECT_LE(worst_beyond_rounding_mm, 1e-5);  // and float resolution (4.9e-6 mm measured)
  RecordProperty("worst_marker_difference_mm", std::to_string(worst_mm));
}

/// std_walking2_analog.sto: every 1000th analog sample (and the last), the channels as stored (N, N mm).
TEST(C3dWalking2, AnalogMatchesOpenSimsStdSto) {
  const mmc::io::C3dFile& f = walking2();
  const mmc::io::MotFile analog = mmc::io::readMot(kStd + "std_walking2_analog.sto");
  ASSERT_EQ(analog.motion.frames, 11);
  ASSERT_EQ(analog.motion.numCoordinates(), 12);
  double worst = 0.0;
  for (int r = 0; r < analog.motion.frames; ++r) {
    const int sample = static_cast<int>(std::lround(analog.time[r] * 2000.0));
    EXPECT_EQ(sample, r == 10 ? 9991 : 1000 * r);
    for (int c = 0; c < 12; ++c) {
      const int channel = f.analog.find(analog.motion.coordinate_names[c]);
      ASSERT_EQ(channel, c);
      worst = std::max(worst, std::abs(f.analog.at(sample, channel) - analog.motion.at(r, c)));
    }
  }
  EXPECT_LT(worst, 1e-9);
}

/// The columns of OpenSim's force files: per platform f (N), p (mm), m (N mm); every 100th analog sample.
struct StdForces {
  mmc::io::MotFile file;
  int sample(int row) const { return static_cast<int>(std::lround(file.time[row] * 2000.0)); }
};

StdForces readStdForces(const std::string& name) {
  StdForces s{mmc::io::readMot(kStd + name)};
  EXPECT_EQ(s.file.motion.frames, 101);
  const std::vector<std::string> expected = {"f1_1", "f1_2", "f1_3", "p1_1", "p1_2", "p1_3", "m1_1", "m1_2", "m1_3",
                                             "f2_1", "f2_2", "f2_3", "p2_1", "p2_2", "p2_3", "m2_1", "m2_2", "m2_3"};
  EXPECT_EQ(s.file.labels, expected);
  return s;
}

/// std_walking2_grfs.sto: the force on the plate, the plate centre, the moment about the plate centre (lab frame).
TEST(C3dWalking2, ForcesAtThePlateCentreMatchOpenSimsStdSto) {
  const mmc::io::C3dFile& f = walking2();
  const StdForces s = readStdForces("std_walking2_grfs.sto");
  double force = 0.0, point = 0.0, moment = 0.0;
  for (int r = 0; r < s.file.motion.frames; ++r) {
    const int sample = s.sample(r);
    EXPECT_EQ(sample, r == 100 ? 9991 : 100 * r);
    for (int k = 0; k < 2; ++k) {
      const mmc::io::C3dForcePlatform& p = f.platforms[k];
      for (int i = 0; i < 3; ++i) {
        force = std::max(force, std::abs(p.force[sample][i] - s.file.motion.at(r, 9 * k + i)));
        point = std::max(point, std::abs(p.centre[i] - s.file.motion.at(r, 9 * k + 3 + i) / 1000.0));
        moment = std::max(moment, std::abs(p.moment[sample][i] - s.file.motion.at(r, 9 * k + 6 + i) / 1000.0));
      }
    }
  }
  EXPECT_LT(force, 1e-6);   // N (measured: 5e-9, the std file's 8 decimals)
  EXPECT_LT(point, 1e-9);   // m
  EXPECT_LT(moment, 1e-6);  // N m (measured: 5e-12)
}

/// std_cop_walking2_grfs.sto: the same force at the centre of pressure (z = 0, the plate surface), with the free
/// moment (only its z is not 0).
TEST(C3dWalking2, ForcesAtTheCentreOfPressureMatchOpenSimsStdSto) {
  const mmc::io::C3dFile& f = walking2();
  const StdForces s = readStdForces("std_cop_walking2_grfs.sto");
  double force = 0.0, cop = 0.0, moment = 0.0;
  for (int r = 0; r < s.file.motion.frames; ++r) {
    const int sample = s.sample(r);
    for (int k = 0; k < 2; ++k) {
      const mmc::io::C3dForcePlatform& p = f.platforms[k];
      ASSERT_TRUE(p.cop[sample].allFinite());
      for (int i = 0; i < 3; ++i) {
        force = std::max(force, std::abs(p.force[sample][i] - s.file.motion.at(r, 9 * k + i)));
        cop = std::max(cop, std::abs(p.cop[sample][i] - s.file.motion.at(r, 9 * k + 3 + i) / 1000.0));
        moment = std::max(moment, std::abs(p.free_moment[sample][i] - s.file.motion.at(r, 9 * k + 6 + i) / 1000.0));
      }
      EXPECT_NEAR(p.cop[sample].z(), 0.0, 1e-12);
      EXPECT_NEAR(p.free_moment[sample].x(), 0.0, 1e-9);
      EXPECT_NEAR(p.free_moment[sample].y(), 0.0, 1e-9);
    }
  }
  EXPECT_LT(force, 1e-6);   // N (this std file's forces differ from the other's in the 8th decimal: 4.6e-8)
  EXPECT_LT(cop, 1e-9);     // m (measured: 5e-11)
  EXPECT_LT(moment, 1e-6);  // N m (measured: 4.9e-10)
}

/// The forces writer's file, read back, is OpenSim's std file to its precision (mm, N mm, as OpenSim writes it).
TEST(C3dWalking2, ForcesMotWriterMatchesOpenSimsLayout) {
  const TemporaryFolder folder("mmc_test_c3d_");
  for (const auto point : {mmc::io::C3dForcePoint::kPlateCentre, mmc::io::C3dForcePoint::kCentreOfPressure}) {
    const bool cop = point == mmc::io::C3dForcePoint::kCentreOfPressure;
    const fs::path file = folder.file(cop ? "cop.mot" : "grfs.mot");
    mmc::io::C3dForcesOptions options;
    options.point = point;
    mmc::io::writeForcesMot(file, walking2(), options);
    const mmc::io::MotFile ours = mmc::io::readMot(file);
    const StdForces s = readStdForces(cop ? "std_cop_walking2_grfs.sto" : "std_walking2_grfs.sto");
    EXPECT_EQ(ours.labels, s.file.labels);
    EXPECT_FALSE(ours.in_degrees);
    ASSERT_EQ(ours.motion.frames, 9992);
    double worst = 0.0;
    for (int r = 0; r < s.file.motion.frames; ++r) {
      const int sample = s.sample(r);
      EXPECT_NEAR(ours.time[sample], s.file.time[r], 1e-9);
      for (int c = 0; c < 18; ++c) worst = std::max(worst, std::abs(ours.motion.at(sample, c) - s.file.motion.at(r, c)));
    }
    EXPECT_LT(worst, 1e-6) << file;  // N, mm, N mm with 10 decimals against the std's 8
  }
  // Metres and OpenSim's Y up: (x, y, z)_lab -> (x, z, -y).
  mmc::io::C3dForcesOptions options;
  options.units = mmc::io::TrcUnits::kMetres;
  options.axes = mmc::io::TrcAxes::kOpenSimYUp;
  const mmc::io::StorageTable table = mmc::io::forcePlatformTable(walking2(), options);
  ASSERT_EQ(table.labels.size(), 18u);
  const mmc::io::C3dForcePlatform& p = walking2().platforms[0];
  const std::size_t s = 5000;
  EXPECT_DOUBLE_EQ(table.values[s * 18 + 0], p.force[s].x());
  EXPECT_DOUBLE_EQ(table.values[s * 18 + 1], p.force[s].z());
  EXPECT_DOUBLE_EQ(table.values[s * 18 + 2], -p.force[s].y());
  EXPECT_DOUBLE_EQ(table.values[s * 18 + 4], p.centre.z());
  EXPECT_DOUBLE_EQ(table.values[s * 18 + 8], -p.moment[s].y());
}

// --- synthetic files: every processor, both storages, unsigned analog, LABELS2, many parameter blocks -----------

/// A C3D file built byte by byte, in any processor's format.
class C3dBuilder {
 public:
  explicit C3dBuilder(int processor) : processor_(processor) {}

  void group(int id, const std::string& name) { groups_.push_back({id, name}); }
  void parameter(int group, const std::string& name, int type, std::vector<int> dims, const std::string& data,
                 bool locked = false) {
    parameters_.push_back({group, name, type, std::move(dims), data, locked});
  }
  void integers(int group, const std::string& name, const std::vector<int>& values, std::vector<int> dims = {}) {
    std::string data;
    for (int v : values) data += word(v);
    if (dims.empty() && values.size() != 1) dims = {static_cast<int>(values.size())};
    parameter(group, name, 2, dims, data);
  }
  void floats(int group, const std::string& name, const std::vector<double>& values, std::vector<int> dims = {}) {
    std::string data;
    for (double v : values) data += real(v);
    if (dims.empty() && values.size() != 1) dims = {static_cast<int>(values.size())};
    parameter(group, name, 4, dims, data);
  }
  void strings(int group, const std::string& name, const std::vector<std::string>& values, int width) {
    std::string data;
    for (const std::string& v : values) data += v + std::string(static_cast<std::size_t>(width) - v.size(), ' ');
    parameter(group, name, -1, {width, static_cast<int>(values.size())}, data);
  }

  /// An int16 in the processor's byte order.
  std::string word(int value) const {
    const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(value));
    std::string s(2, '\0');
    s[processor_ == 86 ? 1 : 0] = static_cast<char>(u & 0xFF);
    s[processor_ == 86 ? 0 : 1] = static_cast<char>(u >> 8);
    return s;
  }
  std::string unsignedWord(int value) const { return word(static_cast<std::int16_t>(static_cast<std::uint16_t>(value))); }
  /// A float: IEEE little- or big-endian, or VAX F (DEC).
  std::string real(double value) const {
    std::uint32_t bits = 0;
    if (processor_ == 85) {
      if (value != 0.0) {
        int exponent = 0;
        const double m = std::frexp(std::abs(value), &exponent);  // value = m 2^exponent, 0.5 <= m < 1
        const auto fraction = static_cast<std::uint32_t>(std::lround((m - 0.5) * 16777216.0));
        bits = (value < 0 ? 0x80000000u : 0u) | (static_cast<std::uint32_t>(exponent + 128) << 23) | fraction;
      }
      std::string s(4, '\0');
      s[0] = static_cast<char>((bits >> 16) & 0xFF);
      s[1] = static_cast<char>(bits >> 24);
      s[2] = static_cast<char>(bits & 0xFF);
      s[3] = static_cast<char>((bits >> 8) & 0xFF);
      return s;
    }
    const float f = static_cast<float>(value);
    std::memcpy(&bits, &f, 4);
    std::string s(4, '\0');
    for (int i = 0; i < 4; ++i) s[processor_ == 86 ? 3 - i : i] = static_cast<char>((bits >> (8 * i)) & 0xFF);
    return s;
  }

  /// The file: header (block 1), parameters (from block 2), then `data` (the frames) from the next block.
  std::string build(int points, int analog_words, int first_frame, int last_frame, double scale, int samples_per_frame,
                    double rate, const std::string& data) const {
    std::string section = std::string(1, '\x01') + "P" + std::string(2, '\0');  // blocks and processor set below
    auto record = [&](int name_length, int id, const std::string& name, const std::string& body) {
      std::string r;
      r.push_back(static_cast<char>(name_length));
      r.push_back(static_cast<char>(id));
      r += name;
      r += word(static_cast<int>(body.size()) + 2);
      r += body;
      return r;
    };
    for (const auto& p : parameters_) {
      std::string body;
      body.push_back(static_cast<char>(p.type));
      body.push_back(static_cast<char>(p.dims.size()));
      for (int d : p.dims) body.push_back(static_cast<char>(d));
      body += p.data;
      body.push_back('\0');  // no description
      const int length = static_cast<int>(p.name.size());
      section += record(p.locked ? -length : length, p.group, p.name, body);
    }
    for (const auto& g : groups_) section += record(static_cast<int>(g.name.size()), -g.id, g.name, std::string(1, '\0'));
    section += std::string(2, '\0');  // a record of name length 0: the end
    const std::size_t blocks = (section.size() + 511) / 512;
    section.resize(blocks * 512, '\0');
    section[2] = static_cast<char>(blocks);
    section[3] = static_cast<char>(processor_);
    std::string header(512, '\0');
    header[0] = 2;
    header[1] = 0x50;
    header.replace(2, 2, word(points));
    header.replace(4, 2, word(analog_words));
    header.replace(6, 2, unsignedWord(first_frame));
    header.replace(8, 2, unsignedWord(last_frame));
    header.replace(12, 4, real(scale));
    header.replace(16, 2, word(static_cast<int>(2 + blocks)));
    header.replace(18, 2, word(samples_per_frame));
    header.replace(20, 4, real(rate));
    std::string out = header + section + data;
    out.resize((out.size() + 511) / 512 * 512, '\0');
    return out;
  }

 private:
  struct Group {
    int id;
    std::string name;
  };
  struct Parameter {
    int group;
    std::string name;
    int type;
    std::vector<int> dims;
    std::string data;
    bool locked;
  };
  int processor_;
  std::vector<Group> groups_;
  std::vector<Parameter> parameters_;
};

/// Two markers, 3 frames, 2 analog channels x 2 samples per frame; values exact in float, VAX F and int16.
std::string twoMarkers(int processor, bool float_storage, const std::string& units = "mm") {
  C3dBuilder b(processor);
  const double scale = float_storage ? -0.5 : 0.5;
  b.integers(1, "USED", {2});
  b.floats(1, "SCALE", {scale});
  b.floats(1, "RATE", {100.0});
  b.strings(1, "LABELS", {"LHEE", "RHEE"}, 4);
  b.strings(1, "UNITS", {units}, static_cast<int>(units.size()));
  b.integers(2, "USED", {2});
  b.floats(2, "GEN_SCALE", {2.0});
  b.floats(2, "SCALE", {0.25, -1.5});
  b.integers(2, "OFFSET", {0, 10});
  b.strings(2, "LABELS", {"EMG1", "EMG2"}, 4);
  b.strings(2, "UNITS", {"V", "mV"}, 2);
  b.group(1, "POINT");
  b.group(2, "ANALOG");
  std::string data;
  for (int f = 0; f < 3; ++f) {
    for (int m = 0; m < 2; ++m) {
      const bool invalid = f == 1 && m == 1;
      const int camera_mask = 0x15, residual = 3;  // residual word: mask in the high byte, residual / |scale| low
      const double x = 100.0 * (m + 1) + f, y = -50.0 + 2 * f, z = 1000.0 - 4 * m;  // in units of |scale| = 0.5
      if (float_storage) {
        data += b.real(x * 0.5) + b.real(y * 0.5) + b.real(z * 0.5);
        data += b.real(invalid ? -1.0 : camera_mask * 256 + residual);
      } else {
        data += b.word(static_cast<int>(x)) + b.word(static_cast<int>(y)) + b.word(static_cast<int>(z));
        data += b.word(invalid ? -1 : camera_mask * 256 + residual);
      }
    }
    for (int s = 0; s < 2; ++s)
      for (int c = 0; c < 2; ++c) {
        const int raw = 100 * f + 10 * s + c - 20;
        data += float_storage ? b.real(raw) : b.word(raw);
      }
  }
  return b.build(2, 4, 1, 3, scale, 2, 100.0, data);
}

void expectTwoMarkers(const mmc::io::C3dFile& f, double metres_per_unit) {
  ASSERT_EQ(f.frames, 3);
  ASSERT_EQ(f.markers.numMarkers(), 2);
  EXPECT_EQ(f.markers.marker_names, (std::vector<std::string>{"LHEE", "RHEE"}));
  EXPECT_EQ(f.point_rate, 100.0);
  for (int fr = 0; fr < 3; ++fr)
    for (int m = 0; m < 2; ++m) {
      const Eigen::Vector3d p = f.markers.point(fr, m);
      if (fr == 1 && m == 1) {
        EXPECT_TRUE(p.array().isNaN().all());
        EXPECT_EQ(f.markers.pointConfidence(fr, m), 0.0);
        EXPECT_TRUE(std::isnan(f.residuals[fr * 2 + m]));
        continue;
      }
      const Eigen::Vector3d expected = Eigen::Vector3d(100.0 * (m + 1) + fr, -50.0 + 2 * fr, 1000.0 - 4 * m) * 0.5 *
                                       metres_per_unit;
      EXPECT_LT((p - expected).cwiseAbs().maxCoeff(), 1e-12) << fr << " " << m;
      EXPECT_EQ(f.markers.pointConfidence(fr, m), 1.0);
      EXPECT_NEAR(f.residuals[fr * 2 + m], 3 * 0.5 * metres_per_unit, 1e-15);
    }
  ASSERT_EQ(f.analog.numChannels(), 2);
  EXPECT_EQ(f.analog.rate, 200.0);
  ASSERT_EQ(f.analog.samples, 6);
  EXPECT_EQ(f.analog.units, (std::vector<std::string>{"V", "mV"}));
  for (int fr = 0; fr < 3; ++fr)
    for (int s = 0; s < 2; ++s)
      for (int c = 0; c < 2; ++c) {
        const double raw = 100 * fr + 10 * s + c - 20;
        const double expected = (raw - (c == 0 ? 0 : 10)) * (c == 0 ? 0.25 : -1.5) * 2.0;
        EXPECT_DOUBLE_EQ(f.analog.at(fr * 2 + s, c), expected);
      }
}

TEST(C3dSynthetic, IntelDecAndMipsFloatStorageReadTheSameValues) {
  const TemporaryFolder folder("mmc_test_c3d_");
  for (int processor : {84, 85, 86}) {
    SCOPED_TRACE(processor);
    const mmc::io::C3dFile f = mmc::io::readC3d(folder.write("f.c3d", twoMarkers(processor, true)));
    EXPECT_EQ(static_cast<int>(f.processor), processor);
    EXPECT_TRUE(f.float_storage);
    expectTwoMarkers(f, 1e-3);
  }
}

TEST(C3dSynthetic, IntegerStorageInEveryProcessorWithScaleAndUnits) {
  const TemporaryFolder folder("mmc_test_c3d_");
  for (int processor : {84, 85, 86}) {
    SCOPED_TRACE(processor);
    const mmc::io::C3dFile f = mmc::io::readC3d(folder.write("i.c3d", twoMarkers(processor, false, "cm")));
    EXPECT_FALSE(f.float_storage);
    EXPECT_EQ(f.point_scale, 0.5);
    EXPECT_EQ(f.point_units, "cm");
    expectTwoMarkers(f, 1e-2);
  }
}

TEST(C3dSynthetic, DecFloatsAreVaxF) {
  const auto dec = [](std::uint8_t b0, std::uint8_t b1, std::uint8_t b2, std::uint8_t b3) {
    const unsigned char b[4] = {b0, b1, b2, b3};
    return mmc::io::detail::C3dBytes::decToFloat(b);
  };
  EXPECT_EQ(dec(0x80, 0x40, 0x00, 0x00), 1.0f);   // VAX 1.0: words 0x4080 0x0000
  EXPECT_EQ(dec(0x80, 0xC0, 0x00, 0x00), -1.0f);
  EXPECT_EQ(dec(0x20, 0x41, 0x00, 0x00), 2.5f);   // 0.625 x 2^2: exponent 130, fraction 0.125 x 2^24
  EXPECT_EQ(dec(0x00, 0x00, 0x00, 0x00), 0.0f);
  EXPECT_TRUE(std::isnan(dec(0x00, 0x80, 0x00, 0x00)));  // reserved operand
  const C3dBuilder b(85);
  for (double v : {0.15625, -1234.5, 3.0e-20, 6.5e37}) {
    const std::string bytes = b.real(v);
    EXPECT_EQ(mmc::io::detail::C3dBytes::decToFloat(reinterpret_cast<const unsigned char*>(bytes.data())),
              static_cast<float>(v));
  }
}

TEST(C3dSynthetic, UnsignedAnalogWordsWithOffsets) {
  C3dBuilder b(84);
  b.integers(1, "USED", {0});
  b.floats(1, "SCALE", {0.1});
  b.integers(2, "USED", {1});
  b.floats(2, "GEN_SCALE", {1.0});
  b.floats(2, "SCALE", {0.5});
  b.integers(2, "OFFSET", {2048});
  b.strings(2, "LABELS", {"FSR"}, 3);
  b.strings(2, "FORMAT", {"UNSIGNED"}, 8);
  b.group(1, "POINT");
  b.group(2, "ANALOG");
  const std::string data = b.unsignedWord(40000) + b.unsignedWord(0) + b.unsignedWord(65535);
  const TemporaryFolder folder("mmc_test_c3d_");
  const mmc::io::C3dFile f = mmc::io::readC3d(folder.write("u.c3d", b.build(0, 1, 1, 3, 0.1, 1, 50.0, data)));
  EXPECT_TRUE(f.analog.unsigned_integers);
  ASSERT_EQ(f.analog.samples, 3);
  EXPECT_DOUBLE_EQ(f.analog.at(0, 0), (40000.0 - 2048.0) * 0.5);
  EXPECT_DOUBLE_EQ(f.analog.at(1, 0), -1024.0);
  EXPECT_DOUBLE_EQ(f.analog.at(2, 0), (65535.0 - 2048.0) * 0.5);
  EXPECT_EQ(f.markers.numMarkers(), 0);
}

/// 300 points: their labels in POINT:LABELS (255) and LABELS2 (45), a parameter section of 5 blocks or more, a locked
/// parameter, a multi-dimensional one, a group declared after its parameters, Vicon's model outputs
/// (POINT:ANGLES) kept apart from the markers.
TEST(C3dSynthetic, Labels2ManyParameterBlocksLockedAndLateGroups) {
  C3dBuilder b(84);
  const int points = 300;
  std::vector<std::string> labels, labels2;
  for (int i = 0; i < points; ++i) (i < 255 ? labels : labels2).push_back("M" + std::to_string(i));
  b.integers(1, "USED", {points});
  b.floats(1, "SCALE", {-1.0});
  b.strings(1, "LABELS", labels, 8);
  b.strings(1, "LABELS2", labels2, 8);
  b.strings(1, "UNITS", {"m"}, 1);
  b.strings(1, "ANGLES", {"M7", "M299"}, 4);
  b.parameter(3, "MATRIX", 2, {3, 2}, b.word(1) + b.word(2) + b.word(3) + b.word(-4) + b.word(5) + b.word(32767), true);
  b.group(1, "POINT");
  b.group(3, "LATE");
  std::string data;
  for (int i = 0; i < points; ++i) data += b.real(i) + b.real(-i) + b.real(0.5 * i) + b.real(0.0);
  const TemporaryFolder folder("mmc_test_c3d_");
  const std::string bytes = b.build(points, 0, 1, 1, -1.0, 0, 120.0, data);
  const mmc::io::C3dFile f = mmc::io::readC3d(folder.write("many.c3d", bytes));
  const int blocks = static_cast<unsigned char>(bytes[512 + 2]);
  EXPECT_GE(blocks, 5);  // 300 labels of 8 characters and more: a parameter section of several blocks
  EXPECT_EQ(f.data_start, static_cast<std::size_t>(1 + blocks) * 512u);
  ASSERT_EQ(f.markers.numMarkers(), points - 2);
  ASSERT_EQ(f.other_points.labels, (std::vector<std::string>{"M7", "M299"}));
  EXPECT_EQ(f.other_points.kinds, (std::vector<std::string>{"ANGLES", "ANGLES"}));
  EXPECT_EQ(f.other_points.xyz[3], 299.0);  // in the file's units, not converted
  EXPECT_EQ(f.markers.marker_names[7], "M8");
  EXPECT_EQ(f.markers.marker_names.back(), "M298");
  EXPECT_EQ(f.markers.point(0, 297).x(), 298.0);
  EXPECT_EQ(f.markers.point(0, 297).y(), -298.0);
  const mmc::io::C3dParameter* matrix = f.find("LATE", "MATRIX");
  ASSERT_NE(matrix, nullptr);
  EXPECT_TRUE(matrix->locked);
  EXPECT_EQ(matrix->dimensions, (std::vector<int>{3, 2}));
  EXPECT_EQ(matrix->numbers, (std::vector<double>{1, 2, 3, -4, 5, 32767}));
  EXPECT_FALSE(f.find("POINT", "LABELS2")->locked);
}

// --- malformed copies of walking2.c3d ---------------------------------------------------------------------------

std::string walking2Bytes() { return mmc::test::readFile(kWalking2); }

/// The byte where a parameter's values start.
std::size_t valuesAt(const mmc::io::C3dParameter& p) { return p.offset + 2 + p.name.size() + 4 + p.dimensions.size(); }

void putWord(std::string& bytes, std::size_t at, int value) {
  const auto u = static_cast<std::uint16_t>(value);
  bytes[at] = static_cast<char>(u & 0xFF);
  bytes[at + 1] = static_cast<char>(u >> 8);
}

/// Reads `bytes` as a file and expects one mmc::Error that starts with its path, is one line and holds `words`.
void expectOneError(const std::string& bytes, const std::vector<std::string>& words) {
  const TemporaryFolder folder("mmc_test_c3d_bad_");
  const fs::path file = folder.write("walking2.c3d", bytes);
  try {
    mmc::io::readC3d(file);
    ADD_FAILURE() << "accepted";
  } catch (const mmc::Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    for (const std::string& w : words) EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' in: " << message;
  }
}

TEST(C3dBadInput, MissingFile) {
  const TemporaryFolder folder("mmc_test_c3d_bad_");
  EXPECT_THROW(
      {
        try {
          mmc::io::readC3d(folder.file("none.c3d"));
        } catch (const mmc::Error& e) {
          EXPECT_NE(std::string(e.what()).find("none.c3d: cannot open the file"), std::string::npos) << e.what();
          throw;
        }
      },
      mmc::Error);
}

TEST(C3dBadInput, EmptyOrShorterThanTheHeader) {
  expectOneError("", {"0 bytes, fewer than the 512 of a C3D header"});
  expectOneError(walking2Bytes().substr(0, 300), {"300 bytes, fewer than the 512"});
}

TEST(C3dBadInput, NotAC3dFile) {
  std::string bytes = walking2Bytes();
  bytes[1] = 'X';
  expectOneError(bytes, {"byte 1: 88", "expected 80, the key 0x50"});
}

TEST(C3dBadInput, TruncatedData) {
  // Half of the frames: the header still says 1249.
  expectOneError(walking2Bytes().substr(0, 13 * 512 + 600 * 1088),
                 {"byte 6656: 1249 frames of 1088 bytes need 1358912 bytes, the file has 652800", "truncated"});
}

TEST(C3dBadInput, TruncatedParameterSection) {
  // The file ends inside the 12 parameter blocks (bytes 512-6656).
  expectOneError(walking2Bytes().substr(0, 4000),
                 {"byte 512: the parameter section of 12 blocks ends at byte 6656", "4000 bytes", "truncated parameter"});
  // A section that claims fewer blocks than its records use: the records run past its end.
  std::string bytes = walking2Bytes();
  bytes[512 + 2] = 3;  // 3 blocks: ends at byte 2048, inside POINT:DESCRIPTIONS (byte 2340 on)
  expectOneError(bytes, {"parameter 'LABELS' at byte 1005", "past the end of the parameter section at byte 2048"});
}

TEST(C3dBadInput, BadProcessorType) {
  std::string bytes = walking2Bytes();
  bytes[512 + 3] = 87;
  expectOneError(bytes, {"byte 515: processor type 87", "expected 84 Intel, 85 DEC or 86 MIPS"});
}

TEST(C3dBadInput, WrongPointCount) {
  std::string bytes = walking2Bytes();
  putWord(bytes, valuesAt(*walking2().find("POINT", "USED")), 45);
  expectOneError(bytes, {"parameter POINT:USED at byte 840: 45 points, but the header (byte 2) says 44"});
}

TEST(C3dBadInput, WrongAnalogCount) {
  std::string bytes = walking2Bytes();
  putWord(bytes, valuesAt(*walking2().find("ANALOG", "USED")), 13);
  expectOneError(bytes, {"parameter ANALOG:USED at byte 4607: 13 channels, but the header says 12"});
}

TEST(C3dBadInput, FewerLabelsThanPoints) {
  // The header and POINT:USED say 45 points; POINT:LABELS has 44.
  std::string bytes = walking2Bytes();
  putWord(bytes, valuesAt(*walking2().find("POINT", "USED")), 45);
  putWord(bytes, 2, 45);
  putWord(bytes, 8, 1200);  // fewer frames, so that the data of 45 points fit in the file
  expectOneError(bytes, {"parameter POINT:LABELS at byte 1005: 44 labels", "for 45 points"});
}

TEST(C3dBadInput, ForcePlatformChannelBeyondTheAnalogChannels) {
  std::string bytes = walking2Bytes();
  putWord(bytes, valuesAt(*walking2().find("FORCE_PLATFORM", "CHANNEL")) + 2 * 7, 13);
  expectOneError(bytes, {"parameter FORCE_PLATFORM:CHANNEL at byte 5909: platform 2 channel 2 is analog channel 13",
                         "expected 1 to 12"});
}

TEST(C3dBadInput, HugeFrameCountIsAnErrorNotAnAllocation) {
  // The header's last frame at 65000...
  std::string bytes = walking2Bytes();
  putWord(bytes, 8, 65000);
  expectOneError(bytes, {"65000 frames of 1088 bytes need 70720000 bytes, the file has 1358912"});
  // ... and TRIAL:ACTUAL_END_FIELD at 2^31 - 1 (32-bit frame numbers, read when the header's is 65535): 2.3 TB.
  bytes = walking2Bytes();
  putWord(bytes, 8, 65535);
  const std::size_t end_field = valuesAt(*walking2().find("TRIAL", "ACTUAL_END_FIELD"));
  putWord(bytes, end_field, 0xFFFF);
  putWord(bytes, end_field + 2, 0x7FFF);
  expectOneError(bytes, {"2147483647 frames of 1088 bytes need 2336462207936 bytes"});
}

TEST(C3dBadInput, UnknownParameterType) {
  std::string bytes = walking2Bytes();
  const mmc::io::C3dParameter& used = *walking2().find("POINT", "USED");
  bytes[used.offset + 2 + used.name.size() + 2] = 3;
  expectOneError(bytes, {"parameter 'USED' at byte 840: type 3", "expected -1 characters, 1 byte, 2 integer or 4 float"});
}

TEST(C3dBadInput, UnknownUnits) {
  std::string bytes = walking2Bytes();
  bytes[valuesAt(*walking2().find("POINT", "UNITS"))] = 'i';
  bytes[valuesAt(*walking2().find("POINT", "UNITS")) + 1] = 'n';
  expectOneError(bytes, {"parameter POINT:UNITS at byte 990: unknown units 'in' (expected mm, cm or m)"});
}

}  // namespace
