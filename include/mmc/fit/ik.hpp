// Per-frame inverse kinematics: the coordinates of one frame that put the model's markers on measured 3D points, for
// a known subject (scales, marker offsets). A small dense Levenberg-Marquardt on the terms of costs/marker.hpp (the
// marker residual with a Huber loss on its distance, soft joint limits, coordinate tasks, optional smoothness toward
// a previous pose), with analytic Jacobians from kinematics: used warm-started frame after frame (tracking), and cold
// (pelvis first, restarted over the heading) where there is nothing to start from.
//
// Cost (the same as the Ceres problems of fit/subject_fit.hpp assemble from MarkerCost and CoordinateTermsCost):
//   0.5 sum_m w_m rho(|p_m(q) - x_m|^2) + 0.5 sum_c r_c(q)^2 + 0.5 w_s |q - q_prev|^2
// rho = ceres::HuberLoss(delta): s below delta^2, 2 delta sqrt(s) - delta^2 beyond; w_m = marker weight x point
// confidence. Gauss-Newton normal equations with the robust weight rho'(s) (iteratively reweighted), damped by
// lambda diag(H) (Marquardt), locked coordinates held at their value; assembled from per-subtree sums of the marker
// terms (assemble()) and factored along the coordinate tree (dampedStepTree()): a tracking frame of the
// 40-coordinate, 87-marker model in about 26 us on a 2.1 GHz EPYC core (BM_TrackingIkFrame).
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/types.hpp>
#include <mmc/costs/marker.hpp>
#include <mmc/kinematics.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::fit {

/// The knobs of per-frame IK (defaults: the published soft limits, a 3 cm Huber knee).
struct IkOptions {
  double huber_m = 0.03;            ///< delta of the Huber loss on the marker distance (m); +inf: least squares
  /// Soft joint limits on every unlocked coordinate with limits but the root's (IkSolver::rootCoordinates()).
  bool soft_limits = true;
  double joint_limit_weight = 5.0;  ///< their weight (the published pipeline's 5)
  /// Hard limits instead (for comparison, as the published ablation): coordinates held inside their range, steps
  /// projected onto it (IK) or Ceres parameter bounds (the subject fit); the root's coordinates stay free.
  bool hard_limits = false;
  std::vector<costs::CoordinateTerm> tasks;  ///< coordinate tasks (e.g. hold subtalar near 0)
  /// Weight of 0.5 w |q - q_prev|^2 toward the previous frame's solution when tracking (rad^-2 units as the
  /// limits; 0: off).
  double smoothness_weight = 0.0;
  int max_iterations = 50;
  double function_tolerance = 1e-6;   ///< stop when the relative cost decrease is below this (Ceres default)
  double step_tolerance = 1e-6;       ///< stop when the largest coordinate step is below this (rad, m)
  int min_markers = 6;                ///< fewer usable markers in a frame: not solved
  /// Tracking: a warm-started frame whose RMS marker distance is above this (m) is solved cold as well, and the
  /// better of the two is kept.
  double restart_rms_m = 0.04;
  /// Tracking: markers farther than this from the solved model marker (m) are outliers (a wrong detection, a swapped
  /// side): dropped from the frame and the frame solved again, once; +inf: none dropped.
  double outlier_m = 0.1;
};

/// The outcome of one frame.
struct FrameIk {
  bool solved = false;  ///< false: too few markers (q left as it was given)
  int iterations = 0;
  int markers = 0;          ///< markers used
  double rms_m = kNaN;      ///< sqrt(mean |p - x|^2) over the markers used (m)
  double max_m = kNaN;      ///< the largest marker distance (m)
  double cost = kNaN;       ///< the final cost
  bool restarted = false;   ///< a cold solve was tried (tracking)
  int outliers = 0;         ///< markers dropped as outliers (tracking)

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

/// Per-frame IK for one model. Holds its own kinematics Data and scratch: one solver per thread.
class IkSolver {
 public:
  IkSolver(const kinematics::Model<double>& model, IkOptions options)
      : model_(&model),
        options_(std::move(options)),
        data_(model),
        all_(model.numCoordinates(), true),
        body_sums_(model.numBodies()) {
    const int nq = model.numCoordinates();
    for (int c = 0; c < nq; ++c)
      if (!model.coordinate(c).locked) {
        free_coordinates_.push_back(c);
      }
    findRoot();
    setUpAssembly();
    if (options_.hard_limits)
      hard_ = costs::softJointLimits(model, 1.0, root_coordinates_);
    else if (options_.soft_limits)
      terms_ = costs::softJointLimits(model, options_.joint_limit_weight, root_coordinates_);
    for (const auto& t : options_.tasks) terms_.push_back(t);
  }

  const IkOptions& options() const { return options_; }
  /// The coordinate terms of the cost: the soft limits and the tasks.
  const std::vector<costs::CoordinateTerm>& coordinateTerms() const { return terms_; }
  /// With hard_limits: the ranges the coordinates are held in.
  const std::vector<costs::CoordinateTerm>& hardLimits() const { return hard_; }
  /// The coordinates common to every marker's path (the pelvis' six for a full-body model), and among them the
  /// rotation about the axis closest to world Z at the default pose (the heading), -1 if none.
  const std::vector<int>& rootCoordinates() const { return root_coordinates_; }
  int headingCoordinate() const { return heading_; }

  /// Solves one frame from `q` (in: the start, out: the solution). `targets` (3 x markers, model order; NaN: not
  /// measured) and `weights` (per marker, marker weight x confidence; <= 0: unused); `scales` (3 x groups) and
  /// `offsets` (3 x markers) as kinematics::computeMarkers takes them. `previous` (may be null) is the pose the
  /// smoothness term pulls toward.
  FrameIk solve(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                const Eigen::VectorXd& weights, Eigen::VectorXd& q, const Eigen::VectorXd* previous = nullptr) {
    checkInputs(targets, weights, q);
    return levenbergMarquardt(scales, offsets, targets, weights, q, previous, all_, nullptr);
  }

  /// Solves one frame without a start: the root coordinates first from the defaults on the root body's markers (all
  /// markers when it has fewer than three), restarted with the heading at 0, 90, 180 and 270 degrees; then from the
  /// best, outward joint by joint (the coordinates of the bodies up to a path length, on their markers), then all
  /// coordinates. `q` is output only.
  FrameIk solveCold(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                    const Eigen::VectorXd& weights, Eigen::VectorXd& q) {
    q = model_->defaultCoordinates();
    checkInputs(targets, weights, q);
    if (usable(targets, weights, nullptr) < options_.min_markers) return {};
    std::vector<bool> root_mask(model_->numCoordinates(), false), translation_mask = root_mask;
    for (int c : root_coordinates_) {
      root_mask[c] = true;
      if (!model_->coordinate(c).rotational) translation_mask[c] = true;
    }
    const std::vector<bool>* subset = usable(targets, weights, &root_markers_) >= 3 ? &root_markers_ : nullptr;
    Eigen::VectorXd best = q;
    double best_cost = std::numeric_limits<double>::infinity();
    int iterations = 0;
    const double quarter = 1.5707963267948966;
    const int starts = heading_ >= 0 ? 4 : 1;
    for (int k = 0; k < starts; ++k) {
      Eigen::VectorXd start = model_->defaultCoordinates();
      if (heading_ >= 0) start[heading_] = k * quarter;
      FrameIk t = levenbergMarquardt(scales, offsets, targets, weights, start, nullptr, translation_mask, subset);
      FrameIk r = levenbergMarquardt(scales, offsets, targets, weights, start, nullptr, root_mask, subset);
      iterations += t.iterations + r.iterations;
      if (r.solved && r.cost < best_cost) {
        best_cost = r.cost;
        best = start;
      }
    }
    // Two ways on from the best root pose, the better kept: all coordinates at once; and outward from the root (the
    // coordinates of the bodies whose paths have at most d coordinates, on their markers, for increasing d), so
    // that a distal marker never pulls a proximal joint into a wrong branch (raised arms from arms down).
    std::vector<bool> all(model_->numCoordinates(), true);
    q = best;
    FrameIk result = levenbergMarquardt(scales, offsets, targets, weights, q, nullptr, all, nullptr);
    iterations += result.iterations;
    Eigen::VectorXd outward = best;
    std::vector<bool> mask(model_->numCoordinates(), false), near(model_->numMarkers(), false);
    for (std::size_t depth : marker_depths_) {
      for (int m = 0; m < model_->numMarkers(); ++m) {
        const auto& path = model_->supportCoordinates(model_->marker(m).body);
        if (path.size() > depth) continue;
        near[m] = true;
        for (int c : path) mask[c] = true;
      }
      iterations += levenbergMarquardt(scales, offsets, targets, weights, outward, nullptr, mask, &near).iterations;
    }
    const FrameIk staged = levenbergMarquardt(scales, offsets, targets, weights, outward, nullptr, all, nullptr);
    iterations += staged.iterations;
    if (staged.solved && (!result.solved || staged.cost < result.cost)) {
      result = staged;
      q = outward;
    }
    result.iterations = iterations;
    wrapRootAngles(q);
    return result;
  }

  /// Brings the root's rotational coordinates (which no limit term holds) to within pi of the middle of their range
  /// (of 0 when unbounded): the same pose, but not pelvis_rotation = 720 degrees after a restart at another heading.
  void wrapRootAngles(Eigen::VectorXd& q) const {
    const double two_pi = 6.283185307179586;
    for (int c : root_coordinates_) {
      const auto& coordinate = model_->coordinate(c);
      if (!coordinate.rotational || coordinate.locked) continue;
      const double center = std::isfinite(coordinate.lower) && std::isfinite(coordinate.upper)
                                ? 0.5 * (coordinate.lower + coordinate.upper)
                                : 0.0;
      q[c] -= two_pi * std::floor((q[c] - center + 0.5 * two_pi) / two_pi);
    }
  }

  /// Tracking: a warm start from `q`, and a cold solve as well when the warm one ends above restart_rms_m; in
  /// either, markers beyond outlier_m dropped and the frame solved again. The better of warm and cold (by the cost
  /// of all the frame's markers) is kept. `before` (may be null) is the solution of the frame before the one `q`
  /// holds: the warm start is then extrapolated at constant velocity, q + (q - before) (rotations by their
  /// difference wrapped to +-pi, inside the range with hard_limits), where that fits this frame's markers better
  /// than q. Not solved (too few markers): `q` is left as it was given.
  FrameIk track(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                const Eigen::VectorXd& weights, Eigen::VectorXd& q, bool have_start,
                const Eigen::VectorXd* before = nullptr) {
    if (!have_start) {
      FrameIk r = withoutOutliers(scales, offsets, targets, weights, q, nullptr, true);
      r.restarted = true;
      return r;
    }
    checkInputs(targets, weights, q);
    previous_ = q;
    const Eigen::VectorXd* previous = options_.smoothness_weight > 0.0 ? &previous_ : nullptr;
    const bool predicted = before && predict(scales, offsets, targets, weights, q, previous, *before);
    FrameIk warm =
        withoutOutliers(scales, offsets, targets, weights, q, previous, false, predicted ? &start_ : nullptr);
    if (!warm.solved) q = previous_;
    if (!warm.solved || warm.rms_m <= options_.restart_rms_m) return warm;
    Eigen::VectorXd cold_q;
    FrameIk cold = withoutOutliers(scales, offsets, targets, weights, cold_q, nullptr, true);
    const double warm_cost = evaluate(scales, offsets, targets, weights, q, nullptr, nullptr, false, nullptr);
    const double cold_cost = cold.solved
                                 ? evaluate(scales, offsets, targets, weights, cold_q, nullptr, nullptr, false, nullptr)
                                 : std::numeric_limits<double>::infinity();
    if (cold_cost < warm_cost) {
      q = cold_q;
      cold.restarted = true;
      cold.iterations += warm.iterations;
      return cold;
    }
    warm.restarted = true;
    return warm;
  }

 private:
  /// track()'s constant-velocity start: q becomes q + (q - before) when that lowers the frame's cost; true then,
  /// with its evaluation in data_, the body sums and start_ (what levenbergMarquardt() would compute first).
  bool predict(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
               const Eigen::VectorXd& weights, Eigen::VectorXd& q, const Eigen::VectorXd* previous,
               const Eigen::VectorXd& before) {
    check(before.size() == q.size(), "IkSolver::track", "expected ", q.size(), " coordinates before the start, got ",
          before.size());
    predicted_ = q;
    for (int c : free_coordinates_) {
      const double velocity = q[c] - before[c];
      const bool wrap = model_->coordinate(c).rotational && std::abs(velocity) > 3.141592653589793;
      predicted_[c] += wrap ? std::remainder(velocity, 6.283185307179586) : velocity;
    }
    holdInRange(predicted_);
    if (!predicted_.allFinite() || usable(targets, weights, nullptr) < options_.min_markers) return false;
    const double at_q = evaluate(scales, offsets, targets, weights, q, previous, nullptr, false, nullptr);
    start_ = FrameIk();
    if (!(evaluate(scales, offsets, targets, weights, predicted_, previous, nullptr, true, &start_) < at_q))
      return false;
    q = predicted_;
    return true;
  }

  /// With hard_limits, the coordinates clamped into their ranges.
  void holdInRange(Eigen::VectorXd& q) const {
    if (options_.hard_limits)
      for (const costs::CoordinateTerm& t : hard_) q[t.coordinate] = std::clamp(q[t.coordinate], t.lower, t.upper);
  }

  /// solve() or solveCold(), then the markers beyond outlier_m dropped and the frame solved again from there.
  /// `evaluated` (warm only, may be null): q's evaluation is in data_ and the body sums (see levenbergMarquardt()).
  FrameIk withoutOutliers(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                          const Eigen::VectorXd& weights, Eigen::VectorXd& q, const Eigen::VectorXd* previous,
                          bool cold, const FrameIk* evaluated = nullptr) {
    FrameIk r = cold ? solveCold(scales, offsets, targets, weights, q)
                     : levenbergMarquardt(scales, offsets, targets, weights, q, previous, all_, nullptr, evaluated);
    if (!r.solved || !(r.max_m > options_.outlier_m)) return r;
    // The markers at q (data_ may hold the solve's last, rejected, trial).
    kinematics::computeMarkers(*model_, data_, q.data(), scales, offsets);
    inliers_ = weights;
    int dropped = 0;
    for (int m = 0; m < model_->numMarkers(); ++m)
      if (used(targets, weights, m, nullptr) && (data_.marker_positions.col(m) - targets.col(m)).norm() > options_.outlier_m) {
        inliers_[m] = 0.0;
        ++dropped;
      }
    if (usable(targets, inliers_, nullptr) < options_.min_markers) return r;
    Eigen::VectorXd again = q;
    FrameIk second = solve(scales, offsets, targets, inliers_, again, previous);
    if (!second.solved) return r;
    q = again;
    second.iterations += r.iterations;
    second.outliers = dropped;
    return second;
  }

  void checkInputs(const Eigen::Matrix3Xd& targets, const Eigen::VectorXd& weights, const Eigen::VectorXd& q) const {
    check(targets.cols() == model_->numMarkers() && weights.size() == model_->numMarkers(), "IkSolver",
          "expected targets and weights for the model's ", model_->numMarkers(), " markers, got ", targets.cols(),
          " and ", weights.size());
    check(q.size() == model_->numCoordinates() && q.allFinite(), "IkSolver", "expected ", model_->numCoordinates(),
          " finite coordinates");
  }

  bool used(const Eigen::Matrix3Xd& targets, const Eigen::VectorXd& weights, int m,
            const std::vector<bool>* subset) const {
    return weights[m] > 0.0 && std::isfinite(weights[m]) && targets.col(m).allFinite() &&
           (!subset || (*subset)[m]);
  }
  int usable(const Eigen::Matrix3Xd& targets, const Eigen::VectorXd& weights, const std::vector<bool>* subset) const {
    int n = 0;
    for (int m = 0; m < model_->numMarkers(); ++m) n += used(targets, weights, m, subset);
    return n;
  }

  void findRoot() {
    const kinematics::Model<double>& model = *model_;
    root_markers_.assign(model.numMarkers(), false);
    if (model.numMarkers() == 0) return;
    std::vector<int> common = model.supportCoordinates(model.marker(0).body);
    for (int m = 1; m < model.numMarkers(); ++m) {
      const auto& path = model.supportCoordinates(model.marker(m).body);
      std::vector<int> kept;
      for (int c : common)
        if (std::find(path.begin(), path.end(), c) != path.end()) kept.push_back(c);
      common = kept;
    }
    root_coordinates_ = common;
    for (int m = 0; m < model.numMarkers(); ++m) {
      const std::size_t depth = model.supportCoordinates(model.marker(m).body).size();
      if (depth > common.size() &&
          std::find(marker_depths_.begin(), marker_depths_.end(), depth) == marker_depths_.end())
        marker_depths_.push_back(depth);
    }
    std::sort(marker_depths_.begin(), marker_depths_.end());
    for (int m = 0; m < model.numMarkers(); ++m)
      root_markers_[m] = model.supportCoordinates(model.marker(m).body).size() == common.size();
    // The heading: the root rotation whose axis is closest to world Z at the default pose.
    const Eigen::VectorXd q = model.defaultCoordinates();
    kinematics::forwardKinematics(model, data_, q.data());
    kinematics::computeDofColumns(model, data_, q.data());
    double best = 0.5;  // |cos| of at most 60 degrees from vertical
    for (int d = 0; d < model.numDofs(); ++d) {
      const int c = model.dofs()[d].coordinate;
      if (std::find(common.begin(), common.end(), c) == common.end() || !model.coordinate(c).rotational ||
          model.coordinate(c).locked)
        continue;
      const double n = data_.dof_angular[d].norm();
      if (n <= 0.0) continue;
      const double alignment = std::abs(data_.dof_angular[d].z()) / n;
      if (alignment > best) {
        best = alignment;
        heading_ = c;
      }
    }
  }

  void setUpAssembly() {
    const kinematics::Model<double>& model = *model_;
    std::vector<bool> has_markers(model.numBodies(), false);
    for (int b : model.bodiesWithMarkers()) has_markers[b] = true;
    const std::vector<int>& order = model.fkOrder();  // parents before children
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
      if (!has_markers[*it]) continue;
      sum_bodies_.push_back(*it);
      if (model.joint(*it).parent >= 0) has_markers[model.joint(*it).parent] = true;
    }
    pair_begin_.assign(model.numDofs() + 1, 0);
    for (int d = 0; d < model.numDofs(); ++d) {
      const kinematics::Dof& dof = model.dofs()[d];
      pair_begin_[d] = static_cast<int>(pair_dofs_.size());
      if (dof.coordinate < 0 || model.coordinate(dof.coordinate).locked || !has_markers[dof.joint]) continue;
      assembly_dofs_.push_back(d);
      for (const kinematics::SupportEntry& e : model.supportDofs(dof.joint)) {
        const kinematics::Dof& other = model.dofs()[e.dof];
        if (other.coordinate < 0 || model.coordinate(other.coordinate).locked) continue;
        if (other.joint == dof.joint && e.dof > d) continue;
        pair_dofs_.push_back(e.dof);
      }
    }
    pair_begin_[model.numDofs()] = static_cast<int>(pair_dofs_.size());
    // The coordinates as a tree: each unlocked coordinate's parent is the unlocked coordinate before it on the path
    // of its first joint (the topmost when its joints are on one path). H couples two coordinates only when a marker's
    // path holds both; when every marker path is a chain of parents, H's pattern is the tree's (tree_) and
    // dampedStepTree() applies; otherwise (a coordinate driving joints on two branches) the dense LLT.
    const int nq = model.numCoordinates();
    coordinate_parent_.assign(nq, -1);
    depth_.assign(nq, 0);
    std::vector<bool> seen(nq, false);
    for (const kinematics::Dof& dof : model.dofs()) {
      const int c = dof.coordinate;
      if (c < 0 || seen[c] || model.coordinate(c).locked) continue;
      seen[c] = true;
      for (int a : model.supportCoordinates(dof.joint)) {
        if (a == c) break;
        if (model.coordinate(a).locked) continue;
        coordinate_parent_[c] = a;
        ++depth_[c];
      }
    }
    tree_ = true;
    for (int b : model.bodiesWithMarkers()) {
      int above = -1;
      for (int c : model.supportCoordinates(b)) {
        if (model.coordinate(c).locked) continue;
        if (coordinate_parent_[c] != above) tree_ = false;
        above = c;
      }
    }
  }

  /// The cost at q, with the frame's statistics into `stats` (may be null); when `sums`, also the per-body sums of the
  /// marker terms that assemble() needs. Leaves data_ at q.
  double evaluate(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                  const Eigen::VectorXd& weights, const Eigen::VectorXd& q, const Eigen::VectorXd* previous,
                  const std::vector<bool>* subset, bool sums, FrameIk* stats) {
    const kinematics::Model<double>& model = *model_;
    kinematics::computeMarkers(model, data_, q.data(), scales, offsets);
    if (sums)
      for (int b : sum_bodies_) body_sums_[b] = BodySums();
    const double delta = options_.huber_m, delta2 = delta * delta;
    double cost = 0.0, sum_sq = 0.0, max_sq = 0.0;
    int count = 0;
    for (int m = 0; m < model.numMarkers(); ++m) {
      if (!used(targets, weights, m, subset)) continue;
      const Eigen::Vector3d p = data_.marker_positions.col(m);
      const Eigen::Vector3d e = p - targets.col(m);
      const double s = e.squaredNorm();
      double rho = s, rho1 = 1.0;
      if (s > delta2) {
        const double d = std::sqrt(s);
        rho = 2.0 * delta * d - delta2;
        rho1 = delta / d;
      }
      cost += 0.5 * weights[m] * rho;
      sum_sq += s;
      max_sq = std::max(max_sq, s);
      ++count;
      if (!sums) continue;
      // The Gauss-Newton terms with the robust weight rho'(s) (IRLS), summed per body (see assemble()).
      const double w = weights[m] * rho1;
      BodySums& b = body_sums_[model.marker(m).body];
      b.weight += w;
      b.p += w * p;
      b.pp.noalias() += (w * p) * p.transpose();
      b.e += w * e;
      b.pe += w * p.cross(e);
    }
    for (const costs::CoordinateTerm& t : terms_) {
      const double r = costs::CoordinateTermsCost::residual(t, q[t.coordinate], nullptr);
      cost += 0.5 * r * r;
    }
    if (previous)
      for (int c : free_coordinates_) {
        const double r = q[c] - (*previous)[c];
        cost += 0.5 * options_.smoothness_weight * r * r;
      }
    if (stats) {
      stats->markers = count;
      stats->rms_m = count ? std::sqrt(sum_sq / count) : FrameIk::kNaN;
      stats->max_m = count ? std::sqrt(max_sq) : FrameIk::kNaN;
      stats->cost = cost;
    }
    return cost;
  }

  /// The Gauss-Newton H (into hessian_, see setUpSystem()) and gradient g_ over the n coordinates of the system at q,
  /// from the last evaluate(..., sums = true), which must have been at the same q (data_ holds its kinematics).
  ///
  /// A point p on a body moved by dof d moves by v_d + w_d x p = v_d - [p]x w_d per unit rate (the dof's spatial
  /// column (v_d, w_d), world frame), so marker m contributes to H(d, e) (both dofs on its path)
  ///   w_m (v_e - [p]x w_e)' (v_d - [p]x w_d) = s_e' M_m s_d,   M_m = w_m [[I, -[p]x], [[p]x, [p]x'[p]x]],
  /// and to g(d) w_m (v_d . e_m + w_d . (p x e_m)). M_m is linear in (w, w p, w p p'): summed over the markers of a
  /// body, then over the bodies of a subtree (children before parents), the sums at the child body of d's joint
  /// hold every marker whose path has d, and H(d, e) = s_e' M_subtree(d) s_d for each dof e on that path. So one
  /// 6-vector M s_d per dof and one 6-dot per pair of dofs on a path (composite-rigid-body style), instead of a
  /// k x k block per body; a coordinate with several dofs (a coupled knee) sums over them.
  void assemble(const Eigen::VectorXd& q, const Eigen::VectorXd* previous, int n) {
    const kinematics::Model<double>& model = *model_;
    kinematics::computeDofColumns(model, data_, q.data());
    for (int b : sum_bodies_) {  // children before parents
      const int parent = model.joint(b).parent;
      if (parent >= 0) body_sums_[parent] += body_sums_[b];
    }
    hessian_.setZero();
    g_.setZero(n);
    double* h = hessian_.data();
    for (const SystemDof& sd : system_dofs_) {
      const BodySums& sums = body_sums_[model.dofs()[sd.dof].joint];
      const Eigen::Vector3d& v = data_.dof_linear[sd.dof];
      const Eigen::Vector3d& w = data_.dof_angular[sd.dof];
      const Eigen::Vector3d top = sums.weight * v - sums.p.cross(w);
      const Eigen::Vector3d bottom = sums.p.cross(v) + sums.pp.trace() * w - sums.pp * w;  // [p]x'[p]x = |p|^2 I - p p'
      g_[sd.row] += v.dot(sums.e) + w.dot(sums.pe);
      for (int k = sd.begin; k < sd.end; ++k) {
        const SystemPair& pair = system_pairs_[k];
        h[pair.slot] += pair.factor * (data_.dof_linear[pair.dof].dot(top) + data_.dof_angular[pair.dof].dot(bottom));
      }
    }
    for (const costs::CoordinateTerm& t : terms_) {
      const int i = index_[t.coordinate];
      if (i < 0) continue;
      double d;
      const double r = costs::CoordinateTermsCost::residual(t, q[t.coordinate], &d);
      h[diagonalSlot(i, n)] += d * d;
      g_[i] += d * r;
    }
    if (previous)
      for (int i = 0; i < n; ++i) {
        const int c = coordinates_[i];
        h[diagonalSlot(i, n)] += options_.smoothness_weight;
        g_[i] += options_.smoothness_weight * (q[c] - (*previous)[c]);
      }
  }

  /// index_ (coordinate -> row of the system, -1 when not solved for) and coordinates_ (the inverse) for the free
  /// coordinates of `mask`, and where assemble() puts each term of H: with a tree-structured H (tree_) rows are
  /// ordered parents before children and hessian_ holds the diagonal, then per row its entries in the columns of its
  /// ancestors (ancestors_[row_begin_[i], row_begin_[i + 1]), nearest first); otherwise the lower triangle of the
  /// dense n x n matrix (column-major). Returns n.
  int setUpSystem(const std::vector<bool>& mask) {
    if (mask == system_mask_) return static_cast<int>(coordinates_.size());  // tracking: all coordinates every frame
    system_mask_ = mask;
    const kinematics::Model<double>& model = *model_;
    index_.assign(model.numCoordinates(), -1);
    coordinates_.clear();
    for (int c : free_coordinates_)
      if (mask[c]) coordinates_.push_back(c);
    if (tree_)
      std::stable_sort(coordinates_.begin(), coordinates_.end(), [&](int a, int b) { return depth_[a] < depth_[b]; });
    const int n = static_cast<int>(coordinates_.size());
    for (int i = 0; i < n; ++i) index_[coordinates_[i]] = i;
    row_begin_.assign(1, 0);
    ancestors_.clear();
    if (tree_) {
      for (int i = 0; i < n; ++i) {
        for (int p = coordinate_parent_[coordinates_[i]]; p >= 0; p = coordinate_parent_[p])
          if (index_[p] >= 0) ancestors_.push_back(index_[p]);
        row_begin_.push_back(static_cast<int>(ancestors_.size()));
      }
      hessian_.resize(n + static_cast<Eigen::Index>(ancestors_.size()));
      diagonal_.resize(n);
      packed_.resize(ancestors_.size());
    } else {
      hessian_.resize(static_cast<Eigen::Index>(n) * n);
    }
    system_dofs_.clear();
    system_pairs_.clear();
    for (int d : assembly_dofs_) {
      const int i = index_[model.dofs()[d].coordinate];
      if (i < 0) continue;
      SystemDof sd{d, i, static_cast<int>(system_pairs_.size()), 0};
      for (int k = pair_begin_[d]; k < pair_begin_[d + 1]; ++k) {
        const int e = pair_dofs_[k];
        const int j = index_[model.dofs()[e].coordinate];
        if (j < 0) continue;
        // H(d, e) and, for two dofs of one coordinate, H(e, d) in the same diagonal entry.
        system_pairs_.push_back({e, slot(i, j, n), i == j && e != d ? 2.0 : 1.0});
      }
      sd.end = static_cast<int>(system_pairs_.size());
      system_dofs_.push_back(sd);
    }
    return n;
  }

  /// Where H(i, j) is in hessian_: in the lower triangle, or when tree_ in the row of the deeper of the two (one is
  /// an ancestor of the other; the ancestor has the lower row, rows being ordered by depth).
  int slot(int i, int j, int n) const {
    const int row = std::max(i, j), column = std::min(i, j);
    if (!tree_) return column * n + row;
    if (i == j) return i;
    for (int t = row_begin_[row]; t < row_begin_[row + 1]; ++t)
      if (ancestors_[t] == column) return n + t;
    throw Error("IkSolver", str("coordinates ", model_->coordinate(coordinates_[i]).name, " and ",
                                model_->coordinate(coordinates_[j]).name,
                                " share a path but neither is above the other"));
  }
  int diagonalSlot(int i, int n) const { return tree_ ? i : i * n + i; }

  /// The damped step: step_ solves (H + lambda diag(H)) step = -g; false when that matrix is not positive definite.
  bool dampedStep(double lambda, int n) {
    if (tree_) return dampedStepTree(lambda, n);
    A_ = Eigen::Map<const Eigen::MatrixXd>(hessian_.data(), n, n);  // the lower triangle holds H
    for (int i = 0; i < n; ++i) A_(i, i) += lambda * std::max(A_(i, i), 1e-9) + 1e-12;
    llt_.compute(A_);
    if (llt_.info() != Eigen::Success) return false;
    step_ = llt_.solve(-g_);
    return true;
  }

  /// dampedStep() for a tree-structured H (an entry off the diagonal only between a row and a row above it in the
  /// tree): Featherstone's LTL factorisation A = L' L ("Efficient factorization of the joint-space inertia matrix
  /// for branched kinematic trees", IJRR 2005), which has no fill-in, in sum over rows of depth^2 / 2
  /// multiply-adds instead of n^3 / 6. L is stored as hessian_: a diagonal and per row, contiguous, its entries in
  /// the columns of its ancestors, so that eliminating a row updates each ancestor's row with one contiguous axpy.
  bool dampedStepTree(double lambda, int n) {
    for (int k = 0; k < n; ++k) diagonal_[k] = hessian_[k] + lambda * std::max(hessian_[k], 1e-9) + 1e-12;
    std::copy(hessian_.data() + n, hessian_.data() + hessian_.size(), packed_.begin());
    double* L = packed_.data();
    for (int k = n - 1; k >= 0; --k) {
      if (!(diagonal_[k] > 0.0)) return false;
      const double d = std::sqrt(diagonal_[k]), inverse = 1.0 / d;
      diagonal_[k] = d;
      double* row = L + row_begin_[k];
      const int* above = ancestors_.data() + row_begin_[k];
      const int m = row_begin_[k + 1] - row_begin_[k];
      for (int t = 0; t < m; ++t) row[t] *= inverse;
      for (int t = 0; t < m; ++t) {  // ancestor i = above[t]: its own ancestors are the row's from t + 1 on
        const double l = row[t];
        diagonal_[above[t]] -= l * l;
        double* target = L + row_begin_[above[t]] - (t + 1);
        for (int u = t + 1; u < m; ++u) target[u] -= l * row[u];
      }
    }
    step_ = -g_;  // L' y = -g (rows from the leaves up), then L x = y (from the root down)
    for (int i = n - 1; i >= 0; --i) {
      step_[i] /= diagonal_[i];
      for (int t = row_begin_[i]; t < row_begin_[i + 1]; ++t) step_[ancestors_[t]] -= L[t] * step_[i];
    }
    for (int i = 0; i < n; ++i) {
      for (int t = row_begin_[i]; t < row_begin_[i + 1]; ++t) step_[i] -= L[t] * step_[ancestors_[t]];
      step_[i] /= diagonal_[i];
    }
    return true;
  }

  /// `evaluated` (may be null): data_ and the body sums hold evaluate(q, previous, subset, sums = true) already,
  /// with these statistics.
  FrameIk levenbergMarquardt(const double* scales, const double* offsets, const Eigen::Matrix3Xd& targets,
                             const Eigen::VectorXd& weights, Eigen::VectorXd& q, const Eigen::VectorXd* previous,
                             const std::vector<bool>& mask, const std::vector<bool>* subset,
                             const FrameIk* evaluated = nullptr) {
    FrameIk result;
    if (usable(targets, weights, subset) < std::min(options_.min_markers, subset ? 3 : options_.min_markers))
      return result;
    const int n = setUpSystem(mask);
    if (evaluated) result = *evaluated;
    double cost = evaluated ? evaluated->cost
                            : evaluate(scales, offsets, targets, weights, q, previous, subset, n > 0, &result);
    if (n == 0 || !std::isfinite(cost)) {
      result.solved = std::isfinite(cost);
      return result;
    }
    assemble(q, previous, n);
    double lambda = 1e-3;
    FrameIk at_trial;
    for (int it = 0; it < options_.max_iterations; ++it) {
      result.iterations = it + 1;
      bool accepted = false;
      for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
        if (!dampedStep(lambda, n)) {
          lambda *= 10.0;
          continue;
        }
        trial_ = q;
        for (int i = 0; i < n; ++i) trial_[coordinates_[i]] += step_[i];
        holdInRange(trial_);
        const double trial_cost =
            evaluate(scales, offsets, targets, weights, trial_, previous, subset, true, &at_trial);
        if (std::isfinite(trial_cost) && trial_cost <= cost) {
          accepted = true;
          const double decrease = cost - trial_cost;
          q = trial_;
          cost = trial_cost;
          result.markers = at_trial.markers;
          result.rms_m = at_trial.rms_m;
          result.max_m = at_trial.max_m;
          result.cost = at_trial.cost;
          lambda = std::max(lambda / 3.0, 1e-9);
          if (decrease <= options_.function_tolerance * std::max(cost, 1e-300) ||
              step_.cwiseAbs().maxCoeff() < options_.step_tolerance) {
            result.solved = true;
            return result;
          }
          assemble(q, previous, n);  // data_ and the sums are at the accepted point: no second kinematics pass
        } else {
          lambda *= 4.0;
        }
      }
      if (!accepted) break;  // no decrease along any damping: at a minimum to round-off
    }
    result.solved = true;
    return result;
  }

  /// Per body, the weighted sums of its markers' terms in the normal equations (see assemble()); after assemble(),
  /// of the markers of its subtree.
  struct BodySums {
    double weight = 0.0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), e = Eigen::Vector3d::Zero(), pe = Eigen::Vector3d::Zero();
    Eigen::Matrix3d pp = Eigen::Matrix3d::Zero();
    BodySums& operator+=(const BodySums& o) {
      weight += o.weight;
      p += o.p;
      e += o.e;
      pe += o.pe;
      pp += o.pp;
      return *this;
    }
  };

  const kinematics::Model<double>* model_;
  IkOptions options_;
  kinematics::Data<double> data_;
  std::vector<int> free_coordinates_, root_coordinates_;
  std::vector<bool> root_markers_, all_;  ///< all_: every coordinate (solve()'s mask)
  std::vector<std::size_t> marker_depths_;  ///< the distinct path lengths of the marker bodies beyond the root
  int heading_ = -1;
  std::vector<costs::CoordinateTerm> terms_, hard_;
  std::vector<BodySums> body_sums_;
  /// The bodies whose subtree has markers, children before parents (the sums evaluate() fills and assemble() adds
  /// up the tree).
  std::vector<int> sum_bodies_;
  /// The dofs of unlocked coordinates whose joint moves markers, and per dof d the dofs e of its H(d, e) terms,
  /// pair_dofs_[pair_begin_[d], pair_begin_[d + 1]): those on its joint's path to the root (of its own joint: e <= d).
  std::vector<int> assembly_dofs_, pair_begin_, pair_dofs_;
  /// Per coordinate its parent in the coordinate tree (-1: none) and its depth there (see setUpAssembly()).
  std::vector<int> coordinate_parent_, depth_;
  bool tree_ = false;  ///< H has the tree's pattern: dampedStepTree() instead of the dense LLT
  /// The system of the current solve (setUpSystem()): per dof of a solved coordinate its row and its pairs, each
  /// the other dof, the slot of their term in hessian_ and its multiplicity.
  struct SystemDof {
    int dof, row, begin, end;
  };
  struct SystemPair {
    int dof, slot;
    double factor;
  };
  std::vector<bool> system_mask_;  ///< the mask the system was set up for
  std::vector<int> index_, coordinates_, row_begin_, ancestors_;
  std::vector<SystemDof> system_dofs_;
  std::vector<SystemPair> system_pairs_;
  std::vector<double> packed_;  ///< dampedStepTree()'s L off the diagonal
  Eigen::VectorXd hessian_, diagonal_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd g_, step_, trial_, inliers_, previous_, predicted_;
  FrameIk start_;  ///< the evaluation of track()'s predicted start
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

}  // namespace mmc::fit
