// `mmc demo`: the full-body model at its default pose and at a walking-like pose (forward kinematics only, until
// fitting lands): selected marker positions, head height above the lowest heel, and the time per evaluation.
#include "commands.hpp"

#include <mmc/io/load_model.hpp>
#include <mmc/io/model_search.hpp>
#include <mmc/kinematics.hpp>

#include <CLI/CLI.hpp>

#include <chrono>
#include <filesystem>

#ifndef MMC_INSTALL_MODELS_DIR
#define MMC_INSTALL_MODELS_DIR ""
#endif
#ifndef MMC_SOURCE_MODELS_DIR
#define MMC_SOURCE_MODELS_DIR ""
#endif

namespace mmc::tools {

std::string findModelFile(const std::string& relative) {
  return io::findModelFile(relative, {MMC_INSTALL_MODELS_DIR, MMC_SOURCE_MODELS_DIR});
}

namespace {

namespace fs = std::filesystem;
using kinematics::Model;

constexpr const char* kDefaultModel = "rajagopal_neck/rajagopal_neck.urdf";
constexpr const char* kDefaultMarkers = "rajagopal_neck/markers_movi87.toml";
constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;

/// One coordinate set away from the default pose (degrees for rotations).
struct PoseChange {
  const char* coordinate;
  double degrees;
};

// Right leg forward, left knee bent in swing, arms swinging opposite to the legs: a mid-stride-like pose.
constexpr PoseChange kWalkingPose[] = {
    {"hip_flexion_r", 30.0}, {"hip_flexion_l", -10.0}, {"knee_angle_l", 40.0},
    {"arm_flex_r", -20.0},   {"arm_flex_l", 20.0},     {"elbow_flex_r", 15.0},
    {"elbow_flex_l", 15.0},
};

// Markers of the MOVI set shown in the table; others are skipped when the set lacks them.
constexpr const char* kShownMarkers[] = {"rhee", "lhee", "rkne", "lkne", "rhip", "lhip", "head", "rwri", "lwri"};

/// The walking-like pose and a description of what it changed (coordinates the model lacks are left out).
Eigen::VectorXd walkingPose(const Model<double>& model, std::string& description) {
  Eigen::VectorXd q = model.defaultCoordinates();
  for (const PoseChange& change : kWalkingPose) {
    const int c = model.findCoordinate(change.coordinate);
    if (c < 0) continue;
    q[c] = change.degrees * kRadiansPerDegree;
    description += str(description.empty() ? "" : ", ", change.coordinate, " ", change.degrees);
  }
  if (description.empty()) description = "none of its coordinates are in this model; same as default";
  return q;
}

/// Height (z) of the head marker above the lowest heel marker, in metres; NaN when either is missing.
double headAboveLowestHeel(const Model<double>& model, const kinematics::Data<double>& data) {
  const int head = model.findMarker("head"), rhee = model.findMarker("rhee"), lhee = model.findMarker("lhee");
  if (head < 0 || (rhee < 0 && lhee < 0)) return NAN;
  double lowest = INFINITY;
  for (int heel : {rhee, lhee})
    if (heel >= 0) lowest = std::min(lowest, data.marker_positions(2, heel));
  return data.marker_positions(2, head) - lowest;
}

std::string mm(double metres) { return formatFixed(1000.0 * metres, 1); }

}  // namespace

int runDemo(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc demo";
  CLI::App app("Forward kinematics of the full-body model at its default pose and a walking-like pose.", command);
  std::string model_path, markers_path;
  int iterations = 20000;
  app.add_option("--model", model_path,
                 std::string("the model (default: ") + kDefaultModel + " under $MMC_MODELS_DIR, ./models or " +
                     (*MMC_INSTALL_MODELS_DIR ? MMC_INSTALL_MODELS_DIR : "the install location") + ")");
  app.add_option("--markers", markers_path,
                 std::string("a marker-set file (default with the default model: ") + kDefaultMarkers + ")");
  app.add_option("--iterations", iterations, "forward-kinematics evaluations timed")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }

  return reportErrors(command, err, [&] {
    if (model_path.empty()) {
      model_path = findModelFile(kDefaultModel);
      if (markers_path.empty()) markers_path = findModelFile(kDefaultMarkers);
    }
    const Model<double> model = io::loadModel(model_path, markers_path);
    out << "Model        " << model_path << (markers_path.empty() ? "" : " with markers " + markers_path) << "\n";
    printModelSummary(model, out);

    kinematics::Data<double> data(model);
    const Eigen::VectorXd q_default = model.defaultCoordinates();
    std::string walking_description;
    const Eigen::VectorXd q_walking = walkingPose(model, walking_description);
    out << "\nWalking-like pose: default, then (deg) " << walking_description << "\n";

    kinematics::computeMarkers(model, data, q_default.data());
    const Eigen::Matrix3Xd at_default = data.marker_positions;
    const double height_default = headAboveLowestHeel(model, data);
    kinematics::computeMarkers(model, data, q_walking.data());
    const Eigen::Matrix3Xd at_walking = data.marker_positions;
    const double height_walking = headAboveLowestHeel(model, data);

    out << "\nMarker world positions (mm, Z up)\n";
    TextTable table({"marker", "default x", "y", "z", "walking x", "y", "z"}, "lrrrrrr");
    for (const char* name : kShownMarkers) {
      const int m = model.findMarker(name);
      if (m < 0) continue;
      table.addRow({name, mm(at_default(0, m)), mm(at_default(1, m)), mm(at_default(2, m)), mm(at_walking(0, m)),
                    mm(at_walking(1, m)), mm(at_walking(2, m))});
    }
    table.print(out);
    if (std::isnan(height_default)) {
      out << "\nHead above lowest heel: n/a (the marker set has no 'head' or no 'rhee'/'lhee')\n";
    } else {
      out << "\nHead above lowest heel: " << mm(height_default) << " mm at the default pose, " << mm(height_walking)
          << " mm at the walking pose\n";
    }

    // Time computeMarkers (forward kinematics of every body, then every marker) at the walking pose.
    double checksum = 0.0;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < iterations; ++i) {
      kinematics::computeMarkers(model, data, q_walking.data());
      checksum += data.world_from_body.back().t.z();
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    check(std::isfinite(checksum), command, "forward kinematics produced a non-finite position");
    out << "Forward kinematics (" << model.numBodies() << " bodies) + " << model.numMarkers()
        << " markers: " << formatFixed(1e6 * seconds / iterations, 2) << " us per evaluation (mean of "
        << iterations << ", one thread)\n";
    return 0;
  });
}

}  // namespace mmc::tools
