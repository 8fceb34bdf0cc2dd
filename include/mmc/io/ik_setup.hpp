// OpenSim inverse-kinematics set-up files: an <InverseKinematicsTool> or a bare <IKTaskSet> (the tasks file of an
// IK set-up), read into marker weights and coordinate tasks for mmc's IK.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/kinematics/model.hpp>

#include <tinyxml2.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace mmc::io {

/// One IKMarkerTask or IKCoordinateTask. A coordinate task holds its coordinate near `value` (radians or metres as
/// in the .osim) with `weight`: value_type "default_value" (the model's default, resolved by coordinateTasks()),
/// "manual_value" (`value`) or "from_file" (not supported: an error when applied).
struct IkTask {
  std::string name;
  bool apply = true;
  double weight = 1.0;
  std::string value_type = "default_value";  ///< coordinate tasks only
  double value = 0.0;                        ///< coordinate tasks with manual_value
  int line = 0;
};

/// What an IK set-up file says. Paths are as written (relative to the file's folder in OpenSim).
struct IkSetup {
  std::string path;
  std::vector<IkTask> marker_tasks, coordinate_tasks;
  std::string model_file, marker_file, coordinate_file, output_motion_file;
  double time_start = std::numeric_limits<double>::quiet_NaN(), time_end = std::numeric_limits<double>::quiet_NaN();
  double accuracy = 1e-5;                ///< OpenSim's default
  double constraint_weight = INFINITY;   ///< OpenSim's default (constraints enforced exactly)
};

namespace detail {

inline std::string ikText(const tinyxml2::XMLElement* e, const char* tag) {
  const tinyxml2::XMLElement* c = e ? e->FirstChildElement(tag) : nullptr;
  if (!c || !c->GetText()) return "";
  std::string s = c->GetText();
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

inline double ikNumber(const std::string& path, const tinyxml2::XMLElement* e, const char* tag, double fallback,
                       bool allow_infinite = false) {
  const std::string t = ikText(e, tag);
  if (t.empty()) return fallback;
  if (allow_infinite && (t == "Inf" || t == "inf" || t == "Infinity")) return INFINITY;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  check(end && *end == '\0' && std::isfinite(v), str(path, ": line ", e->FirstChildElement(tag)->GetLineNum()), "<",
        tag, "> is '", t, "', expected a finite number");
  return v;
}

}  // namespace detail

/// Reads an OpenSim IK set-up (<InverseKinematicsTool> with its <IKTaskSet>, or a tasks file whose top element is
/// <IKTaskSet>). mmc::Error naming the file and line for malformed XML, a task without a name, twice the same task,
/// an <apply> that is not true/false, a weight that is not a finite number >= 0.
inline IkSetup readIkSetup(const std::string& path) {
  using tinyxml2::XMLElement;
  check(std::filesystem::exists(path), path, "no such file");
  tinyxml2::XMLDocument doc;
  const tinyxml2::XMLError status = doc.LoadFile(path.c_str());
  check(status == tinyxml2::XML_SUCCESS, path, "malformed XML at line ", doc.ErrorLineNum(), ": ",
        doc.ErrorStr() ? doc.ErrorStr() : "");
  const XMLElement* top = doc.FirstChildElement("OpenSimDocument");
  check(top != nullptr, path, "expected an <OpenSimDocument> element at the top (an OpenSim set-up file)");
  IkSetup setup;
  setup.path = path;
  const XMLElement* tool = top->FirstChildElement("InverseKinematicsTool");
  const XMLElement* tasks = tool ? tool->FirstChildElement("IKTaskSet") : top->FirstChildElement("IKTaskSet");
  check(tool != nullptr || tasks != nullptr, path, "expected an <InverseKinematicsTool> or an <IKTaskSet>");
  if (tool) {
    setup.model_file = detail::ikText(tool, "model_file");
    setup.marker_file = detail::ikText(tool, "marker_file");
    setup.coordinate_file = detail::ikText(tool, "coordinate_file");
    setup.output_motion_file = detail::ikText(tool, "output_motion_file");
    setup.accuracy = detail::ikNumber(path, tool, "accuracy", setup.accuracy);
    setup.constraint_weight = detail::ikNumber(path, tool, "constraint_weight", setup.constraint_weight, true);
    const std::string range = detail::ikText(tool, "time_range");
    if (!range.empty()) {
      char* end = nullptr;
      setup.time_start = std::strtod(range.c_str(), &end);
      const char* second = end;
      setup.time_end = std::strtod(second, &end);
      check(end != second && std::isfinite(setup.time_start) && std::isfinite(setup.time_end), path,
            "<time_range> is '", range, "', expected two numbers");
    }
  }
  const XMLElement* objects = tasks ? tasks->FirstChildElement("objects") : nullptr;
  if (!objects) return setup;
  for (const XMLElement* t = objects->FirstChildElement(); t; t = t->NextSiblingElement()) {
    const std::string tag = t->Name();
    const std::string at = str(path, ": line ", t->GetLineNum());
    check(tag == "IKMarkerTask" || tag == "IKCoordinateTask", at, "<", tag,
          "> in the IKTaskSet (expected IKMarkerTask or IKCoordinateTask)");
    IkTask task;
    task.line = t->GetLineNum();
    task.name = t->Attribute("name") ? t->Attribute("name") : "";
    check(!task.name.empty(), at, "<", tag, "> without a name");
    const std::string apply = detail::ikText(t, "apply");
    check(apply.empty() || apply == "true" || apply == "false", at, tag, " '", task.name, "': <apply> is '", apply,
          "', expected true or false");
    task.apply = apply != "false";
    task.weight = detail::ikNumber(path, t, "weight", 1.0);
    check(task.weight >= 0.0, at, tag, " '", task.name, "': a negative weight");
    std::vector<IkTask>& list = tag == "IKMarkerTask" ? setup.marker_tasks : setup.coordinate_tasks;
    for (const IkTask& other : list)
      check(other.name != task.name, at, tag, " '", task.name, "' is given twice (also line ", other.line, ")");
    if (tag == "IKCoordinateTask") {
      const std::string type = detail::ikText(t, "value_type");
      if (!type.empty()) task.value_type = type;
      check(task.value_type == "default_value" || task.value_type == "manual_value" || task.value_type == "from_file",
            at, "IKCoordinateTask '", task.name, "': <value_type> is '", task.value_type,
            "', expected default_value, manual_value or from_file");
      task.value = detail::ikNumber(path, t, "value", 0.0);
    }
    list.push_back(task);
  }
  return setup;
}

/// Sets every marker's weight from the set-up's marker tasks, as OpenSim's IK does: a marker with an applied task
/// gets its weight, any other marker weight 0 (not used). Returns the names of applied tasks the model has no
/// marker for.
inline std::vector<std::string> applyIkMarkerWeights(kinematics::Model<double>& model, const IkSetup& setup) {
  std::vector<kinematics::Marker<double>> markers = model.markers();
  for (auto& m : markers) m.weight = 0.0;
  std::vector<std::string> missing;
  for (const IkTask& t : setup.marker_tasks) {
    if (!t.apply) continue;
    const int m = model.findMarker(t.name);
    if (m < 0) {
      missing.push_back(t.name);
      continue;
    }
    markers[m].weight = t.weight;
  }
  model.clearMarkers();
  for (const auto& m : markers) model.addMarker(m);
  return missing;
}

/// One applied coordinate task resolved against a model: hold `coordinate` near `value` with `weight`.
struct CoordinateTask {
  int coordinate = -1;
  double value = 0.0;
  double weight = 0.0;
};

/// The set-up's applied coordinate tasks with weight > 0 on `model`'s coordinates; mmc::Error naming the set-up
/// file and line for a coordinate the model does not have or a from_file task.
inline std::vector<CoordinateTask> coordinateTasks(const kinematics::Model<double>& model, const IkSetup& setup) {
  std::vector<CoordinateTask> out;
  for (const IkTask& t : setup.coordinate_tasks) {
    if (!t.apply || t.weight <= 0.0) continue;
    const std::string at = str(setup.path, ": line ", t.line);
    const int c = model.findCoordinate(t.name);
    check(c >= 0, at, "IKCoordinateTask '", t.name, "': the model has no such coordinate");
    check(t.value_type != "from_file", at, "IKCoordinateTask '", t.name,
          "': value_type from_file is not supported (give manual_value or default_value)");
    out.push_back({c, t.value_type == "manual_value" ? t.value : model.coordinate(c).default_value, t.weight});
  }
  return out;
}

}  // namespace mmc::io
