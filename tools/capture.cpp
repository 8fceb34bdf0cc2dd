// `mmc capture`: records synchronised GigE Vision cameras (Aravis) into one lossless video (or raw frames) per
// camera, per-frame timestamps and a sync-quality report. Records only in builds with Aravis (MMC_HAVE_ARAVIS,
// set for this file alone); without it the command says how to get it.
#include "commands.hpp"

#if MMC_HAVE_ARAVIS

#include <mmc/capture/aravis.hpp>
#include <mmc/capture/ptp.hpp>
#include <mmc/capture/recorder.hpp>
#include <mmc/capture/session_files.hpp>
#include <mmc/capture/sync_report.hpp>
#include <mmc/capture/video.hpp>

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <memory>

namespace mmc::tools {
namespace {

namespace fs = std::filesystem;

std::atomic<capture::Recorder*> g_recorder{nullptr};

extern "C" void stopOnSignal(int) {
  if (capture::Recorder* r = g_recorder.load()) r->requestStop();
}

/// Installs the SIGINT / SIGTERM handler for the life of the object (restores the previous ones after).
class StopOnSignal {
 public:
  explicit StopOnSignal(capture::Recorder& recorder) {
    g_recorder.store(&recorder);
    previous_int_ = std::signal(SIGINT, stopOnSignal);
    previous_term_ = std::signal(SIGTERM, stopOnSignal);
  }
  ~StopOnSignal() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
    g_recorder.store(nullptr);
  }

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

std::string milliseconds(double seconds) { return formatFixed(seconds * 1e3, 3); }

}  // namespace

int runCapture(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Record synchronised GigE Vision cameras: lossless video, per-frame timestamps, sync quality",
               "mmc capture"};
  std::vector<std::string> cameras;
  int fake_cameras = 0;
  std::string output, timebase = "auto";
  capture::CameraConfig config;
  double duration = 10.0, ptp_wait = 10.0, lost_after = 10.0, control_wait = 4.0;
  bool raw = false, no_ptp = false, quiet = false;
  app.add_option("--camera,-c", cameras, "a camera's IPv4 address (repeat for each camera; no discovery, no names)");
  app.add_option("--fake", fake_cameras,
                 "record N of Aravis's in-process fake cameras instead (no network), e.g. to try the tool")
      ->check(CLI::Range(1, 64));
  app.add_option("--fps", config.fps, "frame rate (AcquisitionFrameRate)")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--duration", duration, "seconds to record (0: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--out,-o", output, "output folder (created)")->required();
  app.add_option("--pixel-format", config.pixel_format, "GenICam PixelFormat")->capture_default_str();
  app.add_option("--exposure-us", config.exposure_us, "ExposureTime, microseconds (default: the camera's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--width", config.width, "region width from the sensor's corner, pixels (default: the camera's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--height", config.height, "region height, pixels (default: the camera's)")->check(CLI::PositiveNumber);
  app.add_option("--packet-size", config.packet_size, "GigE Vision packet size, bytes (jumbo frames: 8192 or 9000)")
      ->check(CLI::Range(576, 16384))
      ->capture_default_str();
  app.add_option("--buffers", config.buffer_count, "stream buffers per camera")->check(CLI::Range(2, 256))->capture_default_str();
  app.add_flag("--raw", raw, "write raw frames (one PGM per frame, cam<N>/) instead of FFV1 video");
  app.add_flag("--no-ptp", no_ptp, "leave PTP (IEEE 1588) off");
  app.add_option("--ptp-wait", ptp_wait, "seconds to wait for the cameras to lock to one PTP master")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--timebase", timebase,
                 "clock to match frames across cameras: device (PTP), host (arrival), auto (device when PTP-locked)")
      ->check(CLI::IsMember({"auto", "device", "host"}))
      ->capture_default_str();
  app.add_option("--lost-after", lost_after, "declare a camera lost after this many seconds without a frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--control-wait", control_wait,
                 "seconds to wait for control of a camera still held by a killed capture (its heartbeat timeout)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag("--quiet,-q", quiet, "no progress line");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err) == 0 ? 0 : 2;
  }
  if (cameras.empty() == (fake_cameras == 0)) {
    err << "mmc capture: give the cameras with --camera IP (one per camera) or --fake N\n";
    return 2;
  }
  config.enable_ptp = !no_ptp;
  return reportErrors("mmc capture", err, [&] {
    fs::create_directories(output);
    check(fs::is_directory(output), output, "cannot create the output folder");

    capture::AravisOptions options;
    options.control_wait_s = control_wait;
    std::vector<std::unique_ptr<capture::AravisSource>> sources;
    if (fake_cameras > 0) {
      for (int i = 0; i < fake_cameras; ++i) {
        const std::string serial = "FAKE" + std::to_string(i + 1);
        GError* error = nullptr;
        ArvDevice* device = arv_fake_device_new(serial.c_str(), &error);
        check(device != nullptr, serial, "cannot create an Aravis fake device: ", capture::detail::takeError(error));
        sources.push_back(std::make_unique<capture::AravisSource>(device, serial, options));
      }
    } else {
      for (const std::string& ip : cameras) sources.push_back(std::make_unique<capture::AravisSource>(ip, options));
    }
    const int n = static_cast<int>(sources.size());
    std::vector<capture::CameraSource*> pointers;
    std::vector<capture::CameraLog> logs(n);
    for (int c = 0; c < n; ++c) {
      capture::AravisSource& source = *sources[c];
      logs[c].name = "cam" + std::to_string(c + 1);
      logs[c].info = source.open();
      source.configure(config);
      pointers.push_back(&source);
      const capture::CameraInfo& info = logs[c].info;
      out << logs[c].name << ": " << info.vendor << " " << info.model << " (serial " << info.serial << ") at "
          << info.address << ", sensor " << info.sensor_width << "x" << info.sensor_height << "\n";
    }

    capture::PtpSummary ptp;
    if (config.enable_ptp) {
      ptp = capture::waitForPtpLock(pointers, ptp_wait);
      out << "PTP: " << (ptp.unavailable == n ? "no camera has PTP (timestamps from each camera's own clock)"
                                               : ptp.description)
          << "\n";
    } else {
      std::vector<capture::PtpStatus> states;
      for (auto* s : pointers) states.push_back(s->ptpStatus());
      ptp = capture::summarizePtp(states);
    }
    for (int c = 0; c < n; ++c) logs[c].ptp_at_start = ptp.cameras[c];

    capture::RecorderOptions recorder_options;
    recorder_options.duration_s = duration;
    recorder_options.lost_after_s = lost_after;
    const double fps = config.fps;
    capture::SinkFactory sinks = [&](int camera, const capture::Frame& first) -> std::unique_ptr<capture::FrameSink> {
      const fs::path base = fs::path(output) / ("cam" + std::to_string(camera + 1));
      if (raw) return std::make_unique<capture::RawFrameSink>(base);
      return std::make_unique<capture::VideoFrameSink>(base.string() + ".avi", fps, first.width, first.height);
    };
    capture::Recorder recorder(pointers, recorder_options, sinks);
    out << "Recording " << n << " camera" << (n == 1 ? "" : "s") << " at " << formatFixed(fps, 2) << " fps"
        << (duration > 0 ? " for " + formatFixed(duration, 1) + " s" : " until Ctrl-C") << " into " << output
        << (raw ? " (raw frames)" : " (FFV1 video)") << "\n";
    std::vector<capture::CameraLog> recorded;
    {
      StopOnSignal stop_on_signal(recorder);
      recorded = recorder.run(logs, [&](const capture::RecorderProgress& p) {
        if (quiet) return;
        err << "\r" << formatFixed(p.elapsed_s, 1) << " s:";
        for (int c = 0; c < n; ++c)
          err << " cam" << (c + 1) << " " << p.received[c] << (p.lost[c] ? " LOST" : "")
              << (p.dropped[c] + p.incomplete[c] + p.overruns[c] ? " (" + std::to_string(p.dropped[c]) + " dropped, " +
                                                                      std::to_string(p.incomplete[c]) + " incomplete, " +
                                                                      std::to_string(p.overruns[c]) + " overruns)"
                                                                : "");
        err << "   " << std::flush;
      });
      if (!quiet) err << "\n";
    }
    std::vector<capture::PtpStatus> start_states;
    for (int c = 0; c < n; ++c) {
      recorded[c].ptp_at_end = recorded[c].lost ? capture::PtpStatus{} : pointers[c]->ptpStatus();
      start_states.push_back(recorded[c].ptp_at_start);
    }
    const capture::Timebase base = timebase == "device" ? capture::Timebase::kDevice
                                   : timebase == "host" ? capture::Timebase::kHost
                                                        : capture::chooseTimebase(start_states);
    const capture::SyncReport report = capture::computeSyncReport(recorded, fps, base);
    for (const capture::CameraLog& log : recorded)
      capture::writeTimestampsCsv(fs::path(output) / (log.name + ".csv"), log);
    capture::writeSyncCsv(fs::path(output) / "sync.csv", report, recorded);
    capture::writeSyncReportJson(fs::path(output) / "sync.json", report, recorded);

    TextTable table({"camera", "received", "written", "dropped", "late", "incomplete", "overruns", "missing",
                     "period ms", "PTP"},
                    "lrrrrrrrrl");
    bool any_lost = false;
    for (int c = 0; c < n; ++c) {
      const capture::CameraSyncSummary& s = report.per_camera[c];
      table.addRow({s.name, std::to_string(s.received), std::to_string(s.written), std::to_string(s.dropped),
                    std::to_string(s.late), std::to_string(s.incomplete), std::to_string(s.overruns),
                    std::to_string(s.missing), milliseconds(s.median_period_s),
                    capture::ptpRoleName(recorded[c].ptp_at_start.role)});
      any_lost = any_lost || s.lost;
    }
    table.print(out);
    out << "Sync (" << capture::timebaseName(report.timebase) << " timestamps): " << report.complete_frames << " of "
        << report.session_frames << " session frames have every camera; spread median "
        << milliseconds(report.median_spread_s) << " ms, p95 " << milliseconds(report.p95_spread_s) << " ms, worst "
        << milliseconds(report.max_spread_s) << " ms (session frame " << report.worst_frame << ")\n";
    out << "Wrote " << output << ": " << (raw ? "cam<N>/ raw frames" : "cam<N>.avi") << ", cam<N>.csv, sync.csv, sync.json\n";
    for (const capture::CameraLog& log : recorded)
      if (log.lost)
        err << "mmc capture: " << log.name << " (" << log.info.address << ") was lost after "
            << formatFixed(log.lost_after_s, 1) << " s and " << log.frames.size() << " frames: " << log.lost_reason << "\n";
    return any_lost ? 1 : 0;
  });
}

}  // namespace mmc::tools

#else  // no Aravis

namespace mmc::tools {

int runCapture(int, char**, std::ostream&, std::ostream& err) {
  err << "mmc capture: this mmc was built without Aravis; install libaravis-dev, aravis-tools and libusb-1.0-0-dev "
         "(scripts/setup.sh) so that 'pkg-config aravis-0.8' finds it, and rebuild\n";
  return 1;
}

}  // namespace mmc::tools

#endif
