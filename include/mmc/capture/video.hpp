// VideoFrameSink: one camera's frames as a lossless video (FFV1 in AVI, through OpenCV's VideoWriter).
#pragma once

#include <mmc/capture/recorder.hpp>
#include <mmc/capture/source.hpp>
#include <mmc/core/error.hpp>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <string>
#include <system_error>

namespace mmc::capture {

/// Writes 8-bit single-channel frames (Mono8, or 8-bit Bayer mosaics kept raw) to an AVI with the FFV1 codec, which
/// is lossless (MJPG is not): the frames read back bit for bit. The video is written to ".partial-<name>" in the
/// same folder and renamed to `file` by close(), so a failed recording never leaves a complete-looking video.
/// 16-bit formats are an mmc::Error (OpenCV 4.6's writer takes 8 bits; record them as raw frames).
class VideoFrameSink : public FrameSink {
 public:
  VideoFrameSink(std::filesystem::path file, double fps, int width, int height)
      : file_(std::move(file)), partial_(file_.parent_path() / (".partial-" + file_.filename().string())) {
    check(fps > 0, file_.string(), "frame rate must be positive, got ", fps);
    writer_.open(partial_.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps,
                 cv::Size(width, height), false);
    check(writer_.isOpened(), file_.string(),
          "cannot open an FFV1 video writer (OpenCV with FFmpeg is needed; is the folder writable?)");
    width_ = width;
    height_ = height;
  }

  ~VideoFrameSink() override {
    if (writer_.isOpened()) {  // not closed: a failed recording; leave no partial file
      writer_.release();
      std::error_code ignored;
      std::filesystem::remove(partial_, ignored);
    }
  }

  void write(const Frame& frame) override {
    check(frame.bytes_per_pixel == 1, file_.string(), "pixel format ", frame.pixel_format,
          ": lossless video takes 8-bit formats; record 16-bit formats as raw frames");
    check(frame.width == width_ && frame.height == height_, file_.string(), "frame ", frame.frame_id, " is ",
          frame.width, "x", frame.height, ", the video is ", width_, "x", height_);
    check(frame.pixels.size() >= static_cast<std::size_t>(width_) * height_, file_.string(), "frame ",
          frame.frame_id, " holds too few pixels");
    const cv::Mat image(height_, width_, CV_8UC1, const_cast<std::uint8_t*>(frame.pixels.data()));
    writer_.write(image);
  }

  void close() override {
    if (!writer_.isOpened()) return;
    writer_.release();
    std::error_code ec;
    std::filesystem::rename(partial_, file_, ec);
    check(!ec, file_.string(), "cannot rename ", partial_.string(), ": ", ec.message());
  }

 private:
  std::filesystem::path file_, partial_;
  cv::VideoWriter writer_;
  int width_ = 0, height_ = 0;
};

}  // namespace mmc::capture
