// The subcommands of the `mmc` tool, its command table and the small text helpers they share.
// Each subcommand parses its own options and calls typed library functions; tests call them in-process.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/version.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

namespace mmc::kinematics {
template <typename S>
class Model;
}  // namespace mmc::kinematics

namespace mmc::tools {

/// A subcommand. argv[0] is the command's full name ("mmc model info"), the rest are its arguments. Returns the
/// exit code: 0 on success, 1 on bad input (an mmc::Error, printed to `err` as "mmc <command>: <message>"),
/// 2 on bad usage (unknown option or command).
using CommandFunction = int (*)(int argc, char** argv, std::ostream& out, std::ostream& err);

struct Command {
  const char* name;
  const char* description;
  CommandFunction run;
};

/// `mmc calibrate <subcommand>`: board calibration (nested table: intrinsics, extrinsics).
int runCalibrate(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc calibrate intrinsics --images GLOB_OR_DIR --board chessboard|charuco --cols N --rows N --square M [...]
/// --out FILE.toml`: one camera's intrinsics (OpenCV), per-view and total RMS.
int runCalibrateIntrinsics(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc calibrate extrinsics --calibration FILE.toml --observations CSV_OR_DIR --out FILE.toml`: a rig's poses.
int runCalibrateExtrinsics(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc model <subcommand>`: inspect a model (nested table: info).
int runModel(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc model info MODEL [--markers SET.toml] [--pose default|zero] [--json FILE]`.
int runModelInfo(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc demo [--model MODEL] [--markers SET.toml]`: forward kinematics of the full-body model.
int runDemo(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc triangulate --calibration FILE --keypoints DIR_OR_FILE [--keypoint-set NAME] [--method dlt|robust]
/// --out FILE.trc`: 3D marker trajectories from 2D keypoints.
int runTriangulate(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc reconstruct --calibration FILE --keypoints DIR_OR_FILE [--keypoint-set NAME] [--method spline|explicit|robust]
/// --out FILE.trc`: 3D trajectories fitted over the whole trial.
int runReconstruct(int argc, char** argv, std::ostream& out, std::ostream& err);

/// `mmc convert INPUT [options]`: another tool's file to the files mmc and OpenSim read; the input's extension
/// chooses the conversion (one function per kind below; an unknown kind exits 2).
int runConvert(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc convert FILE.c3d --out FILE.trc [--forces FILE.mot] [--force-point centre|cop] [--units mm|m]
/// [--axes world|opensim]`: the markers (metres in memory, written in mm by default) and the force platforms.
int convertC3d(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc convert MODEL.osim --out DIR [--name NAME]`: an OpenSim model as DIR/NAME.urdf, the sidecar DIR/NAME.toml
/// and the marker set DIR/markers_NAME.toml, printing what the URDF + sidecar cannot hold.
int convertOsim(int argc, char** argv, std::ostream& out, std::ostream& err);

/// io::findModelFile() with the tools' folders: $MMC_MODELS_DIR, ./models, the install location, the source tree's
/// models/ (defined in demo.cpp, where the build gives the last two).
std::string findModelFile(const std::string& relative);
/// `mmc synth --out DIR [--config FILE] [--seed N] [--duration S] [--keypoints SETS]`: a synthetic session with truth.
int runSynth(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc eval [--truth DIR [--self]] [--motion F.mot] [--subject F.toml] [--markers F.trc] [--walkway F.csv]
/// [--json F]`: every metric of a reconstruction against its detections and the truth.
int runEval(int argc, char** argv, std::ostream& out, std::ostream& err);

/// `mmc fit [--model MODEL] [--markers SET] --out DIR TRIAL.trc...`: the subject and every trial's joint angles.
int runFit(int argc, char** argv, std::ostream& out, std::ostream& err);
/// `mmc ik [--model MODEL] [--markers SET] [--subject F.toml] --out DIR TRIAL.trc...`: joint angles, known subject.
int runIk(int argc, char** argv, std::ostream& out, std::ostream& err);

/// `mmc capture --camera IP [--camera IP ...] [--fps F] [--duration S] --out DIR`: records GigE Vision cameras
/// (Aravis) into lossless video, per-frame timestamps and a sync report. In builds without Aravis it says so
/// and exits 1.
int runCapture(int argc, char** argv, std::ostream& out, std::ostream& err);

inline int runModel(int argc, char** argv) { return runModel(argc, argv, std::cout, std::cerr); }
inline int runModelInfo(int argc, char** argv) { return runModelInfo(argc, argv, std::cout, std::cerr); }
inline int runDemo(int argc, char** argv) { return runDemo(argc, argv, std::cout, std::cerr); }

/// The one-paragraph model summary shared by `model info` and `demo` (bodies, joints by type, dofs, markers).
void printModelSummary(const kinematics::Model<double>& model, std::ostream& out);

/// The top-level commands of `mmc`, in the order `mmc help` lists them.
inline const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"calibrate", "board calibration: 'mmc calibrate intrinsics' (a camera), 'mmc calibrate extrinsics' (a rig)",
       runCalibrate},
      {"demo", "forward kinematics of the full-body model at two poses, with timings", runDemo},
      {"model", "inspect a model: 'mmc model info MODEL' lists bodies, coordinates, markers", runModel},
      {"triangulate", "2D keypoints (OpenPose JSON or .npz) + calibration -> 3D trajectories (.trc)", runTriangulate},
      {"reconstruct", "2D keypoints + calibration -> 3D trajectories fitted over time (B-spline; .trc)", runReconstruct},
      {"fit", "3D marker trajectories (.trc) of a subject's trials -> body scales, marker offsets, joint angles (.mot)",
       runFit},
      {"ik", "joint angles (.mot) of trials for a known subject (per-frame IK, warm-started)", runIk},
      {"synth", "a synthetic gait-lab session with ground truth: 'mmc synth --out DIR [--config FILE] [--seed N]'",
       runSynth},
      {"eval", "score a reconstruction (GC, marker error, limits, noise, truth, walkway): 'mmc eval --truth DIR ...'",
       runEval},
      {"convert", "other tools' files: C3D markers -> .trc and forces -> .mot; an OpenSim .osim -> URDF + sidecar + markers", runConvert},
      {"capture", "record GigE Vision cameras (Aravis): 'mmc capture --camera IP ... --out DIR'", runCapture},
  };
  return table;
}

/// Runs `body` (which returns an exit code); an mmc::Error becomes "<command>: <message>" on `err` and exit 1.
template <typename Body>
int reportErrors(const std::string& command, std::ostream& err, Body&& body) {
  try {
    return body();
  } catch (const Error& e) {
    err << command << ": " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << command << ": unexpected error: " << e.what() << "\n";
    return 1;
  }
}

/// Dispatches argv[1] through `table` for the program `program` ("mmc", "mmc model"): no argument or 'help' lists
/// the commands, 'help CMD' shows CMD's options, an unknown command exits 2.
inline int dispatch(const std::string& program, const std::vector<Command>& table, int argc, char** argv,
                    std::ostream& out, std::ostream& err) {
  auto list = [&](std::ostream& os) {
    os << "usage: " << program << " <command> [options]\n\ncommands:\n";
    std::size_t width = 4;
    for (const Command& c : table) width = std::max(width, std::string(c.name).size());
    for (const Command& c : table)
      os << "  " << c.name << std::string(width + 2 - std::string(c.name).size(), ' ') << c.description << "\n";
    os << "  help" << std::string(width - 2, ' ') << "this list; '" << program << " help <command>' for its options\n";
  };
  if (argc < 2) {
    list(out);
    return 0;
  }
  std::string name = argv[1];
  bool want_help = false;
  if (name == "help" || name == "-h" || name == "--help") {
    if (argc < 3) {
      list(out);
      return 0;
    }
    name = argv[2];
    want_help = true;
  }
  for (const Command& c : table) {
    if (name != c.name) continue;
    const std::string full_name = program + " " + c.name;
    std::vector<std::string> args = {full_name};
    if (want_help) {
      args.push_back("--help");
    } else {
      for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    }
    std::vector<char*> pointers;
    for (std::string& a : args) pointers.push_back(a.data());
    pointers.push_back(nullptr);
    return reportErrors(full_name, err,
                        [&] { return c.run(static_cast<int>(args.size()), pointers.data(), out, err); });
  }
  err << program << ": unknown command '" << name << "'; run '" << program << " help' for the list of commands\n";
  return 2;
}

/// The `mmc` program: the command table plus `--version`.
inline int runMmc(int argc, char** argv, std::ostream& out, std::ostream& err) {
  if (argc >= 2 && (std::string(argv[1]) == "--version" || std::string(argv[1]) == "version")) {
    out << "mmc " << kVersion << "\n";
    return 0;
  }
  return dispatch("mmc", commands(), argc, argv, out, err);
}

/// Runs `command` on `args` (args[0] the command name), as the shell would; for tests.
inline int runWithArgs(CommandFunction command, std::vector<std::string> args, std::ostream& out, std::ostream& err) {
  std::vector<char*> pointers;
  for (std::string& a : args) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  return command(static_cast<int>(args.size()), pointers.data(), out, err);
}

/// `value` with `decimals` digits after the point; "inf" / "-inf" for unbounded limits, "nan" for NaN.
inline std::string formatFixed(double value, int decimals) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string s = buffer;
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0.0"
  return s;
}

/// A plain text table: a header, a rule, rows; columns padded to their widest cell, left or right aligned.
class TextTable {
 public:
  /// `align` holds one 'l' or 'r' per column (missing columns are left aligned).
  TextTable(std::vector<std::string> header, std::string align) : header_(std::move(header)), align_(std::move(align)) {}

  void addRow(std::vector<std::string> cells) {
    cells.resize(header_.size());
    rows_.push_back(std::move(cells));
  }

  void print(std::ostream& out, const std::string& indent = "  ") const {
    std::vector<std::size_t> width(header_.size());
    for (std::size_t c = 0; c < header_.size(); ++c) {
      width[c] = header_[c].size();
      for (const auto& row : rows_) width[c] = std::max(width[c], row[c].size());
    }
    auto line = [&](const std::vector<std::string>& cells) {
      std::string s = indent;
      for (std::size_t c = 0; c < cells.size(); ++c) {
        const std::string pad(width[c] - cells[c].size(), ' ');
        const bool right = c < align_.size() && align_[c] == 'r';
        s += right ? pad + cells[c] : cells[c] + (c + 1 < cells.size() ? pad : "");
        if (c + 1 < cells.size()) s += "  ";
      }
      while (!s.empty() && s.back() == ' ') s.pop_back();
      out << s << "\n";
    };
    line(header_);
    std::vector<std::string> rule;
    for (std::size_t w : width) rule.push_back(std::string(w, '-'));
    line(rule);
    for (const auto& row : rows_) line(row);
  }

 private:
  std::vector<std::string> header_;
  std::string align_;
  std::vector<std::vector<std::string>> rows_;
};

}  // namespace mmc::tools
