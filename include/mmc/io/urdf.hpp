// Loading a URDF robot description into a kinematics::Model (the only header that includes urdfdom).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/kinematics/model.hpp>

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <algorithm>
#include <cstdlib>
#include <map>
#include <sstream>
#include <set>
#include <string>
#include <vector>

namespace mmc::io {

namespace detail {

/// Checks that an attribute, when present, holds `count` finite numbers (origin xyz/rpy, axis, limits, mimic).
inline void checkNumbers(const tinyxml2::XMLElement* element, const char* attribute, int count,
                         const std::string& path, const std::string& where, bool required = false) {
  if (!element) return;
  const char* text = element->Attribute(attribute);
  if (!text) {
    check(!required, path, where, ": <", element->Name(), "> needs attribute '", attribute, "'");
    return;
  }
  std::istringstream in(text);
  int n = 0;
  for (std::string word; in >> word; ++n) {
    char* end = nullptr;
    const double v = std::strtod(word.c_str(), &end);
    check(end && *end == '\0' && std::isfinite(v), path, where, ": <", element->Name(), " ", attribute, "=\"",
          text, "\">: '", word, "' is not a finite number");
  }
  check(n == count, path, where, ": <", element->Name(), " ", attribute, "=\"", text, "\">: expected ", count,
        count == 1 ? " number" : " numbers", ", got ", n);
}

/// Structural checks with line numbers before urdfdom parses the file (urdfdom's own failures say little and are
/// printed through console_bridge): well-formed XML, a <robot>, known joint types, joints naming existing links,
/// finite numbers in origins, axes, limits and mimics, every link with at most one parent (no loops), exactly one
/// root. Returns each joint's position in the file (urdfdom orders children by joint name; mmc keeps file order).
inline std::map<std::string, int> validateUrdfStructure(const std::string& path) {
  tinyxml2::XMLDocument doc;
  const tinyxml2::XMLError status = doc.LoadFile(path.c_str());
  check(status != tinyxml2::XML_ERROR_FILE_NOT_FOUND && status != tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED,
        path, "cannot open the file");
  check(status == tinyxml2::XML_SUCCESS, path, "malformed XML at line ", doc.ErrorLineNum(), ": ",
        doc.ErrorStr() ? doc.ErrorStr() : "");
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  check(robot != nullptr, path, "expected a <robot> element at the top");
  std::set<std::string> links;
  for (auto* link = robot->FirstChildElement("link"); link; link = link->NextSiblingElement("link")) {
    const char* name = link->Attribute("name");
    check(name && *name, path, "line ", link->GetLineNum(), ": <link> without a name");
    check(links.insert(name).second, path, "line ", link->GetLineNum(), ": link '", name, "' is defined twice");
  }
  check(!links.empty(), path, "the robot has no <link>");
  std::map<std::string, std::string> parent_of;
  std::set<std::string> joints;
  std::map<std::string, int> file_index;
  for (auto* joint = robot->FirstChildElement("joint"); joint; joint = joint->NextSiblingElement("joint")) {
    const int line = joint->GetLineNum();
    const char* name = joint->Attribute("name");
    check(name && *name, path, "line ", line, ": <joint> without a name");
    const std::string where = str("joint '", name, "' (line ", line, ")");
    check(joints.insert(name).second, path, where, " is defined twice");
    file_index[name] = static_cast<int>(file_index.size());
    const char* type = joint->Attribute("type");
    check(type != nullptr, path, where, ": missing type");
    const std::string t = type;
    check(t != "planar", path, where,
          ": planar joints are not supported (expected fixed, revolute, continuous, prismatic or floating)");
    check(t == "fixed" || t == "revolute" || t == "continuous" || t == "prismatic" || t == "floating", path, where,
          ": unknown joint type '", t, "' (expected fixed, revolute, continuous, prismatic or floating)");
    const tinyxml2::XMLElement* parent = joint->FirstChildElement("parent");
    const tinyxml2::XMLElement* child = joint->FirstChildElement("child");
    check(parent && parent->Attribute("link"), path, where, ": missing <parent link=...>");
    check(child && child->Attribute("link"), path, where, ": missing <child link=...>");
    const std::string p = parent->Attribute("link"), c = child->Attribute("link");
    check(links.count(p) > 0, path, where, ": parent link '", p, "' is not defined");
    check(links.count(c) > 0, path, where, ": child link '", c, "' is not defined");
    check(p != c, path, where, ": a link cannot be its own parent");
    const auto existing = parent_of.find(c);
    if (existing != parent_of.end())
      throw Error(path, str(where, ": link '", c, "' already has parent '", existing->second,
                            "' (a kinematic loop; only trees are supported)"));
    parent_of[c] = p;
    if (t == "revolute" || t == "prismatic") {
      const tinyxml2::XMLElement* limit = joint->FirstChildElement("limit");
      check(limit != nullptr, path, where, ": a ", t, " joint needs a <limit>");
      checkNumbers(limit, "lower", 1, path, where, true);
      checkNumbers(limit, "upper", 1, path, where, true);
    }
    if (const tinyxml2::XMLElement* origin = joint->FirstChildElement("origin")) {
      checkNumbers(origin, "xyz", 3, path, where);
      checkNumbers(origin, "rpy", 3, path, where);
    }
    checkNumbers(joint->FirstChildElement("axis"), "xyz", 3, path, where);
    if (const tinyxml2::XMLElement* mimic = joint->FirstChildElement("mimic")) {
      check(t != "floating" && t != "fixed", path, where, ": a ", t, " joint cannot mimic");
      checkNumbers(mimic, "multiplier", 1, path, where);
      checkNumbers(mimic, "offset", 1, path, where);
    }
  }
  std::vector<std::string> roots;
  for (const auto& l : links)
    if (parent_of.count(l) == 0) roots.push_back(l);
  check(roots.size() == 1, path, "expected exactly one root link, found ", roots.size(),
        roots.empty() ? " (every link has a parent: a loop)" : "");
  // Loops that do not touch the root: walk up from every link.
  for (const auto& l : links) {
    std::string cur = l;
    for (std::size_t steps = 0; parent_of.count(cur); ++steps) {
      check(steps <= links.size(), path, "link '", l, "' is part of a kinematic loop");
      cur = parent_of[cur];
    }
  }
  return file_index;
}

/// Suppresses urdfdom's console_bridge output while in scope (library code never prints). console_bridge's level is
/// global: loading URDFs from several threads at once may leave another thread's logging silenced meanwhile.
struct ConsoleBridgeSilencer {
  console_bridge::LogLevel saved = console_bridge::getLogLevel();
  ConsoleBridgeSilencer() { console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE); }
  ~ConsoleBridgeSilencer() { console_bridge::setLogLevel(saved); }
};

inline kinematics::Transform<double> toTransform(const urdf::Pose& pose) {
  kinematics::Transform<double> T;
  const Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  T.R = q.normalized().toRotationMatrix();
  T.t = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

}  // namespace detail

/// Loads a URDF file into a Model<double>. Links become bodies in depth-first order from the root (which is
/// attached to the world by a fixed identity joint); each revolute, continuous and prismatic joint gets one
/// coordinate named after it (limits from <limit>; continuous joints are unbounded), a floating joint gets six
/// (<name>_tx, _ty, _tz, _rx, _ry, _rz), and a <mimic> joint is driven by the coordinate of the joint it mimics
/// (value = multiplier q + offset) without a coordinate of its own. Children are visited in the order of their joints
/// in the file, so coordinates come in file order. Links with an <inertial> (the root too) become scale groups of
/// their own; massless links are not scaled. Throws mmc::Error naming the file and element on bad input.
inline kinematics::Model<double> loadUrdf(const std::string& path) {
  using kinematics::Coordinate;
  using kinematics::Joint;
  using kinematics::Model;
  const std::map<std::string, int> file_index = detail::validateUrdfStructure(path);
  urdf::ModelInterfaceSharedPtr urdf;
  {
    detail::ConsoleBridgeSilencer silence;
    urdf = urdf::parseURDFFile(path);
  }
  check(urdf != nullptr, path, "urdfdom could not parse the robot description (check origins, axes and limits)");
  urdf::LinkConstSharedPtr root = urdf->getRoot();
  check(root != nullptr, path, "no root link");
  // urdfdom parses the XML with its own parser; where the two read a name differently (a bare '&', bytes that are
  // not UTF-8) the joint would be unknown to the checks above: refuse the file rather than guess.
  for (const auto& [name, joint] : urdf->joints_) {
    check(file_index.count(name) > 0, path, "joint '", name, "': urdfdom reads a joint name that the XML check does ",
          "not find (a name with '&', '<' or bytes that are not UTF-8?)");
  }

  // Depth-first order, children in the order of their joints in the file.
  std::vector<urdf::LinkConstSharedPtr> order;
  std::function<void(const urdf::LinkConstSharedPtr&)> visit = [&](const urdf::LinkConstSharedPtr& link) {
    order.push_back(link);
    std::vector<urdf::LinkConstSharedPtr> children(link->child_links.begin(), link->child_links.end());
    std::sort(children.begin(), children.end(), [&](const auto& a, const auto& b) {
      return file_index.at(a->parent_joint->name) < file_index.at(b->parent_joint->name);
    });
    for (const auto& child : children) visit(child);
  };
  visit(root);

  Model<double> model;
  // Coordinates first (a mimic joint may come before the joint it mimics).
  std::map<std::string, int> coordinate_of_joint;  // revolute, continuous and prismatic joints only
  std::map<std::string, int> first_coordinate_of_floating;
  for (const auto& link : order) {
    const auto& j = link->parent_joint;
    if (!j || j->mimic) continue;
    const std::string where = str("joint '", j->name, "'");
    switch (j->type) {
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::PRISMATIC: {
        Coordinate<double> c;
        c.name = j->name;
        c.lower = j->limits ? j->limits->lower : -INFINITY;
        c.upper = j->limits ? j->limits->upper : INFINITY;
        check(std::isfinite(c.lower) && std::isfinite(c.upper) && c.lower <= c.upper, path, where,
              ": expected finite limits with lower <= upper, got [", c.lower, ", ", c.upper, "]");
        c.rotational = j->type == urdf::Joint::REVOLUTE;
        c.default_value = std::min(std::max(0.0, c.lower), c.upper);
        coordinate_of_joint[j->name] = model.addCoordinate(c);
        break;
      }
      case urdf::Joint::CONTINUOUS: {
        Coordinate<double> c;
        c.name = j->name;
        coordinate_of_joint[j->name] = model.addCoordinate(c);
        break;
      }
      case urdf::Joint::FLOATING: {
        const char* suffix[6] = {"_tx", "_ty", "_tz", "_rx", "_ry", "_rz"};
        for (int k = 0; k < 6; ++k) {
          Coordinate<double> c;
          c.name = j->name + suffix[k];
          c.rotational = k >= 3;
          const int index = model.addCoordinate(c);
          if (k == 0) first_coordinate_of_floating[j->name] = index;
        }
        break;
      }
      case urdf::Joint::FIXED:
        break;
      default:
        throw Error(path, str(where, ": unsupported joint type"));
    }
  }

  std::map<std::string, int> body_of_link;
  for (const auto& link : order) {
    const auto& j = link->parent_joint;
    Joint<double> joint;
    if (!j) {
      joint = Joint<double>::fixed(kinematics::Transform<double>::Identity());
      joint.name = "world_" + link->name;
    } else {
      const std::string where = str("joint '", j->name, "'");
      const kinematics::Transform<double> placement = detail::toTransform(j->parent_to_joint_origin_transform);
      const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
      int coordinate = -1;
      kinematics::AxisFunction<double> motion = kinematics::AxisFunction<double>::identity();
      if (j->mimic) {
        check(j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS ||
                  j->type == urdf::Joint::PRISMATIC,
              path, where, ": only revolute, continuous and prismatic joints can mimic");
        auto it = coordinate_of_joint.find(j->mimic->joint_name);
        check(it != coordinate_of_joint.end(), path, where, ": mimics joint '", j->mimic->joint_name,
              "', which is not a revolute, continuous or prismatic joint of this robot (or mimics another)");
        coordinate = it->second;
        motion = kinematics::AxisFunction<double>::linear(j->mimic->multiplier, j->mimic->offset);
      } else if (j->type != urdf::Joint::FIXED && j->type != urdf::Joint::FLOATING) {
        coordinate = coordinate_of_joint.at(j->name);
      }
      switch (j->type) {
        case urdf::Joint::FIXED: joint = Joint<double>::fixed(placement); break;
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS: joint = Joint<double>::revolute(placement, axis, coordinate, motion); break;
        case urdf::Joint::PRISMATIC: joint = Joint<double>::prismatic(placement, axis, coordinate, motion); break;
        case urdf::Joint::FLOATING:
          joint = Joint<double>::floating(placement, first_coordinate_of_floating.at(j->name));
          break;
        default: throw Error(path, str(where, ": unsupported joint type"));
      }
      joint.name = j->name;
      joint.parent = body_of_link.at(j->parent_link_name);
    }
    try {
      body_of_link[link->name] = model.addBody(link->name, joint);
    } catch (const Error& e) {
      throw Error(path, str("link '", link->name, "': ", e.what()));
    }
  }
  for (const auto& link : order)
    if (link->inertial) model.setScaleGroup(link->name, {body_of_link.at(link->name)});
  return model;
}

}  // namespace mmc::io
