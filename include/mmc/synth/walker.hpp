// The walker of a synthetic walk: the pelvis placed over time from the planted feet (one contact point at a time,
// heel to ball to toe tip), the gait events (heel strikes where the swing foot reaches the floor or as planned,
// toe offs a stance fraction later), the footfalls a walkway records, and the steady-state steps and toe
// clearance measured on them. Local frame: X forward, Y left, Z up, floor at z = 0.
#pragma once

#include <mmc/core/error.hpp>
#include <mmc/core/footfall.hpp>
#include <mmc/kinematics.hpp>
#include <mmc/synth/foot_contact.hpp>
#include <mmc/synth/gait_pattern.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace mmc::synth {

namespace detail {

/// Height (m) above the floor of a swing foot at its planned heel strike above which the strike counts as forced.
inline constexpr double kForcedStrikeHeight = 0.005;
/// Depth (m) below the floor a swing foot must reach to land before its planned heel strike: one that only grazes
/// the floor before it (the vertical closure of generateWalk() brings its lowest point to the floor) lands then.
inline constexpr double kEarlyContactDepth = 0.002;

/// Places the pelvis over time from the planted feet and finds the gait events. Each stance foot is planted at one
/// contact point at a time (the lower of heel and ball, which gives a heel-to-toe roll); while one foot stands the
/// pelvis translation is exactly the one that keeps its contact point where it landed; in double support the
/// placement passes from the trailing to the leading foot. Heel strike is planned kContactPhase after the nominal
/// one (a foot still above the floor then is put on it; one that goes kEarlyContactDepth below the floor before
/// lands then), toe off a stance fraction after the planned strike.
class Walker {
 public:
  struct Contact {
    double start = 0.0;
    int point = 0;  ///< FootGeometry::kHeel, kBall or kTip
    Eigen::Vector3d world = Eigen::Vector3d::Zero();
  };
  struct Stance {
    double heel_strike = 0.0;
    double toe_off = std::numeric_limits<double>::infinity();
    std::vector<Contact> contacts;
    bool forced = false;  ///< the swing foot was more than kForcedStrikeHeight above the floor at its planned strike
  };

  Walker(const kinematics::Model<double>& model, const FootGeometry& feet, const double* group_scales,
         const GaitPattern& pattern, double blend)
      : model_(model), feet_(feet), group_scales_(group_scales), pattern_(pattern), blend_(blend), data_(model),
        q_(model.numCoordinates()) {}

  const GaitPattern& pattern() const { return pattern_; }
  const std::vector<Stance>& stances(Side side) const { return stances_[static_cast<int>(side)]; }

  /// Contact points [side][heel, ball, tip] at time t with the pelvis translation 0 (world = this + pelvis
  /// translation).
  FootPoints contactPoints(double t) const {
    pattern_.coordinates(t, q_.data(), false);
    kinematics::forwardKinematics(model_, data_, q_.data(), group_scales_);
    return feet_.points(data_);
  }

  /// The world pelvis translation at t (after simulate() covered t).
  Eigen::Vector3d pelvisTranslation(double t) const { return placement(t, contactPoints(t)); }

  /// Time at which simulate() starts: right midstance of the first cycle (a quarter cycle after its heel strike).
  double beginTime() const { return 0.25 * pattern_.period(); }

  /// Builds the stance timeline over [beginTime(), t_end]. It starts in right midstance: the right foot planted on
  /// its lower contact point below the pelvis (x = y = 0), the left foot in swing.
  void simulate(double t_end) {
    const double T = pattern_.period();
    const double h = T / 120.0;
    const double t_begin = beginTime();
    for (auto& s : stances_) s.clear();
    {
      const auto c = contactPoints(t_begin);
      Stance right;
      right.heel_strike = 0.0;
      right.toe_off = pattern_.toeOffPhase() * T;
      Contact contact;
      contact.start = t_begin;
      contact.point = lowestPoint(c[0]);
      contact.world = c[0][contact.point];
      contact.world.z() = 0.0;
      right.contacts.push_back(contact);
      stances_[0].push_back(right);
      in_stance_[0] = true;
      in_stance_[1] = false;
      last_toe_off_[1] = (pattern_.toeOffPhase() - 0.5) * T;
    }
    double t = t_begin;
    while (t < t_end) {
      const double t_next = std::min(t + h, t_end);
      // Scheduled events: toe off of a stance foot whose other foot stands.
      double event_time = std::numeric_limits<double>::infinity();
      int event_kind = -1, event_side = -1;
      for (int side = 0; side < 2; ++side) {
        if (!in_stance_[side] || !in_stance_[1 - side]) continue;
        const double to = stances_[side].back().toe_off;
        if (to > t && to <= t_next && to < event_time) {
          event_time = to;
          event_kind = 0;
          event_side = side;
        }
      }
      // The planned heel strike, kContactPhase after the nominal one, of a swing foot that has not reached the floor
      // before (the vertical closure of generateWalk() puts it on the floor then).
      for (int side = 0; side < 2; ++side) {
        if (in_stance_[side]) continue;
        const double planned =
            nominalHeelStrike(static_cast<Side>(side), last_toe_off_[side] + 0.2 * T) + kContactPhase * T;
        if (planned > t && planned <= t_next && planned < event_time) {
          event_time = planned;
          event_kind = 3;
          event_side = side;
        }
      }
      // Crossings: the swing foot's lowest point reaching the floor; another point of a stance foot going below its
      // planted one.
      auto crossings = [&](double time) {
        const auto c = contactPoints(time);
        const Eigen::Vector3d p = placement(time, c);
        std::array<double, 4> f;
        for (int side = 0; side < 2; ++side) {
          if (in_stance_[side]) {
            const int anchor = stances_[side].back().contacts.back().point;
            f[side] = c[side][lowestPoint(c[side])].z() - c[side][anchor].z();  // < 0: roll onto the lowest point
            f[2 + side] = 1.0;
          } else {
            f[side] = 1.0;
            f[2 + side] = heelStrikeAllowed(side, time)
                              ? c[side][lowestPoint(c[side])].z() + p.z() + kEarlyContactDepth
                              : 1.0;
          }
        }
        return f;
      };
      const auto f0 = crossings(t), f1 = crossings(t_next);
      for (int i = 0; i < 4; ++i) {
        if (!(f0[i] >= 0.0 && f1[i] < 0.0)) continue;
        double lo = t, hi = t_next;
        for (int iteration = 0; iteration < 60 && hi - lo > 1e-12; ++iteration) {
          const double mid = 0.5 * (lo + hi);
          (crossings(mid)[i] < 0.0 ? hi : lo) = mid;
        }
        if (hi < event_time) {
          event_time = hi;
          event_kind = i < 2 ? 1 : 2;
          event_side = i % 2;
        }
      }
      if (event_kind < 0) {
        t = t_next;
        continue;
      }
      applyEvent(event_kind, event_side, event_time);
      t = event_time;
    }
  }

  /// The pelvis translation for contact points `c` at time t from the stance timeline.
  Eigen::Vector3d placement(double t, const FootPoints& c) const {
    const Stance* active[2] = {nullptr, nullptr};
    for (int side = 0; side < 2; ++side) active[side] = activeStance(side, t);
    Eigen::Vector3d p[2];
    for (int side = 0; side < 2; ++side) {
      if (!active[side]) continue;
      const Contact& contact = activeContact(*active[side], t);
      p[side] = contact.world - c[side][contact.point];
    }
    if (active[0] && active[1]) {
      const int lead = active[0]->heel_strike >= active[1]->heel_strike ? 0 : 1;
      const Stance& leading = *active[lead];
      const Stance& trailing = *active[1 - lead];
      const double duration = std::max(1e-9, blend_ * (trailing.toe_off - leading.heel_strike));
      const double w = smoothstep((t - leading.heel_strike) / duration);
      return w * p[lead] + (1.0 - w) * p[1 - lead];
    }
    if (active[0]) return p[0];
    if (active[1]) return p[1];
    // Before the first or after the last stance (not reached in a simulated interval): the nearest stance.
    int best = -1;
    double best_gap = std::numeric_limits<double>::infinity();
    for (int side = 0; side < 2; ++side) {
      for (const Stance& s : stances_[side]) {
        const double gap = t < s.heel_strike ? s.heel_strike - t : (t > s.toe_off ? t - s.toe_off : 0.0);
        if (gap < best_gap) {
          best_gap = gap;
          best = side;
          active[side] = &s;
        }
      }
    }
    check(best >= 0, "Walker", "no stance simulated");
    const Contact& contact = t < active[best]->heel_strike ? active[best]->contacts.front() : active[best]->contacts.back();
    return contact.world - c[best][contact.point];
  }

 private:
  double nominalHeelStrike(Side side, double after) const {
    const double T = pattern_.period();
    const double offset = side == Side::Left ? 0.5 * T : 0.0;
    return std::ceil((after - offset) / T) * T + offset;
  }
  bool heelStrikeAllowed(int side, double t) const {
    const double T = pattern_.period();
    const double nominal = nominalHeelStrike(static_cast<Side>(side), last_toe_off_[side] + 0.2 * T);
    return t >= last_toe_off_[side] + 0.2 * T && t >= nominal - 0.2 * T;
  }
  const Stance* activeStance(int side, double t) const {
    const std::vector<Stance>& list = stances_[side];
    for (auto it = list.rbegin(); it != list.rend(); ++it) {
      if (it->heel_strike <= t && t < it->toe_off) return &*it;
      if (it->heel_strike <= t) break;
    }
    return nullptr;
  }
  static const Contact& activeContact(const Stance& stance, double t) {
    for (auto it = stance.contacts.rbegin(); it != stance.contacts.rend(); ++it)
      if (it->start <= t) return *it;
    return stance.contacts.front();
  }

  void applyEvent(int kind, int side, double t) {
    const double T = pattern_.period();
    const auto c = contactPoints(t);
    const Eigen::Vector3d p = placement(t, c);
    if (kind == 0) {  // toe off
      stances_[side].back().toe_off = t;
      in_stance_[side] = false;
      last_toe_off_[side] = t;
    } else if (kind == 1) {  // roll onto the lowest contact point, where it is now
      Stance& stance = stances_[side].back();
      Contact contact;
      contact.start = t;
      contact.point = lowestPoint(c[side]);
      contact.world = c[side][contact.point] + p;
      stance.contacts.push_back(contact);
    } else {  // heel strike (2: reached the floor, 3: planned)
      Stance stance;
      stance.heel_strike = t;
      stance.forced = kind == 3 && c[side][lowestPoint(c[side])].z() + p.z() > kForcedStrikeHeight;
      // The stance lasts the requested fraction of the cycle from the contact, also when the foot reached the floor
      // a little before its planned strike.
      stance.toe_off = t + pattern_.stanceFraction() * T;
      Contact contact;
      contact.start = t;
      contact.point = lowestPoint(c[side]);
      contact.world = c[side][contact.point] + p;
      contact.world.z() = 0.0;
      stance.contacts.push_back(contact);
      stances_[side].push_back(stance);
      in_stance_[side] = true;
      // The other foot leaves no earlier than a short double support after this contact.
      Stance& other = stances_[1 - side].back();
      if (in_stance_[1 - side]) other.toe_off = std::max(other.toe_off, t + 0.03 * T);
    }
  }

  const kinematics::Model<double>& model_;
  const FootGeometry& feet_;
  const double* group_scales_;
  const GaitPattern& pattern_;
  double blend_;
  mutable kinematics::Data<double> data_;
  mutable Eigen::VectorXd q_;
  std::array<std::vector<Stance>, 2> stances_;
  bool in_stance_[2] = {false, false};
  double last_toe_off_[2] = {0.0, 0.0};
};

/// Footfalls of a simulated walker (local frame), each with its heel and toe floor points.
inline std::vector<Footfall> footfallsOf(const Walker& walker) {
  std::vector<Footfall> result;
  for (int side = 0; side < 2; ++side) {
    for (const Walker::Stance& stance : walker.stances(static_cast<Side>(side))) {
      Footfall f;
      f.side = static_cast<Side>(side);
      f.heel_strike_time = stance.heel_strike;
      f.toe_off_time = stance.toe_off;
      f.heel_first = !stance.contacts.empty() && stance.contacts.front().point == 0;
      bool have_heel = false, have_toe = false;
      for (const Walker::Contact& c : stance.contacts) {
        if (c.point == 0 && !have_heel) {
          f.heel = c.world.head<2>();
          have_heel = true;
        }
        if (c.point == 1 && !have_toe) {
          f.toe = c.world.head<2>();
          have_toe = true;
        }
      }
      if (!have_heel || !have_toe) {
        // The point that never touched: its floor projection at its lowest during stance.
        const double end = std::isfinite(stance.toe_off) ? stance.toe_off : stance.heel_strike + 0.3;
        double lowest = std::numeric_limits<double>::infinity();
        for (int i = 0; i <= 40; ++i) {
          const double t = stance.heel_strike + (end - stance.heel_strike) * i / 40.0;
          const auto c = walker.contactPoints(t);
          const Eigen::Vector3d p = walker.placement(t, c);
          const int k = have_heel ? 1 : 0;
          const Eigen::Vector3d w = c[side][k] + p;
          if (w.z() < lowest) {
            lowest = w.z();
            (k == 0 ? f.heel : f.toe) = w.head<2>();
          }
        }
      }
      result.push_back(f);
    }
  }
  std::sort(result.begin(), result.end(),
            [](const Footfall& a, const Footfall& b) { return a.heel_strike_time < b.heel_strike_time; });
  return result;
}

/// Steady-state spatial parameters of footfalls (strides and steps whose earlier heel strike is at t >= t_from; the
/// walker's first footfall is where it was placed, not where a foot landed): the direction of progression d (the
/// mean stride vector, unit), mean stride length, mean step length per side along d (the side's heel ahead of the
/// previous contralateral heel), and the mean step width, the lateral distance between successive heels (across d).
struct StepSummary {
  double stride = 0.0, step[2] = {0.0, 0.0}, width = 0.0;
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();
  int count = 0;
};
inline StepSummary summarizeSteps(const std::vector<Footfall>& footfalls, double t_from) {
  StepSummary s;
  Eigen::Vector2d direction_sum = Eigen::Vector2d::Zero();
  double stride_sum = 0.0;
  for (std::size_t i = 2; i < footfalls.size(); ++i) {
    if (footfalls[i - 2].heel_strike_time < t_from || footfalls[i - 2].side != footfalls[i].side) continue;
    const Eigen::Vector2d d = (footfalls[i].heel - footfalls[i - 2].heel).head<2>();
    direction_sum += d;
    stride_sum += d.norm();
    ++s.count;
  }
  if (s.count == 0) return s;
  s.stride = stride_sum / s.count;
  s.direction = direction_sum.normalized();
  const Eigen::Vector2d across(-s.direction.y(), s.direction.x());
  double step_sum[2] = {0.0, 0.0}, width_sum = 0.0;
  int steps[2] = {0, 0};
  for (std::size_t i = 1; i < footfalls.size(); ++i) {
    if (footfalls[i - 1].heel_strike_time < t_from || footfalls[i - 1].side == footfalls[i].side) continue;
    const Eigen::Vector2d d = (footfalls[i].heel - footfalls[i - 1].heel).head<2>();
    const int side = static_cast<int>(footfalls[i].side);
    step_sum[side] += d.dot(s.direction);
    ++steps[side];
    width_sum += std::abs(d.dot(across));
  }
  for (int k = 0; k < 2; ++k)
    if (steps[k] > 0) s.step[k] = step_sum[k] / steps[k];
  if (steps[0] + steps[1] > 0) s.width = width_sum / (steps[0] + steps[1]);
  return s;
}

/// Minimum height of the swing foot's contact points (the toe tip, mostly) over the middle of each swing (30-70 % of
/// it, where the minimum toe clearance of walking lies: before it the toe lifts off and rises to a first maximum,
/// after it the foot comes down to land), m, per side, t >= t_from.
inline std::array<double, 2> swingClearance(const Walker& walker, double t_from) {
  std::array<double, 2> clearance = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (int side = 0; side < 2; ++side) {
    const auto& list = walker.stances(static_cast<Side>(side));
    for (std::size_t i = 0; i + 1 < list.size(); ++i) {
      const double a = list[i].toe_off, b = list[i + 1].heel_strike;
      if (!std::isfinite(a) || a < t_from) continue;
      for (int k = 1; k < 24; ++k) {
        const double t = a + (b - a) * (0.3 + 0.4 * k / 24.0);
        const auto c = walker.contactPoints(t);
        const Eigen::Vector3d p = walker.placement(t, c);
        clearance[side] = std::min(clearance[side], c[side][lowestPoint(c[side])].z() + p.z());
      }
    }
  }
  return clearance;
}

}  // namespace detail

}  // namespace mmc::synth
