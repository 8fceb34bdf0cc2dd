// Bad input, reader by reader: every row of docs/bad-input.md is a case here. Each case writes a file, reads it
// with its reader and checks the one mmc::Error it gets: the message starts with the file's path and says what is
// wrong and what was expected. The inputs the fuzzers found (tests/fuzz) are kept at the end as regression tests.
#include <mmc/calibration/board.hpp>
#include <mmc/capture/session_files.hpp>
#include <mmc/io/c3d.hpp>
#include <mmc/io/calibration_toml.hpp>
#include <mmc/io/ik_setup.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/io/mot.hpp>
#include <mmc/io/npy.hpp>
#include <mmc/io/openpose_json.hpp>
#include <mmc/io/session_toml.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/io/urdf.hpp>
#include <mmc/io/walkway_csv.hpp>
#include <mmc/synth/config_toml.hpp>

#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using mmc::test::TemporaryFolder;

const mmc::KeypointSet& threeKeypoints() {
  static const mmc::KeypointSet set{"three", {"Nose", "LEye", "REye"}, {}, {}};
  return set;
}

/// The readers, by the names docs/bad-input.md uses; each reads `file` and discards the result.
const std::map<std::string, std::function<void(const fs::path&)>>& readers() {
  static const std::map<std::string, std::function<void(const fs::path&)>> table = {
      {"calibration_toml", [](const fs::path& f) { mmc::io::readCalibrationToml(f); }},
      {"openpose_json", [](const fs::path& f) { mmc::io::readOpenPoseFrame(f, threeKeypoints()); }},
      {"npy", [](const fs::path& f) { mmc::io::readNpy(f); }},
      {"npz_detections", [](const fs::path& f) { mmc::io::readDetectionsNpz(f); }},
      {"trc", [](const fs::path& f) { mmc::io::readTrc(f); }},
      {"confidence_csv",
       [](const fs::path& f) {
         mmc::MarkerTrajectories t(2, {"LHeel", "RHeel"}, 100.0);
         mmc::io::readConfidenceCsv(f, t);
       }},
      {"mot", [](const fs::path& f) { mmc::io::readMot(f); }},
      {"urdf", [](const fs::path& f) { mmc::io::loadUrdf(f.string()); }},
      {"marker_set",
       [](const fs::path& f) {
         static const mmc::kinematics::Model<double> model =
             mmc::io::loadModel(MMC_SOURCE_DIR "/models/rajagopal_neck/rajagopal_neck.urdf");
         mmc::kinematics::Model<double> copy = model;
         mmc::io::applyMarkerSet(copy, mmc::io::readMarkerSet(f.string()), f.string());
       }},
      {"keypoint_set", [](const fs::path& f) { mmc::io::readKeypointSet(f.string()); }},
      {"model_sidecar", [](const fs::path& f) { mmc::io::loadModel(f.string()); }},
      {"subject_toml", [](const fs::path& f) { mmc::io::readSubjectToml(f); }},
      {"session_info", [](const fs::path& f) { mmc::io::readSessionInfo(f.parent_path()); }},
      {"session_config", [](const fs::path& f) { mmc::synth::readSessionConfig(f); }},
      {"walkway_csv", [](const fs::path& f) { mmc::io::readWalkwayCsv(f); }},
      {"timestamps_csv", [](const fs::path& f) { mmc::capture::readTimestampsCsv(f); }},
      {"board_views_csv", [](const fs::path& f) { mmc::calibration::readBoardViewsCsv(f); }},
      {"c3d", [](const fs::path& f) { mmc::io::readC3d(f); }},  // its cases: C3dBadInput.* (tests/io/test_c3d.cpp)
      {"osim", [](const fs::path& f) { mmc::io::readOsim(f.string()); }},  // Osim.BadInput* (tests/io/test_osim.cpp)
      {"ik_setup", [](const fs::path& f) { mmc::io::readIkSetup(f.string()); }},  // tests/io/test_ik_setup.cpp
  };
  return table;
}

/// One row of the table: a reader, a class of bad input, the file's name and contents (`missing` when there is no
/// file at all), and the words the error must hold besides the path.
struct BadInput {
  std::string reader;
  std::string kind;
  std::string file_name;
  std::string contents;
  std::vector<std::string> expected;
  bool missing = false;
};

void PrintTo(const BadInput& c, std::ostream* os) { *os << c.reader << " / " << c.kind; }

std::string printable(const testing::TestParamInfo<BadInput>& info) {
  return info.param.reader + "_" + info.param.kind;
}

class BadInputTest : public testing::TestWithParam<BadInput> {};

TEST_P(BadInputTest, OneErrorNamingTheFileAndWhatWasExpected) {
  const BadInput& c = GetParam();
  const TemporaryFolder folder("mmc_test_bad_input_");
  const fs::path file = c.missing ? folder.file(c.file_name) : folder.write(c.file_name, c.contents);
  const auto reader = readers().find(c.reader);
  ASSERT_NE(reader, readers().end()) << c.reader;
  try {
    reader->second(file);
    FAIL() << c.reader << " accepted " << c.kind << " input:\n" << c.contents;
  } catch (const mmc::Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(file.string(), 0), 0u) << "the message must start with the file: " << message;
    for (const std::string& words : c.expected) EXPECT_NE(message.find(words), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
  }
}

// --- the files the cases edit ----------------------------------------------------------------------------------
const std::string kCamera =
    "[cam_1]\nname = \"cam_1\"\nsize = [1280, 720]\nmatrix = [[800.0, 0.0, 640.0], [0.0, 800.0, 360.0], [0.0, 0.0, "
    "1.0]]\ndistortions = [0.0, 0.0, 0.0, 0.0]\nrotation = [0.0, 0.0, 0.0]\ntranslation = [0.0, 0.0, 3.0]\n";
std::string camera(const std::string& name, const std::string& key, const std::string& value) {
  std::string text = kCamera;
  std::size_t at = 0;
  while ((at = text.find("cam_1", at)) != std::string::npos) text.replace(at, 5, name), at += name.size();
  if (key.empty()) return text;
  const std::size_t begin = text.find("\n" + key + " = ") + 1;
  const std::size_t end = text.find('\n', begin);
  return text.substr(0, begin) + key + " = " + value + text.substr(end);
}

std::string openPose(const std::string& keypoints) { return "{\"version\":1.3,\"people\":[{\"pose_keypoints_2d\":[" + keypoints + "]}]}"; }

std::string npyFile(const std::string& dict, const std::string& data) {
  std::string header = dict;
  header.append((64 - (10 + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8);
  bytes.push_back(static_cast<char>(header.size() & 0xFF));
  bytes.push_back(static_cast<char>(header.size() >> 8));
  return bytes + header + data;
}

std::string trc(const std::string& units, const std::string& frames, const std::string& names,
                const std::string& rows) {
  return "PathFileType\t4\t(X/Y/Z)\tm.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t" + frames +
         "\t2\t" + units + "\nFrame#\tTime\t" + names + "\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n" + rows;
}
const std::string kTrcRows = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n";

std::string mot(const std::string& header, const std::string& rows) {
  return "motion\nversion=1\nnRows=2\nnColumns=3\n" + header + "endheader\ntime\thip_flexion_r\tknee_angle_r\n" + rows;
}

const std::string kUrdfLinks = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>";
std::string urdf(const std::string& joint) { return kUrdfLinks + joint + "</robot>"; }
std::string revolute(const std::string& limit) {
  return "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 1\"/>" + limit +
         "</joint>";
}

std::string markerSet(const std::string& markers) { return "[marker_set]\nname = \"m\"\n" + markers; }
std::string marker(const std::string& name, const std::string& body, const std::string& offset) {
  return "[[marker]]\nname = \"" + name + "\"\nbody = \"" + body + "\"\noffset = " + offset + "\n";
}

const std::string kSubjectHead = "[subject]\nsex = \"male\"\nstature = 1.8\nmass = 80.0\n";
const std::string kSubjectBody = "[scale_groups]\npelvis = [1.0, 1.0, 1.0]\n[marker_offsets]\nRKnee = [0.0, 0.0, 0.0]\n";

const std::string kWalkwayHeader =
    "footfall,side,heel_strike_s,toe_off_s,heel_x_m,heel_y_m,toe_x_m,toe_y_m,initial_contact,step_length_m,"
    "stride_length_m,step_width_m\n";
const std::string kTimestampsHeader = "frame_id,index,device_timestamp_ns,host_timestamp_ns,fate,video_frame\n";
const std::string kBoardHeader = "sync_index,cam_id,keypoint_id,img_loc_x,img_loc_y,obj_loc_x,obj_loc_y\n";

std::vector<BadInput> cases() {
  const std::string models = MMC_SOURCE_DIR "/models/rajagopal_neck/";
  return {
      // calibration TOML
      {"calibration_toml", "missing_file", "calib.toml", "", {"no such file"}, true},
      {"calibration_toml", "empty", "calib.toml", "", {"no camera tables"}},
      {"calibration_toml", "truncated", "calib.toml", kCamera.substr(0, kCamera.find("0.0, 360.0")), {"invalid TOML at line 4"}},
      {"calibration_toml", "wrong_type", "calib.toml", camera("cam_1", "size", "\"1280x720\""), {"[cam_1] size", "expected [width, height]", "a string"}},
      {"calibration_toml", "wrong_counts", "calib.toml", camera("cam_1", "matrix", "[[800.0, 0.0, 640.0], [0.0, 800.0, 360.0]]"), {"[cam_1] matrix", "3x3 numbers, got 2 rows", "(line 4)"}},
      {"calibration_toml", "nan", "calib.toml", camera("cam_1", "translation", "[nan, 0.0, 3.0]"), {"[cam_1] translation[0]", "finite number"}},
      {"calibration_toml", "infinite", "calib.toml", camera("cam_1", "distortions", "[inf, 0.0, 0.0, 0.0]"), {"distortions[0]", "finite number"}},
      {"calibration_toml", "wrong_units", "calib.toml", camera("cam_1", "translation", "[150.0, -820.0, 3200.0]"), {"[cam_1] translation", "millimetres", "metres"}},
      {"calibration_toml", "duplicate_names", "calib.toml", camera("cam_1", "", "") + camera("cam_2", "name", "\"cam_1\""), {"[cam_2] name", "'cam_1' is already in the rig"}},
      {"calibration_toml", "bad_rotation", "calib.toml", camera("cam_1", "rotation", "[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]"), {"[cam_1]", "rotation"}},
      // OpenPose JSON
      {"openpose_json", "missing_file", "f_000000000000_keypoints.json", "", {"cannot"}, true},
      {"openpose_json", "empty", "f.json", "", {"malformed JSON"}},
      {"openpose_json", "truncated", "f.json", openPose("1,2,0.9,3,4,0.8,5,6,0.7").substr(0, 40), {"malformed JSON at byte"}},
      {"openpose_json", "wrong_type", "f.json", openPose("1,2,0.9,\"x\",4,0.8,5,6,0.7"), {"people[0].pose_keypoints_2d[3]", "expected a number", "string"}},
      {"openpose_json", "wrong_counts", "f.json", openPose("1,2,0.9,3,4,0.8"), {"person 0", "2 keypoints", "has 3"}},
      {"openpose_json", "not_triples", "f.json", openPose("1,2,0.9,3,4"), {"people[0].pose_keypoints_2d", "not a multiple of 3"}},
      {"openpose_json", "number_overflow", "f.json", openPose("1e400,2,0.9,3,4,0.8,5,6,0.7"), {"invalid JSON", "1e400"}},
      {"openpose_json", "no_people", "f.json", "{\"version\":1.3}", {"expected a 'people' array"}},
      // .npy
      {"npy", "missing_file", "a.npy", "", {"cannot open"}, true},
      {"npy", "empty", "a.npy", "", {"not a .npy file"}},
      {"npy", "truncated", "a.npy", npyFile("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", std::string(40, '\0')), {"the data should be 48 bytes", "the file has 40"}},
      {"npy", "huge_shape", "a.npy", npyFile("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000, 1000000), }", std::string(8, '\0')), {"the data should be 8000000000000 bytes"}},
      {"npy", "wrong_type", "a.npy", npyFile("{'descr': '|O', 'fortran_order': False, 'shape': (1,), }", std::string(8, '\0')), {"object arrays"}},
      {"npy", "unknown_keys", "a.npy", npyFile("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), 'extra': 1, }", std::string(8, '\0')), {"unexpected key 'extra'"}},
      {"npy", "zero_width_strings", "a.npy", npyFile("{'descr': '<U0', 'fortran_order': False, 'shape': (1000000000000,), }", ""), {"strings of width 0"}},
      {"npy", "bad_utf8", "a.npy", npyFile("{'descr': '|S2', 'fortran_order': False, 'shape': (1,), }", "\xff\xfe"), {"string 0", "invalid UTF-8"}},
      // .npz Detections
      {"npz_detections", "missing_file", "d.npz", "", {"cannot open"}, true},
      {"npz_detections", "empty", "d.npz", "", {"not a zip (.npz) archive"}},
      {"npz_detections", "truncated", "d.npz", std::string("PK\x03\x04", 4) + std::string(30, '\0'), {"no end of central directory"}},
      // .trc
      {"trc", "missing_file", "m.trc", "", {"cannot open"}, true},
      {"trc", "empty", "m.trc", "", {"ends before the header"}},
      {"trc", "truncated", "m.trc", trc("mm", "2", "LHeel\t\t\tRHeel", kTrcRows).substr(0, 60), {"ends before"}},
      {"trc", "wrong_type", "m.trc", trc("mm", "2", "LHeel\t\t\tRHeel", "1\t0\t1\t2\t3\t4\t5\tsix\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), {":6:", "RHeel Z", "'six' is not a number"}},
      {"trc", "wrong_counts", "m.trc", trc("mm", "3", "LHeel\t\t\tRHeel", kTrcRows), {"NumFrames 3", "2 data rows"}},
      {"trc", "wrong_fields", "m.trc", trc("mm", "2", "LHeel\t\t\tRHeel", "1\t0\t1\t2\t3\t4\t5\n"), {":6:", "7 fields, expected 8"}},
      {"trc", "infinite_time", "m.trc", trc("mm", "2", "LHeel\t\t\tRHeel", "1\tinf\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), {"Time 'inf' is not a number"}},
      {"trc", "wrong_units", "m.trc", trc("in", "2", "LHeel\t\t\tRHeel", kTrcRows), {"unknown Units 'in'", "mm, cm or m"}},
      {"trc", "duplicate_names", "m.trc", trc("mm", "2", "LHeel\t\t\tLHeel", kTrcRows), {"marker 'LHeel'", "twice"}},
      // confidence CSV
      {"confidence_csv", "missing_file", "c.csv", "", {"cannot open"}, true},
      {"confidence_csv", "empty", "c.csv", "", {"ends before the header"}},
      {"confidence_csv", "wrong_names", "c.csv", "frame,time,LHeel,LToe\n1,0,1,1\n2,0.01,1,1\n", {"marker names differ"}},
      {"confidence_csv", "wrong_counts", "c.csv", "frame,time,LHeel,RHeel\n1,0,1,1\n", {"1 rows", "2 frames"}},
      {"confidence_csv", "wrong_type", "c.csv", "frame,time,LHeel,RHeel\n1,0,1,high\n2,0.01,1,1\n", {":2:", "column RHeel", "'high' is not a number"}},
      // .mot / .sto
      {"mot", "missing_file", "m.mot", "", {"cannot open"}, true},
      {"mot", "empty", "m.mot", "", {"no 'endheader'"}},
      {"mot", "truncated", "m.mot", "motion\nversion=1\nnRows=2\n", {"no 'endheader'"}},
      {"mot", "wrong_type", "m.mot", mot("inDegrees=yes\n", "0\t10\t20\n0.01\tten\t20\n"), {"line 9, column 2", "expected a number, got 'ten'"}},
      {"mot", "wrong_counts", "m.mot", mot("inDegrees=yes\n", "0\t10\t20\n0.01\t10\n"), {"line 9", "expected 3 fields", "got 2"}},
      {"mot", "nan", "m.mot", mot("inDegrees=yes\n", "0\t10\t20\n0.01\tnan\t20\n"), {"line 9, column 2 (hip_flexion_r)", "finite number, got 'nan'"}},
      {"mot", "infinite_time", "m.mot", mot("inDegrees=yes\n", "0\t10\t20\ninf\t10\t20\n"), {"line 9, column 1 (time)", "finite"}},
      {"mot", "wrong_units", "m.mot", mot("inDegrees=maybe\n", "0\t10\t20\n"), {"inDegrees: expected yes or no, got 'maybe'"}},
      {"mot", "no_time_column", "m.mot", "motion\nendheader\nhip_flexion_r\tknee_angle_r\n1\t2\n", {"column labels starting with 'time'"}},
      {"mot", "header_count_overflow", "m.mot", "motion\nnRows=99999999999\nendheader\ntime\n0\n", {"nrows: expected a non-negative integer"}},
      // URDF
      {"urdf", "missing_file", "r.urdf", "", {"cannot open"}, true},
      {"urdf", "empty", "r.urdf", "", {"malformed XML"}},
      {"urdf", "truncated", "r.urdf", urdf(revolute("")).substr(0, 70), {"malformed XML at line 1"}},
      {"urdf", "wrong_type", "r.urdf", urdf(revolute("<limit lower=\"low\" upper=\"1\"/>")), {"joint 'j' (line 1)", "'low' is not a finite number"}},
      {"urdf", "wrong_counts", "r.urdf", urdf("<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/><origin xyz=\"0 0\"/></joint>"), {"joint 'j'", "expected 3 numbers, got 2"}},
      {"urdf", "nan", "r.urdf", urdf(revolute("<limit lower=\"nan\" upper=\"1\"/>")), {"'nan' is not a finite number"}},
      {"urdf", "unknown_joint_type", "r.urdf", urdf("<joint name=\"j\" type=\"screw\"><parent link=\"a\"/><child link=\"b\"/></joint>"), {"unknown joint type 'screw'"}},
      {"urdf", "duplicate_names", "r.urdf", "<robot name=\"r\"><link name=\"a\"/><link name=\"a\"/></robot>", {"link 'a' is defined twice"}},
      {"urdf", "loop", "r.urdf", "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint><joint name=\"j2\" type=\"fixed\"><parent link=\"c\"/><child link=\"b\"/></joint></robot>", {"already has parent", "kinematic loop"}},
      // marker set
      {"marker_set", "missing_file", "markers.toml", "", {"no such file"}, true},
      {"marker_set", "empty", "markers.toml", "", {"expected a [marker_set] table"}},
      {"marker_set", "wrong_type", "markers.toml", markerSet(marker("RKnee", "tibia_r", "\"zero\"")), {"marker 'RKnee'", "offset = [x, y, z]"}},
      {"marker_set", "wrong_counts", "markers.toml", markerSet(marker("RKnee", "tibia_r", "[0.0, 0.0]")), {"marker 'RKnee'", "offset = [x, y, z]"}},
      {"marker_set", "nan", "markers.toml", markerSet(marker("RKnee", "tibia_r", "[nan, 0.0, 0.0]")), {"marker 'RKnee' offset", "finite"}},
      {"marker_set", "duplicate_names", "markers.toml", markerSet(marker("RKnee", "tibia_r", "[0.0, 0.0, 0.0]") + marker("RKnee", "femur_r", "[0.0, 0.0, 0.0]")), {"marker 'RKnee': defined twice"}},
      {"marker_set", "unknown_body", "markers.toml", markerSet(marker("RKnee", "shin_r", "[0.0, 0.0, 0.0]")), {"marker 'RKnee': body 'shin_r' is not a body of the model"}},
      // keypoint set
      {"keypoint_set", "missing_file", "k.toml", "", {"no such file"}, true},
      {"keypoint_set", "empty", "k.toml", "", {"expected a [keypoint_set] table"}},
      {"keypoint_set", "duplicate_names", "k.toml", "[keypoint_set]\nname = \"k\"\nkeypoints = [\"Nose\", \"Nose\"]\n", {"'Nose' appears twice"}},
      {"keypoint_set", "unknown_names", "k.toml", "[keypoint_set]\nname = \"k\"\nkeypoints = [\"Nose\", \"LEye\"]\nlimbs = [[\"Nose\", \"REye\"]]\n", {"limbs", "REye"}},
      {"keypoint_set", "wrong_type", "k.toml", "[keypoint_set]\nname = \"k\"\nkeypoints = [\"Nose\", 3]\n", {"[keypoint_set] keypoints"}},
      // model sidecar
      {"model_sidecar", "missing_file", "model.toml", "", {"no such file"}, true},
      {"model_sidecar", "empty", "model.toml", "", {"expected a [model] table"}},
      {"model_sidecar", "missing_urdf", "model.toml", "[model]\nname = \"m\"\nurdf = \"nowhere.urdf\"\n", {"[model] urdf = 'nowhere.urdf'", "no such file"}},
      {"model_sidecar", "unknown_coordinate", "model.toml", "[model]\nname = \"m\"\nurdf = \"" + models + "rajagopal_neck.urdf\"\n[coordinates]\nlocked = [\"elbow_twist\"]\n", {"'elbow_twist' is not a coordinate of the model"}},
      {"model_sidecar", "nan", "model.toml", "[model]\nname = \"m\"\nurdf = \"" + models + "rajagopal_neck.urdf\"\n[coordinates.default]\nknee_angle_r = nan\n", {"[coordinates.default] knee_angle_r"}},
      // subject TOML
      {"subject_toml", "missing_file", "subject.toml", "", {"no such file"}, true},
      {"subject_toml", "empty", "subject.toml", "", {"expected a [subject] table"}},
      {"subject_toml", "wrong_type", "subject.toml", "[subject]\nsex = \"male\"\nstature = \"tall\"\nmass = 80.0\n" + kSubjectBody, {"expected numbers stature and mass"}},
      {"subject_toml", "wrong_counts", "subject.toml", kSubjectHead + "[scale_groups]\npelvis = [1.0, 1.0]\n[marker_offsets]\n", {"[scale_groups] pelvis", "array of 3 numbers"}},
      {"subject_toml", "nan", "subject.toml", "[subject]\nsex = \"male\"\nstature = nan\nmass = 80.0\n" + kSubjectBody, {"[subject] stature", "expected a height in metres", "got nan"}},
      {"subject_toml", "wrong_units", "subject.toml", "[subject]\nsex = \"male\"\nstature = 1800.0\nmass = 80.0\n" + kSubjectBody, {"[subject] stature", "metres"}},
      {"subject_toml", "bad_order", "subject.toml", kSubjectHead + "scale_group_order = [\"pelvis\", \"pelvis\"]\n[scale_groups]\npelvis = [1.0, 1.0, 1.0]\ntorso = [1.0, 1.0, 1.0]\n[marker_offsets]\n", {"[subject] scale_group_order", "twice"}},
      // session folder and configuration
      {"session_info", "missing_file", "session.toml", "", {"not found"}, true},
      {"session_info", "empty", "session.toml", "", {"[session] keypoint_sets"}},
      {"session_info", "wrong_type", "session.toml", "[session]\nkeypoint_sets = \"movi87\"\n", {"[session] keypoint_sets: expected a list of strings"}},
      {"session_config", "unknown_keys", "session.toml", "[rig]\ncamera = 4\n", {"[rig]", "camera"}},
      {"session_config", "wrong_type", "session.toml", "[rig]\ncameras = \"four\"\n", {"[rig] cameras"}},
      {"session_config", "out_of_range", "session.toml", "[rig]\ncameras = 0\n", {"[rig] cameras"}},
      // walkway CSV
      {"walkway_csv", "missing_file", "w.csv", "", {"cannot open"}, true},
      {"walkway_csv", "empty", "w.csv", "", {"empty file"}},
      {"walkway_csv", "wrong_header", "w.csv", "footfall,side\n", {"line 1: expected the header"}},
      {"walkway_csv", "wrong_counts", "w.csv", kWalkwayHeader + "1,right,0.1,0.7,0.5,-0.08,0.65\n", {"line 2: expected 12 fields, got 7"}},
      {"walkway_csv", "wrong_type", "w.csv", kWalkwayHeader + "1,middle,0.1,0.7,0.5,-0.08,0.65,-0.08,heel,,,\n", {"line 2: side: expected left or right, got 'middle'"}},
      {"walkway_csv", "nan", "w.csv", kWalkwayHeader + "1,right,nan,0.7,0.5,-0.08,0.65,-0.08,heel,,,\n", {"line 2, field 3", "finite number, got 'nan'"}},
      {"walkway_csv", "infinite", "w.csv", kWalkwayHeader + "1,right,0.1,0.7,inf,-0.08,0.65,-0.08,heel,,,\n", {"line 2, field 5", "finite number"}},
      // capture timestamps CSV
      {"timestamps_csv", "missing_file", "cam1.csv", "", {"cannot open"}, true},
      {"timestamps_csv", "empty", "cam1.csv", "", {"line 1: expected the header"}},
      {"timestamps_csv", "wrong_counts", "cam1.csv", kTimestampsHeader + "1,0,1000,2000,written\n", {"line 2: expected 6 comma-separated fields"}},
      {"timestamps_csv", "wrong_type", "cam1.csv", kTimestampsHeader + "1,0,1000,2000,lost,0\n", {"line 2: unknown fate 'lost'"}},
      // board views CSV
      {"board_views_csv", "missing_file", "xy.csv", "", {"cannot open"}, true},
      {"board_views_csv", "empty", "xy.csv", "", {"expected a header row"}},
      {"board_views_csv", "missing_column", "xy.csv", "sync_index,cam_id\n", {"line 1: expected a column 'keypoint_id'"}},
      {"board_views_csv", "wrong_counts", "xy.csv", kBoardHeader + "0,0,1,10.0\n", {"line 2", "expected 7 columns, got 4"}},
      {"board_views_csv", "nan", "xy.csv", kBoardHeader + "0,0,1,nan,20.0,0.0,0.0\n", {"line 2", "finite"}},
  };
}

INSTANTIATE_TEST_SUITE_P(Readers, BadInputTest, testing::ValuesIn(cases()), printable);

/// The inputs the fuzzers found, in tests/data/fuzz/<reader>/: before their fixes each one crashed, threw another
/// exception type or was accepted with contents the rest of mmc cannot handle; now each is one mmc::Error naming
/// the file.
TEST(FuzzFindings, EachIsOneMmcErrorNamingTheFile) {
  const fs::path root = fs::path(MMC_SOURCE_DIR) / "tests" / "data" / "fuzz";
  int found = 0;
  for (const auto& folder : fs::directory_iterator(root)) {
    const auto reader = readers().find(folder.path().filename().string());
    ASSERT_NE(reader, readers().end()) << "no reader for " << folder.path();
    for (const auto& input : fs::directory_iterator(folder.path())) {
      ++found;
      try {
        reader->second(input.path());
        ADD_FAILURE() << input.path() << " was accepted";
      } catch (const mmc::Error& e) {
        EXPECT_EQ(std::string(e.what()).rfind(input.path().string(), 0), 0u) << e.what();
      }
    }
  }
  EXPECT_GE(found, 3);
}

}  // namespace
