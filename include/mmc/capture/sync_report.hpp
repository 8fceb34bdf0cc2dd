// What a capture session recorded per camera (CameraLog) and how well its cameras were synchronised (SyncReport):
// frames matched across cameras by timestamp, the spread of the timestamps of each matched frame, its median and
// worst case, and the frames each camera is missing.
#pragma once

#include <mmc/capture/source.hpp>
#include <mmc/core/error.hpp>
#include <mmc/metrics/common.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace mmc::capture {

/// What happened to a received frame.
enum class FrameFate {
  kWritten,     ///< complete, in order, handed to the frame sink (video or raw frames)
  kIncomplete,  ///< packets were missing; not written
  kLate,        ///< arrived after a newer frame; not written (the video stays in order)
  kOverrun,     ///< the writer was behind and its queue full; not written
};

inline const char* frameFateName(FrameFate fate) {
  switch (fate) {
    case FrameFate::kWritten: return "written";
    case FrameFate::kIncomplete: return "incomplete";
    case FrameFate::kLate: return "late";
    case FrameFate::kOverrun: return "overrun";
  }
  return "unknown";
}

/// One received frame of one camera.
struct FrameRecord {
  std::uint64_t frame_id = 0;        ///< the camera's id (wraps)
  std::int64_t index = 0;            ///< unwrapped index from the camera's first frame (FrameIdTracker)
  std::int64_t device_timestamp_ns = 0;
  std::int64_t host_timestamp_ns = 0;
  FrameFate fate = FrameFate::kWritten;
  std::int64_t video_frame = -1;     ///< its frame number in the camera's video (or raw frame file); -1 if not written
};

/// Everything a session recorded about one camera.
struct CameraLog {
  std::string name;
  CameraInfo info;
  PtpStatus ptp_at_start, ptp_at_end;
  std::vector<FrameRecord> frames;  ///< in arrival order
  std::int64_t dropped = 0;         ///< ids never received (gaps in the id sequence)
  std::int64_t late = 0, incomplete = 0, overruns = 0;
  bool lost = false;
  std::string lost_reason;
  double lost_after_s = std::numeric_limits<double>::quiet_NaN();  ///< seconds from the start of the recording
  std::string error;                ///< a sink (writer) error that stopped this camera's recording, "" if none
};

/// Which clock matches frames across cameras: the cameras' own timestamps (meaningful across cameras only when
/// they share a PTP master) or the host's arrival times (always common, but with the network's jitter).
enum class Timebase { kDevice, kHost };

inline const char* timebaseName(Timebase t) { return t == Timebase::kDevice ? "device" : "host"; }

/// Device timestamps when every camera is PTP-locked to one master (exactly one Master, every other camera a
/// Slave), else host timestamps.
inline Timebase chooseTimebase(const std::vector<PtpStatus>& cameras) {
  int masters = 0, slaves = 0;
  for (const PtpStatus& s : cameras) {
    masters += s.role == PtpRole::kMaster;
    slaves += s.role == PtpRole::kSlave;
  }
  const int n = static_cast<int>(cameras.size());
  return n > 0 && masters == 1 && masters + slaves == n ? Timebase::kDevice : Timebase::kHost;
}

/// Sync quality of one camera.
struct CameraSyncSummary {
  std::string name;
  std::int64_t received = 0, written = 0;
  std::int64_t dropped = 0, late = 0, incomplete = 0, overruns = 0;
  /// Session frames (see SyncReport) in which this camera has no usable (complete, in-order) frame.
  std::int64_t missing = 0;
  double median_period_s = std::numeric_limits<double>::quiet_NaN();  ///< robustPeriod() of its usable frames, s
  double period_error = std::numeric_limits<double>::quiet_NaN();     ///< median period * fps - 1 (0.01 = 1 % slow)
  bool lost = false;
  std::string lost_reason;
};

/// How well a session's cameras were synchronised. Frames are matched across cameras by their ids: a camera's
/// unwrapped frame index (FrameIdTracker) plus a per-camera offset, found from the timestamps on the chosen
/// timebase (the median over the camera's frames of the nearest frame of the first camera), is its session frame.
/// Matching by id instead of by nearest time keeps drops, late starts and timing jitter of up to half a period
/// from mixing frames up; a camera whose clock drifts away shows as a growing spread. Session frames count from
/// the first frame of the camera that started last to the last frame of the first camera that stopped normally
/// (lost cameras count as missing until then). Only usable frames (complete, in order) take part.
struct SyncReport {
  Timebase timebase = Timebase::kHost;
  double fps = 0;
  int cameras = 0;
  std::int64_t session_frames = 0;   ///< session frames in the counted range
  std::int64_t complete_frames = 0;  ///< of those, session frames with a frame from every camera
  /// Spread of a session frame = latest - earliest timestamp of its frames (two or more cameras), seconds.
  double median_spread_s = std::numeric_limits<double>::quiet_NaN();
  double p95_spread_s = std::numeric_limits<double>::quiet_NaN();
  double max_spread_s = std::numeric_limits<double>::quiet_NaN();
  std::int64_t worst_frame = -1;     ///< the session frame with the largest spread
  std::vector<CameraSyncSummary> per_camera;
  /// The session frames: for each, per camera the index into CameraLog::frames of its frame, or -1.
  std::vector<std::vector<std::int64_t>> matched;
  std::vector<double> spread_s;      ///< per session frame, NaN with fewer than two cameras
  std::vector<std::int64_t> time_ns; ///< per session frame, its earliest timestamp on the timebase (0 if empty)
};

/// A camera's frame period in seconds from its usable frames `frames` ((index, record) pairs in index order): the
/// median of (t[j + h] - t[j]) / (index[j + h] - index[j]) with h half their number, a Theil-Sen slope over half
/// the run, so that the jitter of single frames (host arrival times, a loaded machine) averages out and outliers
/// do not count. NaN with fewer than two frames.
inline double robustPeriod(const CameraLog& log, const std::vector<std::pair<std::int64_t, std::int64_t>>& frames,
                           Timebase timebase) {
  const auto stamp = [&](std::int64_t i) {
    const FrameRecord& r = log.frames[static_cast<std::size_t>(i)];
    return static_cast<double>(timebase == Timebase::kDevice ? r.device_timestamp_ns : r.host_timestamp_ns);
  };
  const std::size_t n = frames.size(), h = std::max<std::size_t>(1, n / 2);
  std::vector<double> slopes;
  for (std::size_t j = 0; j + h < n; ++j)
    if (frames[j + h].first > frames[j].first)
      slopes.push_back((stamp(frames[j + h].second) - stamp(frames[j].second)) * 1e-9 /
                       static_cast<double>(frames[j + h].first - frames[j].first));
  return slopes.empty() ? std::numeric_limits<double>::quiet_NaN() : metrics::quantile(slopes, 0.5);
}

/// The sync report of `logs` recorded at `fps` frames per second, matching frames on `timebase`.
inline SyncReport computeSyncReport(const std::vector<CameraLog>& logs, double fps, Timebase timebase) {
  check(fps > 0 && std::isfinite(fps), "computeSyncReport", "fps must be positive, got ", fps);
  SyncReport report;
  report.timebase = timebase;
  report.fps = fps;
  report.cameras = static_cast<int>(logs.size());
  const double period_ns = 1e9 / fps;
  const auto stamp = [timebase](const FrameRecord& r) {
    return timebase == Timebase::kDevice ? r.device_timestamp_ns : r.host_timestamp_ns;
  };
  const auto usable = [](const FrameRecord& r) { return r.fate != FrameFate::kIncomplete && r.fate != FrameFate::kLate; };

  // Each camera's usable frames by unwrapped index. The session frame of a camera's frame is its index plus the
  // camera's offset: 0 for the reference (the first camera with frames), and for the others the median over their
  // frames of (the reference's frame nearest in time) - index, so that jitter below half a period, drops and late
  // starts change nothing.
  std::vector<std::vector<std::pair<std::int64_t, std::int64_t>>> by_index(report.cameras);  // (index, record)
  for (int c = 0; c < report.cameras; ++c)
    for (std::size_t i = 0; i < logs[c].frames.size(); ++i)
      if (usable(logs[c].frames[i])) by_index[c].emplace_back(logs[c].frames[i].index, static_cast<std::int64_t>(i));
  int reference = -1;
  for (int c = 0; c < report.cameras && reference < 0; ++c)
    if (!by_index[c].empty()) reference = c;
  std::vector<std::int64_t> offset(report.cameras, 0);
  std::vector<bool> has_frames(report.cameras, false);
  if (reference >= 0) {
    // The reference's time at index k: t0 + k * period, t0 the median of (t - k * period) over its frames, with its
    // own median period (the camera's clock, not the nominal rate).
    std::vector<double> intercepts;
    const auto& ref = by_index[reference];
    const double measured = robustPeriod(logs[reference], ref, timebase);
    const double period = std::isfinite(measured) ? measured * 1e9 : period_ns;
    for (const auto& [k, i] : ref)
      intercepts.push_back(static_cast<double>(stamp(logs[reference].frames[i])) - static_cast<double>(k) * period);
    const double t0 = metrics::quantile(intercepts, 0.5);
    for (int c = 0; c < report.cameras; ++c) {
      if (by_index[c].empty()) continue;
      has_frames[c] = true;
      std::vector<double> candidates;
      for (const auto& [k, i] : by_index[c])
        candidates.push_back(std::round((static_cast<double>(stamp(logs[c].frames[i])) - t0) / period) -
                             static_cast<double>(k));
      offset[c] = c == reference ? 0 : static_cast<std::int64_t>(std::llround(metrics::quantile(candidates, 0.5)));
    }
  }
  // Counted range: from the first session frame of the camera that started last to the last one of the first
  // camera that stopped normally (or the last of all when every camera was lost).
  std::int64_t first_slot = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_slot = std::numeric_limits<std::int64_t>::max();
  std::int64_t last_any = std::numeric_limits<std::int64_t>::min();
  bool any_normal_end = false;
  for (int c = 0; c < report.cameras; ++c) {
    if (!has_frames[c]) continue;
    std::int64_t lo = std::numeric_limits<std::int64_t>::max(), hi = std::numeric_limits<std::int64_t>::min();
    for (const auto& [k, i] : by_index[c]) {
      lo = std::min(lo, k + offset[c]);
      hi = std::max(hi, k + offset[c]);
    }
    first_slot = std::max(first_slot, lo);
    last_any = std::max(last_any, hi);
    if (!logs[c].lost) {
      last_slot = std::min(last_slot, hi);
      any_normal_end = true;
    }
  }
  if (!any_normal_end) last_slot = last_any;
  std::vector<std::vector<std::int64_t>> groups;
  if (reference >= 0 && last_slot >= first_slot) {
    groups.assign(static_cast<std::size_t>(last_slot - first_slot + 1), std::vector<std::int64_t>(report.cameras, -1));
    for (int c = 0; c < report.cameras; ++c)
      for (const auto& [k, i] : by_index[c]) {
        const std::int64_t slot = k + offset[c];
        if (slot >= first_slot && slot <= last_slot) groups[static_cast<std::size_t>(slot - first_slot)][c] = i;
      }
  }
  std::vector<double> spreads;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    std::int64_t lo = std::numeric_limits<std::int64_t>::max(), hi = std::numeric_limits<std::int64_t>::min();
    int present = 0;
    for (int c = 0; c < report.cameras; ++c) {
      if (groups[g][c] < 0) continue;
      const std::int64_t t = stamp(logs[c].frames[groups[g][c]]);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      ++present;
    }
    const double spread = present >= 2 ? static_cast<double>(hi - lo) * 1e-9 : std::numeric_limits<double>::quiet_NaN();
    report.matched.push_back(groups[g]);
    report.spread_s.push_back(spread);
    report.time_ns.push_back(present ? lo : 0);
    report.complete_frames += present == report.cameras;
    if (present >= 2) {
      spreads.push_back(spread);
      if (!(spread <= report.max_spread_s)) {
        report.max_spread_s = spread;
        report.worst_frame = static_cast<std::int64_t>(report.matched.size()) - 1;
      }
    }
  }
  report.session_frames = static_cast<std::int64_t>(report.matched.size());
  if (!spreads.empty()) {
    report.median_spread_s = metrics::quantile(spreads, 0.5);
    report.p95_spread_s = metrics::quantile(spreads, 0.95);
  }

  for (int c = 0; c < report.cameras; ++c) {
    const CameraLog& log = logs[c];
    CameraSyncSummary s;
    s.name = log.name;
    s.received = static_cast<std::int64_t>(log.frames.size());
    for (const FrameRecord& r : log.frames) s.written += r.fate == FrameFate::kWritten;
    s.dropped = log.dropped;
    s.late = log.late;
    s.incomplete = log.incomplete;
    s.overruns = log.overruns;
    s.lost = log.lost;
    s.lost_reason = log.lost_reason;
    for (const auto& m : report.matched) s.missing += m[c] < 0;
    s.median_period_s = robustPeriod(log, by_index[c], timebase);
    if (std::isfinite(s.median_period_s)) s.period_error = s.median_period_s * fps - 1.0;
    report.per_camera.push_back(s);
  }
  return report;
}

}  // namespace mmc::capture
