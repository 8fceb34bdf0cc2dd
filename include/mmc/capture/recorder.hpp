// Recorder: records several opened CameraSources at once, one grab thread and one writer thread per camera, into
// per-camera FrameSinks (lossless video or raw frames), and logs every frame's ids and timestamps (CameraLog).
#pragma once

#include <mmc/capture/frame_ids.hpp>
#include <mmc/capture/source.hpp>
#include <mmc/capture/sync_report.hpp>
#include <mmc/core/error.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace mmc::capture {

/// Where one camera's frames go. write() receives complete frames in id order; it and close() throw mmc::Error.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void write(const Frame& frame) = 0;
  virtual void close() = 0;
};

/// Makes the sink of camera `camera` (0-based) when its first frame arrives (which gives the image size).
using SinkFactory = std::function<std::unique_ptr<FrameSink>(int camera, const Frame& first)>;

struct RecorderOptions {
  double duration_s = 0;            ///< stop this long (seconds, host clock) after every camera has started;
                                    ///< 0: until stopped or max_frames
  std::int64_t max_frames = 0;      ///< stop a camera after this many received frames; 0: no limit
  double grab_timeout_s = 0.2;      ///< each wait for a frame; bounds how long a stop request takes
  double lost_after_s = 10.0;       ///< a camera that sends nothing for this long is declared lost
  int queue_frames = 32;            ///< frames waiting for the writer before new ones are dropped as overruns
  double progress_period_s = 0.5;   ///< how often the progress callback runs
};

/// A snapshot for progress displays.
struct RecorderProgress {
  double elapsed_s = 0;
  std::vector<std::int64_t> received, dropped, incomplete, late, overruns;
  std::vector<bool> lost;
};

class Recorder {
 public:
  /// `sources` must be opened and configured, not started; they must outlive the recorder.
  Recorder(std::vector<CameraSource*> sources, RecorderOptions options, SinkFactory sinks)
      : sources_(std::move(sources)), options_(options), sinks_(std::move(sinks)) {
    check(!sources_.empty(), "Recorder", "no camera to record");
    check(options_.queue_frames >= 1, "Recorder", "queue_frames must be at least 1");
    check(options_.grab_timeout_s > 0, "Recorder", "grab_timeout_s must be positive");
  }

  /// Asks run() to stop soon (within about grab_timeout_s). Safe from other threads and from a signal handler.
  void requestStop() noexcept { stop_.store(true); }

  /// Starts every source (each in its own grab thread, so that none waits for the others), records until the
  /// duration, max_frames, a stop request or the loss of every camera, stops the sources, closes the sinks and
  /// returns each camera's log (in the order of `sources`). `logs` may be given name/info/ptp_at_start fields by
  /// the caller beforehand (they are kept). A camera that fails to start, or a sink error, stops the recording
  /// (CameraLog::error) and is rethrown as mmc::Error after everything is stopped.
  std::vector<CameraLog> run(std::vector<CameraLog> logs = {},
                             const std::function<void(const RecorderProgress&)>& progress = {}) {
    const int n = static_cast<int>(sources_.size());
    logs.resize(n);
    for (int c = 0; c < n; ++c)
      if (logs[c].name.empty()) logs[c].name = sources_[c]->name();
    std::vector<std::unique_ptr<Camera>> cameras;
    for (int c = 0; c < n; ++c) cameras.push_back(std::make_unique<Camera>(c, logs[c]));
    stop_.store(false);
    const auto t0 = std::chrono::steady_clock::now();
    for (int c = 0; c < n; ++c) {
      Camera& cam = *cameras[c];
      cam.writer = std::thread([this, &cam] { writeLoop(cam); });
      cam.grabber = std::thread([this, &cam, t0] { grabLoop(cam, t0); });
    }
    auto next_progress = t0;
    bool all_started = false;
    auto recording_start = t0;  // the duration counts from when every camera streams
    for (;;) {
      bool all_done = true;
      for (const auto& cam : cameras) all_done = all_done && cam->grab_done.load();
      if (all_done) break;
      const auto now = std::chrono::steady_clock::now();
      const double elapsed = std::chrono::duration<double>(now - t0).count();
      if (!all_started) {
        all_started = true;
        for (const auto& cam : cameras) all_started = all_started && cam->started.load();
        if (all_started) recording_start = now;
      }
      if (options_.duration_s > 0 && all_started &&
          std::chrono::duration<double>(now - recording_start).count() >= options_.duration_s)
        stop_.store(true);
      if (progress && now >= next_progress) {
        progress(snapshot(cameras, elapsed));
        next_progress = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(options_.progress_period_s));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (auto& cam : cameras) cam->grabber.join();
    for (int c = 0; c < n; ++c) sources_[c]->stop();
    for (auto& cam : cameras) {
      {
        std::lock_guard<std::mutex> lock(cam->mutex);
        cam->writer_stop = true;
      }
      cam->ready.notify_all();
      cam->writer.join();
    }
    if (progress) progress(snapshot(cameras, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
    std::string errors, start_errors;
    for (int c = 0; c < n; ++c) {
      Camera& cam = *cameras[c];
      cam.log.dropped = cam.ids.dropped();
      if (!cam.start_error.empty()) start_errors += (start_errors.empty() ? "" : "; ") + cam.start_error;
      if (!cam.log.error.empty()) errors += (errors.empty() ? "" : "; ") + cam.log.name + ": " + cam.log.error;
    }
    if (!start_errors.empty()) throw Error(start_errors);
    check(errors.empty(), "capture", errors);
    return logs;
  }

 private:
  struct Camera {
    Camera(int index_, CameraLog& log_) : index(index_), log(log_) {}
    int index;
    CameraLog& log;
    FrameIdTracker ids;
    std::thread grabber, writer;
    std::atomic<bool> started{false}, grab_done{false};
    std::atomic<std::int64_t> received{0}, dropped{0}, incomplete{0}, late{0}, overruns{0};
    std::atomic<bool> lost{false};
    std::mutex mutex;  // guards the queue, the spare frames, writer_stop and log.error
    std::condition_variable ready;
    std::deque<Frame> queue;
    std::vector<Frame> spare;
    bool writer_stop = false;
    std::int64_t next_video_frame = 0;
    std::string start_error;  // written by the grab thread before grab_done
  };

  RecorderProgress snapshot(const std::vector<std::unique_ptr<Camera>>& cameras, double elapsed) const {
    RecorderProgress p;
    p.elapsed_s = elapsed;
    for (const auto& cam : cameras) {
      p.received.push_back(cam->received.load());
      p.dropped.push_back(cam->dropped.load());
      p.incomplete.push_back(cam->incomplete.load());
      p.late.push_back(cam->late.load());
      p.overruns.push_back(cam->overruns.load());
      p.lost.push_back(cam->lost.load());
    }
    return p;
  }

  void grabLoop(Camera& cam, std::chrono::steady_clock::time_point t0) {
    CameraSource& source = *sources_[cam.index];
    // Each camera starts in its own thread and is read at once: a camera started while another one is still
    // starting (creating a GigE Vision stream can take a second) would otherwise run out of buffers and drop frames.
    try {
      source.start();
    } catch (const std::exception& e) {
      cam.start_error = e.what();
      stop_.store(true);  // no recording without every camera
      cam.grab_done.store(true);
      return;
    }
    cam.started.store(true);
    Frame frame;
    auto last_frame = std::chrono::steady_clock::now();
    while (!stop_.load()) {
      const GrabResult r = source.next(frame, options_.grab_timeout_s);
      const auto now = std::chrono::steady_clock::now();
      if (r == GrabResult::kEnded) break;
      if (r == GrabResult::kLost || (r == GrabResult::kTimeout &&
                                     std::chrono::duration<double>(now - last_frame).count() > options_.lost_after_s)) {
        cam.log.lost = true;
        std::ostringstream silent;
        silent << "no frame for " << options_.lost_after_s << " s";
        cam.log.lost_reason = r == GrabResult::kLost ? source.lostReason() : silent.str();
        cam.log.lost_after_s = std::chrono::duration<double>(now - t0).count();
        cam.lost.store(true);
        break;
      }
      if (r != GrabResult::kFrame) continue;
      last_frame = now;
      const FrameIdTracker::Result id = cam.ids.add(frame.frame_id);
      FrameRecord record;
      record.frame_id = frame.frame_id;
      record.index = id.index;
      record.device_timestamp_ns = frame.device_timestamp_ns;
      record.host_timestamp_ns = frame.host_timestamp_ns;
      if (id.kind == FrameIdTracker::Kind::kLate) {
        record.fate = FrameFate::kLate;
        ++cam.log.late;
      } else if (!frame.complete) {
        record.fate = FrameFate::kIncomplete;
        ++cam.log.incomplete;
      } else {
        std::lock_guard<std::mutex> lock(cam.mutex);
        if (!cam.log.error.empty() || static_cast<int>(cam.queue.size()) >= options_.queue_frames) {
          record.fate = FrameFate::kOverrun;
          ++cam.log.overruns;
        } else {
          record.fate = FrameFate::kWritten;
          record.video_frame = cam.next_video_frame++;
          cam.queue.push_back(std::move(frame));
          frame = Frame();
          if (!cam.spare.empty()) {  // reuse a written frame's pixel buffer
            frame = std::move(cam.spare.back());
            cam.spare.pop_back();
          }
        }
      }
      if (record.fate == FrameFate::kWritten) cam.ready.notify_one();
      cam.log.frames.push_back(record);
      cam.received.store(static_cast<std::int64_t>(cam.log.frames.size()));
      cam.dropped.store(cam.ids.dropped());
      cam.incomplete.store(cam.log.incomplete);
      cam.late.store(cam.log.late);
      cam.overruns.store(cam.log.overruns);
      if (options_.max_frames > 0 && static_cast<std::int64_t>(cam.log.frames.size()) >= options_.max_frames) break;
    }
    cam.grab_done.store(true);
  }

  void writeLoop(Camera& cam) {
    std::unique_ptr<FrameSink> sink;
    for (;;) {
      Frame frame;
      {
        std::unique_lock<std::mutex> lock(cam.mutex);
        cam.ready.wait(lock, [&] { return !cam.queue.empty() || cam.writer_stop; });
        if (cam.queue.empty()) break;
        frame = std::move(cam.queue.front());
        cam.queue.pop_front();
      }
      try {
        if (!sink && sinks_) sink = sinks_(cam.index, frame);
        if (sink) sink->write(frame);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(cam.mutex);
        cam.log.error = e.what();
        cam.queue.clear();
        cam.writer_stop = true;
        stop_.store(true);  // a full disk or a broken writer ends the whole recording
      }
      std::lock_guard<std::mutex> lock(cam.mutex);
      if (cam.spare.size() < 4) cam.spare.push_back(std::move(frame));
      if (!cam.log.error.empty()) break;
    }
    try {
      if (sink) sink->close();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(cam.mutex);
      if (cam.log.error.empty()) cam.log.error = e.what();
    }
  }

  std::vector<CameraSource*> sources_;
  RecorderOptions options_;
  SinkFactory sinks_;
  std::atomic<bool> stop_{false};
};

}  // namespace mmc::capture
