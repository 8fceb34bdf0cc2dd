// The files of a capture session besides the videos: per-camera frame timestamps (CSV), the matched session frames
// (sync CSV), the sync-quality report (JSON), and raw frames as PGM images (RawFrameSink).
#pragma once

#include <mmc/capture/recorder.hpp>
#include <mmc/capture/sync_report.hpp>
#include <mmc/core/error.hpp>
#include <mmc/io/atomic_file.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mmc::capture {

/// Columns of a camera's timestamps CSV, one row per received frame in arrival order.
inline const char* kTimestampsCsvHeader = "frame_id,index,device_timestamp_ns,host_timestamp_ns,fate,video_frame";

/// Writes `log`'s frames as CSV (kTimestampsCsvHeader): the camera's id, the unwrapped index, the device and host
/// timestamps in ns (host: since 1970), written / incomplete / late / overrun, and the frame number in the video
/// (-1 when not written).
inline void writeTimestampsCsv(const std::filesystem::path& file, const CameraLog& log) {
  std::ostringstream out;
  out << kTimestampsCsvHeader << "\n";
  for (const FrameRecord& r : log.frames)
    out << r.frame_id << ',' << r.index << ',' << r.device_timestamp_ns << ',' << r.host_timestamp_ns << ','
        << frameFateName(r.fate) << ',' << r.video_frame << '\n';
  io::writeFileAtomically(file, out.str());
}

/// Reads a timestamps CSV written by writeTimestampsCsv back into a log's frames (mmc::Error naming the file and
/// line otherwise). The log's counters are recounted from the fates; `dropped` from the gaps in the indices.
inline CameraLog readTimestampsCsv(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file);
  check(in.is_open(), where, "cannot open");
  std::string line;
  check(static_cast<bool>(std::getline(in, line)) && line == kTimestampsCsvHeader, where,
        "line 1: expected the header '", kTimestampsCsvHeader, "'");
  CameraLog log;
  log.name = file.stem().string();
  std::int64_t newest = -1;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    std::istringstream fields(line);
    FrameRecord r;
    std::string fate;
    char c1 = 0, c2 = 0, c3 = 0, c4 = 0;
    fields >> r.frame_id >> c1 >> r.index >> c2 >> r.device_timestamp_ns >> c3 >> r.host_timestamp_ns >> c4;
    std::getline(fields, fate, ',');
    fields >> r.video_frame;
    check(!fields.fail() && c1 == ',' && c2 == ',' && c3 == ',' && c4 == ',', where, "line ", number,
          ": expected 6 comma-separated fields (", kTimestampsCsvHeader, "), got '", line, "'");
    if (fate == "written") r.fate = FrameFate::kWritten;
    else if (fate == "incomplete") r.fate = FrameFate::kIncomplete;
    else if (fate == "late") r.fate = FrameFate::kLate;
    else if (fate == "overrun") r.fate = FrameFate::kOverrun;
    else throw Error(where, str("line ", number, ": unknown fate '", fate, "' (written, incomplete, late, overrun)"));
    log.incomplete += r.fate == FrameFate::kIncomplete;
    log.late += r.fate == FrameFate::kLate;
    log.overruns += r.fate == FrameFate::kOverrun;
    if (r.fate != FrameFate::kLate) {
      if (newest >= 0 && r.index > newest + 1) log.dropped += r.index - newest - 1;
      newest = std::max(newest, r.index);
    } else if (r.index < newest && log.dropped > 0) {
      --log.dropped;  // counted as dropped when its successor came, as FrameIdTracker does
    }
    log.frames.push_back(r);
  }
  return log;
}

/// The matched session frames as CSV: session_frame, time_ns (earliest timestamp on the report's timebase),
/// spread_ns (empty with fewer than two cameras), then per camera the frame's number in that camera's video
/// (empty when it has none): the table that aligns the videos.
inline void writeSyncCsv(const std::filesystem::path& file, const SyncReport& report,
                         const std::vector<CameraLog>& logs) {
  std::ostringstream out;
  out << "session_frame,time_ns,spread_ns";
  for (const CameraLog& log : logs) out << ',' << log.name << "_video_frame";
  out << '\n';
  for (std::size_t f = 0; f < report.matched.size(); ++f) {
    out << f << ',' << report.time_ns[f] << ',';
    if (std::isfinite(report.spread_s[f])) out << std::llround(report.spread_s[f] * 1e9);
    for (std::size_t c = 0; c < logs.size(); ++c) {
      out << ',';
      const std::int64_t i = report.matched[f][c];
      if (i >= 0 && logs[c].frames[i].video_frame >= 0) out << logs[c].frames[i].video_frame;
    }
    out << '\n';
  }
  io::writeFileAtomically(file, out.str());
}

namespace detail {
inline nlohmann::json jsonNumber(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

inline nlohmann::json ptpJson(const PtpStatus& s) {
  return {{"role", ptpRoleName(s.role)},
          {"status", s.status_text},
          {"offset_from_master_ns", jsonNumber(s.offset_from_master_ns)}};
}
}  // namespace detail

/// The sync-quality report as JSON: the timebase, the spread of matched frames (median, 95th percentile, worst and
/// where, in ms), session frames with every camera, and per camera its device, PTP state at start and end, frames
/// received / written / dropped / late / incomplete / overrun / missing, its median period and whether it was lost.
inline nlohmann::json syncReportJson(const SyncReport& report, const std::vector<CameraLog>& logs) {
  nlohmann::json cameras = nlohmann::json::array();
  for (std::size_t c = 0; c < report.per_camera.size(); ++c) {
    const CameraSyncSummary& s = report.per_camera[c];
    const CameraLog& log = logs[c];
    cameras.push_back({{"name", s.name},
                       {"address", log.info.address},
                       {"vendor", log.info.vendor},
                       {"model", log.info.model},
                       {"serial", log.info.serial},
                       {"ptp_at_start", detail::ptpJson(log.ptp_at_start)},
                       {"ptp_at_end", detail::ptpJson(log.ptp_at_end)},
                       {"received", s.received},
                       {"written", s.written},
                       {"dropped", s.dropped},
                       {"late", s.late},
                       {"incomplete", s.incomplete},
                       {"overruns", s.overruns},
                       {"missing_session_frames", s.missing},
                       {"median_period_ms", detail::jsonNumber(s.median_period_s * 1e3)},
                       {"period_error_percent", detail::jsonNumber(s.period_error * 100)},
                       {"lost", s.lost},
                       {"lost_reason", s.lost_reason},
                       {"lost_after_s", detail::jsonNumber(log.lost_after_s)}});
  }
  return {{"timebase", timebaseName(report.timebase)},
          {"fps", report.fps},
          {"cameras", report.cameras},
          {"session_frames", report.session_frames},
          {"complete_session_frames", report.complete_frames},
          {"spread_median_ms", detail::jsonNumber(report.median_spread_s * 1e3)},
          {"spread_p95_ms", detail::jsonNumber(report.p95_spread_s * 1e3)},
          {"spread_max_ms", detail::jsonNumber(report.max_spread_s * 1e3)},
          {"worst_session_frame", report.worst_frame},
          {"per_camera", cameras}};
}

/// Writes syncReportJson() to `file` (atomically).
inline void writeSyncReportJson(const std::filesystem::path& file, const SyncReport& report,
                                const std::vector<CameraLog>& logs) {
  io::writeFileAtomically(file, syncReportJson(report, logs).dump(2) + "\n");
}

/// Raw frames, one binary PGM (P5) file per frame, `<folder>/<number, 6 digits>.pgm`, numbered as video_frame.
/// Mono8 and 8-bit Bayer frames are written as 8-bit PGM (Bayer mosaics unchanged), 16-bit formats as 16-bit PGM
/// (big-endian, as the format requires). Other formats are an mmc::Error.
class RawFrameSink : public FrameSink {
 public:
  explicit RawFrameSink(std::filesystem::path folder) : folder_(std::move(folder)) {
    std::error_code ec;
    std::filesystem::create_directories(folder_, ec);
    check(!ec, folder_.string(), "cannot create the raw-frame folder: ", ec.message());
  }

  void write(const Frame& frame) override {
    check(frame.bytes_per_pixel == 1 || frame.bytes_per_pixel == 2, folder_.string(), "pixel format ",
          frame.pixel_format, ": raw frames take 8- or 16-bit single-channel formats");
    const std::size_t bytes = static_cast<std::size_t>(frame.width) * frame.height * frame.bytes_per_pixel;
    check(frame.pixels.size() >= bytes, folder_.string(), "frame ", frame.frame_id, " holds ", frame.pixels.size(),
          " bytes, expected ", bytes);
    char name[32];
    std::snprintf(name, sizeof(name), "%06lld.pgm", static_cast<long long>(count_++));
    io::writeFileAtomically(folder_ / name, [&](std::ostream& out) {
      out << "P5\n" << frame.width << ' ' << frame.height << '\n' << (frame.bytes_per_pixel == 1 ? 255 : 65535) << '\n';
      if (frame.bytes_per_pixel == 1) {
        out.write(reinterpret_cast<const char*>(frame.pixels.data()), static_cast<std::streamsize>(bytes));
      } else {
        swapped_.resize(bytes);
        for (std::size_t i = 0; i + 1 < bytes; i += 2) {  // GenICam 16-bit formats are little-endian
          swapped_[i] = frame.pixels[i + 1];
          swapped_[i + 1] = frame.pixels[i];
        }
        out.write(reinterpret_cast<const char*>(swapped_.data()), static_cast<std::streamsize>(bytes));
      }
    });
  }

  void close() override {}

 private:
  std::filesystem::path folder_;
  std::int64_t count_ = 0;
  std::vector<std::uint8_t> swapped_;
};

}  // namespace mmc::capture
