// metrics::Evaluation as JSON (what `mmc eval --json` writes): every number of the report, with its units in the key
// names (_mm, _m, _s, _deg, _px); NaN and undefined values are null. "pose_noise" is the seed's RMS definition,
// "pose_noise_mean_square" the mean-square one; "marker_rmse_mean_mm" is the marker error as the seed reports it.
#pragma once

#include <mmc/core/version.hpp>
#include <mmc/io/atomic_file.hpp>
#include <mmc/io/json.hpp>
#include <mmc/metrics/evaluation.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace mmc::io {

namespace detail {

inline nlohmann::json number(double x) { return jsonNumber(x); }

inline nlohmann::json numbers(const std::vector<double>& xs) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : xs) a.push_back(number(x));
  return a;
}

inline nlohmann::json statistic(const metrics::Statistic& s) { return s.valid ? number(s.value) : nullptr; }

/// An error summary; `unit` is appended to the keys ("_mm").
inline nlohmann::json summary(const metrics::ErrorSummary& s, const std::string& unit) {
  return {{"count", s.count},          {"skipped", s.skipped},
          {"mean" + unit, number(s.mean)}, {"mean_abs" + unit, number(s.mean_abs)},
          {"median" + unit, number(s.median)}, {"rmse" + unit, number(s.rmse)},
          {"sigma_iqr" + unit, number(s.sigma_iqr)}, {"p95_abs" + unit, number(s.p95_abs)},
          {"max_abs" + unit, number(s.max_abs)}};
}

inline nlohmann::json distances(const metrics::DistanceSummary& d) {
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t k = 0; k < d.per_marker.keypoint_names.size(); ++k)
    per[d.per_marker.keypoint_names[k]] = {{"mean_mm", statistic(d.per_marker.per_keypoint_mm[k])},
                                          {"rmse_mm", statistic(d.per_marker.per_keypoint_rmse_mm[k])},
                                          {"points", d.per_marker.per_keypoint_mm[k].count}};
  return {{"distance", summary(d.distance_mm, "_mm")},
          {"marker_rmse_mean_mm", statistic(d.marker_rmse_mean_mm)},
          {"points_skipped", d.per_marker.skipped},
          {"per_marker", per}};
}

inline nlohmann::json limits(const metrics::LimitViolations& v) {
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t j = 0; j < v.coordinate_names.size(); ++j) per[v.coordinate_names[j]] = statistic(v.per_coordinate_v0[j]);
  return {{"v0", statistic(v.v0)},     {"v50", statistic(v.v50)},         {"v100", statistic(v.v100)},
          {"samples", v.v0.count},     {"below_lower", statistic(v.under)}, {"above_upper", statistic(v.over)},
          {"missing", v.missing},      {"per_coordinate_v0", per},        {"skipped_coordinates", v.skipped_coordinates}};
}

inline nlohmann::json poseNoise(const metrics::PoseNoise& p, const char* key) {
  return {{key, statistic(p.value)}, {"differences", p.value.count}, {"coordinates", p.coordinate_names.size()},
          {"skipped_differences", p.skipped_differences}};
}

inline nlohmann::json footfalls(const std::vector<metrics::Footfall>& fs, const metrics::SpatialParameters& p) {
  nlohmann::json a = nlohmann::json::array();
  for (std::size_t i = 0; i < fs.size(); ++i)
    a.push_back({{"side", metrics::toString(fs[i].side)},
                 {"heel_strike_s", number(fs[i].heel_strike_time)},
                 {"toe_off_s", number(fs[i].toe_off_time)},
                 {"heel_m", numbers({fs[i].heel.x(), fs[i].heel.y()})},
                 {"step_length_m", number(p.step_length[i])},
                 {"stride_length_m", number(p.stride_length[i])},
                 {"step_width_m", number(p.step_width[i])}});
  return a;
}

inline nlohmann::json walkway(const metrics::WalkwayComparison& c) {
  return {{"matched", c.matches.size()},
          {"unmatched_measured", c.unmatched_measured},
          {"unmatched_reference", c.unmatched_reference},
          {"heel_strike", summary(c.heel_strike_s, "_s")},
          {"toe_off", summary(c.toe_off_s, "_s")},
          {"heel_position", summary(c.heel_position_m, "_m")},
          {"step_length", summary(c.step_length_m, "_m")},
          {"stride_length", summary(c.stride_length_m, "_m")},
          {"step_width", summary(c.step_width_m, "_m")}};
}

inline nlohmann::json cycles(const metrics::GaitCycles& c) {
  return {{"count", c.count}, {"skipped", c.skipped}, {"mean", numbers(c.mean)}, {"sd", numbers(c.sd)}};
}

}  // namespace detail

/// The report as a JSON object (see the file comment). Cycle curves are in the model's units (rad, m).
inline nlohmann::json evaluationJson(const metrics::Evaluation& ev) {
  using namespace detail;
  nlohmann::json j = {{"generator", std::string("mmc ") + kVersion + " eval"}, {"frames", ev.frames},
                      {"fps", number(ev.fps)}, {"notes", ev.notes}};
  if (const auto& gc = ev.geometric_consistency) {
    nlohmann::json by = nlohmann::json::object();
    for (std::size_t i = 0; i < gc->thresholds_px.size(); ++i) {
      char key[32];
      std::snprintf(key, sizeof(key), "GC_%g", gc->thresholds_px[i]);
      by[key] = number(gc->fraction[i]);
    }
    j["geometric_consistency"] = {{"source", ev.geometric_consistency_source},
                                  {"detections", gc->detections},
                                  {"unprojectable", gc->unprojectable},
                                  {"keypoints_matched", gc->keypoints_matched},
                                  {"thresholds_px", gc->thresholds_px},
                                  {"fraction", by}};
  }
  if (ev.marker_error) j["marker_error"] = distances(*ev.marker_error);
  if (ev.limits) j["joint_limits"] = limits(*ev.limits);
  if (ev.limits_seed) j["joint_limits_seed"] = limits(*ev.limits_seed);
  // Pose noise: the seed's RMS (comparable with the paper's 0.047) under the plain name, the mean square after.
  if (ev.pose_noise_seed) j["pose_noise"] = poseNoise(*ev.pose_noise_seed, "rms_per_frame");
  if (ev.pose_noise) j["pose_noise_mean_square"] = poseNoise(*ev.pose_noise, "rad2_per_frame");
  nlohmann::json truth = nlohmann::json::object();
  if (ev.joint_angles) {
    nlohmann::json per = nlohmann::json::object();
    for (const auto& c : ev.joint_angles->coordinates)
      per[c.name] = {{c.rotational ? "rmse_deg" : "rmse_mm", statistic(c.rmse_reported)}, {"frames", c.rmse.count}};
    truth["joint_angles"] = {{"rotational_rmse_deg", statistic(ev.joint_angles->rotational_rmse_deg)},
                             {"translational_rmse_mm", statistic(ev.joint_angles->translational_rmse_mm)},
                             {"per_coordinate", per}};
  }
  if (ev.model_markers_truth_distance) truth["model_markers"] = distances(*ev.model_markers_truth_distance);
  if (ev.keypoints_vs_truth) truth["keypoints"] = distances(*ev.keypoints_vs_truth);
  if (ev.model_markers_aim_distance || ev.keypoints_vs_aim) {
    nlohmann::json aim = nlohmann::json::object();
    if (ev.model_markers_aim_distance) aim["model_markers"] = distances(*ev.model_markers_aim_distance);
    if (ev.keypoints_vs_aim) aim["keypoints"] = distances(*ev.keypoints_vs_aim);
    truth["aim_points"] = aim;
  }
  if (ev.subject) {
    nlohmann::json groups = nlohmann::json::object(), markers = nlohmann::json::object();
    for (std::size_t g = 0; g < ev.subject->scale_group_names.size(); ++g) {
      const Eigen::Vector3d& e = ev.subject->scale_relative_error[g];
      groups[ev.subject->scale_group_names[g]] = numbers({e.x(), e.y(), e.z()});
    }
    for (std::size_t m = 0; m < ev.subject->marker_names.size(); ++m)
      markers[ev.subject->marker_names[m]] = number(ev.subject->offset_error_mm[m]);
    truth["subject"] = {{"scale_mean_abs_relative_error", statistic(ev.subject->scale_mean_abs_relative_error)},
                        {"scale_relative_error", groups},
                        {"offset_mean_error_mm", statistic(ev.subject->offset_mean_error_mm)},
                        {"offset_error_mm", markers}};
  }
  if (ev.true_limits) truth["joint_limits"] = limits(*ev.true_limits);
  if (ev.true_pose_noise_seed) truth["pose_noise"] = poseNoise(*ev.true_pose_noise_seed, "rms_per_frame");
  if (ev.true_pose_noise) truth["pose_noise_mean_square"] = poseNoise(*ev.true_pose_noise, "rad2_per_frame");
  if (!truth.empty()) j["truth"] = truth;
  if (!ev.gait.empty()) {
    nlohmann::json gait = nlohmann::json::array();
    for (const auto& g : ev.gait) {
      nlohmann::json item = {{"source", g.source},
                             {"footfalls", g.footfalls.size()},
                             {"cadence_steps_per_min", number(g.cadence_steps_per_min)},
                             {"step_length", summary(g.step_length_m, "_m")},
                             {"stride_length", summary(g.stride_length_m, "_m")},
                             {"step_width", summary(g.step_width_m, "_m")},
                             {"footfall_list", footfalls(g.footfalls, g.parameters)}};
      if (g.walkway) item["walkway"] = walkway(*g.walkway);
      if (g.walkway_timing) item["walkway_timing"] = walkway(*g.walkway_timing);
      gait.push_back(item);
    }
    j["gait"] = gait;
  }
  if (!ev.cycles.empty()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& c : ev.cycles) {
      nlohmann::json item = {{"coordinate", c.coordinate},
                             {"side", metrics::toString(c.side)},
                             {"unit", c.unit},
                             {"range", number(c.range_deg)},
                             {"mean_rmse_vs_truth", number(c.mean_rmse_deg)},
                             {"cycles", cycles(c.cycles)}};
      if (c.truth) item["truth_cycles"] = cycles(*c.truth);
      a.push_back(item);
    }
    j["gait_cycles"] = a;
  }
  return j;
}

/// Writes evaluationJson(ev) to `file` atomically (indented by 2). Throws mmc::Error naming the file.
inline void writeEvaluationJson(const std::filesystem::path& file, const metrics::Evaluation& ev) {
  writeFileAtomically(file, evaluationJson(ev).dump(2) + "\n");
}

}  // namespace mmc::io
