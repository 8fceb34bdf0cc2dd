// AravisSource: a GigE Vision camera (or an Aravis fake device) as a CameraSource, through Aravis 0.8.
// Only the mmc::aravis target (built when pkg-config finds aravis-0.8) can include this header.
#pragma once

#include <mmc/capture/source.hpp>
#include <mmc/core/error.hpp>

#include <arv.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>

namespace mmc::capture {

namespace detail {

/// The message of a GError (and frees it); "" when there is none.
inline std::string takeError(GError*& error) {
  if (!error) return "";
  std::string message = error->message ? error->message : "unknown Aravis error";
  g_clear_error(&error);
  return message;
}

/// The host address the kernel would send from to reach `device_ip` (a UDP socket "connected" to the camera's
/// GVCP port: connect() on UDP sends nothing, it only chooses the route). No broadcast, no DNS.
inline std::string localAddressFor(const std::string& device_ip) {
  sockaddr_in device{};
  device.sin_family = AF_INET;
  device.sin_port = htons(3956);
  check(inet_pton(AF_INET, device_ip.c_str(), &device.sin_addr) == 1, device_ip,
        "expected an IPv4 address such as 192.168.1.10 (cameras are opened by address: names are not looked up "
        "and nothing is broadcast)");
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  check(fd >= 0, device_ip, "cannot create a UDP socket: ", std::strerror(errno));
  sockaddr_in local{};
  socklen_t length = sizeof(local);
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&device), sizeof(device)) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&local), &length) == 0;
  const int saved = errno;
  close(fd);
  check(ok, device_ip, "no route to the camera: ", std::strerror(saved));
  char text[INET_ADDRSTRLEN] = {0};
  inet_ntop(AF_INET, &local.sin_addr, text, sizeof(text));
  return text;
}

}  // namespace detail

/// How an AravisSource opens its camera.
struct AravisOptions {
  /// Seconds to keep trying to become the camera's controller. A camera whose controller was killed stays
  /// controlled until its heartbeat timeout (about 3 s) has passed; until then no stream can be created.
  double control_wait_s = 4.0;
  /// The GigE Vision heartbeat: control-lost is reported this long after a camera stops answering (Aravis's
  /// default is about 5 s, not changed here); documented for messages only.
  double expected_control_lost_s = 5.0;
};

/// A camera through Aravis. Opened by IPv4 address with arv_gv_device_new (never by name, never by discovery, both
/// of which broadcast or look names up), or adopting any ArvDevice (e.g. arv_fake_device_new for tests). One
/// thread may call next() while no other call is made; the control-lost signal (Aravis's heartbeat thread) only
/// sets a flag that next() reports.
class AravisSource : public CameraSource {
 public:
  /// A GigE Vision camera at `ip` (e.g. "192.168.1.10").
  explicit AravisSource(std::string ip, AravisOptions options = {}) : name_(std::move(ip)), options_(options) {}

  /// Adopts `device` (one reference is taken over), named `name`.
  AravisSource(ArvDevice* device, std::string name, AravisOptions options = {})
      : name_(std::move(name)), options_(options), device_(device) {}

  AravisSource(const AravisSource&) = delete;
  AravisSource& operator=(const AravisSource&) = delete;

  ~AravisSource() override {
    stop();
    if (device_ && lost_handler_) g_signal_handler_disconnect(device_, lost_handler_);
    g_clear_object(&camera_);
    g_clear_object(&device_);
  }

  std::string name() const override { return name_; }

  CameraInfo open() override {
    GError* error = nullptr;
    CameraInfo info;
    if (!device_) {
      const std::string local = detail::localAddressFor(name_);
      GInetAddress* interface_address = g_inet_address_new_from_string(local.c_str());
      GInetAddress* device_address = g_inet_address_new_from_string(name_.c_str());
      device_ = arv_gv_device_new(interface_address, device_address, &error);
      g_object_unref(interface_address);
      g_object_unref(device_address);
      check(device_ != nullptr, name_, "cannot open the GigE Vision camera (from ", local,
            "): ", detail::takeError(error), " (is it powered, on this subnet, and its address right?)");
      info.address = name_;
    } else {
      info.address = "aravis:" + name_;
    }
    g_clear_error(&error);
    lost_handler_ = g_signal_connect(device_, "control-lost", G_CALLBACK(&AravisSource::onControlLost), this);
    camera_ = arv_camera_new_with_device(device_, &error);
    check(camera_ != nullptr, name_, "cannot create the Aravis camera: ", detail::takeError(error));
    auto text = [&](const char* s) { return std::string(s ? s : ""); };
    info.vendor = text(arv_camera_get_vendor_name(camera_, &error));
    g_clear_error(&error);
    info.model = text(arv_camera_get_model_name(camera_, &error));
    g_clear_error(&error);
    info.serial = text(arv_camera_get_device_serial_number(camera_, &error));
    g_clear_error(&error);
    arv_camera_get_sensor_size(camera_, &info.sensor_width, &info.sensor_height, &error);
    g_clear_error(&error);
    if (ARV_IS_GV_DEVICE(device_)) {
      info.timestamp_frequency_hz = arv_gv_device_get_timestamp_tick_frequency(ARV_GV_DEVICE(device_), &error);
      g_clear_error(&error);
    }
    return info;
  }

  void configure(const CameraConfig& config) override {
    check(camera_ != nullptr, name_, "configure() before open()");
    config_ = config;
    GError* error = nullptr;
    auto ok = [&](const char* what) {
      check(error == nullptr, name_, "cannot set ", what, ": ", detail::takeError(error));
    };
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    ok("AcquisitionMode Continuous");
    if (!config.pixel_format.empty()) {
      arv_camera_set_pixel_format_from_string(camera_, config.pixel_format.c_str(), &error);
      ok(("PixelFormat " + config.pixel_format).c_str());
    }
    if (config.width > 0 || config.height > 0) {
      gint x = 0, y = 0, w = 0, h = 0;
      arv_camera_get_region(camera_, &x, &y, &w, &h, &error);
      ok("the region (reading it)");
      arv_camera_set_region(camera_, 0, 0, config.width > 0 ? config.width : w, config.height > 0 ? config.height : h,
                            &error);
      ok("the region (Width, Height)");
    }
    if (std::isfinite(config.fps)) {
      arv_camera_set_frame_rate(camera_, config.fps, &error);
      ok(("AcquisitionFrameRate " + std::to_string(config.fps)).c_str());
    }
    if (std::isfinite(config.exposure_us)) {
      arv_camera_set_exposure_time(camera_, config.exposure_us, &error);
      ok("ExposureTime");
    }
    if (arv_camera_is_gv_device(camera_) && config.packet_size > 0) {
      arv_camera_gv_set_packet_size(camera_, config.packet_size, &error);
      ok(("GevSCPSPacketSize " + std::to_string(config.packet_size)).c_str());
    }
    ptp_enable_ = ptp_status_ = ptp_latch_ = ptp_offset_ = "";
    if (feature("PtpEnable")) {  // SFNC 2.x names
      ptp_enable_ = "PtpEnable";
      ptp_status_ = "PtpStatus";
      ptp_latch_ = feature("PtpDataSetLatch") ? "PtpDataSetLatch" : "";
      ptp_offset_ = feature("PtpOffsetFromMaster") ? "PtpOffsetFromMaster" : "";
    } else if (feature("GevIEEE1588")) {  // GigE Vision 1.x / older SFNC
      ptp_enable_ = "GevIEEE1588";
      ptp_status_ = "GevIEEE1588Status";
      ptp_latch_ = feature("GevIEEE1588DataSetLatch") ? "GevIEEE1588DataSetLatch" : "";
      ptp_offset_ = feature("GevIEEE1588OffsetFromMaster") ? "GevIEEE1588OffsetFromMaster" : "";
    }
    if (!ptp_enable_.empty()) {
      arv_camera_set_boolean(camera_, ptp_enable_.c_str(), config.enable_ptp, &error);
      ok(ptp_enable_.c_str());
    }
    payload_ = arv_camera_get_payload(camera_, &error);
    ok("(reading) PayloadSize");
    const char* format = arv_camera_get_pixel_format_as_string(camera_, &error);
    ok("(reading) PixelFormat");
    pixel_format_ = format ? format : "";
  }

  PtpStatus ptpStatus() override {
    PtpStatus s;
    if (!camera_ || ptp_enable_.empty()) return s;  // kUnavailable
    GError* error = nullptr;
    if (!arv_camera_get_boolean(camera_, ptp_enable_.c_str(), &error)) {
      g_clear_error(&error);
      s.role = PtpRole::kDisabled;
      s.status_text = "Disabled";
      return s;
    }
    if (!ptp_latch_.empty()) {
      arv_camera_execute_command(camera_, ptp_latch_.c_str(), &error);
      g_clear_error(&error);
    }
    if (feature(ptp_status_.c_str())) {
      const char* text = arv_camera_get_string(camera_, ptp_status_.c_str(), &error);
      s.status_text = text && !error ? text : "";
      g_clear_error(&error);
      s.role = parsePtpRole(s.status_text);
    } else {
      s.role = PtpRole::kUnknown;
    }
    if (!ptp_offset_.empty()) {
      const gint64 offset = arv_camera_get_integer(camera_, ptp_offset_.c_str(), &error);
      if (!error) s.offset_from_master_ns = static_cast<double>(offset);
      g_clear_error(&error);
    }
    return s;
  }

  void start() override {
    check(camera_ != nullptr, name_, "start() before open()");
    GError* error = nullptr;
    if (ARV_IS_GV_DEVICE(device_)) {
      // Control is taken when the device is opened; a camera still held by a killed capture refuses it until its
      // heartbeat timeout has passed.
      ArvGvDevice* gv = ARV_GV_DEVICE(device_);
      const auto t0 = std::chrono::steady_clock::now();
      while (!arv_gv_device_is_controller(gv)) {
        if (arv_gv_device_take_control(gv, &error)) break;
        g_clear_error(&error);
        check(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < options_.control_wait_s,
              name_, "cannot take control of the camera for ", options_.control_wait_s,
              " s: another application controls it, or a capture that was killed held it less than its heartbeat "
              "timeout (about 3 s) ago; try again");
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
      }
    }
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    check(stream_ != nullptr, name_, "cannot create the stream: ", detail::takeError(error),
          " (after a capture was killed the camera refuses a new stream until its heartbeat timeout, about 3 s, "
          "has passed; try again)");
    if (ARV_IS_GV_STREAM(stream_)) {
      // Without AUTO a non-root process gets incomplete frames almost always (the default socket buffer is small).
      g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, "socket-buffer-size", 0, nullptr);
    }
    for (int i = 0; i < config_.buffer_count; ++i) arv_stream_push_buffer(stream_, arv_buffer_new(payload_, nullptr));
    arv_camera_start_acquisition(camera_, &error);
    if (error) {
      const std::string message = detail::takeError(error);
      g_clear_object(&stream_);
      throw Error(name_, "cannot start the acquisition: " + message);
    }
    acquiring_ = true;
  }

  GrabResult next(Frame& frame, double timeout_s) override {
    if (!stream_) return GrabResult::kEnded;
    if (control_lost_.load()) return lost();
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, static_cast<guint64>(std::max(0.0, timeout_s) * 1e6));
    if (!buffer) return control_lost_.load() ? lost() : GrabResult::kTimeout;
    const ArvBufferStatus status = arv_buffer_get_status(buffer);
    if (status == ARV_BUFFER_STATUS_ABORTED || status == ARV_BUFFER_STATUS_CLEARED) {
      arv_stream_push_buffer(stream_, buffer);
      return GrabResult::kTimeout;
    }
    frame.frame_id = arv_buffer_get_frame_id(buffer);
    frame.device_timestamp_ns = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
    frame.host_timestamp_ns = static_cast<std::int64_t>(arv_buffer_get_system_timestamp(buffer));
    frame.complete = status == ARV_BUFFER_STATUS_SUCCESS;
    if (frame.complete && arv_buffer_get_payload_type(buffer) == ARV_BUFFER_PAYLOAD_TYPE_IMAGE) {
      const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
      frame.width = arv_buffer_get_image_width(buffer);
      frame.height = arv_buffer_get_image_height(buffer);
      frame.bytes_per_pixel = static_cast<int>((ARV_PIXEL_FORMAT_BIT_PER_PIXEL(format) + 7) / 8);
      if (frame.pixel_format != pixel_format_) frame.pixel_format = pixel_format_;
      size_t size = 0;
      const auto* data = static_cast<const std::uint8_t*>(arv_buffer_get_image_data(buffer, &size));
      frame.pixels.assign(data, data + size);
    }
    arv_stream_push_buffer(stream_, buffer);
    return GrabResult::kFrame;
  }

  void stop() noexcept override {
    if (acquiring_ && camera_ && !control_lost_.load()) {  // a lost camera would only make each write time out
      GError* error = nullptr;
      arv_camera_stop_acquisition(camera_, &error);  // bounded by GVCP's retries on a dead camera
      g_clear_error(&error);
    }
    acquiring_ = false;
    g_clear_object(&stream_);
  }

  std::string lostReason() const override { return lost_reason_; }

  /// Frames the stream completed, failed (incomplete) and missed for lack of a buffer (underruns), from Aravis.
  void streamStatistics(std::uint64_t& completed, std::uint64_t& failures, std::uint64_t& underruns) const {
    guint64 c = 0, f = 0, u = 0;
    if (stream_) arv_stream_get_statistics(stream_, &c, &f, &u);
    completed = c;
    failures = f;
    underruns = u;
  }

 private:
  static void onControlLost(ArvDevice*, gpointer self) { static_cast<AravisSource*>(self)->control_lost_.store(true); }

  GrabResult lost() {
    lost_reason_ = "control lost: the camera stopped answering its GigE Vision heartbeat (reported about " +
                   std::to_string(static_cast<int>(options_.expected_control_lost_s)) +
                   " s after it died or was disconnected)";
    return GrabResult::kLost;
  }

  bool feature(const char* name) {
    GError* error = nullptr;
    const bool available = arv_camera_is_feature_available(camera_, name, &error);
    g_clear_error(&error);
    return available;
  }

  std::string name_;
  AravisOptions options_;
  CameraConfig config_;
  ArvDevice* device_ = nullptr;
  ArvCamera* camera_ = nullptr;
  ArvStream* stream_ = nullptr;
  gulong lost_handler_ = 0;
  std::atomic<bool> control_lost_{false};
  bool acquiring_ = false;
  guint payload_ = 0;
  std::string pixel_format_;
  std::string ptp_enable_, ptp_status_, ptp_latch_, ptp_offset_;
  std::string lost_reason_;
};

}  // namespace mmc::capture
