// Capture without cameras: frame-id unwrapping, PTP states, the recorder and the sync report against scripted mock
// cameras whose ids, timestamps, drops, late frames and deaths are known.
#include <mmc/capture/frame_ids.hpp>
#include <mmc/capture/mock_source.hpp>
#include <mmc/capture/ptp.hpp>
#include <mmc/capture/recorder.hpp>
#include <mmc/capture/session_files.hpp>
#include <mmc/capture/sync_report.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <thread>

namespace mmc::capture {
namespace {

namespace fs = std::filesystem;

TEST(FrameIdTracker, UnwrapsTheGigEVisionWrapFrom65535To1) {
  FrameIdTracker ids;
  const std::uint64_t sequence[] = {65533, 65534, 65535, 1, 2, 3};
  for (int i = 0; i < 6; ++i) {
    const auto r = ids.add(sequence[i]);
    EXPECT_EQ(r.index, i) << "id " << sequence[i];
    EXPECT_EQ(r.kind, FrameIdTracker::Kind::kNext) << "id " << sequence[i];
  }
  EXPECT_EQ(ids.dropped(), 0);
  EXPECT_EQ(ids.late(), 0);
  EXPECT_EQ(FrameIdTracker::difference16(1, 65535), 1);
  EXPECT_EQ(FrameIdTracker::difference16(65535, 1), -1);
  EXPECT_EQ(FrameIdTracker::difference16(3, 65530), 8);  // 65531..65535, 1, 2, 3
}

TEST(FrameIdTracker, CountsDropsAcrossTheWrapAndLateFrames) {
  FrameIdTracker ids;
  ids.add(65534);
  const auto after_gap = ids.add(2);  // 65535 and 1 were dropped
  EXPECT_EQ(after_gap.kind, FrameIdTracker::Kind::kAfterDrop);
  EXPECT_EQ(after_gap.gap, 2);
  EXPECT_EQ(after_gap.index, 3);
  EXPECT_EQ(ids.dropped(), 2);
  const auto late = ids.add(1);  // one of them arrives after all
  EXPECT_EQ(late.kind, FrameIdTracker::Kind::kLate);
  EXPECT_EQ(late.index, 2);
  EXPECT_EQ(ids.dropped(), 1);
  EXPECT_EQ(ids.late(), 1);
  EXPECT_EQ(ids.add(3).index, 4);
  EXPECT_EQ(ids.add(3).kind, FrameIdTracker::Kind::kLate);  // a duplicate
  EXPECT_EQ(ids.late(), 2);
}

TEST(FrameIdTracker, SixtyFourBitIdsDoNotWrap) {
  FrameIdTracker ids;
  ids.add(70000);
  EXPECT_EQ(ids.add(70001).index, 1);
  EXPECT_EQ(ids.add(70005).gap, 3);
}

PtpStatus ptp(PtpRole role, double offset_ns = std::numeric_limits<double>::quiet_NaN()) {
  PtpStatus s;
  s.role = role;
  s.status_text = ptpRoleName(role);
  s.offset_from_master_ns = offset_ns;
  return s;
}

TEST(Ptp, ParsesTheGenICamStatusNames) {
  EXPECT_EQ(parsePtpRole("Slave"), PtpRole::kSlave);
  EXPECT_EQ(parsePtpRole("MASTER"), PtpRole::kMaster);
  EXPECT_EQ(parsePtpRole("Pre_Master"), PtpRole::kPreMaster);
  EXPECT_EQ(parsePtpRole("Uncalibrated"), PtpRole::kUncalibrated);
  EXPECT_EQ(parsePtpRole("Listening"), PtpRole::kListening);
  EXPECT_EQ(parsePtpRole("Disabled"), PtpRole::kDisabled);
  EXPECT_EQ(parsePtpRole("Grandmaster?"), PtpRole::kUnknown);
  for (PtpRole r : {PtpRole::kDisabled, PtpRole::kInitializing, PtpRole::kFaulty, PtpRole::kListening,
                    PtpRole::kPreMaster, PtpRole::kMaster, PtpRole::kPassive, PtpRole::kUncalibrated, PtpRole::kSlave})
    EXPECT_EQ(parsePtpRole(ptpRoleName(r)), r) << ptpRoleName(r);
}

TEST(Ptp, WaitsUntilOneMasterAndAllSlaves) {
  MockScript a, b, c;
  a.name = "a";
  a.ptp_states = {ptp(PtpRole::kListening), ptp(PtpRole::kMaster)};
  b.name = "b";
  b.ptp_states = {ptp(PtpRole::kListening), ptp(PtpRole::kUncalibrated, 5e5), ptp(PtpRole::kSlave, 120)};
  c.name = "c";
  c.ptp_states = {ptp(PtpRole::kInitializing), ptp(PtpRole::kListening), ptp(PtpRole::kUncalibrated, 9e4),
                  ptp(PtpRole::kSlave, -80)};
  MockSource sa(a), sb(b), sc(c);
  for (MockSource* s : {&sa, &sb, &sc}) {
    s->open();
    s->configure({});
  }
  const PtpSummary summary = waitForPtpLock({&sa, &sb, &sc}, 5.0, 0.001);
  EXPECT_TRUE(summary.locked);
  EXPECT_EQ(summary.masters, 1);
  EXPECT_EQ(summary.slaves, 2);
  EXPECT_EQ(summary.cameras[2].offset_from_master_ns, -80);  // the fourth poll's state
  EXPECT_EQ(summary.description, "locked: 1 master, 2 slaves");
  EXPECT_EQ(chooseTimebase(summary.cameras), Timebase::kDevice);
}

TEST(Ptp, ReportsCamerasWithoutPtpAndTwoMasters) {
  MockScript a, b, none;
  a.ptp_states = {ptp(PtpRole::kMaster)};
  b.ptp_states = {ptp(PtpRole::kMaster)};  // two masters: two clocks, not locked
  MockSource sa(a), sb(b), sn(none);
  for (MockSource* s : {&sa, &sb, &sn}) {
    s->open();
    s->configure({});
  }
  const PtpSummary two = waitForPtpLock({&sa, &sb}, 0.02, 0.005);
  EXPECT_FALSE(two.locked);
  EXPECT_EQ(two.masters, 2);
  EXPECT_NE(two.description.find("not locked: 2 masters, 0 slaves"), std::string::npos) << two.description;
  EXPECT_EQ(chooseTimebase(two.cameras), Timebase::kHost);

  const PtpSummary mixed = waitForPtpLock({&sa, &sn}, 0.02, 0.005);
  EXPECT_FALSE(mixed.locked);
  EXPECT_EQ(mixed.unavailable, 1);
  EXPECT_NE(mixed.description.find("1 without PTP"), std::string::npos) << mixed.description;

  const PtpSummary nothing = waitForPtpLock({&sn}, 10.0, 0.5);  // nothing to wait for: returns at once
  EXPECT_LT(nothing.waited_s, 0.4);
  EXPECT_EQ(nothing.cameras[0].role, PtpRole::kUnavailable);

  MockScript off = a;
  MockSource disabled(off);
  disabled.open();
  CameraConfig no_ptp;
  no_ptp.enable_ptp = false;
  disabled.configure(no_ptp);
  EXPECT_EQ(disabled.ptpStatus().role, PtpRole::kDisabled);
}

/// A sink that keeps what it was given.
struct KeptFrames {
  std::vector<std::uint64_t> ids;
  std::vector<std::vector<std::uint8_t>> pixels;
  bool closed = false;
};

class KeepingSink : public FrameSink {
 public:
  KeepingSink(KeptFrames& kept, int fail_at = -1) : kept_(kept), fail_at_(fail_at) {}
  void write(const Frame& frame) override {
    check(static_cast<int>(kept_.ids.size()) != fail_at_, "test sink", "disk full");
    kept_.ids.push_back(frame.frame_id);
    kept_.pixels.push_back(frame.pixels);
  }
  void close() override { kept_.closed = true; }

 private:
  KeptFrames& kept_;
  int fail_at_;
};

/// Two mock cameras 3 ms apart: camera a drops exposures 10 and 11, delivers 20 incomplete and 30 late; camera b
/// arrives 5 ms later than a on the host and dies after 60 frames.
struct TwoCameraSession {
  MockScript a, b;
  std::vector<KeptFrames> kept = std::vector<KeptFrames>(2);
  std::vector<CameraLog> logs;

  TwoCameraSession() {
    a.name = "a";
    a.first_id = 65500;  // wraps at exposure 35
    a.exposures = 100;
    a.dropped = {10, 11};
    a.incomplete = {20};
    a.late = {30};
    b.name = "b";
    b.first_id = 7;
    b.exposures = 100;
    b.phase_ns = 3'000'000;
    b.host_latency_ns = 2'000'000 + 5'000'000;
    b.lost_after = 60;
  }

  void record() {
    RecorderOptions options;
    options.queue_frames = 1000;  // the mocks deliver at once: a short queue would overrun (see the overrun test)
    MockSource sa(a), sb(b);
    for (MockSource* s : {&sa, &sb}) {
      s->open();
      s->configure({});
    }
    Recorder recorder({&sa, &sb}, options, [this](int camera, const Frame&) {
      return std::make_unique<KeepingSink>(kept[camera]);
    });
    logs = recorder.run();
  }
};

TEST(Recorder, LogsDropsLateIncompleteFramesAndCameraDeath) {
  TwoCameraSession session;
  session.record();
  const CameraLog& a = session.logs[0];
  const CameraLog& b = session.logs[1];
  ASSERT_EQ(a.frames.size(), 98u);  // 100 exposures, 2 dropped
  EXPECT_EQ(a.dropped, 2);
  EXPECT_EQ(a.late, 1);
  EXPECT_EQ(a.incomplete, 1);
  EXPECT_FALSE(a.lost);
  EXPECT_EQ(b.frames.size(), 60u);
  EXPECT_TRUE(b.lost);
  EXPECT_NE(b.lost_reason.find("control lost"), std::string::npos) << b.lost_reason;

  // Written: every complete in-order frame, in order, numbered 0, 1, ...; their pixels are their exposures'.
  const KeptFrames& kept = session.kept[0];
  ASSERT_EQ(kept.ids.size(), 96u);  // 98 received - incomplete - late
  EXPECT_TRUE(kept.closed);
  std::int64_t video = 0;
  for (const FrameRecord& r : a.frames) {
    if (r.fate != FrameFate::kWritten) {
      EXPECT_EQ(r.video_frame, -1);
      continue;
    }
    ASSERT_EQ(r.video_frame, video);
    EXPECT_EQ(kept.ids[video], r.frame_id);
    const std::int64_t exposure = r.index;  // a's index is its exposure number: its first frame is exposure 0
    EXPECT_EQ(r.frame_id, mockFrameId(65500, exposure));
    EXPECT_EQ(kept.pixels[video][5 + 2 * 32], mockPixel(5, 2, exposure));
    ++video;
  }
  // The late frame is exposure 30, logged after exposure 31, with its own index.
  const auto late = std::find_if(a.frames.begin(), a.frames.end(), [](const FrameRecord& r) { return r.fate == FrameFate::kLate; });
  ASSERT_NE(late, a.frames.end());
  EXPECT_EQ(late->index, 30);
  EXPECT_EQ((late - 1)->index, 31);
  // Ids wrapped 65535 -> 1 between exposures 35 and 36 without a drop being counted.
  EXPECT_EQ(mockFrameId(65500, 35), 65535u);
  EXPECT_EQ(mockFrameId(65500, 36), 1u);
}

TEST(SyncReport, SpreadsAndMissingFramesMatchTheScript) {
  TwoCameraSession session;
  session.record();
  const SyncReport host = computeSyncReport(session.logs, 30.0, Timebase::kHost);
  // a ends normally after exposure 99; b died: session frames are a's 100 exposures.
  EXPECT_EQ(host.session_frames, 100);
  EXPECT_EQ(host.complete_frames, 100 - 4 - 40);  // a misses 10, 11, 20, 30; b misses 60..99
  EXPECT_EQ(host.per_camera[0].missing, 4);
  EXPECT_EQ(host.per_camera[1].missing, 40);
  // Host arrival: b is 3 ms (phase) + 5 ms (latency) behind a.
  EXPECT_NEAR(host.median_spread_s, 8e-3, 2e-9);
  EXPECT_NEAR(host.max_spread_s, 8e-3, 2e-9);
  // Device clocks (PTP-locked): only the 3 ms phase.
  const SyncReport device = computeSyncReport(session.logs, 30.0, Timebase::kDevice);
  EXPECT_NEAR(device.median_spread_s, 3e-3, 2e-9);
  EXPECT_NEAR(device.p95_spread_s, 3e-3, 2e-9);
  EXPECT_EQ(device.complete_frames, host.complete_frames);
  for (const CameraSyncSummary& s : device.per_camera) {
    EXPECT_NEAR(s.median_period_s, 1.0 / 30, 2e-9) << s.name;
    EXPECT_NEAR(s.period_error, 0.0, 1e-7) << s.name;
  }
  EXPECT_EQ(device.per_camera[0].dropped, 2);
  EXPECT_TRUE(device.per_camera[1].lost);
}

TEST(SyncReport, StartUpFramesBeforeEveryCameraRunsAreNotCounted) {
  MockScript early, late_start;
  early.exposures = 40;
  late_start.exposures = 30;
  late_start.phase_ns = 10 * 33'333'333 + 1'000'000;  // starts 10 frames later, 1 ms after a's 10th exposure
  MockSource se(early), sl(late_start);
  for (MockSource* s : {&se, &sl}) {
    s->open();
    s->configure({});
  }
  Recorder recorder({&se, &sl}, {}, nullptr);
  const std::vector<CameraLog> logs = recorder.run();
  const SyncReport report = computeSyncReport(logs, 30.0, Timebase::kDevice);
  EXPECT_EQ(report.session_frames, 30);  // exposures 10..39 of the early camera
  EXPECT_EQ(report.complete_frames, 30);
  EXPECT_EQ(report.per_camera[0].missing, 0);
  EXPECT_NEAR(report.max_spread_s, 1e-3, 1e-6);
}

TEST(Recorder, StopsAfterItsDurationWithRealtimeCameras) {
  MockScript a, b;
  a.fps = b.fps = 200;
  a.realtime = b.realtime = true;
  b.phase_ns = 1'000'000;
  MockSource sa(a), sb(b);
  for (MockSource* s : {&sa, &sb}) {
    s->open();
    s->configure({});
  }
  RecorderOptions options;
  options.duration_s = 0.25;
  options.grab_timeout_s = 0.05;
  int progress_calls = 0;
  Recorder recorder({&sa, &sb}, options, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<CameraLog> logs = recorder.run({}, [&](const RecorderProgress&) { ++progress_calls; });
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(took, 0.25);
  EXPECT_LT(took, 0.6);
  for (const CameraLog& log : logs) {
    EXPECT_GE(log.frames.size(), 40u) << log.name;  // 50 frames in 0.25 s at 200 fps
    EXPECT_LE(log.frames.size(), 56u) << log.name;  // + the frame at 0 and the 10 ms stop check
    EXPECT_EQ(log.dropped, 0);
  }
  EXPECT_GE(progress_calls, 2);
}

TEST(Recorder, DeclaresASilentCameraLostAndDoesNotHang) {
  MockScript slow;
  slow.fps = 0.5;  // a frame at once, the next after 2 s
  slow.realtime = true;
  MockSource source(slow);
  source.open();
  source.configure({});
  RecorderOptions options;
  options.lost_after_s = 0.3;
  options.grab_timeout_s = 0.05;
  Recorder recorder({&source}, options, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<CameraLog> logs = recorder.run();
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(took, 1.0);
  ASSERT_EQ(logs[0].frames.size(), 1u);
  EXPECT_TRUE(logs[0].lost);
  EXPECT_EQ(logs[0].lost_reason, "no frame for 0.3 s");
  EXPECT_GE(logs[0].lost_after_s, 0.3);
}

TEST(Recorder, AStopRequestEndsTheRecording) {
  MockScript endless;
  endless.fps = 100;
  endless.realtime = true;
  MockSource source(endless);
  source.open();
  source.configure({});
  RecorderOptions options;
  options.grab_timeout_s = 0.05;
  Recorder recorder({&source}, options, nullptr);
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    recorder.requestStop();
  });
  const std::vector<CameraLog> logs = recorder.run();
  stopper.join();
  EXPECT_GE(logs[0].frames.size(), 10u);
  EXPECT_LE(logs[0].frames.size(), 30u);
}

TEST(Recorder, ACameraThatCannotStartStopsTheRecordingAndIsNamed) {
  MockScript good, bad;
  good.name = "good";
  good.fps = 100;
  good.realtime = true;
  bad.name = "bad";
  bad.start_error = "cannot create the stream";
  MockSource sg(good), sb(bad);
  for (MockSource* s : {&sg, &sb}) {
    s->open();
    s->configure({});
  }
  RecorderOptions options;
  options.duration_s = 5;
  options.grab_timeout_s = 0.05;
  Recorder recorder({&sg, &sb}, options, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    recorder.run();
    FAIL() << "expected mmc::Error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "bad: cannot create the stream");
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(Recorder, ASinkErrorStopsTheRecordingAndIsReported) {
  MockScript a;
  a.exposures = 1000;
  MockSource source(a);
  source.open();
  source.configure({});
  KeptFrames kept;
  Recorder recorder({&source}, {}, [&](int, const Frame&) { return std::make_unique<KeepingSink>(kept, 5); });
  try {
    recorder.run();
    FAIL() << "expected mmc::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
  }
  EXPECT_EQ(kept.ids.size(), 5u);
}

/// A sink that takes its time.
class SlowSink : public FrameSink {
 public:
  void write(const Frame&) override { std::this_thread::sleep_for(std::chrono::milliseconds(2)); }
  void close() override {}
};

TEST(Recorder, AWriterThatFallsBehindCountsOverrunsAndNeverBlocksTheGrab) {
  MockScript fast;
  fast.exposures = 200;  // delivered at once, written at 2 ms each
  MockSource source(fast);
  source.open();
  source.configure({});
  RecorderOptions options;
  options.queue_frames = 4;
  Recorder recorder({&source}, options, [](int, const Frame&) { return std::make_unique<SlowSink>(); });
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<CameraLog> logs = recorder.run();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.2);
  const CameraLog& log = logs[0];
  ASSERT_EQ(log.frames.size(), 200u);
  std::int64_t written = 0;
  for (const FrameRecord& r : log.frames) written += r.fate == FrameFate::kWritten;
  EXPECT_GT(log.overruns, 100);
  EXPECT_GE(written, 4);
  EXPECT_EQ(written + log.overruns, 200);
  EXPECT_EQ(log.dropped, 0);  // overruns are the writer's, not the camera's
}

TEST(SessionFiles, TimestampsCsvRoundTripsAndBadLinesAreNamed) {
  TwoCameraSession session;
  session.record();
  const fs::path dir = fs::temp_directory_path() / "mmc_test_capture_csv";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::vector<CameraLog> read;
  for (const CameraLog& log : session.logs) {
    writeTimestampsCsv(dir / (log.name + ".csv"), log);
    read.push_back(readTimestampsCsv(dir / (log.name + ".csv")));
  }
  for (int c = 0; c < 2; ++c) {
    ASSERT_EQ(read[c].frames.size(), session.logs[c].frames.size());
    for (std::size_t i = 0; i < read[c].frames.size(); ++i) {
      const FrameRecord& x = read[c].frames[i];
      const FrameRecord& y = session.logs[c].frames[i];
      EXPECT_EQ(x.frame_id, y.frame_id);
      EXPECT_EQ(x.index, y.index);
      EXPECT_EQ(x.device_timestamp_ns, y.device_timestamp_ns);
      EXPECT_EQ(x.host_timestamp_ns, y.host_timestamp_ns);
      EXPECT_EQ(x.fate, y.fate);
      EXPECT_EQ(x.video_frame, y.video_frame);
    }
  }
  EXPECT_EQ(read[0].dropped, 2);  // recounted from the indices
  EXPECT_EQ(read[0].late, 1);
  EXPECT_EQ(read[0].incomplete, 1);

  const SyncReport report = computeSyncReport(session.logs, 30.0, Timebase::kDevice);
  writeSyncCsv(dir / "sync.csv", report, session.logs);
  writeSyncReportJson(dir / "sync.json", report, session.logs);
  std::ifstream sync(dir / "sync.csv");
  std::string header, first;
  std::getline(sync, header);
  std::getline(sync, first);
  EXPECT_EQ(header, "session_frame,time_ns,spread_ns,a_video_frame,b_video_frame");
  EXPECT_EQ(first, "0,1700000000000000000,3000000,0,0");
  const auto json = nlohmann::json::parse(std::ifstream(dir / "sync.json"));
  EXPECT_EQ(json["per_camera"][1]["missing_session_frames"], 40);
  EXPECT_NEAR(json["spread_median_ms"].get<double>(), 3.0, 1e-6);

  {
    std::ofstream bad(dir / "bad.csv");
    bad << kTimestampsCsvHeader << "\n1,0,5,6,written,0\n2,1,x,7,written,1\n";
  }
  try {
    readTimestampsCsv(dir / "bad.csv");
    FAIL() << "expected mmc::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv: line 3"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(SessionFiles, RawFramesAreBigEndianPgm) {
  const fs::path dir = fs::temp_directory_path() / "mmc_test_capture_raw";
  fs::remove_all(dir);
  RawFrameSink sink(dir);
  Frame frame;
  frame.width = 2;
  frame.height = 1;
  frame.pixel_format = "Mono16";
  frame.bytes_per_pixel = 2;
  frame.pixels = {0x34, 0x12, 0xcd, 0xab};  // little-endian 0x1234, 0xabcd
  sink.write(frame);
  sink.close();
  std::ifstream in(dir / "000000.pgm", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes, std::string("P5\n2 1\n65535\n\x12\x34\xab\xcd", 17));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mmc::capture
