// `mmc fit` and `mmc ik` in-process: a short synthetic session's true markers fitted and scored against its true
// motion and subject, and bad input.
#include <gtest/gtest.h>

#include "tool_util.hpp"

#include <mmc/io/mot.hpp>
#include <mmc/io/subject_toml.hpp>
#include <mmc/io/trc.hpp>
#include <mmc/metrics/truth.hpp>

#include "../test_util.hpp"

#include <cmath>
#include <filesystem>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;
using tool_test::run;

/// RMSE (deg) of one coordinate of `result` against `truth` over the frames both have.
double rmseDeg(const Motion& result, const Motion& truth, const std::string& name) {
  const int a = result.find(name), b = truth.find(name);
  EXPECT_GE(a, 0) << name;
  EXPECT_GE(b, 0) << name;
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < std::min(result.frames, truth.frames); ++f) {
    const double d = result.at(f, a) - truth.at(f, b);
    sum += d * d;
    ++n;
  }
  return n ? std::sqrt(sum / n) * 180.0 / 3.14159265358979 : NAN;
}

TEST(FitTool, FitsTheTrueMarkersOfASyntheticSession) {
  mmc::test::TemporaryFolder tmp("mmc_fit_tool");
  const std::string session = (tmp.path() / "session").string(), out = (tmp.path() / "fit").string();
  ASSERT_EQ(run(runSynth, {"mmc synth", "--out", session, "--duration", "3", "--keypoints", "movi87", "--quiet"}).code,
            0);
  const std::string trc = session + "/movi87/truth/markers.trc";
  const auto r = run(runFit, {"mmc fit", "--out", out, trc});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("frames solved"), std::string::npos) << r.out;
  for (const char* file : {"subject.toml", "markers.mot", "markers_model_markers.trc", "report.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / file)) << file;
  const Motion motion = io::readMot(fs::path(out) / "markers.mot").motion;
  const Motion truth = io::readMot(fs::path(session) / "truth" / "motion.mot").motion;
  ASSERT_EQ(motion.frames, truth.frames);
  // Exact markers, but displaced on the body up to 2 cm: the fit absorbs the displacements into the offsets (the
  // 10 s demo session: 0.6-0.7 hip, 0.3-0.5 knee).
  for (const char* name : {"hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l"})
    EXPECT_LT(rmseDeg(motion, truth, name), 2.0) << name;
  const Subject fitted = io::readSubjectToml(fs::path(out) / "subject.toml").body;
  const Subject true_subject = io::readSubjectToml(fs::path(session) / "movi87" / "truth" / "subject.toml").body;
  const metrics::SubjectErrors errors = metrics::subjectErrors(fitted, true_subject);
  ASSERT_TRUE(errors.scale_mean_abs_relative_error.valid);
  EXPECT_LT(errors.scale_mean_abs_relative_error.value, 0.06);
  // The model's markers land on the true ones.
  const MarkerTrajectories model_markers = io::readTrc(fs::path(out) / "markers_model_markers.trc");
  const MarkerTrajectories true_markers = io::readTrc(trc);
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < true_markers.frames; ++f)
    for (int k = 0; k < true_markers.numMarkers(); ++k) {
      const int m = std::find(model_markers.marker_names.begin(), model_markers.marker_names.end(),
                              true_markers.marker_names[k]) - model_markers.marker_names.begin();
      ASSERT_LT(m, model_markers.numMarkers());
      sum += (model_markers.point(f, m) - true_markers.point(f, k)).squaredNorm();
      ++n;
    }
  EXPECT_LT(std::sqrt(sum / n), 0.008);

  // mmc ik with the fitted subject gives the same angles as the fit's tracking.
  const std::string ik_out = (tmp.path() / "ik").string();
  const auto ik = run(runIk, {"mmc ik", "--subject", out + "/subject.toml", "--out", ik_out, trc});
  ASSERT_EQ(ik.code, 0) << ik.err;
  const Motion again = io::readMot(fs::path(ik_out) / "markers.mot").motion;
  EXPECT_LT(rmseDeg(again, motion, "knee_angle_r"), 1e-3);
}

TEST(FitTool, RefusesATrialWithoutTheModelsMarkers) {
  mmc::test::TemporaryFolder tmp("mmc_fit_bad");
  MarkerTrajectories other(5, {"a", "b", "c"}, 30.0);
  for (double& x : other.xyz) x = 0.1;
  for (double& c : other.confidence) c = 1.0;
  const std::string trc = (tmp.path() / "other.trc").string();
  io::writeTrc(trc, other);
  const auto r = run(runFit, {"mmc fit", "--out", (tmp.path() / "out").string(), trc});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("other"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("markers of the model"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "out" / "subject.toml"));
}

}  // namespace
}  // namespace mmc::tools
