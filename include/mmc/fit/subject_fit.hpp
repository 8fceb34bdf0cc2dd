// Biomechanical fitting: one subject's body scales and marker offsets, and the joint angles of every frame, from 3D
// marker trajectories of one or more trials, with no standing calibration trial (the bilevel marker fitting of
// Werling et al. 2022, AddBiomechanics, that the published pipeline ran in nimblephysics; here one sparse Ceres
// problem of costs/marker.hpp's functors on kinematics).
//
// fitSubject() runs, in order:
//   1. the overall scale s_0 from distances between markers on the same body (median measured / model);
//   2. per-frame IK (fit/ik.hpp) of a subsample of frames across the trials (up to max_sample_frames, evenly
//      spread), with every scale s_0 and the model's offsets;
//   3. the subject fit: those frames' coordinates, every scale group's three scales, s_0 and the marker offsets in
//      one Ceres problem (cost below), the per-frame blocks eliminated by the Schur complement (DENSE_SCHUR by
//      default: the subject block is a few hundred parameters);
//   4. tracking IK of every frame of every trial with the subject fixed, warm-started frame to frame.
// Cost of step 3 (Ceres' 0.5 sum of squares; data summed over the sampled frames, priors once):
//   0.5 sum_{t,m} w_tm rho(|p_m(q_t, s, o) - x_tm|^2)          w = marker weight x confidence, rho = Huber (m)
// + 0.5 sum_t sum_c limit_c(q_t)^2                              soft joint limits (weight 5), coordinate tasks
// + 0.5 w_s sum_g |s_g - s_0|^2 + 0.5 w_lr sum_{r,l} |s_r - s_l|^2
// + 0.5 sum_m w_o(m) |o_m - o_m,model|^2                        w_o anatomical 1 / tracking 0.1 (m^-2);
//                                                                |o - o_model|_inf <= 5 cm
// Locked coordinates stay at their default; scales are bounded to [0.5, 2].
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/subject.hpp>
#include <mmc/core/types.hpp>
#include <mmc/costs/marker.hpp>
#include <mmc/fit/ik.hpp>
#include <mmc/kinematics.hpp>

#include <ceres/ceres.h>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace mmc::fit {

/// Which trajectory column each model marker reads (-1: none), matched by name.
struct MarkerBinding {
  std::vector<int> column;                ///< per model marker
  std::vector<std::string> unused_names;  ///< trajectory points the model has no marker for
  int bound = 0;                          ///< model markers with a trajectory
};

/// Binds `trajectories` to `model`'s markers by name; mmc::Error when fewer than `min_markers` match.
inline MarkerBinding bindMarkers(const kinematics::Model<double>& model, const MarkerTrajectories& trajectories,
                                 const std::string& where, int min_markers = 4) {
  MarkerBinding b;
  b.column.assign(model.numMarkers(), -1);
  for (int j = 0; j < trajectories.numMarkers(); ++j) {
    const int m = model.findMarker(trajectories.marker_names[j]);
    if (m < 0) {
      b.unused_names.push_back(trajectories.marker_names[j]);
      continue;
    }
    if (b.column[m] < 0) ++b.bound;
    b.column[m] = j;
  }
  check(b.bound >= min_markers, where, "only ", b.bound, " of its ", trajectories.numMarkers(),
        " points are markers of the model (", model.numMarkers(),
        " markers; names must match, e.g. a MOVI .trc with the MOVI marker set); expected at least ", min_markers);
  return b;
}

/// One frame's targets (3 x model markers, NaN where not measured) and weights (marker weight x confidence, 0 where
/// not measured or below `min_confidence`).
inline void frameTargets(const kinematics::Model<double>& model, const MarkerTrajectories& trajectories,
                         const MarkerBinding& binding, int frame, double min_confidence, Eigen::Matrix3Xd& targets,
                         Eigen::VectorXd& weights) {
  targets.setConstant(3, model.numMarkers(), std::numeric_limits<double>::quiet_NaN());
  weights.setZero(model.numMarkers());
  for (int m = 0; m < model.numMarkers(); ++m) {
    const int j = binding.column[m];
    if (j < 0) continue;
    const auto p = trajectories.point(frame, j);
    const double c = trajectories.pointConfidence(frame, j);
    if (!p.allFinite() || !(c > min_confidence)) continue;
    targets.col(m) = p;
    weights[m] = model.marker(m).weight * c;
  }
}

/// The knobs of fitting: the published values where there are some (limits weight 5, scale prior 0.2, 150 frames,
/// 10 trials, 5 cm offsets), except the offset prior weights (measured, see there).
struct FitOptions {
  IkOptions ik;  ///< per-frame IK (Huber knee, soft limits weight 5, tasks) for steps 2 and 4
  double min_confidence = 0.0;  ///< points at or below this confidence are not used
  int max_sample_frames = 150;  ///< frames of the subject fit across trials (the seed: 150)
  int max_trials = 10;          ///< trials of the subject fit (the seed: up to 10)
  bool fit_scales = true;
  bool fit_offsets = true;
  double scale_prior_weight = 0.2;     ///< every group's scales toward s_0 (the seed's 0.2)
  double symmetry_prior_weight = 0.2;  ///< right and left groups equal
  /// Offset prior weights of anatomical and tracking markers (m^-2, against the data summed over the sampled
  /// frames). The published pipeline's are 100 and 10 (its cost's normalisation is not reproduced here); against
  /// this problem's data term they hold the offsets so tight that the detector's per-keypoint bias (1-3 cm) is not
  /// absorbed. Measured on 10 s spline
  /// reconstructions (mmc_bench_fit --table and three seeds of mmc fit): hip / knee / ankle flexion RMSE mean
  /// 2.8 deg at 100 / 10, 2.0 at 10 / 1, 1.6 at 1 / 0.1 (seed 1), model markers 9.6 / 3.6 / 2.9 mm from the aim
  /// points; weaker still (0.01 / 0.001) lets constant segment rotations into the offsets (4.4 deg). The published
  /// ratio is kept, the scale is the measured best.
  double anatomical_offset_weight = 1.0;
  double tracking_offset_weight = 0.1;
  double max_offset_m = 0.05;               ///< |o - o_model| per axis at most (published: 5 cm)
  double min_scale = 0.5, max_scale = 2.0;
  ceres::LinearSolverType linear_solver = ceres::DENSE_SCHUR;
  ceres::TrustRegionStrategyType trust_region = ceres::LEVENBERG_MARQUARDT;
  /// Iterations of the subject fit at most, and its relative cost-change tolerance. The tracking of step 4 refines
  /// every pose afterwards, so the subject needs only converged scales and offsets: on the demo session's spline
  /// reconstruction the joint angles and subject errors after 5, 10, 20 and 40 iterations agree within 0.2 degrees
  /// and 0.2 mm while the time grows tenfold (DENSE_SCHUR, 0.3-0.5 s per iteration at 150 frames x 87 markers).
  int max_iterations = 20;
  double function_tolerance = 1e-5;
  int threads = 1;  ///< Ceres threads of the subject fit (the autodiff twin always runs on one)
  /// Use the autodiff twin of the marker residual (MarkerCostFunctor) instead of the analytic one: for comparison.
  bool autodiff = false;
};

/// Progress of a fit: stage ("sample IK", "subject fit", "tracking <trial>"), done of total.
using FitProgress = std::function<void(const std::string& stage, int done, int total)>;

/// One trial's motion and per-frame figures.
struct TrialFit {
  Motion motion;              ///< model coordinates (rad, m) per frame; NaN in frames not solved
  std::vector<FrameIk> frames;
  int solved_frames = 0;
  int restarted_frames = 0;   ///< frames where tracking fell back to a cold start
  int outlier_points = 0;     ///< points dropped as outliers (IkOptions::outlier_m)
  double rms_m = kNaNFit;     ///< RMS marker distance over all solved frames and markers (m)
  static constexpr double kNaNFit = std::numeric_limits<double>::quiet_NaN();
};

/// The result of fitSubject().
struct FitResult {
  Subject subject;  ///< scales and offsets in the model's group and marker order
  double overall_scale = 1.0;  ///< s_0 (fitted)
  double initial_overall_scale = 1.0;  ///< step 1's estimate
  std::vector<TrialFit> trials;
  std::vector<int> sample_frames_per_trial;  ///< how many frames of each trial the subject fit used
  ceres::Solver::Summary summary;            ///< of the subject fit (step 3)
  int sample_outliers = 0;                   ///< sampled points left out of step 3 as outliers
  /// Per model marker: RMS distance over every solved frame of every trial (m), and the frame count; NaN / 0 for
  /// markers without data.
  std::vector<double> marker_rms_m;
  std::vector<int> marker_frames;
  double seconds_sample_ik = 0.0, seconds_subject = 0.0, seconds_tracking = 0.0;
};

/// s_0: the median over frames and over pairs of markers on the same scaled body of measured distance / model
/// distance (pairs at least 5 cm apart on the model). 1 when there is no such pair.
inline double estimateOverallScale(const kinematics::Model<double>& model,
                                   const std::vector<const MarkerTrajectories*>& trials,
                                   const std::vector<MarkerBinding>& bindings, int max_frames_per_trial = 60) {
  std::vector<double> ratios;
  const Eigen::Matrix3Xd& offsets = model.markerOffsets();
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const MarkerTrajectories& tr = *trials[t];
    const int step = std::max(1, tr.frames / std::max(1, max_frames_per_trial));
    for (int a = 0; a < model.numMarkers(); ++a) {
      for (int b = a + 1; b < model.numMarkers(); ++b) {
        if (model.marker(a).body != model.marker(b).body || model.scaleGroup(model.marker(a).body) < 0) continue;
        const int ja = bindings[t].column[a], jb = bindings[t].column[b];
        if (ja < 0 || jb < 0) continue;
        const double model_distance = (offsets.col(a) - offsets.col(b)).norm();
        if (model_distance < 0.05) continue;
        for (int f = 0; f < tr.frames; f += step) {
          if (!(tr.pointConfidence(f, ja) > 0.0) || !(tr.pointConfidence(f, jb) > 0.0)) continue;
          const double d = (tr.point(f, ja) - tr.point(f, jb)).norm();
          if (std::isfinite(d)) ratios.push_back(d / model_distance);
        }
      }
    }
  }
  if (ratios.empty()) return 1.0;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

/// Tracking IK of every frame of one trial for a known subject (scales 3 x groups, offsets 3 x markers, model
/// order): warm-started from the previous solved frame (extrapolated at constant velocity from the two frames before
/// when both were solved, IkSolver::track), cold where there is none or tracking is lost.
inline TrialFit trackTrial(const kinematics::Model<double>& model, const Eigen::Matrix3Xd& scales,
                           const Eigen::Matrix3Xd& offsets, const MarkerTrajectories& trajectories,
                           const MarkerBinding& binding, const FitOptions& options,
                           const FitProgress& progress = {}, const std::string& stage = "tracking") {
  check(scales.cols() == model.numScaleGroups() && offsets.cols() == model.numMarkers(), "fit::trackTrial",
        "expected scales of ", model.numScaleGroups(), " groups and offsets of ", model.numMarkers(), " markers");
  TrialFit out;
  std::vector<std::string> names;
  for (const auto& c : model.coordinates()) names.push_back(c.name);
  out.motion = Motion(trajectories.frames, names, trajectories.fps);
  IkSolver solver(model, options.ik);
  Eigen::Matrix3Xd targets;
  Eigen::VectorXd weights, q = model.defaultCoordinates(), before, last;
  bool have_start = false;
  int run = 0;  // solved frames in a row just before f: from two on, the start is extrapolated from the last two
  double sum_sq = 0.0;
  long count = 0;
  for (int f = 0; f < trajectories.frames; ++f) {
    frameTargets(model, trajectories, binding, f, options.min_confidence, targets, weights);
    last = q;
    FrameIk r =
        solver.track(scales.data(), offsets.data(), targets, weights, q, have_start, run >= 2 ? &before : nullptr);
    run = r.solved ? run + 1 : 0;
    before.swap(last);
    if (r.solved) {
      out.motion.row(f) = q;
      ++out.solved_frames;
      out.restarted_frames += r.restarted && have_start;
      out.outlier_points += r.outliers;
      sum_sq += r.rms_m * r.rms_m * r.markers;
      count += r.markers;
      have_start = true;
    } else {
      out.motion.row(f).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    out.frames.push_back(r);
    if (progress && (f % 30 == 29 || f + 1 == trajectories.frames)) progress(stage, f + 1, trajectories.frames);
  }
  out.rms_m = count ? std::sqrt(sum_sq / count) : TrialFit::kNaNFit;  // over the points kept (not the outliers)
  return out;
}

/// Fills the frames of `motion` with a non-finite coordinate by linear interpolation between the nearest finite
/// frames of that coordinate (held at the ends), so that the motion can be written where a missing angle cannot be
/// (.mot). Returns the number of frames that had a non-finite value; a coordinate with no finite frame is left.
inline int interpolateMissingFrames(Motion& motion) {
  int filled = 0;
  for (int f = 0; f < motion.frames; ++f) filled += !motion.row(f).allFinite();
  for (int c = 0; c < motion.numCoordinates(); ++c) {
    int previous = -1;
    for (int f = 0; f <= motion.frames; ++f) {
      if (f < motion.frames && !std::isfinite(motion.at(f, c))) continue;
      for (int g = previous + 1; g < f; ++g) {  // the gap (previous, f)
        if (previous < 0 && f == motion.frames) break;
        const double a = previous >= 0 ? motion.at(previous, c) : motion.at(f, c);
        const double b = f < motion.frames ? motion.at(f, c) : a;
        const double u = (previous >= 0 && f < motion.frames) ? double(g - previous) / (f - previous) : 0.0;
        motion.at(g, c) = a + u * (b - a);
      }
      previous = f;
    }
  }
  return filled;
}

namespace detail {

/// The bilateral pairs of scale groups: names ending "_r" and "_l" with the same stem (right, left).
inline std::vector<std::pair<int, int>> bilateralGroups(const kinematics::Model<double>& model) {
  std::vector<std::pair<int, int>> pairs;
  for (int g = 0; g < model.numScaleGroups(); ++g) {
    const std::string& name = model.scaleGroupName(g);
    if (name.size() < 3 || name.compare(name.size() - 2, 2, "_r") != 0) continue;
    const int l = model.findScaleGroup(name.substr(0, name.size() - 2) + "_l");
    if (l >= 0) pairs.emplace_back(g, l);
  }
  return pairs;
}

struct SampleFrame {
  int trial = 0, frame = 0;
};

}  // namespace detail

/// Fits one subject to `trials` (3D marker trajectories, world frame, m; names matched to the model's markers) and
/// tracks every frame of every trial (see the top of this file). Throws mmc::Error on input it cannot fit (no
/// trial, a trial without enough model markers, no frame with enough markers).
inline FitResult fitSubject(const kinematics::Model<double>& model, const std::vector<MarkerTrajectories>& trials,
                            const FitOptions& options = {}, const FitProgress& progress = {},
                            const std::vector<std::string>& trial_names = {}) {
  using Clock = std::chrono::steady_clock;
  const char* where = "fit::fitSubject";
  check(!trials.empty(), where, "no trial to fit");
  check(options.max_sample_frames > 0 && options.max_trials > 0, where,
        "expected max_sample_frames and max_trials > 0");
  FitResult result;
  std::vector<MarkerBinding> bindings;
  std::vector<const MarkerTrajectories*> pointers;
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const std::string name = t < trial_names.size() ? trial_names[t] : "trial " + std::to_string(t + 1);
    check(trials[t].frames > 0, name, "has no frames");
    bindings.push_back(bindMarkers(model, trials[t], name, options.ik.min_markers));
    pointers.push_back(&trials[t]);
  }
  const int nq = model.numCoordinates(), ng = model.numScaleGroups(), nm = model.numMarkers();

  // 1. The overall scale.
  const double s0 = estimateOverallScale(model, pointers, bindings);
  result.initial_overall_scale = s0;
  double overall = s0;
  Eigen::Matrix3Xd scales = Eigen::Matrix3Xd::Constant(3, ng, s0);
  Eigen::Matrix3Xd offsets = model.markerOffsets();

  // 2. Sampled frames: evenly over the usable frames of the first max_trials trials.
  const int fit_trials = std::min<int>(options.max_trials, static_cast<int>(trials.size()));
  std::vector<detail::SampleFrame> usable;
  Eigen::Matrix3Xd targets;
  Eigen::VectorXd weights;
  for (int t = 0; t < fit_trials; ++t)
    for (int f = 0; f < trials[t].frames; ++f) {
      frameTargets(model, trials[t], bindings[t], f, options.min_confidence, targets, weights);
      if ((weights.array() > 0.0).count() >= options.ik.min_markers) usable.push_back({t, f});
    }
  check(!usable.empty(), where, "no frame has ", options.ik.min_markers, " or more markers with data");
  std::vector<detail::SampleFrame> samples;
  const int n_samples = std::min<int>(options.max_sample_frames, static_cast<int>(usable.size()));
  for (int i = 0; i < n_samples; ++i)
    samples.push_back(usable[static_cast<std::size_t>((static_cast<double>(i) + 0.5) * usable.size() / n_samples)]);
  result.sample_frames_per_trial.assign(trials.size(), 0);
  for (const auto& s : samples) ++result.sample_frames_per_trial[s.trial];

  auto start = Clock::now();
  IkSolver solver(model, options.ik);
  std::vector<Eigen::VectorXd> q(samples.size(), model.defaultCoordinates());
  std::vector<Eigen::Matrix3Xd> sample_targets(samples.size());
  std::vector<Eigen::VectorXd> sample_weights(samples.size());
  kinematics::Data<double> fk(model);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    frameTargets(model, trials[s.trial], bindings[s.trial], s.frame, options.min_confidence, sample_targets[i],
                 sample_weights[i]);
    const bool warm = i > 0 && samples[i - 1].trial == s.trial;
    if (warm) q[i] = q[i - 1];
    solver.track(scales.data(), offsets.data(), sample_targets[i], sample_weights[i], q[i], warm);
    // Points the sample IK found to be outliers stay out of the subject fit.
    kinematics::computeMarkers(model, fk, q[i].data(), scales.data(), offsets.data());
    for (int m = 0; m < nm; ++m)
      if (sample_weights[i][m] > 0.0 &&
          (fk.marker_positions.col(m) - sample_targets[i].col(m)).norm() > options.ik.outlier_m)
      {
        sample_weights[i][m] = 0.0;
        ++result.sample_outliers;
      }
    if (progress && (i % 30 == 29 || i + 1 == samples.size()))
      progress("sample IK", static_cast<int>(i + 1), static_cast<int>(samples.size()));
  }
  result.seconds_sample_ik = std::chrono::duration<double>(Clock::now() - start).count();

  // 3. The subject fit.
  start = Clock::now();
  if (options.fit_scales || options.fit_offsets) {
    std::vector<std::unique_ptr<costs::FrameKinematics>> kinematics_of;
    std::vector<costs::FrameKinematics*> frames;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      kinematics_of.push_back(
          std::make_unique<costs::FrameKinematics>(model, q[i].data(), scales.data(), offsets.data()));
      frames.push_back(kinematics_of.back().get());
    }
    costs::FrameKinematicsCallback callback(frames);
    ceres::Problem::Options problem_options;
    if (!options.autodiff) problem_options.evaluation_callback = &callback;
    ceres::Problem problem(problem_options);
    std::vector<int> locked;
    for (int c = 0; c < nq; ++c)
      if (model.coordinate(c).locked) locked.push_back(c);
    const std::vector<costs::CoordinateTerm>& terms = solver.coordinateTerms();
    std::vector<bool> offset_used(nm, false), group_used(ng, false);
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    auto jet_kinematics = options.autodiff ? std::make_shared<costs::JetKinematics<4>>(model) : nullptr;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      for (int m = 0; m < nm; ++m) {
        if (!(sample_weights[i][m] > 0.0)) continue;
        ceres::CostFunction* cost;
        std::vector<int> groups = costs::markerScaleGroups(model, m);
        if (options.autodiff)
          cost = costs::MarkerCostFunctor<4>::Create(model, m, sample_targets[i].col(m), scales, offsets,
                                                     jet_kinematics);
        else
          cost = new costs::MarkerCost(model, m, sample_targets[i].col(m), frames[i]);
        std::vector<double*> blocks{q[i].data()};
        for (int g : groups) {
          blocks.push_back(scales.col(g).data());
          group_used[g] = true;
        }
        blocks.push_back(offsets.col(m).data());
        offset_used[m] = true;
        ceres::LossFunction* loss = new ceres::ScaledLoss(
            std::isfinite(options.ik.huber_m) ? new ceres::HuberLoss(options.ik.huber_m) : nullptr,
            sample_weights[i][m], ceres::TAKE_OWNERSHIP);
        problem.AddResidualBlock(cost, loss, blocks);
      }
      if (!problem.HasParameterBlock(q[i].data())) continue;
      if (!terms.empty()) problem.AddResidualBlock(new costs::CoordinateTermsCost(nq, terms), nullptr, q[i].data());
      if (!locked.empty()) problem.SetManifold(q[i].data(), new ceres::SubsetManifold(nq, locked));
      for (const costs::CoordinateTerm& t : solver.hardLimits()) {
        // The sample IK projected onto the range already; bounds need a start inside them.
        q[i][t.coordinate] = std::clamp(q[i][t.coordinate], t.lower, t.upper);
        problem.SetParameterLowerBound(q[i].data(), t.coordinate, t.lower);
        problem.SetParameterUpperBound(q[i].data(), t.coordinate, t.upper);
      }
      ordering->AddElementToGroup(q[i].data(), 0);
    }
    for (int g = 0; g < ng; ++g) {
      if (!group_used[g]) continue;
      problem.AddResidualBlock(costs::ScalePrior::Create(options.scale_prior_weight), nullptr, scales.col(g).data(),
                               &overall);
      for (int i = 0; i < 3; ++i) {
        problem.SetParameterLowerBound(scales.col(g).data(), i, options.min_scale);
        problem.SetParameterUpperBound(scales.col(g).data(), i, options.max_scale);
      }
      if (!options.fit_scales) problem.SetParameterBlockConstant(scales.col(g).data());
      ordering->AddElementToGroup(scales.col(g).data(), 1);
    }
    if (problem.HasParameterBlock(&overall)) {
      ordering->AddElementToGroup(&overall, 1);
      if (!options.fit_scales) problem.SetParameterBlockConstant(&overall);
    }
    for (const auto& [r, l] : detail::bilateralGroups(model)) {
      if (!group_used[r] || !group_used[l]) continue;
      problem.AddResidualBlock(costs::SymmetryPrior::Create(options.symmetry_prior_weight), nullptr,
                               scales.col(r).data(), scales.col(l).data());
    }
    for (int m = 0; m < nm; ++m) {
      if (!offset_used[m]) continue;
      const Eigen::Vector3d placed = model.marker(m).offset;
      const double w = model.marker(m).kind == kinematics::MarkerKind::Anatomical ? options.anatomical_offset_weight
                                                                                 : options.tracking_offset_weight;
      problem.AddResidualBlock(costs::OffsetPrior::Create(placed, w), nullptr, offsets.col(m).data());
      for (int i = 0; i < 3; ++i) {
        problem.SetParameterLowerBound(offsets.col(m).data(), i, placed[i] - options.max_offset_m);
        problem.SetParameterUpperBound(offsets.col(m).data(), i, placed[i] + options.max_offset_m);
      }
      if (!options.fit_offsets) problem.SetParameterBlockConstant(offsets.col(m).data());
      ordering->AddElementToGroup(offsets.col(m).data(), 1);
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = options.linear_solver;
    solver_options.trust_region_strategy_type = options.trust_region;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.num_threads = options.autodiff ? 1 : options.threads;
    solver_options.function_tolerance = options.function_tolerance;
    solver_options.logging_type = ceres::SILENT;
    if (options.linear_solver == ceres::DENSE_SCHUR || options.linear_solver == ceres::SPARSE_SCHUR ||
        options.linear_solver == ceres::ITERATIVE_SCHUR)
      solver_options.linear_solver_ordering = ordering;
    ceres::Solve(solver_options, &problem, &result.summary);
    check(result.summary.IsSolutionUsable(), where, "the subject fit failed: ", result.summary.message);
  }
  result.overall_scale = overall;
  result.seconds_subject = std::chrono::duration<double>(Clock::now() - start).count();

  // 4. Tracking of every trial with the subject.
  start = Clock::now();
  std::vector<std::string> groups, markers;
  for (int g = 0; g < ng; ++g) groups.push_back(model.scaleGroupName(g));
  for (int m = 0; m < nm; ++m) markers.push_back(model.marker(m).name);
  result.subject = Subject(groups, markers);
  result.subject.group_scales = scales;
  result.subject.marker_offsets = offsets;
  std::vector<double> sum_sq(nm, 0.0);
  result.marker_frames.assign(nm, 0);
  kinematics::Data<double> data(model);
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const std::string stage =
        "tracking " + (t < trial_names.size() ? trial_names[t] : "trial " + std::to_string(t + 1));
    result.trials.push_back(trackTrial(model, scales, offsets, trials[t], bindings[t], options, progress, stage));
    const TrialFit& fit = result.trials.back();
    for (int f = 0; f < trials[t].frames; ++f) {
      if (!fit.frames[f].solved) continue;
      frameTargets(model, trials[t], bindings[t], f, options.min_confidence, targets, weights);
      const Eigen::VectorXd qf = fit.motion.row(f);
      kinematics::computeMarkers(model, data, qf.data(), scales.data(), offsets.data());
      for (int m = 0; m < nm; ++m) {
        if (!(weights[m] > 0.0)) continue;
        sum_sq[m] += (data.marker_positions.col(m) - targets.col(m)).squaredNorm();
        ++result.marker_frames[m];
      }
    }
  }
  result.marker_rms_m.resize(nm);
  for (int m = 0; m < nm; ++m)
    result.marker_rms_m[m] =
        result.marker_frames[m] ? std::sqrt(sum_sq[m] / result.marker_frames[m]) : TrialFit::kNaNFit;
  result.seconds_tracking = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

}  // namespace mmc::fit
