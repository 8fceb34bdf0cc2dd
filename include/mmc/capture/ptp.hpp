// PTP (IEEE 1588) across a rig: waiting until the cameras agree on one master, and saying how far they got.
#pragma once

#include <mmc/capture/source.hpp>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace mmc::capture {

/// The PTP state of every camera of a rig.
struct PtpSummary {
  std::vector<PtpStatus> cameras;
  int masters = 0, slaves = 0, unavailable = 0;  ///< cameras in each state (unavailable: no PTP features)
  /// Exactly one master and every other camera its slave: device timestamps are on one clock.
  bool locked = false;
  double waited_s = 0;
  /// One line: "locked: 1 master, 3 slaves", or what is missing ("not locked after 10 s: 2 masters, ...").
  std::string description;
};

/// Summarises the states of `cameras` (waited_s is left 0).
inline PtpSummary summarizePtp(std::vector<PtpStatus> cameras) {
  PtpSummary s;
  s.cameras = std::move(cameras);
  int other = 0;
  for (const PtpStatus& p : s.cameras) {
    s.masters += p.role == PtpRole::kMaster;
    s.slaves += p.role == PtpRole::kSlave;
    s.unavailable += p.role == PtpRole::kUnavailable;
    other += p.role != PtpRole::kMaster && p.role != PtpRole::kSlave && p.role != PtpRole::kUnavailable;
  }
  const int n = static_cast<int>(s.cameras.size());
  s.locked = n > 0 && s.masters == 1 && s.slaves == n - 1;
  auto plural = [](int k, const char* word) { return std::to_string(k) + " " + word + (k == 1 ? "" : "s"); };
  std::string counts = plural(s.masters, "master") + ", " + plural(s.slaves, "slave");
  if (s.unavailable) counts += ", " + std::to_string(s.unavailable) + " without PTP";
  if (other) counts += ", " + std::to_string(other) + " in other states";
  s.description = (s.locked ? "locked: " : "not locked: ") + counts;
  return s;
}

/// Polls every camera's ptpStatus() every `poll_s` seconds until the rig is locked (summarizePtp) or `timeout_s`
/// has passed, and returns the last summary. Returns at once when no camera has PTP (nothing to wait for).
inline PtpSummary waitForPtpLock(const std::vector<CameraSource*>& sources, double timeout_s, double poll_s = 0.25) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    std::vector<PtpStatus> states;
    for (CameraSource* s : sources) states.push_back(s->ptpStatus());
    PtpSummary summary = summarizePtp(std::move(states));
    summary.waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const bool nothing_to_wait_for = summary.unavailable == static_cast<int>(sources.size());
    if (summary.locked || nothing_to_wait_for || summary.waited_s >= timeout_s) {
      if (!summary.locked && !nothing_to_wait_for)
        summary.description += " after " + std::to_string(static_cast<int>(summary.waited_s + 0.5)) + " s";
      return summary;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
}

}  // namespace mmc::capture
