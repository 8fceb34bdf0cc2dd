// The camera-source interface of mmc capture: a camera that is opened, configured, started, yields frames with
// their ids and timestamps, and is stopped; plus the plain types it exchanges (configuration, frames, PTP state).
// Implementations: AravisSource (capture/aravis.hpp, GigE Vision, optional) and MockSource (capture/mock_source.hpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace mmc::capture {

/// What a camera is asked to do. Fields left at their "keep" values (NaN, 0, empty) leave the camera's setting.
struct CameraConfig {
  std::string pixel_format = "Mono8";  ///< GenICam PixelFormat (Mono8, Mono16, BayerRG8, ...); "" keeps it
  double fps = 30.0;                   ///< AcquisitionFrameRate, frames per second; NaN keeps it
  double exposure_us = std::numeric_limits<double>::quiet_NaN();  ///< ExposureTime, microseconds; NaN keeps it
  int width = 0, height = 0;           ///< region of interest from the sensor's corner, pixels; 0 keeps it
  int packet_size = 8192;              ///< GigE Vision stream packet size, bytes (auto sizing does nothing on the
                                       ///< Aravis fake camera, so it is set explicitly); 0 keeps it
  bool enable_ptp = true;              ///< switch IEEE 1588 (PTP) on where the camera has it
  int buffer_count = 16;               ///< stream buffers in the pool
};

/// What an opened camera says about itself.
struct CameraInfo {
  std::string vendor, model, serial;
  std::string address;  ///< e.g. the camera's IP address
  int sensor_width = 0, sensor_height = 0;
  /// Device timestamp ticks per second (1e9 for ns); 0 when the camera does not say.
  std::uint64_t timestamp_frequency_hz = 0;
};

/// IEEE 1588 port state, as GenICam's PtpStatus / GevIEEE1588Status enumerations name it.
enum class PtpRole {
  kUnavailable,   ///< the camera has no PTP features
  kDisabled,      ///< PTP is there but switched off
  kInitializing,
  kFaulty,
  kListening,
  kPreMaster,
  kMaster,
  kPassive,
  kUncalibrated,  ///< a slave that has not locked to the master yet
  kSlave,         ///< locked to the master: timestamps are on the master's clock
  kUnknown,       ///< a state name mmc does not know
};

/// The GenICam name of a PTP role ("Slave", "Master", ...; "Unavailable" / "Unknown" for mmc's own two).
inline const char* ptpRoleName(PtpRole role) {
  switch (role) {
    case PtpRole::kUnavailable: return "Unavailable";
    case PtpRole::kDisabled: return "Disabled";
    case PtpRole::kInitializing: return "Initializing";
    case PtpRole::kFaulty: return "Faulty";
    case PtpRole::kListening: return "Listening";
    case PtpRole::kPreMaster: return "PreMaster";
    case PtpRole::kMaster: return "Master";
    case PtpRole::kPassive: return "Passive";
    case PtpRole::kUncalibrated: return "Uncalibrated";
    case PtpRole::kSlave: return "Slave";
    case PtpRole::kUnknown: return "Unknown";
  }
  return "Unknown";
}

/// The role a camera's PtpStatus / GevIEEE1588Status string names (case-insensitive, as cameras differ);
/// kUnknown for anything else.
inline PtpRole parsePtpRole(const std::string& status) {
  std::string s;
  for (char c : status)
    if (c != ' ' && c != '_') s += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  if (s == "disabled") return PtpRole::kDisabled;
  if (s == "initializing") return PtpRole::kInitializing;
  if (s == "faulty") return PtpRole::kFaulty;
  if (s == "listening") return PtpRole::kListening;
  if (s == "premaster") return PtpRole::kPreMaster;
  if (s == "master") return PtpRole::kMaster;
  if (s == "passive") return PtpRole::kPassive;
  if (s == "uncalibrated") return PtpRole::kUncalibrated;
  if (s == "slave") return PtpRole::kSlave;
  return PtpRole::kUnknown;
}

/// A camera's PTP state at one moment.
struct PtpStatus {
  PtpRole role = PtpRole::kUnavailable;
  /// Offset of the camera's clock from the master's, nanoseconds (PtpOffsetFromMaster); NaN when not reported.
  double offset_from_master_ns = std::numeric_limits<double>::quiet_NaN();
  std::string status_text;  ///< the camera's own word for the state
};

/// One frame from a camera. `pixels` is reused from frame to frame (no allocation once sized).
struct Frame {
  std::uint64_t frame_id = 0;         ///< the camera's block id (GigE Vision 1: 1..65535, then 1 again)
  std::int64_t device_timestamp_ns = 0;  ///< the camera's timestamp, ns (on the PTP master's clock when locked)
  std::int64_t host_timestamp_ns = 0;    ///< the host's wall clock when the frame arrived, ns since 1970
  bool complete = true;               ///< false when packets were missing (the pixels are partly undefined)
  int width = 0, height = 0;
  std::string pixel_format;           ///< GenICam name ("Mono8")
  int bytes_per_pixel = 1;
  std::vector<std::uint8_t> pixels;   ///< row-major, width * height * bytes_per_pixel bytes when complete
};

/// What CameraSource::next() returned.
enum class GrabResult {
  kFrame,    ///< `frame` holds a new frame (complete or not)
  kTimeout,  ///< nothing arrived within the timeout; the camera may still be alive
  kLost,     ///< the camera is gone (control lost, stream error); lostReason() says why; next() will not recover
  kEnded,    ///< a finite source (a mock, a file) has no more frames
};

/// A camera. Calls come in the order open, configure, [ptpStatus], start, next..., stop. Every call returns
/// within its timeout: none may block indefinitely on a dead camera. open(), configure() and start() throw
/// mmc::Error naming the camera and what failed; next() and stop() never throw.
class CameraSource {
 public:
  virtual ~CameraSource() = default;
  /// A short name for messages and file names (the IP address for GigE Vision cameras).
  virtual std::string name() const = 0;
  virtual CameraInfo open() = 0;
  virtual void configure(const CameraConfig& config) = 0;
  /// The current PTP state (kUnavailable when the camera has no PTP).
  virtual PtpStatus ptpStatus() = 0;
  virtual void start() = 0;
  /// Waits up to `timeout_s` seconds for the next frame and fills `frame`.
  virtual GrabResult next(Frame& frame, double timeout_s) = 0;
  virtual void stop() noexcept = 0;
  /// Why the camera was lost ("" while it is not).
  virtual std::string lostReason() const = 0;
};

}  // namespace mmc::capture
