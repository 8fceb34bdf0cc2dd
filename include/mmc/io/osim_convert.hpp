// An OpenSim model (.osim) as mmc's model files: URDF + sidecar + marker set (urdf_writer.hpp), with what those
// cannot hold said in words and, for scaling, measured.
#pragma once

#include <mmc/io/osim.hpp>
#include <mmc/io/urdf.hpp>
#include <mmc/io/urdf_writer.hpp>
#include <mmc/kinematics/forward_kinematics.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <system_error>
#include <string>
#include <vector>

namespace mmc::io {

/// How far a converted model (URDF + sidecar + marker set, loaded) is from the OpenSim model it came from, at
/// random poses within the coordinate ranges (clipped to +-2): every marker and every OpenSim body origin (the
/// point -p_BM of a moved link), and every body's orientation. Unscaled they should agree to rounding; scaled by
/// the same random factors per body (uniform in [1 - spread, 1 + spread] per axis), OpenSim's ScaleTool semantics
/// (readOsim's model) and mmc's URDF semantics differ where the URDF cannot follow OpenSim (see convertOsimFiles).
struct ConversionCheck {
  int poses = 0;
  double marker = 0.0;        ///< unscaled, worst point distance (m)
  double rotation = 0.0;      ///< unscaled, worst |R_urdf - R_osim| entry
  double scale_spread = 0.15;
  double scaled_worst = 0.0;  ///< scaled, worst point distance (m)
  double scaled_median = 0.0; ///< scaled, median over poses of the per-pose worst point distance (m)
  std::string scaled_worst_point;  ///< where the scaled worst is ("marker RHeel", "body toes_r origin")
  double scaled_marker_worst = 0.0;  ///< scaled, worst marker distance alone (m)
};

inline ConversionCheck checkConversion(const OsimModel& osim, const kinematics::Model<double>& converted,
                                       const std::vector<MovedOrigin>& moved, int poses = 20,
                                       double scale_spread = 0.15, unsigned seed = 7) {
  const kinematics::Model<double>& m = osim.model;
  const char* where = "checkConversion";
  std::vector<int> coordinate(m.numCoordinates()), body(m.numBodies()), marker(m.numMarkers());
  for (int c = 0; c < m.numCoordinates(); ++c) {
    coordinate[c] = converted.findCoordinate(m.coordinate(c).name);
    check(coordinate[c] >= 0, where, "the converted model has no coordinate '", m.coordinate(c).name, "'");
  }
  std::vector<Eigen::Vector3d> shift(m.numBodies(), Eigen::Vector3d::Zero());
  for (int b = 0; b < m.numBodies(); ++b) {
    body[b] = converted.findBody(m.bodyName(b));
    check(body[b] >= 0, where, "the converted model has no body '", m.bodyName(b), "'");
    for (const MovedOrigin& o : moved)
      if (o.body == m.bodyName(b)) shift[b] = o.shift;
  }
  for (int k = 0; k < m.numMarkers(); ++k) {
    marker[k] = converted.findMarker(m.marker(k).name);
    check(marker[k] >= 0, where, "the converted model has no marker '", m.marker(k).name, "'");
  }
  kinematics::Data<double> d_osim(m), d_urdf(converted);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ConversionCheck result;
  result.poses = poses;
  result.scale_spread = scale_spread;
  std::vector<double> per_pose;
  for (int trial = 0; trial < 2 * poses; ++trial) {
    const bool scaled = trial >= poses;
    Eigen::VectorXd q = m.defaultCoordinates(), qu = converted.defaultCoordinates();
    for (int c = 0; c < m.numCoordinates(); ++c) {
      const double lo = std::max(m.coordinate(c).lower, -2.0), hi = std::min(m.coordinate(c).upper, 2.0);
      q[c] = lo + (hi - lo) * u(rng);
      qu[coordinate[c]] = q[c];
    }
    Eigen::VectorXd s = Eigen::VectorXd::Ones(3 * m.numScaleGroups()), su = Eigen::VectorXd::Ones(
                                                                            3 * converted.numScaleGroups());
    std::vector<Eigen::Vector3d> factor(m.numBodies(), Eigen::Vector3d::Ones());
    if (scaled)
      for (int b = 0; b < m.numBodies(); ++b) {
        for (int k = 0; k < 3; ++k) factor[b][k] = 1.0 - scale_spread + 2.0 * scale_spread * u(rng);
        if (m.scaleGroup(b) >= 0) s.segment<3>(3 * m.scaleGroup(b)) = factor[b];
        if (converted.scaleGroup(body[b]) >= 0) su.segment<3>(3 * converted.scaleGroup(body[b])) = factor[b];
      }
    kinematics::computeMarkers(m, d_osim, q.data(), s.data());
    kinematics::computeMarkers(converted, d_urdf, qu.data(), su.data());
    double worst = 0.0;
    std::string worst_point;
    auto compare = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::string& what) {
      const double e = (a - b).norm();
      if (e > worst) worst = e, worst_point = what;
    };
    for (int k = 0; k < m.numMarkers(); ++k)
      compare(d_osim.marker_positions.col(k), d_urdf.marker_positions.col(marker[k]), "marker " + m.marker(k).name);
    if (scaled) result.scaled_marker_worst = std::max(result.scaled_marker_worst, worst);
    for (int b = 0; b < m.numBodies(); ++b) {
      compare(d_osim.world_from_body[b].t, d_urdf.world_from_body[body[b]] * Eigen::Vector3d(-shift[b].cwiseProduct(factor[b])),
              "body " + m.bodyName(b) + " origin");
      if (!scaled)
        result.rotation = std::max(
            result.rotation, (d_osim.world_from_body[b].R - d_urdf.world_from_body[body[b]].R).cwiseAbs().maxCoeff());
    }
    if (!scaled) {
      result.marker = std::max(result.marker, worst);
    } else {
      per_pose.push_back(worst);
      if (worst >= result.scaled_worst) result.scaled_worst = worst, result.scaled_worst_point = worst_point;
    }
  }
  if (!per_pose.empty()) {
    std::sort(per_pose.begin(), per_pose.end());
    result.scaled_median = per_pose[per_pose.size() / 2];
  }
  return result;
}

/// What convertOsimFiles() wrote and said.
struct OsimConversion {
  ModelFilePaths paths;
  UrdfExport files;
  std::vector<std::string> notes;  ///< what the URDF + sidecar cannot hold (also the sidecar's opening comments)
  ConversionCheck check;           ///< the written files loaded back against readOsim
  int couplers = 0;
};

namespace detail::osim_convert {

inline std::string millimetres(double metres) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.2f", metres * 1000.0);
  return buffer;
}

inline std::string joinList(const std::vector<std::string>& items, std::size_t at_most = 1000) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < at_most; ++i) out += (i ? ", " : "") + items[i];
  if (items.size() > at_most) out += str(", ... (", items.size() - at_most, " more)");
  return out;
}

}  // namespace detail::osim_convert

/// The file name convertOsimFiles() uses by default: the .osim's stem, with characters other than letters, digits,
/// '_', '-' and '.' replaced by '_'.
inline std::string convertedModelName(const std::string& osim_path) {
  std::string name = std::filesystem::path(osim_path).stem().string();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
  return name.empty() ? "model" : name;
}

/// Reads `osim_path` (readOsim: Z-up), writes <name>.urdf, <name>.toml (sidecar) and markers_<name>.toml into
/// `folder` (urdfFromModel, writeModelFiles; each file written to a temporary file and renamed) and says what they
/// cannot hold, in OsimConversion::notes and in the sidecar's opening comments:
/// - the bodies whose origin moved to the joint centre (URDF has no child offset) and by how much;
/// - OpenSim's scaling semantics: the child offsets scale with the child's factors in OpenSim; mmc scales a link
///   about its own origin, which for a moved origin (the joint centre) is the same thing; but mmc does not scale
///   prismatic joints (the custom-joint translations that are functions: knee splines) nor placements inside a
///   chain, where OpenSim scales them by |axis| . parent factors: measured by checkConversion at 0.85-1.15;
/// - the coordinate couplers, eliminated (the dependent coordinate is no coordinate of the URDF: its axes are mimic
///   joints of the independent one);
/// - clamped flags (no such thing in URDF or the sidecar);
/// - the mimic joints' linear fits (exact in [couplings]);
/// - what readOsim ignored (forces, muscles, geometry, ...).
/// The URDF is parsed back with urdfdom (loadUrdf, from a scratch copy in `folder`) and the sidecar and markers
/// applied; checkConversion's unscaled figures must be rounding (else an mmc::Error: a bug) before any file is
/// written. mmc::Error naming the file on bad input.
inline OsimConversion convertOsimFiles(const std::string& osim_path, const std::string& folder,
                                       std::string name = "") {
  using namespace detail::osim_convert;
  const OsimModel osim = readOsim(osim_path);
  if (name.empty()) name = convertedModelName(osim_path);
  std::vector<BodyInertial> inertials;
  for (const OsimBody& b : osim.bodies) inertials.push_back({b.mass, b.mass_center, b.inertia});
  OsimConversion out;
  out.files = urdfFromModel(osim.model, inertials, name);
  out.couplers = static_cast<int>(osim.couplers.size());
  const kinematics::Model<double>& m = osim.model;
  std::vector<std::string>& notes = out.notes;
  const std::string model_name = osim.name.empty() ? name : osim.name;
  notes.push_back(str("Converted by mmc convert from ", std::filesystem::path(osim_path).filename().string(),
                      " (OpenSim model '", model_name, "', version ", osim.version, "): ", m.numBodies(), " bodies, ",
                      m.numCoordinates(), " coordinates, ", m.numMarkers(), " markers; URDF ", out.files.links,
                      " links (", out.files.massless_links, " massless), ", out.files.joints, " joints (",
                      out.files.mimic_joints, " mimic). World Z up (OpenSim's Y-up ground turned by Rx(+90 deg)."));
  // Moved origins.
  if (!out.files.moved.empty()) {
    std::vector<std::string> items;
    for (const MovedOrigin& o : out.files.moved)
      items.push_back(str(o.body, " ", millimetres(o.shift.norm()), " mm"));
    notes.push_back(str("Link origin at the joint centre (URDF has no child offset; OpenSim's p_BM), axes kept, ",
                        "markers, mass centre and child joints re-expressed: ", joinList(items), "."));
  }
  // Scaling.
  std::vector<std::string> scaled_axes;
  for (int b = 0; b < m.numBodies(); ++b) {
    const kinematics::Joint<double>& j = m.joint(b);
    if (!j.isCustom() || j.parent < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const auto& a = j.translations[k];
      if (!a.scales()) continue;
      if (a.coordinate < 0) continue;  // a constant: in the placement, scaled with the parent
      const auto& c = m.coordinate(a.coordinate);
      const double reference = a.function.evaluate(std::min(std::max(0.0, c.lower), c.upper));
      const auto [lo, hi] = detail::urdf_writer::fitRange(c);
      double largest = 0.0;
      for (int i = 0; i <= 100; ++i)
        largest = std::max(largest, std::abs(a.function.evaluate(lo + (hi - lo) * i / 100.0) - reference));
      if (largest > 0.0)
        scaled_axes.push_back(str(j.name, " translation", k + 1, " (", millimetres(largest), " mm)"));
    }
  }
  notes.push_back(str(
      "Scaling: OpenSim scales a child offset with the child's factors and mmc scales a link about its own origin: ",
      "for a moved origin (the joint centre) that is the same. Not the same: OpenSim scales custom-joint translations ",
      "that are functions or constants by |axis| . parent factors; here their value at the zero pose is in the ",
      "joint's placement (scaled component-wise with the parent: the same when the axis is a parent axis) and the ",
      "joints move by the rest, which mmc does not scale (prismatic mimic joints), so that part keeps its unscaled ",
      "size (its largest excursion)",
      scaled_axes.empty() ? std::string(": none in this model.") : ": " + joinList(scaled_axes, 12) + "."));
  // Couplers.
  if (!osim.couplers.empty()) {
    std::vector<std::string> items;
    for (const OsimCoupler& k : osim.couplers)
      items.push_back(str(k.dependent, " = ", kinematics::AxisFunction<double>::kindName(k.function.kind), "(",
                          k.independent, ")"));
    notes.push_back(str(osim.couplers.size(), " CoordinateCouplerConstraints eliminated: the dependent coordinates ",
                        "are not coordinates here; the axes they drove are mimic joints of the independent one (",
                        joinList(items, 8), ")."));
  }
  // Mimic fits.
  if (!out.files.mimics.empty()) {
    std::vector<std::string> items;
    for (const MimicFit& f : out.files.mimics)
      items.push_back(str(f.joint, " ", f.kind, " ~ ", detail::urdf_writer::number(f.multiplier), " ",
                          f.coordinate, (f.offset == 0.0 ? std::string() : " + " + detail::urdf_writer::number(f.offset)),
                          " (max error ",
                          f.rotation ? str(detail::urdf_writer::number(std::round(f.max_error * 180.0 / M_PI * 1000) / 1000), " deg")
                                     : str(millimetres(f.max_error), " mm"),
                          ")"));
    notes.push_back(str(out.files.mimics.size(), " axes are non-linear functions of a coordinate: the URDF has the ",
                        "least-squares line over the coordinate's range as <mimic> (through 0 where f(0) = 0), the ",
                        "sidecar's [couplings] the exact function (mmc uses it): ", joinList(items, 8), "."));
  }
  // Clamped.
  std::vector<std::string> clamped;
  for (const auto& c : m.coordinates())
    if (c.clamped) clamped.push_back(c.name);
  if (!clamped.empty())
    notes.push_back(str("clamped (a hard range in OpenSim) on ", clamped.size(), " coordinates, not held: URDF limits ",
                        "are the ranges, mmc fits with them as soft limits (", joinList(clamped, 8), ")."));
  for (const std::string& note : out.files.notes) notes.push_back(note + ".");
  if (!osim.ignored.empty())
    notes.push_back(str("Not kinematics, not converted: ", joinList(osim.ignored), "."));

  // The URDF back through urdfdom, the sidecar and markers applied: the check.
  // (From a scratch copy in the folder, removed again, so that a failed check leaves no output behind.)
  out.paths = modelFilePaths(folder, name);
  check(std::filesystem::is_directory(folder), folder, "not a folder (create it first)");
  const std::filesystem::path scratch = std::filesystem::path(folder) / ("." + name + ".check.urdf");
  writeFileAtomically(scratch, out.files.urdf);
  kinematics::Model<double> loaded;
  try {
    loaded = loadUrdf(scratch.string());
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(scratch, ignored);
    throw;
  }
  std::error_code ignored;
  std::filesystem::remove(scratch, ignored);
  applyModelConfig(loaded, out.files.config, out.paths.sidecar);
  if (!out.files.markers.markers.empty()) applyMarkerSet(loaded, out.files.markers, out.paths.markers);
  out.check = checkConversion(osim, loaded, out.files.moved);
  check(out.check.marker < 1e-9 && out.check.rotation < 1e-9, osim_path, "the converted model differs from the ",
        ".osim by ", out.check.marker, " m / ", out.check.rotation, " unscaled (a bug in the URDF writer)");
  notes.push_back(str("Measured (", out.check.poses, " random poses): unscaled the URDF + sidecar reproduce every ",
                      "marker and body origin to ", out.check.marker, " m and every body orientation to ",
                      out.check.rotation, "; with per-body factors uniform in 0.85-1.15 they differ from OpenSim's ",
                      "scaling by up to ", millimetres(out.check.scaled_worst), " mm (",
                      out.check.scaled_worst_point.empty() ? "-" : out.check.scaled_worst_point, "; median of the ",
                      "per-pose worst ", millimetres(out.check.scaled_median), " mm; ",
                      m.numMarkers() == 0 ? std::string("the model has no markers")
                                          : "markers alone up to " + millimetres(out.check.scaled_marker_worst) + " mm",
                      ")."));
  out.files.config.source = notes.front();
  out.paths = writeModelFiles(out.files, folder, notes);
  return out;
}

}  // namespace mmc::io
