// `mmc model info`: what a model file holds (bodies, joints, coordinates, scale groups, markers), as a terminal
// table and optionally as JSON.
#include "commands.hpp"

#include <mmc/io/atomic_file.hpp>
#include <mmc/io/json.hpp>
#include <mmc/io/load_model.hpp>
#include <mmc/kinematics.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using kinematics::JointType;
using kinematics::Model;

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;

/// Where a model came from: its name, URDF, sidecar and source note (the sidecar's, when there is one).
struct ModelFiles {
  std::string name;
  std::string urdf;
  std::string sidecar;
  std::string source;
};

/// The files loadModel() reads for `path` (a URDF, a sidecar naming its URDF, or an .osim), by the same rules.
ModelFiles modelFiles(const std::string& path) {
  ModelFiles files;
  files.sidecar = fs::path(path).extension() == ".osim" ? std::string() : io::modelSidecarPath(path);
  if (files.sidecar != path) files.urdf = path;
  files.name = fs::path(path).stem().string();
  if (!files.sidecar.empty()) {
    const io::ModelConfig config = io::readModelConfig(files.sidecar);
    files.name = config.name;
    files.source = config.source;
    if (files.urdf.empty()) files.urdf = config.urdf_path;
  }
  return files;
}

/// A joint's type for listing; a revolute or prismatic joint driven through a non-identity function of another
/// joint's coordinate is a mimic joint.
std::string jointKind(const kinematics::Joint<double>& joint) {
  std::string kind = kinematics::toString(joint.type);
  if ((joint.type == JointType::Revolute || joint.type == JointType::Prismatic) &&
      !joint.motion_function.isIdentity())
    kind += " (mimic)";
  return kind;
}

/// Joint kinds with their counts, in a fixed order.
std::vector<std::pair<std::string, int>> jointCounts(const Model<double>& model) {
  std::vector<std::pair<std::string, int>> counts;
  for (const char* kind : {"revolute", "revolute (mimic)", "prismatic", "prismatic (mimic)", "custom", "floating",
                           "fixed"}) {
    int n = 0;
    for (int b = 0; b < model.numBodies(); ++b) n += jointKind(model.joint(b)) == kind;
    if (n > 0) counts.emplace_back(kind, n);
  }
  return counts;
}

// Bodies outside every scale group (in mmc's URDF convention the massless joint-chain links and the ground; a
// sidecar may leave out others).
int numUnscaledBodies(const Model<double>& model) {
  int n = 0;
  for (int b = 0; b < model.numBodies(); ++b) n += model.scaleGroup(b) < 0;
  return n;
}

int numMimicJoints(const Model<double>& model) {
  int n = 0;
  for (int b = 0; b < model.numBodies(); ++b) n += jointKind(model.joint(b)).find("mimic") != std::string::npos;
  return n;
}

int numUnlocked(const Model<double>& model) {
  int n = 0;
  for (const auto& c : model.coordinates()) n += !c.locked;
  return n;
}

/// A coordinate value for display: degrees for rotations, metres for translations.
std::string displayValue(const kinematics::Coordinate<double>& c, double value) {
  return c.rotational ? formatFixed(value * kDegreesPerRadian, 1) : formatFixed(value, 3);
}

std::string mm(double metres) { return formatFixed(1000.0 * metres, 1); }

Eigen::VectorXd poseCoordinates(const Model<double>& model, const std::string& pose) {
  return pose == "zero" ? Eigen::VectorXd::Zero(model.numCoordinates()) : model.defaultCoordinates();
}

// --- JSON ------------------------------------------------------------------------------------------------------

/// The model description as JSON, in SI units (rad, m) as the library holds it; unbounded limits are null.
nlohmann::json modelJson(const Model<double>& model, const kinematics::Data<double>& data, const ModelFiles& files,
                         const std::string& marker_set, const std::string& pose) {
  using io::jsonNumber;
  const auto vector = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array({jsonNumber(v.x()), jsonNumber(v.y()), jsonNumber(v.z())});
  };
  nlohmann::json bodies = nlohmann::json::array(), coordinates = nlohmann::json::array(),
                 groups = nlohmann::json::array(), markers = nlohmann::json::array();
  for (int b = 0; b < model.numBodies(); ++b) {
    const auto& j = model.joint(b);
    const int g = model.scaleGroup(b);
    bodies.push_back({{"name", model.bodyName(b)},
                      {"parent", j.parent >= 0 ? nlohmann::json(model.bodyName(j.parent)) : nlohmann::json(nullptr)},
                      {"joint", j.name},
                      {"joint_type", jointKind(j)},
                      {"scale_group", g >= 0 ? nlohmann::json(model.scaleGroupName(g)) : nlohmann::json(nullptr)}});
  }
  for (int i = 0; i < model.numCoordinates(); ++i) {
    const auto& c = model.coordinate(i);
    coordinates.push_back({{"index", i},
                           {"name", c.name},
                           {"unit", c.rotational ? "rad" : "m"},
                           {"default", jsonNumber(c.default_value)},
                           {"lower", jsonNumber(c.lower)},
                           {"upper", jsonNumber(c.upper)},
                           {"locked", c.locked}});
  }
  for (int g = 0; g < model.numScaleGroups(); ++g) {
    nlohmann::json members = nlohmann::json::array();
    for (int b = 0; b < model.numBodies(); ++b)
      if (model.scaleGroup(b) == g) members.push_back(model.bodyName(b));
    groups.push_back({{"name", model.scaleGroupName(g)}, {"bodies", members}});
  }
  for (int m = 0; m < model.numMarkers(); ++m) {
    const auto& mk = model.marker(m);
    markers.push_back({{"name", mk.name},
                       {"body", model.bodyName(mk.body)},
                       {"kind", kinematics::toString(mk.kind)},
                       {"weight", jsonNumber(mk.weight)},
                       {"offset", vector(mk.offset)},
                       {"world", vector(data.marker_positions.col(m))}});
  }
  return {{"mmc_version", kVersion},
          {"model", files.name},
          {"urdf", files.urdf},
          {"sidecar", files.sidecar},
          {"marker_set", marker_set},
          {"pose", pose},
          {"degrees_of_freedom",
           {{"coordinates", model.numCoordinates()},
            {"unlocked", numUnlocked(model)},
            {"mimic_joints", numMimicJoints(model)}}},
          {"bodies", bodies},
          {"coordinates", coordinates},
          {"scale_groups", groups},
          {"markers", markers}};
}

// --- terminal --------------------------------------------------------------------------------------------------

void printCoordinates(const Model<double>& model, std::ostream& out) {
  out << "\nCoordinates (" << model.numCoordinates() << "; degrees for rotations, metres for translations)\n";
  TextTable table({"#", "name", "unit", "default", "lower", "upper", "locked"}, "rllrrrl");
  for (int i = 0; i < model.numCoordinates(); ++i) {
    const auto& c = model.coordinate(i);
    table.addRow({std::to_string(i), c.name, c.rotational ? "deg" : "m", displayValue(c, c.default_value),
                  displayValue(c, c.lower), displayValue(c, c.upper), c.locked ? "locked" : ""});
  }
  table.print(out);
}

void printScaleGroups(const Model<double>& model, std::ostream& out) {
  out << "\nScale groups (" << model.numScaleGroups() << ")\n";
  TextTable table({"group", "bodies"}, "ll");
  for (int g = 0; g < model.numScaleGroups(); ++g) {
    std::string bodies;
    for (int b = 0; b < model.numBodies(); ++b)
      if (model.scaleGroup(b) == g) bodies += (bodies.empty() ? "" : ", ") + model.bodyName(b);
    table.addRow({model.scaleGroupName(g), bodies});
  }
  table.print(out);
}

void printMarkers(const Model<double>& model, const kinematics::Data<double>& data, const std::string& pose,
                  std::ostream& out) {
  out << "\nMarkers (" << model.numMarkers() << "; offset in the body frame and world position at the " << pose
      << " pose, mm)\n";
  if (model.numMarkers() == 0) {
    out << "  (none; pass --markers SET.toml)\n";
    return;
  }
  TextTable table({"body", "marker", "kind", "weight", "offset x", "y", "z", "world x", "y", "z"}, "lllrrrrrrr");
  for (int b = 0; b < model.numBodies(); ++b) {
    bool first = true;
    for (int m = 0; m < model.numMarkers(); ++m) {
      const auto& mk = model.marker(m);
      if (mk.body != b) continue;
      const Eigen::Vector3d world = data.marker_positions.col(m);
      table.addRow({first ? model.bodyName(b) : "", mk.name, kinematics::toString(mk.kind),
                    formatFixed(mk.weight, 2), mm(mk.offset.x()), mm(mk.offset.y()), mm(mk.offset.z()),
                    mm(world.x()), mm(world.y()), mm(world.z())});
      first = false;
    }
  }
  table.print(out);
}

}  // namespace

void printModelSummary(const Model<double>& model, std::ostream& out) {
  const int unscaled = numUnscaledBodies(model);
  out << "Bodies       " << model.numBodies() << " (" << model.numBodies() - unscaled << " scaled, " << unscaled
      << " unscaled links)\n";
  out << "Joints       " << model.numBodies() << ":";
  bool first = true;
  for (const auto& [kind, n] : jointCounts(model)) {
    out << (first ? " " : ", ") << n << " " << kind;
    first = false;
  }
  out << "\n";
  std::string locked;
  for (const auto& c : model.coordinates())
    if (c.locked) locked += (locked.empty() ? "" : ", ") + c.name;
  out << "DoF          " << model.numCoordinates() << " independent coordinates, " << numUnlocked(model)
      << " unlocked";
  if (!locked.empty()) out << " (locked: " << locked << ")";
  out << "\n";
  int anatomical = 0, bodies_with_markers = 0;
  for (const auto& m : model.markers()) anatomical += m.kind == kinematics::MarkerKind::Anatomical;
  for (int b = 0; b < model.numBodies(); ++b) {
    bool has = false;
    for (const auto& m : model.markers()) has = has || m.body == b;
    bodies_with_markers += has;
  }
  out << "Markers      " << model.numMarkers() << " (" << anatomical << " anatomical, "
      << model.numMarkers() - anatomical << " tracking) on " << bodies_with_markers << " bodies\n";
  out << "Scale groups " << model.numScaleGroups() << "\n";
}

int runModelInfo(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string command = argc > 0 ? argv[0] : "mmc model info";
  CLI::App app("Prints what a model holds: bodies, joints, coordinates and limits, scale groups, markers.", command);
  std::string model_path, markers_path, pose = "default", json_path;
  app.add_option("MODEL", model_path, "the model: a URDF (its .toml sidecar beside it is applied) or a sidecar")
      ->required();
  app.add_option("--markers", markers_path, "a marker-set file replacing the model's markers");
  app.add_option("--pose", pose, "pose for the markers' world positions")
      ->check(CLI::IsMember({"default", "zero"}))
      ->capture_default_str();
  app.add_option("--json", json_path, "also write the description as JSON (SI units) to this file");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }

  return reportErrors(command, err, [&] {
    const Model<double> model = io::loadModel(model_path, markers_path);
    const ModelFiles files = modelFiles(model_path);
    const std::string marker_set = markers_path.empty() ? "" : io::readMarkerSet(markers_path).name;

    kinematics::Data<double> data(model);
    const Eigen::VectorXd q = poseCoordinates(model, pose);
    kinematics::computeMarkers(model, data, q.data());

    if (!json_path.empty()) {
      io::writeFileAtomically(json_path, modelJson(model, data, files, marker_set, pose).dump(2) + "\n");
    }

    out << "Model        " << files.name << "\n";
    out << (fs::path(files.urdf).extension() == ".osim" ? "OpenSim      " : "URDF         ") << files.urdf << "\n";
    if (!files.sidecar.empty()) out << "Sidecar      " << files.sidecar << "\n";
    if (!files.source.empty()) out << "Source       " << files.source << "\n";
    if (!markers_path.empty()) out << "Marker set   " << marker_set << " (" << markers_path << ")\n";
    printModelSummary(model, out);
    printCoordinates(model, out);
    printScaleGroups(model, out);
    printMarkers(model, data, pose, out);
    if (!json_path.empty()) out << "\nwrote " << json_path << "\n";
    return 0;
  });
}

int runModel(int argc, char** argv, std::ostream& out, std::ostream& err) {
  static const std::vector<Command> table = {
      {"info", "bodies, joints, coordinates, scale groups and markers of MODEL [--markers SET.toml]", runModelInfo},
  };
  return dispatch(argc > 0 ? argv[0] : "mmc model", table, argc, argv, out, err);
}

}  // namespace mmc::tools
