// AravisSource against Aravis's own fake cameras: the in-process fake device (no network) and in-process GigE
// Vision fakes on 127.0.0.1 and 127.0.0.2 (only inside a private network namespace: tests/capture/netns.sh).
// The fake camera's truth (Aravis src/arvfakecamera.c): ids start at 65401 and wrap 65535 -> 1, Mono8 pixels are
// (x + y + frame_id) mod 255 times 1 + gain + log10(exposure_us / 10000), i.e. exactly that at gain 0, 10 ms.
#include <mmc/capture/aravis.hpp>
#include <mmc/capture/recorder.hpp>
#include <mmc/capture/session_files.hpp>
#include <mmc/capture/sync_report.hpp>
#include <mmc/capture/video.hpp>

#if MMC_CAPTURE_TEST_TOOL
#include "commands.hpp"
#endif

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace mmc::capture {
namespace {

namespace fs = std::filesystem;

CameraConfig smallFast(double fps) {
  CameraConfig config;
  config.pixel_format = "Mono8";
  config.fps = fps;
  config.width = 64;
  config.height = 48;
  config.exposure_us = 10000;  // the fake's pattern scale is exactly 1
  return config;
}

std::unique_ptr<AravisSource> fakeDevice(const std::string& serial) {
  GError* error = nullptr;
  ArvDevice* device = arv_fake_device_new(serial.c_str(), &error);
  EXPECT_NE(device, nullptr) << detail::takeError(error);
  return std::make_unique<AravisSource>(device, serial);
}

/// Whether pixel (x, y) of every pixel in `frame` is the fake's pattern for its id.
::testing::AssertionResult hasFakePattern(const std::uint8_t* pixels, int width, int height, std::uint64_t id) {
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int expected = static_cast<int>((x + y + id) % 255);
      const int got = pixels[static_cast<std::size_t>(y) * width + x];
      if (got != expected)
        return ::testing::AssertionFailure() << "pixel (" << x << ", " << y << ") of id " << id << " is " << got
                                             << ", expected " << expected;
    }
  return ::testing::AssertionSuccess();
}

/// The mean frame period of a log on the device clock, seconds. The fake schedules its frames on multiples of the
/// period of the wall clock, so a loaded machine delays single frames (and their timestamps) without shifting the
/// rest: the mean over the run is the period, where the median of single intervals is not on a busy machine. The
/// first frame is left out: the fake sends it as soon as the acquisition starts.
double meanPeriod(const CameraLog& log) {
  const FrameRecord& first = log.frames.at(1);
  const FrameRecord& last = log.frames.back();
  return static_cast<double>(last.device_timestamp_ns - first.device_timestamp_ns) * 1e-9 /
         static_cast<double>(last.index - first.index);
}

TEST(AravisFakeDevice, GrabsFramesWithTheFakesIdsTimestampsAndPixels) {
  auto source = fakeDevice("MMCFAKE1");
  const CameraInfo info = source->open();
  EXPECT_EQ(info.model, "Fake");
  EXPECT_EQ(info.serial, "MMCFAKE1");
  EXPECT_GT(info.sensor_width, 0);
  source->configure(smallFast(200));
  EXPECT_EQ(source->ptpStatus().role, PtpRole::kUnavailable);  // the fake has no PTP features
  source->start();
  Frame frame;
  std::vector<std::uint64_t> ids;
  std::vector<std::int64_t> stamps;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(source->next(frame, 1.0), GrabResult::kFrame) << "frame " << i;
    ASSERT_TRUE(frame.complete);
    ASSERT_EQ(frame.width, 64);
    ASSERT_EQ(frame.height, 48);
    EXPECT_EQ(frame.pixel_format, "Mono8");
    ASSERT_TRUE(hasFakePattern(frame.pixels.data(), 64, 48, frame.frame_id));
    ids.push_back(frame.frame_id);
    stamps.push_back(frame.device_timestamp_ns);
  }
  source->stop();
  EXPECT_EQ(source->next(frame, 0.1), GrabResult::kEnded);
  for (std::size_t i = 1; i < ids.size(); ++i) {
    EXPECT_EQ(ids[i], ids[i - 1] % 65535 + 1) << i;
    EXPECT_GT(stamps[i], stamps[i - 1]) << i;
  }
}

TEST(AravisFakeDevice, RecordsTwoCamerasIntoLosslessVideoAcrossTheIdWrap) {
  // 200 fps from id 65401: the wrap to 1 comes after 135 frames, 0.7 s.
  auto a = fakeDevice("MMCFAKE2");
  auto b = fakeDevice("MMCFAKE3");
  for (auto* s : {a.get(), b.get()}) {
    s->open();
    s->configure(smallFast(200));
  }
  const fs::path dir = fs::temp_directory_path() / "mmc_test_aravis_video";
  fs::remove_all(dir);
  fs::create_directories(dir);
  RecorderOptions options;
  options.max_frames = 150;
  options.duration_s = 5;  // a bound; max_frames ends it first
  Recorder recorder({a.get(), b.get()}, options, [&](int camera, const Frame& first) {
    return std::make_unique<VideoFrameSink>(dir / ("cam" + std::to_string(camera + 1) + ".avi"), 200, first.width,
                                            first.height);
  });
  const std::vector<CameraLog> logs = recorder.run();
  for (int c = 0; c < 2; ++c) {
    const CameraLog& log = logs[c];
    ASSERT_EQ(log.frames.size(), 150u) << log.name;
    EXPECT_EQ(log.dropped, 0) << log.name;
    EXPECT_EQ(log.incomplete, 0) << log.name;
    EXPECT_EQ(log.overruns, 0) << log.name;
    bool wrapped = false;
    for (std::size_t i = 1; i < log.frames.size(); ++i) {
      EXPECT_EQ(log.frames[i].index, log.frames[i - 1].index + 1);
      wrapped = wrapped || (log.frames[i].frame_id == 1 && log.frames[i - 1].frame_id == 65535);
    }
    EXPECT_TRUE(wrapped) << log.name << ": ids " << log.frames.front().frame_id << " .. " << log.frames.back().frame_id;

    // The video reads back bit for bit: FFV1 is lossless.
    cv::VideoCapture video((dir / ("cam" + std::to_string(c + 1) + ".avi")).string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(video.isOpened());
    cv::Mat image, gray;
    int read = 0;
    while (video.read(image)) {
      ASSERT_LT(read, 150);
      if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      else gray = image;
      ASSERT_EQ(gray.cols, 64);
      ASSERT_EQ(gray.rows, 48);
      ASSERT_TRUE(gray.isContinuous());
      ASSERT_TRUE(hasFakePattern(gray.ptr<std::uint8_t>(), 64, 48, log.frames[read].frame_id)) << "video frame " << read;
      ++read;
    }
    EXPECT_EQ(read, 150);
  }
  // No period check at 200 fps: on a loaded machine the in-process fakes fall behind; the GigE Vision test below
  // and the integration test check the period at lower rates.
  fs::remove_all(dir);
}

TEST(AravisSource, RefusesNamesAndOpensNothingByDiscovery) {
  AravisSource named("camera1.local");
  try {
    named.open();
    FAIL() << "expected mmc::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera1.local: expected an IPv4 address"), std::string::npos) << e.what();
  }
}

#if MMC_CAPTURE_TEST_TOOL
TEST(CaptureTool, RecordsFakeCamerasAndRejectsBadUsage) {
  const fs::path dir = fs::temp_directory_path() / "mmc_test_capture_tool";
  fs::remove_all(dir);
  std::ostringstream out, err;
  const int code = tools::runWithArgs(tools::runCapture,
                                      {"mmc capture", "--fake", "2", "--fps", "100", "--duration", "0.3", "--width",
                                       "64", "--height", "48", "--out", dir.string(), "-q"},
                                      out, err);
  ASSERT_EQ(code, 0) << out.str() << err.str();
  for (const char* file : {"cam1.avi", "cam2.avi", "cam1.csv", "cam2.csv", "sync.csv", "sync.json"})
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  const CameraLog log = readTimestampsCsv(dir / "cam1.csv");
  EXPECT_GE(log.frames.size(), 20u);  // 0.3 s at 100 fps = 30
  EXPECT_LE(log.frames.size(), 45u);
  EXPECT_EQ(log.frames.front().frame_id, 65401u);
  const auto json = nlohmann::json::parse(std::ifstream(dir / "sync.json"));
  EXPECT_EQ(json["cameras"], 2);
  EXPECT_EQ(json["per_camera"][0]["serial"], "FAKE1");
  EXPECT_NE(out.str().find("no camera has PTP"), std::string::npos) << out.str();

  std::ostringstream out2, err2;
  EXPECT_EQ(tools::runWithArgs(tools::runCapture, {"mmc capture", "--out", dir.string()}, out2, err2), 2);
  EXPECT_NE(err2.str().find("give the cameras with --camera IP"), std::string::npos) << err2.str();
  std::ostringstream out3, err3;
  EXPECT_EQ(tools::runWithArgs(tools::runCapture, {"mmc capture", "--camera", "cam-a.local", "--out", dir.string()},
                               out3, err3),
            1);
  EXPECT_NE(err3.str().find("mmc capture: cam-a.local: expected an IPv4 address"), std::string::npos) << err3.str();
  fs::remove_all(dir);
}
#endif

/// The GigE Vision tests bind port 3956 on loopback addresses: only inside netns.sh's private namespace.
bool insidePrivateNetwork() {
  const char* flag = std::getenv("MMC_CAPTURE_NETNS");
  return flag && std::string(flag) == "1";
}

struct InProcessGvFake {
  ArvGvFakeCamera* fake;
  explicit InProcessGvFake(const char* address, const char* serial) : fake(arv_gv_fake_camera_new(address, serial)) {}
  ~InProcessGvFake() { g_clear_object(&fake); }
  bool running() const { return fake && arv_gv_fake_camera_is_running(fake); }
};

TEST(AravisGvFake, RecordsTwoGigEVisionFakesByAddress) {
  if (!insidePrivateNetwork()) GTEST_SKIP() << "needs a private network namespace: run through tests/capture/netns.sh";
  InProcessGvFake fake1("127.0.0.1", "GVTEST1"), fake2("127.0.0.2", "GVTEST2");
  ASSERT_TRUE(fake1.running());
  ASSERT_TRUE(fake2.running());
  AravisSource a("127.0.0.1"), b("127.0.0.2");
  const CameraInfo ia = a.open();
  const CameraInfo ib = b.open();
  EXPECT_EQ(ia.serial, "GVTEST1");
  EXPECT_EQ(ib.serial, "GVTEST2");
  EXPECT_EQ(ia.timestamp_frequency_hz, 1'000'000'000u);
  for (auto* s : {&a, &b}) s->configure(smallFast(50));
  RecorderOptions options;
  options.max_frames = 30;
  options.duration_s = 5;
  Recorder recorder({&a, &b}, options, nullptr);
  const std::vector<CameraLog> logs = recorder.run();
  for (const CameraLog& log : logs) {
    EXPECT_EQ(log.frames.size(), 30u) << log.name;
    EXPECT_EQ(log.dropped + log.incomplete + log.late, 0) << log.name;
    for (std::size_t i = 1; i < log.frames.size(); ++i) {
      EXPECT_EQ(log.frames[i].frame_id, log.frames[i - 1].frame_id % 65535 + 1) << log.name << " " << i;
      EXPECT_GT(log.frames[i].device_timestamp_ns, log.frames[i - 1].device_timestamp_ns);
      EXPECT_GT(log.frames[i].host_timestamp_ns, log.frames[i - 1].host_timestamp_ns);
    }
  }
  for (const CameraLog& log : logs) EXPECT_NEAR(meanPeriod(log), 1.0 / 50, 0.1 / 50) << log.name;  // 10 %
}

TEST(AravisGvFake, ACameraThatIsNotThereFailsToOpenWithinSeconds) {
  if (!insidePrivateNetwork()) GTEST_SKIP() << "needs a private network namespace: run through tests/capture/netns.sh";
  AravisSource nobody("127.0.0.3");
  const auto t0 = std::chrono::steady_clock::now();
  try {
    nobody.open();
    FAIL() << "expected mmc::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.3: cannot open the GigE Vision camera"), std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
}

}  // namespace
}  // namespace mmc::capture
