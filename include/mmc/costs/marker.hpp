// The marker cost functors of biomechanical fitting: a model marker against a measured 3D point, soft joint limits,
// coordinate tasks, and the subject priors (scales toward the overall scale, left equal to right, marker offsets
// toward the model's placement).
//
// Marker residual (Werling et al. 2022's marker term, the published pipeline's fit): for marker m on body b,
//   p_m(q, s, o) = world_from_body_b(q, s) * (s_b .* o_m)            (kinematics::computeMarkers)
//   r = p_m - x_m  (m, world frame),  cost = 0.5 w rho(|r|^2)          w = marker weight * point confidence
// with rho a robust loss on the squared distance (ceres::HuberLoss wrapped in ceres::ScaledLoss(w) where the problem
// is assembled). Parameter blocks of MarkerCost, in this order:
//   q       [numCoordinates] the frame's coordinates (rad, m), one block per frame
//   s_g     [3] per scale group on the marker's path (markerScaleGroups(): the marker's body's group, then the
//           groups of the parents of the joints above it), each a 3-block inside one contiguous 3 x groups array
//   o_m     [3] the marker's offset in its body frame, before scaling (m)
// Analytic Jacobians from kinematics: dp/dq = the compact marker Jacobian (computeMarkerJacobians) scattered to the
// support coordinates, dp/ds_g = markerScaleJacobian's columns, dp/do = R_b diag(s_b) (markerOffsetJacobian).
// MarkerCostFunctor is the autodiff twin (forward kinematics on ceres::Jet) for checking and for researchers who
// want a variant.
//
// Joint limits (the published pipeline's soft limits, weight 5): per limited coordinate
//   r = sqrt(w) (q - upper) if q > upper, sqrt(w) (q - lower) if q < lower, else 0;  0.5 r^2 = 0.5 w max(0, .)^2.
// Subject priors (residuals, cost 0.5 r^2): ScalePrior sqrt(w) (s_g - s_0) over the 3 axes of a group against the
// subject's overall scale s_0 [1]; SymmetryPrior sqrt(w) (s_right - s_left); OffsetPrior sqrt(w) (o - o_model).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/kinematics.hpp>

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/evaluation_callback.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <memory>
#include <type_traits>
#include <vector>

namespace mmc::costs {

/// The scale groups whose scales move marker `marker` (the order of MarkerCost's scale blocks): the group of the
/// marker's body (if any), then the groups of the parents of the joints on its path to the root, each once.
inline std::vector<int> markerScaleGroups(const kinematics::Model<double>& model, int marker) {
  std::vector<int> groups;
  auto add = [&](int g) {
    if (g >= 0 && std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  };
  const int body = model.marker(marker).body;
  add(model.scaleGroup(body));
  for (int b = body; b >= 0; b = model.joint(b).parent) {
    const int parent = model.joint(b).parent;
    if (parent < 0) break;
    add(model.scaleGroup(parent));
  }
  return groups;
}

/// Forward kinematics and marker Jacobians of one frame, shared by all MarkerCost blocks of that frame so that a
/// frame's kinematics is computed once per evaluation, not once per marker. `q`, `group_scales` (3 x groups) and
/// `offsets` (3 x markers) point at the problem's parameter arrays; update() recomputes from their current values.
struct FrameKinematics {
  FrameKinematics(const kinematics::Model<double>& m, const double* q_values, const double* scales,
                  const double* marker_offsets)
      : model(&m), data(m), q(q_values), group_scales(scales), offsets(marker_offsets) {}

  /// Positions (and, when `jacobians`, the marker Jacobians) for the current parameter values.
  void update(bool jacobians) {
    kinematics::computeMarkers(*model, data, q, group_scales, offsets);
    if (jacobians) kinematics::computeMarkerJacobians(*model, data, q);
    has_jacobians = jacobians;
  }

  const kinematics::Model<double>* model;
  kinematics::Data<double> data;
  const double* q;
  const double* group_scales;
  const double* offsets;
  bool has_jacobians = false;
};

/// Calls FrameKinematics::update() on every frame before Ceres evaluates residuals (Ceres' EvaluationCallback: the
/// parameter arrays already hold the point being evaluated).
class FrameKinematicsCallback : public ceres::EvaluationCallback {
 public:
  explicit FrameKinematicsCallback(std::vector<FrameKinematics*> frames) : frames_(std::move(frames)) {}
  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    for (FrameKinematics* f : frames_)
      if (new_evaluation_point || (evaluate_jacobians && !f->has_jacobians)) f->update(evaluate_jacobians);
  }

 private:
  std::vector<FrameKinematics*> frames_;
};

/// The marker residual p_m(q, s, o) - x (3 residuals, m) with its analytic Jacobian; blocks as at the top of this
/// file. Two modes: with a FrameKinematics (the frame's kinematics precomputed by FrameKinematicsCallback for the
/// parameter arrays the blocks point into), or standalone (computes its own forward kinematics from the blocks it
/// is given; `base_scales` and `base_offsets` fill the groups and markers that are not its blocks; not thread-safe:
/// for tests, gradient checks and single problems).
class MarkerCost : public ceres::CostFunction {
 public:
  /// Standalone. `base_scales` (3 x groups) and `base_offsets` (3 x markers) are copied.
  MarkerCost(const kinematics::Model<double>& model, int marker, const Eigen::Vector3d& target,
             const Eigen::Matrix3Xd& base_scales, const Eigen::Matrix3Xd& base_offsets)
      : MarkerCost(model, marker, target) {
    check(base_scales.cols() == model.numScaleGroups() && base_offsets.cols() == model.numMarkers(), "MarkerCost",
          "expected ", model.numScaleGroups(), " scale groups and ", model.numMarkers(), " marker offsets, got ",
          base_scales.cols(), " and ", base_offsets.cols());
    own_ = std::make_unique<Own>(model, base_scales, base_offsets);
  }
  /// Reading `frame`, which must be updated (FrameKinematicsCallback) for the arrays the blocks point into.
  MarkerCost(const kinematics::Model<double>& model, int marker, const Eigen::Vector3d& target,
             const FrameKinematics* frame)
      : MarkerCost(model, marker, target) {
    check(frame != nullptr && frame->model == &model, "MarkerCost", "the frame kinematics is of another model");
    frame_ = frame;
  }

  int marker() const { return marker_; }
  const std::vector<int>& scaleGroups() const { return groups_; }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const kinematics::Model<double>& model = *model_;
    const kinematics::Data<double>* data;
    if (own_) {
      Own& o = *own_;
      for (std::size_t k = 0; k < groups_.size(); ++k)
        for (int i = 0; i < 3; ++i) o.scales(i, groups_[k]) = parameters[1 + k][i];
      for (int i = 0; i < 3; ++i) o.offsets(i, marker_) = parameters[1 + groups_.size()][i];
      kinematics::computeMarkers(model, o.data, parameters[0], o.scales.data(), o.offsets.data());
      if (jacobians) kinematics::computeMarkerJacobians(model, o.data, parameters[0]);
      data = &o.data;
    } else {
      data = &frame_->data;
      if (jacobians && !frame_->has_jacobians) return false;
    }
    const auto p = data->marker_positions.col(marker_);
    for (int i = 0; i < 3; ++i) residuals[i] = p[i] - target_[i];
    if (!jacobians) return true;
    const int nq = model.numCoordinates();
    if (jacobians[0]) {  // 3 x nq, row-major
      std::fill(jacobians[0], jacobians[0] + 3 * nq, 0.0);
      const auto& coords = model.supportCoordinates(model.marker(marker_).body);
      const double* J = data->marker_jacobian.data() + 3 * model.markerJacobianOffset(marker_);
      for (std::size_t c = 0; c < coords.size(); ++c)
        for (int i = 0; i < 3; ++i) jacobians[0][i * nq + coords[c]] = J[3 * c + i];
    }
    bool need_scales = false;
    for (std::size_t k = 0; k < groups_.size(); ++k) need_scales = need_scales || jacobians[1 + k];
    if (need_scales) {
      const double* offsets = own_ ? own_->offsets.data() : frame_->offsets;
      kinematics::markerScaleJacobian(model, *data, marker_, scale_jacobian_, offsets);
      for (std::size_t k = 0; k < groups_.size(); ++k) {
        if (!jacobians[1 + k]) continue;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) jacobians[1 + k][3 * i + j] = scale_jacobian_(i, 3 * groups_[k] + j);
      }
    }
    if (double* Jo = jacobians[1 + groups_.size()]) {
      const Eigen::Matrix3d D = kinematics::markerOffsetJacobian(model, *data, marker_);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Jo[3 * i + j] = D(i, j);
    }
    return true;
  }

 private:
  MarkerCost(const kinematics::Model<double>& model, int marker, const Eigen::Vector3d& target)
      : model_(&model), marker_(marker), target_(target) {
    check(marker >= 0 && marker < model.numMarkers(), "MarkerCost", "marker ", marker, " is not one of the model's ",
          model.numMarkers());
    check(target.allFinite(), "MarkerCost", "marker '", model.marker(marker).name,
          "': expected a finite target point, got [", target.transpose(), "]");
    groups_ = markerScaleGroups(model, marker);
    mutable_parameter_block_sizes()->push_back(model.numCoordinates());
    for (std::size_t k = 0; k < groups_.size(); ++k) mutable_parameter_block_sizes()->push_back(3);
    mutable_parameter_block_sizes()->push_back(3);
    set_num_residuals(3);
  }
  struct Own {
    Own(const kinematics::Model<double>& model, const Eigen::Matrix3Xd& s, const Eigen::Matrix3Xd& o)
        : data(model), scales(s), offsets(o) {}
    kinematics::Data<double> data;
    Eigen::Matrix3Xd scales, offsets;
  };
  const kinematics::Model<double>* model_;
  int marker_;
  Eigen::Vector3d target_;
  std::vector<int> groups_;
  const FrameKinematics* frame_ = nullptr;
  std::unique_ptr<Own> own_;
  mutable Eigen::Matrix<double, 3, Eigen::Dynamic> scale_jacobian_;
};

/// The model cast to a Jet type and a Data for it, shared by the autodiff marker functors of one problem (one
/// Data: evaluate such a problem on one thread).
template <int kStride>
struct JetKinematics {
  using Jet = ceres::Jet<double, kStride>;
  explicit JetKinematics(const kinematics::Model<double>& plain_model)
      : model(plain_model.template cast<Jet>()), data(model), plain(plain_model), plain_data(plain) {}
  kinematics::Model<Jet> model;
  kinematics::Data<Jet> data;
  kinematics::Model<double> plain;  ///< for evaluations without derivatives
  kinematics::Data<double> plain_data;
};

/// Autodiff twin of MarkerCost (same blocks and residuals) for ceres::DynamicAutoDiffCostFunction: forward
/// kinematics of the model cast to the Jet type. `base_scales` / `base_offsets` fill what is not a block.
template <int kStride = 4>
struct MarkerCostFunctor {
  using Jet = ceres::Jet<double, kStride>;
  MarkerCostFunctor(std::shared_ptr<JetKinematics<kStride>> kinematics, const kinematics::Model<double>& model,
                    int marker, const Eigen::Vector3d& target, const Eigen::Matrix3Xd& base_scales,
                    const Eigen::Matrix3Xd& base_offsets)
      : kinematics_(std::move(kinematics)),
        marker_(marker),
        groups_(markerScaleGroups(model, marker)),
        target_(target),
        scales_(base_scales),
        offsets_(base_offsets) {}

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    Eigen::Matrix<T, 3, Eigen::Dynamic> scales = scales_.template cast<T>(), offsets = offsets_.template cast<T>();
    for (std::size_t k = 0; k < groups_.size(); ++k)
      for (int i = 0; i < 3; ++i) scales(i, groups_[k]) = parameters[1 + k][i];
    for (int i = 0; i < 3; ++i) offsets(i, marker_) = parameters[1 + groups_.size()][i];
    if constexpr (std::is_same_v<T, double>) {
      kinematics::computeMarkers(kinematics_->plain, kinematics_->plain_data, parameters[0], scales.data(),
                                 offsets.data());
      for (int i = 0; i < 3; ++i) residuals[i] = kinematics_->plain_data.marker_positions(i, marker_) - target_[i];
    } else {
      kinematics::computeMarkers(kinematics_->model, kinematics_->data, parameters[0], scales.data(),
                                 offsets.data());
      for (int i = 0; i < 3; ++i) residuals[i] = kinematics_->data.marker_positions(i, marker_) - T(target_[i]);
    }
    return true;
  }

  /// The cost function with MarkerCost's block sizes; `kinematics` null: one of its own.
  static ceres::CostFunction* Create(const kinematics::Model<double>& model, int marker,
                                     const Eigen::Vector3d& target, const Eigen::Matrix3Xd& base_scales,
                                     const Eigen::Matrix3Xd& base_offsets,
                                     std::shared_ptr<JetKinematics<kStride>> kinematics = nullptr) {
    if (!kinematics) kinematics = std::make_shared<JetKinematics<kStride>>(model);
    auto* functor = new MarkerCostFunctor(kinematics, model, marker, target, base_scales, base_offsets);
    auto* cost = new ceres::DynamicAutoDiffCostFunction<MarkerCostFunctor, kStride>(functor);
    cost->AddParameterBlock(model.numCoordinates());
    for (std::size_t k = 0; k < functor->groups_.size(); ++k) cost->AddParameterBlock(3);
    cost->AddParameterBlock(3);
    cost->SetNumResiduals(3);
    return cost;
  }

 private:
  std::shared_ptr<JetKinematics<kStride>> kinematics_;
  int marker_;
  std::vector<int> groups_;
  Eigen::Vector3d target_;
  Eigen::Matrix3Xd scales_, offsets_;
};

/// One coordinate's soft limit or task residual, on the whole q block.
struct CoordinateTerm {
  int coordinate = -1;
  double lower = -INFINITY, upper = INFINITY;  ///< a limit: residual outside [lower, upper]; a task: lower = upper
  double weight = 1.0;
};

/// Soft joint limits and coordinate tasks on one frame's q block [numCoordinates]: one residual per term,
///   sqrt(w) (q_c - upper) above upper, sqrt(w) (q_c - lower) below lower, 0 inside (a task is lower = upper =
///   its value). Analytic (the Jacobian is sqrt(w) on the active terms).
class CoordinateTermsCost : public ceres::CostFunction {
 public:
  CoordinateTermsCost(int num_coordinates, std::vector<CoordinateTerm> terms) : terms_(std::move(terms)) {
    for (const CoordinateTerm& t : terms_) {
      check(t.coordinate >= 0 && t.coordinate < num_coordinates, "CoordinateTermsCost", "coordinate ",
            t.coordinate, " is not one of ", num_coordinates);
      check(!(t.lower > t.upper) && std::isfinite(t.weight) && t.weight >= 0.0, "CoordinateTermsCost",
            "coordinate ", t.coordinate, ": expected lower <= upper and a finite weight >= 0");
    }
    mutable_parameter_block_sizes()->push_back(num_coordinates);
    set_num_residuals(static_cast<int>(terms_.size()));
  }

  /// The residual of term `t` at q and d(residual)/dq_c.
  static double residual(const CoordinateTerm& t, double q, double* derivative = nullptr) {
    const double root = std::sqrt(t.weight);
    double r = 0.0, d = 0.0;
    if (q > t.upper) {
      r = root * (q - t.upper);
      d = root;
    } else if (q < t.lower) {
      r = root * (q - t.lower);
      d = root;
    }
    if (derivative) *derivative = d;
    return r;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int nq = parameter_block_sizes()[0];
    if (jacobians && jacobians[0]) std::fill(jacobians[0], jacobians[0] + terms_.size() * nq, 0.0);
    for (std::size_t i = 0; i < terms_.size(); ++i) {
      double d;
      residuals[i] = residual(terms_[i], parameters[0][terms_[i].coordinate], &d);
      if (jacobians && jacobians[0]) jacobians[0][i * nq + terms_[i].coordinate] = d;
    }
    return true;
  }

  const std::vector<CoordinateTerm>& terms() const { return terms_; }

 private:
  std::vector<CoordinateTerm> terms_;
};

/// The soft limits of every unlocked coordinate with finite limits, each with `weight` (the published 5), except
/// the coordinates in `skip`: the root's six (where the body is in the room and which way it faces are not joint
/// angles; OpenSim's pelvis_tz range of +-3 m is shorter than a walkway).
inline std::vector<CoordinateTerm> softJointLimits(const kinematics::Model<double>& model, double weight,
                                                   const std::vector<int>& skip = {}) {
  std::vector<CoordinateTerm> terms;
  for (int c = 0; c < model.numCoordinates(); ++c) {
    const auto& coordinate = model.coordinate(c);
    if (coordinate.locked || !(std::isfinite(coordinate.lower) || std::isfinite(coordinate.upper))) continue;
    if (std::find(skip.begin(), skip.end(), c) != skip.end()) continue;
    terms.push_back({c, coordinate.lower, coordinate.upper, weight});
  }
  return terms;
}

/// sqrt(w) (s_g - s_0): blocks s_g [3], s_0 [1] (dimensionless).
struct ScalePrior {
  explicit ScalePrior(double weight) : root_(std::sqrt(weight)) {}
  template <typename T>
  bool operator()(const T* const s, const T* const overall, T* residuals) const {
    for (int i = 0; i < 3; ++i) residuals[i] = T(root_) * (s[i] - overall[0]);
    return true;
  }
  static ceres::CostFunction* Create(double weight) {
    return new ceres::AutoDiffCostFunction<ScalePrior, 3, 3, 1>(new ScalePrior(weight));
  }

 private:
  double root_;
};

/// sqrt(w) (s_right - s_left): blocks s_right [3], s_left [3].
struct SymmetryPrior {
  explicit SymmetryPrior(double weight) : root_(std::sqrt(weight)) {}
  template <typename T>
  bool operator()(const T* const right, const T* const left, T* residuals) const {
    for (int i = 0; i < 3; ++i) residuals[i] = T(root_) * (right[i] - left[i]);
    return true;
  }
  static ceres::CostFunction* Create(double weight) {
    return new ceres::AutoDiffCostFunction<SymmetryPrior, 3, 3, 3>(new SymmetryPrior(weight));
  }

 private:
  double root_;
};

/// sqrt(w) (o - o_model): block o [3] (m, body frame before scaling).
struct OffsetPrior {
  OffsetPrior(const Eigen::Vector3d& model_offset, double weight) : model_offset_(model_offset), root_(std::sqrt(weight)) {}
  template <typename T>
  bool operator()(const T* const o, T* residuals) const {
    for (int i = 0; i < 3; ++i) residuals[i] = T(root_) * (o[i] - T(model_offset_[i]));
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& model_offset, double weight) {
    return new ceres::AutoDiffCostFunction<OffsetPrior, 3, 3>(new OffsetPrior(model_offset, weight));
  }

 private:
  Eigen::Vector3d model_offset_;
  double root_;
};

}  // namespace mmc::costs
