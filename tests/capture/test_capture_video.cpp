// Lossless video of a camera (VideoFrameSink: FFV1 in AVI) from a mock camera, read back with OpenCV.
#include <mmc/capture/mock_source.hpp>
#include <mmc/capture/recorder.hpp>
#include <mmc/capture/video.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>

namespace mmc::capture {
namespace {

namespace fs = std::filesystem;

TEST(CaptureVideo, Ffv1VideoReadsBackBitForBit) {
  const fs::path dir = fs::temp_directory_path() / "mmc_test_capture_video";
  fs::remove_all(dir);
  fs::create_directories(dir);
  MockScript script;
  script.exposures = 40;
  script.dropped = {7};
  script.width = 40;
  script.height = 30;
  MockSource source(script);
  source.open();
  source.configure({});
  RecorderOptions options;
  options.queue_frames = 1000;  // the mock delivers at once: no overruns
  Recorder recorder({&source}, options, [&](int, const Frame& first) {
    return std::make_unique<VideoFrameSink>(dir / "cam1.avi", 30.0, first.width, first.height);
  });
  const std::vector<CameraLog> logs = recorder.run();
  ASSERT_EQ(logs[0].frames.size(), 39u);
  EXPECT_TRUE(fs::exists(dir / "cam1.avi"));
  EXPECT_FALSE(fs::exists(dir / ".partial-cam1.avi"));

  cv::VideoCapture video((dir / "cam1.avi").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(video.isOpened());
  cv::Mat image, gray;
  int read = 0;
  while (video.read(image)) {
    ASSERT_LT(read, 39);
    if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    else gray = image;
    ASSERT_EQ(gray.cols, 40);
    ASSERT_EQ(gray.rows, 30);
    const std::int64_t exposure = logs[0].frames[read].index;  // exposure 7 was dropped: frame 7 is exposure 8
    EXPECT_EQ(exposure, read < 7 ? read : read + 1);
    int differing = 0;
    for (int y = 0; y < 30; ++y)
      for (int x = 0; x < 40; ++x) differing += gray.at<std::uint8_t>(y, x) != mockPixel(x, y, exposure);
    ASSERT_EQ(differing, 0) << "video frame " << read;
    ++read;
  }
  EXPECT_EQ(read, 39);
  fs::remove_all(dir);
}

TEST(CaptureVideo, AnUnclosedVideoLeavesNoFile) {
  const fs::path dir = fs::temp_directory_path() / "mmc_test_capture_video_partial";
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    VideoFrameSink sink(dir / "cam1.avi", 30.0, 16, 8);
    Frame frame;
    frame.width = 16;
    frame.height = 8;
    frame.pixels.assign(16 * 8, 7);
    sink.write(frame);
    frame.bytes_per_pixel = 2;
    EXPECT_THROW(sink.write(frame), Error);  // 16-bit frames are not for FFV1 through OpenCV 4.6
  }
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mmc::capture
