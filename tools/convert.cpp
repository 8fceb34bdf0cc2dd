// `mmc convert`: files of other tools to the files mmc and OpenSim read. The input's extension chooses the
// conversion, one function per kind of input with its own options (convertC3d: a C3D file's markers to a .trc and
// its force platforms to a .mot; convertOsim: an OpenSim model to mmc's URDF, sidecar and marker set).
#include "commands.hpp"

#include <mmc/io/c3d.hpp>
#include <mmc/io/osim_convert.hpp>
#include <mmc/io/trc.hpp>

#include <CLI/CLI.hpp>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace mmc::tools {
namespace {

struct InputKind {
  const char* extension;  ///< lower case, with the dot
  const char* description;
  CommandFunction run;
};

/// The kinds of input `mmc convert` knows, by extension.
const std::vector<InputKind>& inputKinds() {
  static const std::vector<InputKind> kinds = {
      {".c3d", "motion capture: markers -> .trc (--out), force platforms -> .mot (--forces)", convertC3d},
      {".osim", "OpenSim model -> URDF, model sidecar and marker set in the folder --out", convertOsim},
  };
  return kinds;
}

std::string lowerExtension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

std::string scientific(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.1e", value);
  return buffer;
}

std::string percent(std::size_t part, std::size_t whole) {
  return whole == 0 ? "0" : formatFixed(100.0 * static_cast<double>(part) / static_cast<double>(whole), 1);
}

}  // namespace

int runConvert(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string program = argc > 0 ? argv[0] : "mmc convert";
  const auto usage = [&](std::ostream& os) {
    os << "usage: " << program << " INPUT [options]\n\nThe input's extension chooses the conversion:\n";
    for (const InputKind& kind : inputKinds()) os << "  " << kind.extension << "  " << kind.description << "\n";
    os << "'" << program << " INPUT --help' lists that kind's options.\n";
  };
  if (argc < 2 || argv[1][0] == '-') {
    const bool help = argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h");
    usage(help ? out : err);
    return help ? 0 : 2;
  }
  const std::string extension = lowerExtension(argv[1]);
  for (const InputKind& kind : inputKinds())
    if (extension == kind.extension) return kind.run(argc, argv, out, err);
  std::string known;
  for (const InputKind& kind : inputKinds()) known += (known.empty() ? "" : ", ") + std::string(kind.extension);
  err << program << ": " << argv[1] << ": cannot convert a file of kind '" << extension << "' (expected " << known
      << ")\n";
  return 2;
}

int convertC3d(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string program = argc > 0 ? argv[0] : "mmc convert";
  CLI::App app{"Convert a C3D file: its markers to an OpenSim .trc, its force platforms to a .mot", program};
  std::string input, output, forces, units = "mm", axes = "world", point = "centre";
  app.add_option("input", input, "the .c3d file")->required();
  app.add_option("--out,-o", output, "output .trc of the markers (invalid samples are empty fields)")->required();
  app.add_option("--forces", forces,
                 "also write the force platforms (types 2 and 4) as a .mot in OpenSim's layout: time, then per "
                 "platform k fk_1..3 (N), pk_1..3, mk_1..3");
  app.add_option("--force-point", point,
                 "centre: each force at its plate's centre with the moment about it (OpenSim's default); cop: at "
                 "the centre of pressure with the free moment")
      ->check(CLI::IsMember({"centre", "cop"}))
      ->capture_default_str();
  app.add_option("--units", units,
                 "length unit of the .trc and of the forces' points and moments (mm: N mm, as OpenSim writes "
                 "C3D files in mm; m: N m)")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  app.add_option("--axes", axes, "world: the C3D file's lab frame as it is; opensim: rotated to Y up")
      ->check(CLI::IsMember({"world", "opensim"}))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors(program, err, [&] {
    const io::C3dFile c3d = io::readC3d(input);
    const std::size_t samples = c3d.markers.xyz.size() / 3;
    const std::size_t invalid = c3d.invalidMarkerSamples();
    const char* processor = c3d.processor == io::C3dProcessor::kIntel ? "Intel"
                            : c3d.processor == io::C3dProcessor::kDec ? "DEC"
                                                                       : "MIPS";
    out << input << ": " << processor << ", " << (c3d.float_storage ? "float" : "integer") << " storage; "
        << c3d.markers.numMarkers() << " markers, " << c3d.frames << " frames at "
        << io::detail::shortestNumber(c3d.point_rate) << " Hz (first frame " << c3d.first_frame << "), "
        << c3d.point_units << "; " << invalid << " of " << samples << " marker samples invalid (" << percent(invalid, samples)
        << " %)\n";
    if (!c3d.other_points.labels.empty())
      out << "  " << c3d.other_points.labels.size() << " other points (model angles, forces, moments, powers) not written\n";
    out << "  " << c3d.analog.numChannels() << " analog channels at " << io::detail::shortestNumber(c3d.analog.rate)
        << " Hz; " << c3d.platforms.size() << " force platforms";
    for (std::size_t k = 0; k < c3d.platforms.size(); ++k) {
      const io::C3dForcePlatform& plate = c3d.platforms[k];
      out << (k == 0 ? ": " : ", ") << k + 1 << " type " << plate.type;
      if (!plate.not_computed.empty()) out << " (no forces: " << plate.not_computed << ")";
    }
    out << "\n";

    io::TrcWriteOptions trc;
    trc.units = units == "m" ? io::TrcUnits::kMetres : io::TrcUnits::kMillimetres;
    trc.axes = axes == "opensim" ? io::TrcAxes::kOpenSimYUp : io::TrcAxes::kWorld;
    io::writeTrc(output, c3d.markers, trc);  // times from 0 at the first stored frame, as OpenSim's C3DFileAdapter
    const std::string frame = axes == "opensim" ? "OpenSim Y up" : "the C3D lab frame";
    out << "Wrote " << output << " (" << units << ", " << frame << ")\n";
    if (!forces.empty()) {
      io::C3dForcesOptions options;
      options.units = trc.units;
      options.axes = trc.axes;
      options.point = point == "cop" ? io::C3dForcePoint::kCentreOfPressure : io::C3dForcePoint::kPlateCentre;
      io::writeForcesMot(forces, c3d, options);
      std::size_t undefined = 0, written = 0;
      for (const io::C3dForcePlatform& plate : c3d.platforms) {
        if (!plate.not_computed.empty()) continue;
        ++written;
        for (const Eigen::Vector3d& cop : plate.cop) undefined += !cop.allFinite();
      }
      out << "Wrote " << forces << " (" << written << " platforms, " << c3d.analog.samples << " samples at "
          << io::detail::shortestNumber(c3d.analog.rate) << " Hz, "
          << (point == "cop" ? "at the centres of pressure, free moments" : "at the plate centres") << "; N, "
          << units << ", N " << units << ", " << frame << ")\n";
      if (point == "cop" && undefined > 0)
        out << "  " << undefined << " samples have no centre of pressure (F_z = 0): written as NaN\n";
    }
    return 0;
  });
}

int convertOsim(int argc, char** argv, std::ostream& out, std::ostream& err) {
  const std::string program = argc > 0 ? argv[0] : "mmc convert";
  CLI::App app{"Convert an OpenSim model (.osim) to mmc's URDF, model sidecar and marker set", program};
  std::string input, folder, name;
  app.add_option("input", input, "the .osim file (OpenSim 4.x or 3.x)")->required();
  app.add_option("--out,-o", folder, "the folder to write NAME.urdf, NAME.toml and markers_NAME.toml into (created "
                                     "when missing)")->required();
  app.add_option("--name", name, "the files' name (default: the .osim's stem)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  return reportErrors(program, err, [&] {
    io::readOsim(input);  // a broken model is reported before the folder is created
    std::error_code ec;
    std::filesystem::create_directories(folder, ec);
    check(!ec && std::filesystem::is_directory(folder), folder, "cannot create the folder: ", ec.message());
    const io::OsimConversion c = io::convertOsimFiles(input, folder, name);
    const io::UrdfExport& f = c.files;
    out << input << ": " << c.check.poses << " random poses, unscaled: markers and body origins to "
        << scientific(c.check.marker) << " m, orientations to " << scientific(c.check.rotation) << "\n";
    out << "What the URDF + sidecar cannot hold (also in the sidecar's comments):\n";
    for (std::size_t i = 1; i < c.notes.size(); ++i) out << "  - " << c.notes[i] << "\n";
    out << "Wrote " << c.paths.urdf << " (" << f.links << " links, " << f.joints << " joints, " << f.mimic_joints
        << " mimic)\n";
    out << "Wrote " << c.paths.sidecar << " (" << f.config.locked.size() << " locked, " << f.config.defaults.size()
        << " defaults, " << f.config.scale_groups.size() << " scale groups, " << f.config.couplings.size()
        << " couplings)\n";
    if (!c.paths.markers.empty())
      out << "Wrote " << c.paths.markers << " (" << f.markers.markers.size() << " markers)\n";
    else
      out << "No marker set written: the model has no markers\n";
    return 0;
  });
}

}  // namespace mmc::tools
