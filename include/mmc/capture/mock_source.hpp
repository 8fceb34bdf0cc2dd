// MockSource: a scripted CameraSource with known truth (ids, timestamps, drops, late and incomplete frames, camera
// death, PTP states), for testing capture code without cameras.
#pragma once

#include <mmc/capture/source.hpp>
#include <mmc/core/error.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace mmc::capture {

/// What a MockSource does. Exposure k (k = 0, 1, ...) happens at host time start_host_ns + phase_ns + k * period on
/// the host clock; its device timestamp is that plus device_clock_offset_ns, and it "arrives" host_latency_ns later.
/// Its id is first_id + k, wrapped as GigE Vision 1 ids (65535 -> 1).
struct MockScript {
  std::string name = "mock";
  double fps = 30.0;
  std::uint64_t first_id = 65401;                     ///< Aravis's fake camera starts here
  std::int64_t start_host_ns = 1'700'000'000'000'000'000;
  std::int64_t phase_ns = 0;                          ///< this camera's trigger phase
  std::int64_t device_clock_offset_ns = 0;            ///< device clock - host clock
  std::int64_t host_latency_ns = 2'000'000;           ///< exposure to arrival on the host
  std::vector<std::int64_t> dropped;                  ///< exposures never delivered
  std::vector<std::int64_t> incomplete;               ///< exposures delivered with missing packets
  std::vector<std::int64_t> late;                     ///< exposures delivered after the next one (out of order)
  std::int64_t lost_after = -1;                       ///< after delivering this many exposures the camera is lost
  std::int64_t exposures = -1;                        ///< then kEnded (-1: never ends)
  std::vector<PtpStatus> ptp_states;                  ///< one per ptpStatus() call, the last repeated; empty: no PTP
  std::string start_error;  ///< if not empty, start() throws mmc::Error with it (a camera that cannot stream)
  bool realtime = false;  ///< sleep until each arrival (from start()), else return at once with virtual timestamps
  int width = 32, height = 24;
};

/// The pixel value of the mock's test pattern at (x, y) of exposure k: (x + 2 y + k) mod 256.
inline std::uint8_t mockPixel(int x, int y, std::int64_t k) { return static_cast<std::uint8_t>((x + 2 * y + k) & 255); }

/// Id of exposure k when the first is `first_id`, wrapped on 1..65535.
inline std::uint64_t mockFrameId(std::uint64_t first_id, std::int64_t k) {
  return (first_id - 1 + static_cast<std::uint64_t>(k)) % 65535 + 1;
}

class MockSource : public CameraSource {
 public:
  explicit MockSource(MockScript script) : script_(std::move(script)) {
    check(script_.fps > 0, "MockSource " + script_.name, "fps must be positive");
  }

  std::string name() const override { return script_.name; }

  CameraInfo open() override {
    opened_ = true;
    CameraInfo info;
    info.vendor = "mmc";
    info.model = "MockSource";
    info.serial = script_.name;
    info.address = "mock:" + script_.name;
    info.sensor_width = script_.width;
    info.sensor_height = script_.height;
    info.timestamp_frequency_hz = 1'000'000'000;
    return info;
  }

  void configure(const CameraConfig& config) override {
    check(opened_, script_.name, "configure() before open()");
    config_ = config;
    if (config.width > 0) script_.width = config.width;
    if (config.height > 0) script_.height = config.height;
  }

  PtpStatus ptpStatus() override {
    if (script_.ptp_states.empty() || !config_.enable_ptp) {
      PtpStatus s;
      s.role = script_.ptp_states.empty() ? PtpRole::kUnavailable : PtpRole::kDisabled;
      return s;
    }
    const std::size_t i = std::min(ptp_calls_++, script_.ptp_states.size() - 1);
    return script_.ptp_states[i];
  }

  void start() override {
    check(opened_, script_.name, "start() before open()");
    check(script_.start_error.empty(), script_.name, script_.start_error);
    started_ = true;
    wall_start_ = std::chrono::steady_clock::now();
  }

  GrabResult next(Frame& frame, double timeout_s) override {
    if (!started_) return GrabResult::kEnded;
    if (script_.lost_after >= 0 && delivered_ >= script_.lost_after) {
      lost_reason_ = "control lost (mock camera died after " + std::to_string(delivered_) + " frames)";
      return GrabResult::kLost;
    }
    if (prepared_ < 0) prepared_ = selectNext();
    if (prepared_ < 0) return GrabResult::kEnded;
    const std::int64_t k = prepared_;
    const std::int64_t exposure_ns = script_.start_host_ns + script_.phase_ns +
                                     static_cast<std::int64_t>(static_cast<double>(k) * 1e9 / script_.fps);
    std::int64_t arrival_ns = exposure_ns + script_.host_latency_ns;
    if (contains(script_.late, k)) arrival_ns += static_cast<std::int64_t>(1e9 / script_.fps);
    if (script_.realtime) {
      const auto due = wall_start_ + std::chrono::nanoseconds(arrival_ns - script_.start_host_ns);
      if (due - std::chrono::steady_clock::now() > std::chrono::duration<double>(timeout_s)) {
        std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
        return GrabResult::kTimeout;  // prepared_ is delivered on a later call
      }
      std::this_thread::sleep_until(due);
    }
    frame.frame_id = mockFrameId(script_.first_id, k);
    frame.device_timestamp_ns = exposure_ns + script_.device_clock_offset_ns;
    frame.host_timestamp_ns = arrival_ns;
    frame.complete = !contains(script_.incomplete, k);
    frame.width = script_.width;
    frame.height = script_.height;
    frame.pixel_format = "Mono8";
    frame.bytes_per_pixel = 1;
    frame.pixels.resize(static_cast<std::size_t>(script_.width) * script_.height);
    for (int y = 0; y < script_.height; ++y)
      for (int x = 0; x < script_.width; ++x)
        frame.pixels[static_cast<std::size_t>(y) * script_.width + x] = mockPixel(x, y, k);
    prepared_ = -1;
    ++delivered_;
    return GrabResult::kFrame;
  }

  void stop() noexcept override { started_ = false; }
  std::string lostReason() const override { return lost_reason_; }

  /// Frames delivered so far.
  std::int64_t delivered() const { return delivered_; }

 private:
  /// The exposure to deliver next (-1: ended). A late exposure is held back and delivered after the next one.
  std::int64_t selectNext() {
    if (pending_late_ >= 0 && held_back_done_) {
      const std::int64_t k = pending_late_;
      pending_late_ = -1;
      held_back_done_ = false;
      return k;
    }
    for (;;) {
      if (script_.exposures >= 0 && next_exposure_ >= script_.exposures) {
        const std::int64_t k = pending_late_;  // nothing came after it: deliver it now (or -1)
        pending_late_ = -1;
        return k;
      }
      const std::int64_t k = next_exposure_++;
      if (contains(script_.dropped, k)) continue;
      if (contains(script_.late, k) && pending_late_ < 0) {
        pending_late_ = k;
        continue;
      }
      if (pending_late_ >= 0) held_back_done_ = true;
      return k;
    }
  }

  static bool contains(const std::vector<std::int64_t>& v, std::int64_t k) {
    return std::find(v.begin(), v.end(), k) != v.end();
  }

  MockScript script_;
  CameraConfig config_;
  bool opened_ = false, started_ = false;
  std::size_t ptp_calls_ = 0;
  std::int64_t next_exposure_ = 0, delivered_ = 0;
  std::int64_t prepared_ = -1;      // chosen for the next delivery
  std::int64_t pending_late_ = -1;  // a late exposure held back until its successor is delivered
  bool held_back_done_ = false;
  std::chrono::steady_clock::time_point wall_start_;
  std::string lost_reason_;
};

}  // namespace mmc::capture
