// .trc and confidence CSV: OpenSim's own files read (double-tab header, NaN fields, units to metres), our layout is
// the one OpenSim reads, write-read round trips are exact, the Y-up rotation is the models' convention, and bad
// files throw mmc::Error naming the file and line.
#include <gtest/gtest.h>

#include "../test_util.hpp"

#include <mmc/io/trc.hpp>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(MMC_SOURCE_DIR) + "/../shared/data/";
const std::string kMarkersWalk =
    kData + "opensim-rajagopal-walk/OpenSim/Examples/Moco/example3DWalking/markers_walk.trc";
const std::string kStdWalking2 = kData + "c3d-walking/OpenSim/Common/Test/std_walking2_markers.trc";
const std::string kPose2SimStatic = kData +
                                    "pose2sim-demo/demo_dde50b4/Pose2Sim/Demo/S00_Demo_Session/S00_P00_Participant/"
                                    "S00_P00_T00_StaticTrial/pose-3d/S00_P00_T00_StaticTrial_0-12.trc";

using mmc::test::TemporaryFolder;

std::vector<std::string> readLines(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& line : lines) text += line + "\n";
  return text;
}

template <typename F>
void expectError(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected mmc::Error";
  } catch (const mmc::Error& error) {
    const std::string message = error.what();
    for (const auto& part : parts) EXPECT_NE(message.find(part), std::string::npos) << message << "\nlacks: " << part;
  }
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expectPoint(const mmc::MarkerTrajectories& t, int frame, int marker, const Eigen::Vector3d& expected) {
  EXPECT_NEAR((t.point(frame, marker) - expected).norm(), 0.0, 1e-12)
      << t.marker_names[marker] << " frame " << frame << ": " << t.point(frame, marker).transpose();
}

mmc::MarkerTrajectories randomTrajectories(int frames, std::vector<std::string> names, unsigned seed) {
  mmc::MarkerTrajectories t(frames, std::move(names), 120.0);
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> position(-3.0, 3.0), confidence(0.0, 1.0);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < t.numMarkers(); ++m) {
      if ((f * 7 + m) % 6 == 0) continue;  // missing: NaN, confidence 0
      t.point(f, m) = Eigen::Vector3d(position(random), position(random), position(random));
      t.pointConfidence(f, m) = confidence(random);
    }
  }
  return t;
}

}  // namespace

TEST(Trc, ReadsOpenSimMarkersWalkWithDoubleTabHeader) {
  std::vector<double> times;
  const mmc::MarkerTrajectories t = mmc::io::readTrc(kMarkersWalk, {}, &times);
  ASSERT_EQ(t.numMarkers(), 41);
  ASSERT_EQ(t.frames, 238);
  EXPECT_EQ(t.fps, 100.0);
  EXPECT_EQ(t.marker_names.front(), "R.Shoulder");
  EXPECT_EQ(t.marker_names.back(), "L.Toe");
  ASSERT_EQ(times.size(), 238u);
  EXPECT_EQ(times.front(), 0.0);
  EXPECT_EQ(times.back(), 2.37);
  // By hand from the file (mm): row 1 R.Shoulder -652.630 1529.542 -94.520; row 61 L.Toe 145.783 62.526 -304.520.
  expectPoint(t, 0, 0, {-0.652630, 1.529542, -0.094520});
  expectPoint(t, 60, 40, {0.145783, 0.062526, -0.304520});
  for (double c : t.confidence) EXPECT_EQ(c, 1.0);
  // Read as OpenSim Y-up: world = Rx(+90 deg) * opensim, so the shoulder's height (Y_opensim) becomes Z.
  mmc::io::TrcReadOptions y_up;
  y_up.axes = mmc::io::TrcAxes::kOpenSimYUp;
  const mmc::MarkerTrajectories world = mmc::io::readTrc(kMarkersWalk, y_up);
  expectPoint(world, 0, 0, {-0.652630, 0.094520, 1.529542});
}

TEST(Trc, ReadsOpenSimStdWalking2WithNaNAndShiftedNames) {
  std::vector<double> times;
  const mmc::MarkerTrajectories t = mmc::io::readTrc(kStdWalking2, {}, &times);
  ASSERT_EQ(t.numMarkers(), 44);
  ASSERT_EQ(t.frames, 126);
  EXPECT_EQ(t.marker_names.front(), "RTH1");
  EXPECT_EQ(t.marker_names.back(), "RKJC");
  // DataRate says 250 but the rows are every 10th frame (Time steps of 0.04 s), as OpenSim reads them.
  EXPECT_NEAR(t.fps, 25.0, 1e-9);
  EXPECT_EQ(times.back(), 4.992);
  // Row 1 is all NaN; by hand: row 22 (t = 0.84) RTH1 -2552.2 300.46 860.36 mm; row 61 RKJC 75.343 448.62 489.4 mm.
  EXPECT_TRUE(std::isnan(t.point(0, 0).x()));
  EXPECT_EQ(t.pointConfidence(0, 0), 0.0);
  EXPECT_TRUE(std::isnan(t.point(20, 0).x()));
  expectPoint(t, 21, 0, {-2.5522, 0.30046, 0.86036});
  EXPECT_EQ(t.pointConfidence(21, 0), 1.0);
  expectPoint(t, 60, 43, {0.075343, 0.44862, 0.4894});
  int all_missing = 0;
  for (int f = 0; f < t.frames; ++f) {
    bool any = false;
    for (int m = 0; m < t.numMarkers(); ++m) any = any || t.pointConfidence(f, m) > 0.0;
    all_missing += any ? 0 : 1;
  }
  EXPECT_EQ(all_missing, 24);  // counted in the file
}

TEST(Trc, ReadsPose2SimMetres) {
  const mmc::MarkerTrajectories t = mmc::io::readTrc(kPose2SimStatic);
  ASSERT_EQ(t.numMarkers(), 21);
  ASSERT_EQ(t.frames, 12);
  EXPECT_EQ(t.fps, 60.0);
  EXPECT_EQ(t.marker_names.front(), "RHip");
  EXPECT_EQ(t.marker_names.back(), "LWrist");
  // Units m: the file's numbers unchanged, bit for bit (row 1: RHip -0.08058929090227669 0.8696950332650175 ...).
  EXPECT_EQ(t.point(0, 0).x(), -0.08058929090227669);
  EXPECT_EQ(t.point(0, 0).y(), 0.8696950332650175);
  EXPECT_EQ(t.point(0, 0).z(), 0.07616397712720875);
}

TEST(Trc, WritesTheLayoutOpenSimReads) {
  mmc::MarkerTrajectories t(3, {"LASI", "R Knee"}, 50.0);
  t.point(0, 0) = Eigen::Vector3d(1.0, 2.0, 3.0);
  t.point(0, 1) = Eigen::Vector3d(0.001, -0.5, 0.25);
  t.point(1, 0) = Eigen::Vector3d(0.1, 0.2, 0.3);  // frame 1, R Knee missing; frame 2 all missing
  TemporaryFolder folder;
  const fs::path file = folder.path() / "walk.trc";
  mmc::io::writeTrc(file, t);
  const std::vector<std::string> lines = readLines(file);
  ASSERT_EQ(lines.size(), 9u);
  EXPECT_EQ(lines[0], "PathFileType\t4\t(X/Y/Z)\twalk.trc");
  EXPECT_EQ(lines[1], "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames");
  EXPECT_EQ(lines[2], "50\t50\t3\t2\tmm\t50\t1\t3");
  EXPECT_EQ(lines[3], "Frame#\tTime\tLASI\t\t\tR Knee\t\t");
  EXPECT_EQ(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2");
  EXPECT_EQ(lines[5], "");
  EXPECT_EQ(lines[6], "1\t0\t1000\t2000\t3000\t1\t-500\t250");
  EXPECT_EQ(lines[7], "2\t0.02\t100\t200\t300\t\t\t");  // a missing point: three empty fields
  EXPECT_EQ(lines[8], "3\t0.04\t\t\t\t\t\t");

  // In metres, rotated to OpenSim's Y-up: (x, y, z)_world -> (x, z, -y).
  mmc::io::TrcWriteOptions options;
  options.units = mmc::io::TrcUnits::kMetres;
  options.axes = mmc::io::TrcAxes::kOpenSimYUp;
  options.start_time = 1.5;
  mmc::io::writeTrc(file, t, options);
  const std::vector<std::string> yup = readLines(file);
  EXPECT_EQ(yup[2], "50\t50\t3\t2\tm\t50\t1\t3");
  EXPECT_EQ(yup[6], "1\t1.5\t1\t3\t-2\t0.001\t0.25\t0.5");
  // Only the file is left in the folder.
  int entries = 0;
  for (const auto& entry : fs::directory_iterator(folder.path())) entries += entry.path() == file ? 1 : 100;
  EXPECT_EQ(entries, 1);
}

TEST(Trc, WriteReadRoundTrips) {
  const mmc::MarkerTrajectories original = randomTrajectories(9, {"C7", "T10", "LASI", "RASI", "LHEE"}, 3);
  TemporaryFolder folder;
  const fs::path file = folder.path() / "round.trc";
  for (const auto axes : {mmc::io::TrcAxes::kWorld, mmc::io::TrcAxes::kOpenSimYUp}) {
    // Metres: bit-exact (the rotation is a signed permutation).
    mmc::io::TrcWriteOptions options;
    options.units = mmc::io::TrcUnits::kMetres;
    options.axes = axes;
    mmc::io::writeTrc(file, original, options);
    mmc::io::TrcReadOptions read_options;
    read_options.axes = axes;
    mmc::MarkerTrajectories read = mmc::io::readTrc(file, read_options);
    EXPECT_EQ(read.marker_names, original.marker_names);
    EXPECT_EQ(read.fps, original.fps);
    ASSERT_EQ(read.frames, original.frames);
    for (std::size_t i = 0; i < original.xyz.size(); ++i) {
      EXPECT_TRUE(sameBits(read.xyz[i], original.xyz[i]) || (std::isnan(read.xyz[i]) && std::isnan(original.xyz[i])))
          << i << ": " << read.xyz[i] << " vs " << original.xyz[i];
    }
    for (std::size_t i = 0; i < original.confidence.size(); ++i)
      EXPECT_EQ(read.confidence[i], original.confidence[i] > 0.0 ? 1.0 : 0.0);  // a .trc has no confidence
    // Millimetres: the exact decimal of x * 1000, divided by 1000 on reading: within one rounding.
    options.units = mmc::io::TrcUnits::kMillimetres;
    mmc::io::writeTrc(file, original, options);
    read = mmc::io::readTrc(file, read_options);
    for (std::size_t i = 0; i < original.xyz.size(); ++i) {
      if (std::isnan(original.xyz[i])) {
        EXPECT_TRUE(std::isnan(read.xyz[i]));
      } else {
        EXPECT_NEAR(read.xyz[i], original.xyz[i], 4e-16 * std::abs(original.xyz[i]));
      }
    }
  }
}

TEST(Trc, ConfidenceCsvRoundTripIsExact) {
  mmc::MarkerTrajectories original = randomTrajectories(5, {"C7", "LASI", "RASI"}, 11);
  TemporaryFolder folder;
  const fs::path file = folder.path() / "confidence.csv";
  mmc::io::writeConfidenceCsv(file, original);
  const std::vector<std::string> lines = readLines(file);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0], "frame,time,C7,LASI,RASI");
  EXPECT_EQ(lines[1].rfind("1,0,0,", 0), 0u) << lines[1];  // frame 1 (as Frame# in the .trc), time 0, C7 missing
  mmc::MarkerTrajectories read = original;
  std::fill(read.confidence.begin(), read.confidence.end(), -1.0);
  mmc::io::readConfidenceCsv(file, read);
  EXPECT_EQ(read.confidence, original.confidence);

  mmc::MarkerTrajectories other(5, {"C7", "LASI", "XXX"}, 120.0);
  expectError([&] { mmc::io::readConfidenceCsv(file, other); }, {file.string() + ":1", "marker names differ"});
  mmc::MarkerTrajectories longer(6, original.marker_names, 120.0);
  expectError([&] { mmc::io::readConfidenceCsv(file, longer); }, {file.string(), "5 rows", "6 frames"});
  const fs::path short_row = folder.write("short.csv", "frame,time,C7,LASI,RASI\n1,0,0.5,0.5\n");
  expectError([&] { mmc::io::readConfidenceCsv(short_row, original); }, {short_row.string() + ":2", "4 fields, expected 5"});
  mmc::MarkerTrajectories comma(1, {"a,b"}, 30.0);
  expectError([&] { mmc::io::writeConfidenceCsv(folder.path() / "comma.csv", comma); }, {"comma.csv", "'a,b'"});
}

TEST(Trc, MalformedFilesNameFileAndLine) {
  TemporaryFolder folder;
  const std::vector<std::string> good = readLines(kMarkersWalk);
  ASSERT_GT(good.size(), 10u);

  // A short row: the last field of data row 3 (line 8) cut off.
  std::vector<std::string> lines = good;
  lines[7] = lines[7].substr(0, lines[7].rfind('\t'));
  const fs::path short_row = folder.write("short.trc", joinLines(lines));
  expectError([&] { mmc::io::readTrc(short_row); }, {short_row.string() + ":8", "124 fields, expected 125"});

  // A file cut in the middle of a row.
  const std::string text = joinLines(good);
  const fs::path truncated = folder.write("truncated.trc", text.substr(0, text.find('\t', text.size() / 2)));
  expectError([&] { mmc::io::readTrc(truncated); }, {truncated.string(), "fields, expected 125"});

  lines = good;
  std::vector<std::string> fields = mmc::io::detail::splitFields(lines[9], '\t');
  ASSERT_EQ(fields.size(), 125u);
  fields[5] = "abc";
  lines[9] = fields[0];
  for (std::size_t i = 1; i < fields.size(); ++i) lines[9] += "\t" + fields[i];
  const fs::path not_number = folder.write("number.trc", joinLines(lines));
  expectError([&] { mmc::io::readTrc(not_number); }, {not_number.string() + ":10", "'abc' is not a number"});

  lines = good;
  lines[2] = "  100.0\t\t  100.0\t\t    238\t\t     41\t\t inch\t  100.0\t      1\t    238";
  const fs::path units = folder.write("units.trc", joinLines(lines));
  expectError([&] { mmc::io::readTrc(units); }, {units.string() + ":3", "unknown Units 'inch'"});

  lines = good;
  lines[2] = "  100.0\t\t  100.0\t\t    238\t\t     40\t\t mm\t  100.0\t      1\t    238";
  const fs::path count = folder.write("count.trc", joinLines(lines));
  expectError([&] { mmc::io::readTrc(count); }, {count.string() + ":4", "41 marker names, but NumMarkers is 40"});

  lines = good;
  while (!lines.empty() && lines.back().empty()) lines.pop_back();
  lines.pop_back();
  const fs::path frames = folder.write("frames.trc", joinLines(lines));
  expectError([&] { mmc::io::readTrc(frames); }, {frames.string(), "NumFrames 238", "237 data rows"});

  const fs::path not_trc = folder.write("not.trc", "time,x,y\n0,1,2\n");
  expectError([&] { mmc::io::readTrc(not_trc); }, {not_trc.string() + ":1", "PathFileType"});
  const fs::path header_only = folder.write("header.trc", "PathFileType\t4\t(X/Y/Z)\tx.trc\n");
  expectError([&] { mmc::io::readTrc(header_only); }, {header_only.string(), "ends before the header keys"});
  expectError([&] { mmc::io::readTrc(folder.path() / "absent.trc"); }, {"absent.trc", "cannot open"});
}

TEST(Trc, FailedWritesLeaveTheOldFile) {
  TemporaryFolder folder;
  const fs::path file = folder.write("keep.trc", "old contents");
  mmc::MarkerTrajectories no_rate(2, {"A"}, 0.0);
  expectError([&] { mmc::io::writeTrc(file, no_rate); }, {file.string(), "fps"});
  mmc::MarkerTrajectories tab(2, {"A\tB"}, 30.0);
  expectError([&] { mmc::io::writeTrc(file, tab); }, {file.string(), "tab"});
  EXPECT_EQ(mmc::test::readFile(file), "old contents");
  // A folder that does not exist: the error names the file.
  const fs::path nowhere = folder.path() / "no" / "such" / "folder" / "x.trc";
  expectError([&] { mmc::io::writeTrc(nowhere, mmc::MarkerTrajectories(1, {"A"}, 30.0)); },
              {nowhere.string(), "cannot write"});
}

/// A write killed midway (SIGKILL: no destructor, no cleanup) leaves the old file as it was, never a partial one:
/// writeTrc writes a temporary file and renames it over the old one only when it is complete.
TEST(TrcAtomicWrite, KilledMidwayLeavesTheOldFile) {
  const mmc::test::TemporaryFolder folder("mmc_test_trc_kill_");
  const fs::path file = folder.file("markers.trc");
  mmc::MarkerTrajectories small(2, {"A"}, 100.0);
  small.xyz.assign(6, 0.5);
  small.confidence.assign(2, 1.0);
  mmc::io::writeTrc(file, small);
  const std::string old_contents = mmc::test::readFile(file);

  // ~80 MB of text: long enough to be killed while the temporary file grows.
  std::vector<std::string> names;
  for (int m = 0; m < 87; ++m) names.push_back("marker_" + std::to_string(m));
  mmc::MarkerTrajectories large(60000, names, 100.0);
  for (std::size_t i = 0; i < large.xyz.size(); ++i) large.xyz[i] = 0.1234567 + 1e-7 * static_cast<double>(i);
  std::fill(large.confidence.begin(), large.confidence.end(), 1.0);

  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    mmc::io::writeTrc(file, large);
    std::_Exit(0);
  }
  // Kill it once its temporary file holds a megabyte (a tenth of a second at most; the whole file is ~80 MB).
  bool killed_midway = false;
  for (int wait = 0; wait < 20000 && !killed_midway; ++wait) {
    for (const auto& entry : fs::directory_iterator(folder.path())) {
      std::error_code ec;
      const auto name = entry.path().filename().string();
      if (name.rfind(".markers.trc.tmp-", 0) == 0 && fs::file_size(entry.path(), ec) > (1u << 20) && !ec) {
        kill(child, SIGKILL);
        killed_midway = true;
        break;
      }
    }
    if (!killed_midway) usleep(500);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(killed_midway && WIFSIGNALED(status)) << "the write finished before it could be killed";
  EXPECT_EQ(mmc::test::readFile(file), old_contents) << "the old file must be left as it was";
  EXPECT_NO_THROW(mmc::io::readTrc(file));
}
