// OpenSim .osim models (4.x and 3.x) read into a kinematics::Model: bodies, offset frames, joints, coordinates,
// coordinate couplers and markers. Only the kinematics: forces, muscles, geometry and controllers are listed as
// ignored, by kind and count, never dropped silently. A fitted subject is written back as a scaled .osim
// (writeScaledOsim), the way OpenSim's ScaleTool scales a model.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/kinematics/model.hpp>

#include <tinyxml2.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::io {

/// A body's inertial data as the .osim states it (kg, m in the body frame, kg m^2 about the mass centre:
/// Ixx Iyy Izz Ixy Ixz Iyz). Not used by the kinematics; kept for writing the model back.
struct OsimBody {
  std::string name;
  double mass = 0.0;
  Eigen::Vector3d mass_center = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 1> inertia = Eigen::Matrix<double, 6, 1>::Zero();
};

/// A CoordinateCouplerConstraint honoured by elimination: `dependent` = function(`independent`). The dependent
/// coordinate is not a coordinate of the imported model; every axis it drove is driven by the independent one
/// through the composed function (AxisFunction::compose).
struct OsimCoupler {
  std::string name;
  std::string dependent;
  std::string independent;
  kinematics::AxisFunction<double> function;
};

/// What readOsim() returns. `model` is in mmc's world (Z-up) unless OsimReadOptions::z_up is false: the ground's
/// children are placed through world_from_ground = Rx(+90 deg) (Y_osim -> Z_world, Z_osim -> -Y_world, X kept), so
/// OpenSim's pelvis_ty (height) moves along world Z. Every OpenSim body keeps its own frame (child offset frames
/// are Joint::child_from_joint); each body is its own scale group, named after it.
struct OsimModel {
  kinematics::Model<double> model;
  std::string name;
  int version = 0;                     ///< the document's Version (30000 = 3.x, 40000 and up = 4.x)
  std::vector<OsimBody> bodies;        ///< per body of `model`, same index
  std::vector<OsimCoupler> couplers;   ///< dependent coordinates eliminated
  std::vector<std::string> ignored;    ///< what was read over: "ForceSet: 80 Millard2012EquilibriumMuscle", ...
  kinematics::Transform<double> world_from_ground;
};

struct OsimReadOptions {
  bool z_up = true;  ///< place OpenSim's Y-up ground in mmc's Z-up world (else the world is OpenSim's ground)
};

namespace detail {

namespace osim {

using tinyxml2::XMLElement;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Tf = kinematics::Transform<double>;
using Fn = kinematics::AxisFunction<double>;

struct Context {
  std::string path;
  std::string at(const XMLElement* e) const {
    return str(path, ": line ", e ? e->GetLineNum() : 0);
  }
};

inline std::string trimmed(const char* text) {
  if (!text) return "";
  std::string s(text);
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

inline std::string name(const XMLElement* e) { return trimmed(e->Attribute("name")); }

inline std::string label(const XMLElement* e) {
  const std::string n = name(e);
  return n.empty() ? str("<", e->Name(), ">") : str("<", e->Name(), " name=\"", n, "\">");
}

inline const XMLElement* child(const XMLElement* e, const char* tag) { return e ? e->FirstChildElement(tag) : nullptr; }

inline std::string text(const XMLElement* e, const char* tag) {
  const XMLElement* c = child(e, tag);
  return c ? trimmed(c->GetText()) : std::string();
}

/// All numbers of an element's text (any count; `expected` < 0 accepts any).
inline std::vector<double> numbers(const Context& cx, const XMLElement* e, int expected, const std::string& what) {
  check(e != nullptr, cx.path, what, ": missing");
  std::vector<double> out;
  std::istringstream in(trimmed(e->GetText()));
  for (std::string word; in >> word;) {
    char* end = nullptr;
    const double v = std::strtod(word.c_str(), &end);
    check(end && *end == '\0' && std::isfinite(v), cx.at(e), ": ", what, " <", e->Name(), ">: '", word,
          "' is not a finite number");
    out.push_back(v);
    check(out.size() <= 100000, cx.at(e), ": ", what, " <", e->Name(), ">: more than 100000 numbers");
  }
  if (expected >= 0)
    check(static_cast<int>(out.size()) == expected, cx.at(e), ": ", what, " <", e->Name(), ">: expected ", expected,
          " numbers, got ", out.size());
  return out;
}

inline Vec3 vec3(const Context& cx, const XMLElement* parent, const char* tag, const std::string& what,
                 const Vec3& fallback = Vec3::Zero()) {
  const XMLElement* e = child(parent, tag);
  if (!e) return fallback;
  const std::vector<double> v = numbers(cx, e, 3, what);
  return Vec3(v[0], v[1], v[2]);
}

inline bool flag(const Context& cx, const XMLElement* parent, const char* tag, bool fallback) {
  const XMLElement* e = child(parent, tag);
  if (!e) return fallback;
  const std::string t = trimmed(e->GetText());
  if (t == "true" || t == "1") return true;
  if (t == "false" || t == "0") return false;
  throw Error(cx.at(e), str(label(parent), ": <", tag, "> is '", t, "', expected true or false"));
}

/// OpenSim's orientation: body-fixed X-Y-Z Euler angles, R = Rx(a) Ry(b) Rz(c).
inline Mat3 bodyFixedXyz(const Vec3& angles) {
  return kinematics::axisAngleRotation<double>(Vec3::UnitX(), angles.x()) *
         kinematics::axisAngleRotation<double>(Vec3::UnitY(), angles.y()) *
         kinematics::axisAngleRotation<double>(Vec3::UnitZ(), angles.z());
}

inline Tf transform(const Vec3& translation, const Vec3& orientation) {
  Tf t;
  t.R = bodyFixedXyz(orientation);
  t.t = translation;
  return t;
}

inline Tf compose(const Tf& a, const Tf& b) {
  Tf out;
  out.R = a.R * b.R;
  out.t = a.t + a.R * b.t;
  return out;
}

/// The function element of a TransformAxis or coupler: the element itself, or the one inside a <function>
/// wrapper (3.x and some 4.x files). nullptr when there is none.
inline const XMLElement* functionElement(const XMLElement* holder, const std::set<std::string>& skip) {
  for (const XMLElement* e = holder->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const std::string tag = e->Name();
    if (skip.count(tag)) continue;
    if (tag == "function" || tag == "coupled_coordinates_function") {
      const XMLElement* inner = e->FirstChildElement();
      return inner;
    }
    return e;
  }
  return nullptr;
}

/// An OpenSim Function as an AxisFunction of one variable (MultiplierFunction folded in).
inline Fn function(const Context& cx, const XMLElement* e, const std::string& what, int depth = 0) {
  check(depth < 16, cx.at(e), ": ", what, ": functions nested more than 16 deep");
  const std::string tag = e->Name();
  try {
    if (tag == "Constant") {
      const XMLElement* v = child(e, "value");
      return Fn::constant(v ? numbers(cx, v, 1, what)[0] : 0.0);
    }
    if (tag == "LinearFunction") {
      const XMLElement* c = child(e, "coefficients");
      if (!c) return Fn::identity();
      const std::vector<double> k = numbers(cx, c, 2, what);
      return Fn::linear(k[0], k[1]);
    }
    if (tag == "SimmSpline" || tag == "NaturalCubicSpline" || tag == "PiecewiseLinearFunction") {
      std::vector<double> x = numbers(cx, child(e, "x"), -1, what + " " + tag);
      std::vector<double> y = numbers(cx, child(e, "y"), -1, what + " " + tag);
      check(x.size() == y.size(), cx.at(e), ": ", what, " ", tag, ": ", x.size(), " x values but ", y.size(),
            " y values");
      if (tag == "PiecewiseLinearFunction") return Fn::piecewiseLinear(std::move(x), std::move(y));
      return Fn::cubicSpline(std::move(x), std::move(y),
                             tag == "SimmSpline" ? Fn::SplineEnd::SimmSpline : Fn::SplineEnd::Natural);
    }
    if (tag == "PolynomialFunction") return Fn::polynomial(numbers(cx, child(e, "coefficients"), -1, what + " " + tag));
    if (tag == "MultiplierFunction") {
      const XMLElement* holder = child(e, "function");
      const XMLElement* inner = holder ? holder->FirstChildElement() : nullptr;
      check(inner != nullptr, cx.at(e), ": ", what, " MultiplierFunction: expected a <function> with a function");
      const XMLElement* scale = child(e, "scale");
      const double s = scale ? numbers(cx, scale, 1, what + " MultiplierFunction")[0] : 1.0;
      return function(cx, inner, what, depth + 1).affine(s, 0.0);
    }
  } catch (const Error& error) {
    if (std::string(error.what()).rfind(cx.path, 0) == 0) throw;
    throw Error(cx.at(e), str(what, " ", tag, ": ", error.what()));
  }
  throw Error(cx.at(e), str(what, ": function type <", tag,
                            "> is not supported (expected Constant, LinearFunction, SimmSpline, NaturalCubicSpline, "
                            "PolynomialFunction, PiecewiseLinearFunction or MultiplierFunction)"));
}

struct Frame {
  std::string body;  ///< "" for ground
  Tf body_from_frame;
};

struct AxisSpec {
  bool rotation = true;
  Vec3 axis = Vec3::UnitX();
  std::string coordinate;  ///< "" for none
  Fn fn = Fn::constant(0.0);
};

struct CoordinateSpec {
  kinematics::Coordinate<double> coordinate;
  std::string joint;
  int line = 0;
};

struct JointSpec {
  std::string name, type;
  int line = 0;
  Frame parent, child;
  std::vector<AxisSpec> axes;  ///< in OpenSim's order: rotations then translations for CustomJoint
  std::vector<std::string> coordinates;
};

}  // namespace osim

}  // namespace detail

/// Reads an OpenSim model file (.osim, OpenSim 4.x or 3.x). Joints: CustomJoint (six TransformAxis with Constant,
/// LinearFunction, SimmSpline, NaturalCubicSpline, PolynomialFunction, PiecewiseLinearFunction or
/// MultiplierFunction), PinJoint (rotation about the joint frame's Z), SliderJoint (along X), UniversalJoint (X then
/// Y), GimbalJoint and BallJoint (body-fixed X-Y-Z rotations), PlanarJoint (rotation about Z, translations along X
/// and Y), FreeJoint (translations, then body-fixed X-Y-Z rotations) and WeldJoint, each X_PB = X_PF X_FM(q)
/// inv(X_BM) (Simbody's mobilizer semantics). Coordinates keep range, default, locked and clamped; enforced
/// CoordinateCouplerConstraints of one independent coordinate are honoured by elimination (OsimModel::couplers).
/// Markers: parent frame, location, `fixed` (true: anatomical; otherwise tracking, as nimblephysics' parser).
/// Anything kinematic that cannot be represented (reversed joints, EllipsoidJoint, multi-coordinate functions,
/// closed loops) is an mmc::Error naming the file, line and element.
inline OsimModel readOsim(const std::string& path, const OsimReadOptions& options = {}) {
  using namespace detail::osim;
  namespace fs = std::filesystem;
  Context cx{path};
  check(fs::exists(path), path, "no such file");
  tinyxml2::XMLDocument doc;
  const tinyxml2::XMLError status = doc.LoadFile(path.c_str());
  check(status != tinyxml2::XML_ERROR_FILE_NOT_FOUND && status != tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED,
        path, "cannot open the file");
  check(status == tinyxml2::XML_SUCCESS, path, "malformed XML at line ", doc.ErrorLineNum(), ": ",
        doc.ErrorStr() ? doc.ErrorStr() : "");
  const XMLElement* document = doc.FirstChildElement("OpenSimDocument");
  check(document != nullptr, path, "expected an <OpenSimDocument> element at the top (an OpenSim .osim file)");
  const XMLElement* model_element = child(document, "Model");
  check(model_element != nullptr, cx.at(document), ": <OpenSimDocument> has no <Model>");

  OsimModel result;
  result.name = name(model_element);
  result.version = document->IntAttribute("Version", 0);
  const bool v4 = result.version >= 40000 || child(model_element, "JointSet") != nullptr;
  if (options.z_up) result.world_from_ground.R << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // Rx(+90 deg), exactly
  std::string ground = "ground";
  if (const XMLElement* g = child(model_element, "Ground"); g && !name(g).empty()) ground = name(g);

  // Bodies.
  std::vector<const XMLElement*> body_elements;
  std::map<std::string, int> body_index;  // into body_elements / result.bodies (OpenSim order)
  const XMLElement* body_set = child(child(model_element, "BodySet"), "objects");
  check(body_set != nullptr, cx.at(model_element), ": <Model> has no <BodySet><objects>");
  std::map<std::string, std::pair<const XMLElement*, std::string>> named_frames;  // offset frames on bodies
  for (const XMLElement* b = body_set->FirstChildElement(); b; b = b->NextSiblingElement()) {
    const std::string n = name(b);
    check(std::string(b->Name()) == "Body", cx.at(b), ": <BodySet> holds a <", b->Name(), ">, expected <Body>");
    check(!n.empty(), cx.at(b), ": a <Body> without a name");
    if (!v4 && n == ground) continue;  // 3.x: the ground is a body of the set
    check(body_index.emplace(n, static_cast<int>(body_elements.size())).second, cx.at(b), ": body '", n,
          "' is defined twice");
    check(n != ground, cx.at(b), ": body '", n, "' has the ground's name");
    body_elements.push_back(b);
    OsimBody info;
    info.name = n;
    if (const XMLElement* m = child(b, "mass")) info.mass = numbers(cx, m, 1, "body '" + n + "' mass")[0];
    info.mass_center = vec3(cx, b, "mass_center", "body '" + n + "' mass_center");
    if (const XMLElement* I = child(b, "inertia")) {
      const std::vector<double> v = numbers(cx, I, 6, "body '" + n + "' inertia");
      for (int k = 0; k < 6; ++k) info.inertia[k] = v[k];
    } else {
      const char* tags[] = {"inertia_xx", "inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz"};
      for (int k = 0; k < 6; ++k)
        if (const XMLElement* c = child(b, tags[k])) info.inertia[k] = numbers(cx, c, 1, "body '" + n + "' " + tags[k])[0];
    }
    result.bodies.push_back(info);
    if (const XMLElement* comps = child(b, "components"))
      for (const XMLElement* f = comps->FirstChildElement("PhysicalOffsetFrame"); f;
           f = f->NextSiblingElement("PhysicalOffsetFrame"))
        named_frames[name(f)] = {f, n};
  }
  check(!body_elements.empty(), cx.at(body_set), ": the model has no bodies");
  auto isBody = [&](const std::string& n) { return n == ground || body_index.count(n) > 0; };
  auto lastElement = [](const std::string& p) {
    const auto slash = p.find_last_of('/');
    return slash == std::string::npos ? p : p.substr(slash + 1);
  };

  // Resolves a frame path against a joint's own <frames>, then the bodies and their offset frames.
  std::function<Frame(const std::string&, const XMLElement*, const XMLElement*, int)> resolve =
      [&](const std::string& frame_path, const XMLElement* local_frames, const XMLElement* where, int depth) {
        check(depth < 32, cx.at(where), ": offset frames nested more than 32 deep at '", frame_path, "'");
        const std::string leaf = lastElement(frame_path);
        check(!leaf.empty(), cx.at(where), ": ", label(where), ": an empty frame name");
        const XMLElement* frame = nullptr;
        if (local_frames)
          for (const XMLElement* f = local_frames->FirstChildElement(); f; f = f->NextSiblingElement())
            if (name(f) == leaf) frame = f;
        if (!frame && isBody(leaf) && (frame_path.find("bodyset") != std::string::npos || frame_path == leaf ||
                                       leaf == ground))
          return Frame{leaf == ground ? std::string() : leaf, Tf()};
        if (!frame && named_frames.count(leaf)) frame = named_frames[leaf].first;
        if (!frame && isBody(leaf)) return Frame{leaf == ground ? std::string() : leaf, Tf()};
        check(frame != nullptr, cx.at(where), ": ", label(where), ": frame '", frame_path,
              "' is neither a body, the ground nor an offset frame of the joint or a body");
        check(std::string(frame->Name()) == "PhysicalOffsetFrame", cx.at(frame), ": frame '", leaf, "' is a <",
              frame->Name(), ">, expected <PhysicalOffsetFrame>");
        std::string parent_path = text(frame, "socket_parent");
        if (parent_path.empty()) parent_path = named_frames.count(leaf) ? named_frames[leaf].second : "";
        check(!parent_path.empty(), cx.at(frame), ": offset frame '", leaf, "' has no <socket_parent>");
        check(lastElement(parent_path) != leaf, cx.at(frame), ": offset frame '", leaf, "' is its own parent");
        const Frame base = resolve(parent_path, local_frames, frame, depth + 1);
        const Tf offset = transform(vec3(cx, frame, "translation", "frame '" + leaf + "' translation"),
                                    vec3(cx, frame, "orientation", "frame '" + leaf + "' orientation"));
        return Frame{base.body, compose(base.body_from_frame, offset)};
      };

  // Joints and coordinates.
  std::vector<JointSpec> joints;
  std::vector<CoordinateSpec> coordinates;
  std::map<std::string, int> coordinate_index;
  auto readCoordinates = [&](const XMLElement* holder, JointSpec& joint) {
    if (!holder) return;
    for (const XMLElement* c = holder->FirstChildElement("Coordinate"); c; c = c->NextSiblingElement("Coordinate")) {
      CoordinateSpec spec;
      spec.coordinate.name = name(c);
      spec.joint = joint.name;
      spec.line = c->GetLineNum();
      check(!spec.coordinate.name.empty(), cx.at(c), ": joint '", joint.name, "': a <Coordinate> without a name");
      const std::string what = "coordinate '" + spec.coordinate.name + "'";
      if (const XMLElement* d = child(c, "default_value")) spec.coordinate.default_value = numbers(cx, d, 1, what)[0];
      if (const XMLElement* r = child(c, "range")) {
        const std::vector<double> range = numbers(cx, r, 2, what + " range");
        check(range[0] <= range[1], cx.at(r), ": ", what, ": range ", range[0], " ", range[1],
              " has its lower end above its upper end");
        spec.coordinate.lower = range[0];
        spec.coordinate.upper = range[1];
      }
      spec.coordinate.locked = flag(cx, c, "locked", false);
      spec.coordinate.clamped = flag(cx, c, "clamped", false);
      check(coordinate_index.emplace(spec.coordinate.name, static_cast<int>(coordinates.size())).second, cx.at(c),
            ": coordinate '", spec.coordinate.name, "' is defined twice");
      joint.coordinates.push_back(spec.coordinate.name);
      coordinates.push_back(spec);
    }
  };
  auto readJoint = [&](const XMLElement* j, const std::string& child_body_3x) {
    JointSpec joint;
    joint.name = name(j);
    joint.type = j->Name();
    joint.line = j->GetLineNum();
    check(!joint.name.empty(), cx.at(j), ": a <", joint.type, "> without a name");
    const std::string where = "joint '" + joint.name + "'";
    check(!flag(cx, j, "reverse", false), cx.at(j), ": ", where,
          ": reversed joints (<reverse>true</reverse>) are not supported");
    if (v4 && child_body_3x.empty()) {
      const XMLElement* frames = child(j, "frames");
      const std::string parent_path = text(j, "socket_parent_frame");
      const std::string child_path = text(j, "socket_child_frame");
      check(!parent_path.empty(), cx.at(j), ": ", where, ": no <socket_parent_frame>");
      check(!child_path.empty(), cx.at(j), ": ", where, ": no <socket_child_frame>");
      joint.parent = resolve(parent_path, frames, j, 0);
      joint.child = resolve(child_path, frames, j, 0);
      readCoordinates(child(j, "coordinates"), joint);
    } else {  // 3.x: the joint is inside its child body
      const std::string parent = text(j, "parent_body");
      check(!parent.empty(), cx.at(j), ": ", where, ": no <parent_body>");
      check(isBody(parent), cx.at(j), ": ", where, ": parent body '", parent, "' does not exist");
      joint.parent = Frame{parent == ground ? std::string() : parent,
                           transform(vec3(cx, j, "location_in_parent", where + " location_in_parent"),
                                     vec3(cx, j, "orientation_in_parent", where + " orientation_in_parent"))};
      joint.child = Frame{child_body_3x, transform(vec3(cx, j, "location", where + " location"),
                                                   vec3(cx, j, "orientation", where + " orientation"))};
      readCoordinates(child(child(j, "CoordinateSet"), "objects"), joint);
    }
    check(!joint.child.body.empty(), cx.at(j), ": ", where, ": the child frame is on the ground");
    check(joint.parent.body != joint.child.body, cx.at(j), ": ", where, ": parent and child are the same body '",
          joint.child.body, "'");
    auto coordinateAt = [&](std::size_t k) {
      check(k < joint.coordinates.size(), cx.at(j), ": ", where, ": a ", joint.type, " needs ", k + 1,
            " coordinates, it has ", joint.coordinates.size());
      return joint.coordinates[k];
    };
    auto axis = [](bool rotation, const Vec3& a, const std::string& c) {
      return AxisSpec{rotation, a, c, c.empty() ? Fn::constant(0.0) : Fn::identity()};
    };
    const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
    if (joint.type == "CustomJoint") {
      const XMLElement* st = child(j, "SpatialTransform");
      check(st != nullptr, cx.at(j), ": ", where, ": a CustomJoint without a <SpatialTransform>");
      int count = 0;
      for (const XMLElement* ta = st->FirstChildElement("TransformAxis"); ta;
           ta = ta->NextSiblingElement("TransformAxis"), ++count) {
        check(count < 6, cx.at(ta), ": ", where, ": more than 6 TransformAxis");
        const std::string axis_name = name(ta);
        const std::string what = where + " " + (axis_name.empty() ? "TransformAxis" : axis_name);
        AxisSpec a;
        a.rotation = count < 3;
        const std::vector<double> v = numbers(cx, child(ta, "axis"), 3, what + " axis");
        a.axis = Vec3(v[0], v[1], v[2]);
        check(a.axis.norm() > 1e-12, cx.at(ta), ": ", what, ": a zero axis");
        a.axis.normalize();
        std::istringstream names(text(ta, "coordinates"));
        std::vector<std::string> used;
        for (std::string w; names >> w;) used.push_back(w);
        check(used.size() <= 1, cx.at(ta), ": ", what, ": functions of ", used.size(),
              " coordinates are not supported (expected 0 or 1)");
        if (!used.empty()) {
          a.coordinate = used[0];
          bool found = false;
          for (const std::string& c : joint.coordinates) found = found || c == a.coordinate;
          check(found, cx.at(ta), ": ", what, ": coordinate '", a.coordinate, "' is not a coordinate of the joint");
        }
        const XMLElement* fe = functionElement(ta, {"coordinates", "axis"});
        a.fn = fe ? function(cx, fe, what) : (used.empty() ? Fn::constant(0.0) : Fn::identity());
        if (a.fn.kind == Fn::Kind::Constant) a.coordinate.clear();
        joint.axes.push_back(a);
      }
      check(count == 6, cx.at(st), ": ", where, ": expected 6 TransformAxis (3 rotations, 3 translations), got ",
            count);
    } else if (joint.type == "PinJoint") {
      joint.axes = {axis(true, Z, coordinateAt(0))};
    } else if (joint.type == "SliderJoint") {
      joint.axes = {axis(false, X, coordinateAt(0))};
    } else if (joint.type == "UniversalJoint") {
      joint.axes = {axis(true, X, coordinateAt(0)), axis(true, Y, coordinateAt(1))};
    } else if (joint.type == "GimbalJoint" || joint.type == "BallJoint") {
      joint.axes = {axis(true, X, coordinateAt(0)), axis(true, Y, coordinateAt(1)), axis(true, Z, coordinateAt(2))};
    } else if (joint.type == "PlanarJoint") {
      joint.axes = {axis(true, Z, coordinateAt(0)), axis(false, X, coordinateAt(1)), axis(false, Y, coordinateAt(2))};
    } else if (joint.type == "FreeJoint") {
      joint.axes = {axis(true, X, coordinateAt(0)),  axis(true, Y, coordinateAt(1)),  axis(true, Z, coordinateAt(2)),
                    axis(false, X, coordinateAt(3)), axis(false, Y, coordinateAt(4)), axis(false, Z, coordinateAt(5))};
    } else if (joint.type == "WeldJoint") {
    } else {
      throw Error(cx.at(j), str(where, ": joint type <", joint.type,
                                "> is not supported (expected CustomJoint, PinJoint, SliderJoint, UniversalJoint, "
                                "GimbalJoint, BallJoint, PlanarJoint, FreeJoint or WeldJoint)"));
    }
    joints.push_back(std::move(joint));
  };
  if (v4) {
    const XMLElement* joint_set = child(child(model_element, "JointSet"), "objects");
    check(joint_set != nullptr, cx.at(model_element), ": <Model> has no <JointSet><objects>");
    for (const XMLElement* j = joint_set->FirstChildElement(); j; j = j->NextSiblingElement()) readJoint(j, "");
  } else {
    for (const XMLElement* b : body_elements) {
      const XMLElement* holder = child(b, "Joint");
      const XMLElement* j = holder ? holder->FirstChildElement() : nullptr;
      check(j != nullptr, cx.at(b), ": body '", name(b), "' has no <Joint>");
      readJoint(j, name(b));
    }
  }

  // Couplers.
  std::map<std::string, OsimCoupler> coupler_of;  // by dependent coordinate
  if (const XMLElement* cs = child(child(model_element, "ConstraintSet"), "objects")) {
    std::map<std::string, int> other;
    for (const XMLElement* c = cs->FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string tag = c->Name();
      if (tag != "CoordinateCouplerConstraint") {
        ++other[tag];
        continue;
      }
      const bool enforced = flag(cx, c, "isEnforced", !flag(cx, c, "isDisabled", false));
      const std::string where = "CoordinateCouplerConstraint '" + name(c) + "'";
      if (!enforced) {
        result.ignored.push_back(where + " (not enforced)");
        continue;
      }
      OsimCoupler k;
      k.name = name(c);
      k.dependent = text(c, "dependent_coordinate_name");
      std::istringstream names(text(c, "independent_coordinate_names"));
      std::vector<std::string> independent;
      for (std::string w; names >> w;) independent.push_back(w);
      check(independent.size() == 1, cx.at(c), ": ", where, ": ", independent.size(),
            " independent coordinates (only one is supported)");
      k.independent = independent[0];
      check(coordinate_index.count(k.dependent), cx.at(c), ": ", where, ": dependent coordinate '", k.dependent,
            "' does not exist");
      check(coordinate_index.count(k.independent), cx.at(c), ": ", where, ": independent coordinate '",
            k.independent, "' does not exist");
      check(k.dependent != k.independent, cx.at(c), ": ", where, ": a coordinate coupled to itself");
      const XMLElement* fe = functionElement(c, {"isEnforced", "isDisabled", "independent_coordinate_names",
                                                 "dependent_coordinate_name"});
      check(fe != nullptr, cx.at(c), ": ", where, ": no <coupled_coordinates_function>");
      k.function = function(cx, fe, where);
      check(coupler_of.emplace(k.dependent, k).second, cx.at(c), ": ", where, ": coordinate '", k.dependent,
            "' is coupled twice");
    }
    for (const auto& [tag, n] : other) result.ignored.push_back(str("ConstraintSet: ", n, " ", tag));
  }
  // Dependent -> (root independent coordinate, composed function), following chains of couplers.
  auto rootOf = [&](const std::string& dependent) {
    std::string c = dependent;
    Fn fn = Fn::identity();
    for (int depth = 0; coupler_of.count(c); ++depth) {
      check(depth < 64, path, "coordinate couplers form a cycle through '", dependent, "'");
      const OsimCoupler& k = coupler_of.at(c);
      try {
        fn = Fn::compose(fn, k.function);
      } catch (const Error& error) {
        throw Error(path, str("CoordinateCouplerConstraint '", k.name, "': ", error.what()));
      }
      c = k.independent;
    }
    return std::make_pair(c, fn);
  };

  // The model: independent coordinates in file order, then the bodies parent first.
  kinematics::Model<double>& model = result.model;
  std::map<std::string, int> mmc_coordinate;
  for (const CoordinateSpec& c : coordinates) {
    if (coupler_of.count(c.coordinate.name)) continue;
    try {
      mmc_coordinate[c.coordinate.name] = model.addCoordinate(c.coordinate);
    } catch (const Error& error) {
      throw Error(str(path, ": line ", c.line), error.what());
    }
  }
  std::map<std::string, int> joint_of_child;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointSpec& j = joints[i];
    check(body_index.count(j.child.body), str(path, ": line ", j.line), "joint '", j.name, "': child body '",
          j.child.body, "' does not exist");
    check(j.parent.body.empty() || body_index.count(j.parent.body), str(path, ": line ", j.line), "joint '", j.name,
          "': parent body '", j.parent.body, "' does not exist");
    const auto [existing, inserted] = joint_of_child.emplace(j.child.body, static_cast<int>(i));
    check(inserted, str(path, ": line ", j.line), "joint '", j.name, "': body '", j.child.body,
          "' already has joint '", joints[existing->second].name, "' (closed loops are not supported)");
  }
  for (const auto& [n, index] : body_index)
    check(joint_of_child.count(n), cx.at(body_elements[index]), ": body '", n, "' has no joint (expected one joint "
          "with it as the child)");
  std::vector<OsimBody> ordered_bodies;
  std::map<std::string, int> mmc_body;
  std::vector<bool> added(joints.size(), false);
  for (std::size_t pass = 0; pass <= joints.size() && mmc_body.size() < joints.size(); ++pass) {
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const JointSpec& js = joints[i];
      if (added[i] || (!js.parent.body.empty() && !mmc_body.count(js.parent.body))) continue;
      added[i] = true;
      kinematics::Joint<double> joint;
      joint.name = js.name;
      joint.parent = js.parent.body.empty() ? -1 : mmc_body[js.parent.body];
      joint.parent_from_joint =
          js.parent.body.empty() ? compose(result.world_from_ground, js.parent.body_from_frame) : js.parent.body_from_frame;
      joint.child_from_joint = js.child.body_from_frame;
      // Each axis: its coordinate (through couplers) and function.
      std::vector<kinematics::CustomAxis<double>> rotations, translations;
      for (const AxisSpec& a : js.axes) {
        kinematics::CustomAxis<double> axis;
        axis.axis = a.axis;
        axis.function = a.fn;
        if (!a.coordinate.empty()) {
          auto [root, coupling] = rootOf(a.coordinate);
          if (root != a.coordinate) {
            axis.never_scaled = a.fn.isIdentity();
            try {
              axis.function = Fn::compose(a.fn, coupling);
            } catch (const Error& error) {
              throw Error(str(path, ": line ", js.line), str("joint '", js.name, "' axis driven by coupled coordinate '",
                                                            a.coordinate, "': ", error.what()));
            }
          }
          axis.coordinate = mmc_coordinate.at(root);
        }
        (a.rotation ? rotations : translations).push_back(axis);
      }
      const bool pin_like = translations.empty() && rotations.size() == 1 && js.type != "CustomJoint";
      const bool slider_like = rotations.empty() && translations.size() == 1 && js.type != "CustomJoint";
      if (js.type == "WeldJoint") {
        joint.type = kinematics::JointType::Fixed;
      } else if (pin_like || slider_like) {
        const auto& a = pin_like ? rotations[0] : translations[0];
        joint.type = pin_like ? kinematics::JointType::Revolute : kinematics::JointType::Prismatic;
        joint.axis = a.axis;
        joint.coordinate = a.coordinate;
        joint.motion_function = a.function;
        check(a.coordinate >= 0, str(path, ": line ", js.line), "joint '", js.name, "' has no coordinate");
      } else {
        joint.type = kinematics::JointType::Custom;
        for (std::size_t k = 0; k < 3; ++k) {
          if (k < rotations.size()) joint.rotations[k] = rotations[k];
          if (k < translations.size()) joint.translations[k] = translations[k];
        }
      }
      try {
        mmc_body[js.child.body] = model.addBody(js.child.body, joint);
      } catch (const Error& error) {
        throw Error(str(path, ": line ", js.line), error.what());
      }
      ordered_bodies.push_back(result.bodies[body_index[js.child.body]]);
    }
  }
  check(mmc_body.size() == joints.size(), path, "the joints do not form a tree from the ground (",
        joints.size() - mmc_body.size(), " bodies are not connected to it)");
  result.bodies = std::move(ordered_bodies);
  for (int b = 0; b < model.numBodies(); ++b) model.setScaleGroup(model.bodyName(b), {b});
  for (const auto& [dependent, k] : coupler_of) result.couplers.push_back(k);

  // Markers.
  if (const XMLElement* ms = child(child(model_element, "MarkerSet"), "objects")) {
    for (const XMLElement* mk = ms->FirstChildElement("Marker"); mk; mk = mk->NextSiblingElement("Marker")) {
      const std::string n = name(mk);
      const std::string where = "marker '" + n + "'";
      check(!n.empty(), cx.at(mk), ": a <Marker> without a name");
      std::string frame_path = text(mk, "socket_parent_frame");
      if (frame_path.empty()) frame_path = text(mk, "body");
      check(!frame_path.empty(), cx.at(mk), ": ", where, ": no <socket_parent_frame> (or 3.x <body>)");
      const Frame frame = resolve(frame_path, nullptr, mk, 0);
      check(!frame.body.empty(), cx.at(mk), ": ", where, ": markers on the ground are not supported");
      kinematics::Marker<double> marker;
      marker.name = n;
      marker.body = mmc_body.at(frame.body);
      marker.offset = frame.body_from_frame.t +
                      frame.body_from_frame.R * vec3(cx, mk, "location", where + " location");
      marker.kind = flag(cx, mk, "fixed", false) ? kinematics::MarkerKind::Anatomical
                                                 : kinematics::MarkerKind::Tracking;
      try {
        model.addMarker(marker);
      } catch (const Error& error) {
        throw Error(cx.at(mk), error.what());
      }
    }
  }

  // What is not kinematics, by kind.
  auto countChildren = [&](const XMLElement* holder, const std::string& set_name) {
    if (!holder) return;
    std::map<std::string, int> kinds;
    for (const XMLElement* e = holder->FirstChildElement(); e; e = e->NextSiblingElement()) ++kinds[e->Name()];
    for (const auto& [kind, n] : kinds) result.ignored.push_back(str(set_name, ": ", n, " ", kind));
  };
  for (const char* set : {"ForceSet", "ControllerSet", "ContactGeometrySet", "ProbeSet", "ComponentSet"})
    countChildren(child(child(model_element, set), "objects"), set);
  countChildren(child(model_element, "components"), "components");
  int wraps = 0, geometry = 0;
  for (const XMLElement* b : body_elements) {
    if (const XMLElement* w = child(child(b, "WrapObjectSet"), "objects"))
      for (const XMLElement* e = w->FirstChildElement(); e; e = e->NextSiblingElement()) ++wraps;
    if (const XMLElement* g = child(b, "attached_geometry"))
      for (const XMLElement* e = g->FirstChildElement(); e; e = e->NextSiblingElement()) ++geometry;
  }
  if (wraps) result.ignored.push_back(str("bodies: ", wraps, " wrap objects"));
  if (geometry) result.ignored.push_back(str("bodies: ", geometry, " attached geometries"));
  return result;
}

namespace detail::osim {

inline std::string formatNumbers(const std::vector<double>& v) {
  std::string out;
  char buffer[40];
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::snprintf(buffer, sizeof(buffer), "%.17g", v[i]);
    if (i) out += ' ';
    out += buffer;
  }
  return out;
}

inline void setNumbers(tinyxml2::XMLElement* e, const std::vector<double>& v) { e->SetText(formatNumbers(v).c_str()); }

inline void scaleVector(const Context& cx, tinyxml2::XMLElement* e, const Vec3& s, const std::string& what) {
  if (!e) return;
  const std::vector<double> v = numbers(cx, e, 3, what);
  setNumbers(e, {v[0] * s.x(), v[1] * s.y(), v[2] * s.z()});
}

}  // namespace detail::osim

/// Writes `source` (an OpenSim 4 .osim, the file `model` was read from) to `out` scaled and with the markers placed
/// as `subject` (scales and marker offsets of `model`'s scale groups and markers, e.g. from fit::fitSubject) says,
/// the way OpenSim's ScaleTool scales a model: every offset frame's translation by the factors of the body it is
/// attached to, every custom-joint translation that is not the identity of a coordinate wrapped in (or folded into)
/// a MultiplierFunction of |axis| . parent factors, mass centres and attached meshes' scale_factors by their body's
/// factors; each marker's location = its fitted offset scaled by its body's factors, on its body. Masses and
/// inertias are left as they are (ScaleTool's mass scaling needs a target mass). Re-reading `out` gives the fitted
/// model with unit scales (checked by the tests to 1e-9 m). Written to a temporary file, then renamed.
inline void writeScaledOsim(const std::string& source, const kinematics::Model<double>& model, const Subject& subject,
                            const std::string& out) {
  using namespace detail::osim;
  using tinyxml2::XMLElement;
  Context cx{source};
  subject.validate();
  tinyxml2::XMLDocument doc;
  check(doc.LoadFile(source.c_str()) == tinyxml2::XML_SUCCESS, source, "cannot read the file as XML (line ",
        doc.ErrorLineNum(), ")");
  XMLElement* document = doc.FirstChildElement("OpenSimDocument");
  XMLElement* model_element = document ? document->FirstChildElement("Model") : nullptr;
  check(model_element != nullptr, source, "expected <OpenSimDocument><Model>");
  check(document->IntAttribute("Version", 0) >= 40000 && model_element->FirstChildElement("JointSet"), source,
        "writing a scaled model needs an OpenSim 4 file (Version 40000 or later)");
  auto scaleOf = [&](const std::string& body) -> Vec3 {
    const int b = model.findBody(body);
    if (b < 0) return Vec3::Ones();
    const int g = model.scaleGroup(b);
    if (g < 0) return Vec3::Ones();
    const int sg = subject.findScaleGroup(model.scaleGroupName(g));
    check(sg >= 0, out, "the subject has no scale group '", model.scaleGroupName(g), "'");
    return subject.group_scales.col(sg);
  };
  auto leaf = [](std::string p) {
    const auto slash = p.find_last_of('/');
    return slash == std::string::npos ? p : p.substr(slash + 1);
  };
  // The body an offset frame hangs from: follow socket_parent through the joint's own frames.
  auto baseBody = [&](const XMLElement* frames, std::string frame_path) {
    for (int depth = 0; depth < 32; ++depth) {
      const std::string name = leaf(frame_path);
      const XMLElement* next = nullptr;
      if (frames)
        for (const XMLElement* f = frames->FirstChildElement(); f; f = f->NextSiblingElement())
          if (detail::osim::name(f) == name) next = f;
      if (!next) return name;
      frame_path = text(next, "socket_parent");
    }
    throw Error(source, "offset frames nested more than 32 deep");
  };
  // Bodies: mass centres, meshes and offset frames on them.
  XMLElement* bodies = model_element->FirstChildElement("BodySet")->FirstChildElement("objects");
  std::function<void(XMLElement*, const Vec3&, const std::string&)> scaleMeshes = [&](XMLElement* e, const Vec3& s,
                                                                                       const std::string& body) {
    for (XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
      if (std::string(c->Name()) == "Mesh") scaleVector(cx, c->FirstChildElement("scale_factors"), s, "body '" + body + "' mesh");
      scaleMeshes(c, s, body);
    }
  };
  for (XMLElement* b = bodies ? bodies->FirstChildElement("Body") : nullptr; b; b = b->NextSiblingElement("Body")) {
    const std::string n = name(b);
    const Vec3 s = scaleOf(n);
    scaleVector(cx, b->FirstChildElement("mass_center"), s, "body '" + n + "' mass_center");
    scaleMeshes(b, s, n);
    if (XMLElement* comps = b->FirstChildElement("components"))
      for (XMLElement* f = comps->FirstChildElement("PhysicalOffsetFrame"); f;
           f = f->NextSiblingElement("PhysicalOffsetFrame")) {
        const std::string base = text(f, "socket_parent").empty() ? n : leaf(text(f, "socket_parent"));
        scaleVector(cx, f->FirstChildElement("translation"), base == ".." ? s : scaleOf(base == "" ? n : base),
                    "frame '" + name(f) + "' translation");
      }
  }
  // Joints: offset frames by their base body's factors; custom translations by the parent's.
  XMLElement* joints = model_element->FirstChildElement("JointSet")->FirstChildElement("objects");
  for (XMLElement* j = joints ? joints->FirstChildElement() : nullptr; j; j = j->NextSiblingElement()) {
    XMLElement* frames = j->FirstChildElement("frames");
    if (frames)
      for (XMLElement* f = frames->FirstChildElement("PhysicalOffsetFrame"); f;
           f = f->NextSiblingElement("PhysicalOffsetFrame"))
        scaleVector(cx, f->FirstChildElement("translation"), scaleOf(baseBody(frames, text(f, "socket_parent"))),
                    "frame '" + name(f) + "' translation");
    XMLElement* st = j->FirstChildElement("SpatialTransform");
    if (!st) continue;
    const Vec3 s = scaleOf(baseBody(frames, text(j, "socket_parent_frame")));
    if (s == Vec3::Ones()) continue;
    int index = 0;
    for (XMLElement* ta = st->FirstChildElement("TransformAxis"); ta; ta = ta->NextSiblingElement("TransformAxis"), ++index) {
      if (index < 3) continue;
      XMLElement* fe = const_cast<XMLElement*>(functionElement(ta, {"coordinates", "axis"}));
      if (!fe) continue;
      const std::string tag = fe->Name();
      if (tag == "LinearFunction") {
        const XMLElement* c = fe->FirstChildElement("coefficients");
        const std::vector<double> k = c ? numbers(cx, c, 2, "joint '" + name(j) + "'") : std::vector<double>{1.0, 0.0};
        if (k[0] == 1.0 && k[1] == 0.0) continue;  // a degree of freedom
      }
      const std::vector<double> a = numbers(cx, ta->FirstChildElement("axis"), 3, "joint '" + name(j) + "' axis");
      Vec3 axis(a[0], a[1], a[2]);
      axis.normalize();
      const double factor = std::abs(axis.x()) * s.x() + std::abs(axis.y()) * s.y() + std::abs(axis.z()) * s.z();
      if (tag == "MultiplierFunction") {
        XMLElement* scale = fe->FirstChildElement("scale");
        const double old = scale ? numbers(cx, scale, 1, "joint '" + name(j) + "' MultiplierFunction")[0] : 1.0;
        if (!scale) scale = fe->InsertNewChildElement("scale");
        setNumbers(scale, {old * factor});
        continue;
      }
      XMLElement* wrapper = doc.NewElement("MultiplierFunction");
      wrapper->SetAttribute("name", "function");
      XMLElement* inner = wrapper->InsertNewChildElement("function");
      ta->InsertAfterChild(fe, wrapper);
      inner->InsertEndChild(fe);  // moves the original function inside
      setNumbers(wrapper->InsertNewChildElement("scale"), {factor});
    }
  }
  // Markers: the fitted offsets, scaled, on their bodies.
  std::set<std::string> written;
  XMLElement* marker_set = model_element->FirstChildElement("MarkerSet");
  if (!marker_set) marker_set = model_element->InsertNewChildElement("MarkerSet");
  XMLElement* markers = marker_set->FirstChildElement("objects");
  if (!markers) markers = marker_set->InsertNewChildElement("objects");
  auto place = [&](XMLElement* mk, int m) {
    const int body = model.marker(m).body;
    const int sm = subject.findMarker(model.marker(m).name);
    const Vec3 offset = sm >= 0 ? Vec3(subject.marker_offsets.col(sm)) : model.marker(m).offset;
    const Vec3 location = offset.cwiseProduct(scaleOf(model.bodyName(body)));
    XMLElement* parent = mk->FirstChildElement("socket_parent_frame");
    if (!parent) parent = mk->InsertNewChildElement("socket_parent_frame");
    parent->SetText(("/bodyset/" + model.bodyName(body)).c_str());
    XMLElement* loc = mk->FirstChildElement("location");
    if (!loc) loc = mk->InsertNewChildElement("location");
    setNumbers(loc, {location.x(), location.y(), location.z()});
  };
  for (XMLElement* mk = markers->FirstChildElement("Marker"); mk; mk = mk->NextSiblingElement("Marker")) {
    const int m = model.findMarker(name(mk));
    if (m < 0) continue;
    place(mk, m);
    written.insert(name(mk));
  }
  for (int m = 0; m < model.numMarkers(); ++m) {
    if (written.count(model.marker(m).name)) continue;
    XMLElement* mk = markers->InsertNewChildElement("Marker");
    mk->SetAttribute("name", model.marker(m).name.c_str());
    place(mk, m);
    mk->InsertNewChildElement("fixed")->SetText(model.marker(m).kind == kinematics::MarkerKind::Anatomical ? "true"
                                                                                                           : "false");
  }
  model_element->SetAttribute("name", (name(model_element) + "_scaled_by_mmc").c_str());
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  writeFileAtomically(out, std::string(printer.CStr()));
}

}  // namespace mmc::io
