// The model files of mmc (TOML): marker sets, keypoint sets and the model sidecar (locked coordinates, defaults,
// scale groups, couplings). load_model.hpp combines them with the URDF loader.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/keypoint_set.hpp>
#include <mmc/kinematics/model.hpp>

#include <mmc/io/toml.hpp>

#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace mmc::io {

/// One marker of a marker-set file: a name, the body (URDF link) it is fixed to, its offset in that body's frame
/// (metres), its kind and its weight in fitting.
struct MarkerSpec {
  std::string name;
  std::string body;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  kinematics::MarkerKind kind = kinematics::MarkerKind::Anatomical;
  double weight = 1.0;
};

/// A marker-set file (models/<model>/markers_*.toml):
///   [marker_set] name = "MOVI_87", model = "rajagopal_neck"
///   [[marker]] name = "...", body = "torso", offset = [x, y, z], kind = "anatomical" | "tracking", weight = 1.0
struct MarkerSet {
  std::string name;
  std::string model;
  std::vector<MarkerSpec> markers;
};

/// A joint driven by a function of a coordinate that URDF cannot express (URDF's <mimic> is linear): the sidecar's
///   [couplings.<joint>] coordinate = "knee_angle_r",
///   function = "simm_spline" | "natural_spline" | "piecewise_linear" (x = [...], y = [...], x increasing),
///   "polynomial" (coefficients = [c0, ..., cn], highest order first, as OpenSim's PolynomialFunction)
///   or "linear" (slope = ..., offset = ...)
/// replaces the motion of URDF joint <joint> (a mimic of `coordinate`) by that function (radians or metres).
struct Coupling {
  std::string joint;
  std::string coordinate;
  kinematics::AxisFunction<double> function;
};

/// The model sidecar (models/<model>/<model>.toml):
///   [model] name, urdf (relative to the sidecar), source
///   [coordinates] locked = [names]; [coordinates.default] name = value
///   [scale_groups] group = [bodies]
///   [couplings.<joint>] (see Coupling)
struct ModelConfig {
  std::string name;
  std::string urdf_path;  ///< resolved against the sidecar's folder
  std::string source;
  std::vector<std::string> locked;
  std::map<std::string, double> defaults;
  std::vector<std::pair<std::string, std::vector<std::string>>> scale_groups;
  std::vector<Coupling> couplings;
};

namespace detail {

using io::parseTomlFile;  // io/toml.hpp

inline std::string requireString(const toml::table& t, const std::string& key, const std::string& path,
                                 const std::string& element) {
  const auto v = t[key].value<std::string>();
  check(v.has_value() && !v->empty(), path, element, ": expected a non-empty string '", key, "'");
  return *v;
}

inline double requireNumber(const toml::node& node, const std::string& path, const std::string& element) {
  const auto v = node.value<double>();
  check(v.has_value() && std::isfinite(*v), path, element, ": expected a finite number");
  return *v;
}

inline std::vector<std::string> stringArray(const toml::node* node, const std::string& path,
                                            const std::string& element) {
  std::vector<std::string> out;
  if (!node) return out;
  const toml::array* a = node->as_array();
  check(a != nullptr, path, element, ": expected an array of strings");
  for (std::size_t i = 0; i < a->size(); ++i) {
    const auto s = (*a)[i].value<std::string>();
    check(s.has_value(), path, element, "[", i, "]: expected a string");
    out.push_back(*s);
  }
  return out;
}

inline std::vector<std::pair<int, int>> namePairs(const toml::node* node, const KeypointSet& set,
                                                  const std::string& path, const std::string& key) {
  std::vector<std::pair<int, int>> out;
  if (!node) return out;
  const toml::array* a = node->as_array();
  check(a != nullptr, path, "[keypoint_set] ", key, ": expected an array of [name, name] pairs");
  for (std::size_t i = 0; i < a->size(); ++i) {
    const std::vector<std::string> pair = stringArray(&(*a)[i], path, str("[keypoint_set] ", key, "[", i, "]"));
    check(pair.size() == 2, path, "[keypoint_set] ", key, "[", i, "]: expected 2 names, got ", pair.size());
    const int first = set.find(pair[0]), second = set.find(pair[1]);
    check(first >= 0, path, "[keypoint_set] ", key, "[", i, "]: '", pair[0], "' is not a keypoint of the set");
    check(second >= 0, path, "[keypoint_set] ", key, "[", i, "]: '", pair[1], "' is not a keypoint of the set");
    out.emplace_back(first, second);
  }
  return out;
}

}  // namespace detail

/// Reads a marker-set file; throws mmc::Error naming the file and the marker on bad input.
inline MarkerSet readMarkerSet(const std::string& path) {
  const toml::table root = detail::parseTomlFile(path);
  MarkerSet set;
  const toml::table* header = root["marker_set"].as_table();
  check(header != nullptr, path, "expected a [marker_set] table");
  set.name = detail::requireString(*header, "name", path, "[marker_set]");
  set.model = header->get("model") ? detail::requireString(*header, "model", path, "[marker_set]") : "";
  const toml::array* markers = root["marker"].as_array();
  check(markers != nullptr && !markers->empty(), path, "expected [[marker]] tables");
  std::set<std::string> names;
  for (std::size_t i = 0; i < markers->size(); ++i) {
    const toml::table* t = (*markers)[i].as_table();
    check(t != nullptr, path, "marker ", i, ": expected a table");
    MarkerSpec m;
    m.name = detail::requireString(*t, "name", path, str("marker ", i));
    const std::string element = str("marker '", m.name, "'");
    m.body = detail::requireString(*t, "body", path, element);
    const toml::array* offset = (*t)["offset"].as_array();
    check(offset != nullptr && offset->size() == 3, path, element, ": expected offset = [x, y, z] in metres");
    for (int k = 0; k < 3; ++k) m.offset[k] = detail::requireNumber((*offset)[k], path, element + " offset");
    const std::string kind = t->get("kind") ? detail::requireString(*t, "kind", path, element) : "anatomical";
    check(kind == "anatomical" || kind == "tracking", path, element, ": kind must be 'anatomical' or 'tracking', got '",
          kind, "'");
    m.kind = kind == "anatomical" ? kinematics::MarkerKind::Anatomical : kinematics::MarkerKind::Tracking;
    if (const toml::node* w = t->get("weight")) {
      m.weight = detail::requireNumber(*w, path, element + " weight");
      check(m.weight >= 0, path, element, ": weight must be non-negative");
    }
    check(names.insert(m.name).second, path, element, ": defined twice");
    set.markers.push_back(m);
  }
  return set;
}

/// Replaces the model's markers by the set's (in the set's order); an unknown body is an error naming `where`.
/// The model is unchanged when an error is thrown.
inline void applyMarkerSet(kinematics::Model<double>& model, const MarkerSet& set, const std::string& where = "") {
  std::vector<int> bodies;
  for (const MarkerSpec& m : set.markers) {
    const int body = model.findBody(m.body);
    check(body >= 0, where.empty() ? "marker set " + set.name : where, "marker '", m.name, "': body '", m.body,
          "' is not a body of the model");
    bodies.push_back(body);
  }
  kinematics::Model<double> updated = model;
  updated.clearMarkers();
  for (std::size_t i = 0; i < set.markers.size(); ++i) {
    const MarkerSpec& m = set.markers[i];
    try {
      updated.addMarker({m.name, bodies[i], m.offset, m.kind, m.weight});
    } catch (const Error& e) {
      throw Error(where.empty() ? "marker set " + set.name : where, e.what());
    }
  }
  model = std::move(updated);
}

/// Reads a keypoint-set file: [keypoint_set] name, keypoints = [...], limbs = [[a, b], ...], left_right = [...].
inline KeypointSet readKeypointSet(const std::string& path) {
  const toml::table root = detail::parseTomlFile(path);
  const toml::table* t = root["keypoint_set"].as_table();
  check(t != nullptr, path, "expected a [keypoint_set] table");
  KeypointSet set;
  set.name = detail::requireString(*t, "name", path, "[keypoint_set]");
  set.names = detail::stringArray(t->get("keypoints"), path, "[keypoint_set] keypoints");
  check(!set.names.empty(), path, "[keypoint_set] keypoints: expected a non-empty array of names");
  std::set<std::string> seen;  // a set, not pairs: a hostile file of many names must not take quadratic time
  for (const std::string& name : set.names)
    check(seen.insert(name).second, path, "[keypoint_set] keypoints: '", name, "' appears twice");
  set.limbs = detail::namePairs(t->get("limbs"), set, path, "limbs");
  set.left_right = detail::namePairs(t->get("left_right"), set, path, "left_right");
  return set;
}

/// Reads a model sidecar file (see ModelConfig).
inline ModelConfig readModelConfig(const std::string& path) {
  const toml::table root = detail::parseTomlFile(path);
  ModelConfig c;
  const toml::table* model = root["model"].as_table();
  check(model != nullptr, path, "expected a [model] table");
  c.name = detail::requireString(*model, "name", path, "[model]");
  const std::string urdf = detail::requireString(*model, "urdf", path, "[model]");
  c.urdf_path = (std::filesystem::path(path).parent_path() / urdf).lexically_normal().string();
  if (model->get("source")) c.source = detail::requireString(*model, "source", path, "[model]");
  if (const toml::table* coords = root["coordinates"].as_table()) {
    c.locked = detail::stringArray(coords->get("locked"), path, "[coordinates] locked");
    if (const toml::node* d = coords->get("default")) {
      const toml::table* defaults = d->as_table();
      check(defaults != nullptr, path, "[coordinates.default]: expected a table of name = value");
      for (const auto& [key, value] : *defaults)
        c.defaults[std::string(key.str())] =
            detail::requireNumber(value, path, str("[coordinates.default] ", key.str()));
    }
  }
  if (const toml::table* groups = root["scale_groups"].as_table()) {
    for (const auto& [key, value] : *groups)
      c.scale_groups.emplace_back(std::string(key.str()),
                                  detail::stringArray(&value, path, str("[scale_groups] ", key.str())));
  }
  if (const toml::node* couplings_node = root.get("couplings")) {
    const toml::table* couplings = couplings_node->as_table();
    check(couplings != nullptr, path, "[couplings]: expected tables [couplings.<joint>]");
    for (const auto& [key, value] : *couplings) {
      const std::string element = str("[couplings.", key.str(), "]");
      const toml::table* t = value.as_table();
      check(t != nullptr, path, element, ": expected a table");
      Coupling coupling;
      coupling.joint = std::string(key.str());
      coupling.coordinate = detail::requireString(*t, "coordinate", path, element);
      const std::string function = detail::requireString(*t, "function", path, element);
      auto numbers = [&](const char* name) {
        const toml::array* a = (*t)[name].as_array();
        check(a != nullptr, path, element, ": expected ", name, " = [numbers]");
        std::vector<double> v;
        for (std::size_t i = 0; i < a->size(); ++i)
          v.push_back(detail::requireNumber((*a)[i], path, str(element, " ", name, "[", i, "]")));
        return v;
      };
      try {
        if (function == "simm_spline") {
          coupling.function = kinematics::AxisFunction<double>::simmSpline(numbers("x"), numbers("y"));
        } else if (function == "natural_spline") {
          coupling.function = kinematics::AxisFunction<double>::naturalCubicSpline(numbers("x"), numbers("y"));
        } else if (function == "polynomial") {
          coupling.function = kinematics::AxisFunction<double>::polynomial(numbers("coefficients"));
        } else if (function == "piecewise_linear") {
          coupling.function = kinematics::AxisFunction<double>::piecewiseLinear(numbers("x"), numbers("y"));
        } else if (function == "linear") {
          const toml::node* slope = t->get("slope");
          const toml::node* offset = t->get("offset");
          check(slope != nullptr, path, element, ": a linear coupling needs slope (and optionally offset)");
          coupling.function = kinematics::AxisFunction<double>::linear(
              detail::requireNumber(*slope, path, element + " slope"),
              offset ? detail::requireNumber(*offset, path, element + " offset") : 0.0);
        } else {
          throw Error(path, str(element, ": function must be simm_spline, natural_spline, polynomial, ",
                                "piecewise_linear or linear, got '", function, "'"));
        }
      } catch (const Error& e) {
        if (e.where() == path) throw;
        throw Error(path, str(element, ": ", e.what()));
      }
      c.couplings.push_back(std::move(coupling));
    }
  }
  return c;
}

/// Applies a sidecar to a model: locks coordinates, sets defaults, replaces the scale groups, and replaces the
/// motion of coupled joints.
inline void applyModelConfig(kinematics::Model<double>& model, const ModelConfig& config, const std::string& path) {
  for (const std::string& name : config.locked) {
    const int c = model.findCoordinate(name);
    check(c >= 0, path, "[coordinates] locked: '", name, "' is not a coordinate of the model");
    model.mutableCoordinate(c).locked = true;
  }
  for (const auto& [name, value] : config.defaults) {
    const int c = model.findCoordinate(name);
    check(c >= 0, path, "[coordinates.default]: '", name, "' is not a coordinate of the model");
    const auto& coordinate = model.coordinate(c);
    check(value >= coordinate.lower && value <= coordinate.upper, path, "[coordinates.default] ", name, " = ", value,
          ": outside the coordinate's limits [", coordinate.lower, ", ", coordinate.upper, "]");
    model.mutableCoordinate(c).default_value = value;
  }
  if (!config.scale_groups.empty()) {
    model.clearScaleGroups();
    for (const auto& [group, bodies] : config.scale_groups) {
      std::vector<int> indices;
      for (const std::string& body : bodies) {
        const int b = model.findBody(body);
        check(b >= 0, path, "[scale_groups] ", group, ": '", body, "' is not a body of the model");
        if (model.scaleGroup(b) >= 0)
          throw Error(path, str("[scale_groups] ", group, ": body '", body, "' is already in group '",
                                model.scaleGroupName(model.scaleGroup(b)), "'"));
        indices.push_back(b);
      }
      check(!indices.empty(), path, "[scale_groups] ", group, ": expected at least one body");
      model.setScaleGroup(group, indices);
    }
  }
  for (const Coupling& coupling : config.couplings) {
    const std::string element = str("[couplings.", coupling.joint, "]");
    const int body = model.findJoint(coupling.joint);
    check(body >= 0, path, element, ": '", coupling.joint, "' is not a joint of the model");
    const kinematics::Joint<double>& joint = model.joint(body);
    check(joint.type == kinematics::JointType::Revolute || joint.type == kinematics::JointType::Prismatic, path,
          element, ": joint '", coupling.joint, "' is ", kinematics::toString(joint.type),
          ", expected a revolute or prismatic (mimic) joint");
    const int coordinate = model.findCoordinate(coupling.coordinate);
    check(coordinate >= 0, path, element, ": '", coupling.coordinate, "' is not a coordinate of the model");
    check(coordinate == joint.coordinate, path, element, ": joint '", coupling.joint, "' is driven by '",
          model.coordinate(joint.coordinate).name, "', not '", coupling.coordinate, "'");
    model.setMotionFunction(body, coupling.function);
  }
}

}  // namespace mmc::io
