#!/bin/sh
# fake_gv_integration.sh MMC ARV_FAKE_GV_CAMERA record|loss
# `mmc capture` against two arv-fake-gv-camera-0.8 processes on 127.0.0.1 and 127.0.0.2, inside the private network
# namespace of netns.sh (loopback only: nothing leaves the machine). Each fake is started in the background and
# stopped by its process id (trap).
#   record: about 30 frames from each; checks the frame counts, id continuity modulo the wrap (65535 -> 1), strictly
#           increasing timestamps, a median period within 10 % of the frame rate, the sync report and the videos.
#   loss:   kills one fake while recording: the capture must report it lost (control lost) and end on time; then
#           kills a capture with SIGKILL and checks that a capture not allowed to wait for control says why when it
#           is refused, and that one allowed to wait (the camera's heartbeat timeout) records.
set -u
MMC=$1
FAKE=$2
MODE=$3
if [ "${MMC_CAPTURE_NETNS:-0}" != "1" ]; then
  echo "fake_gv_integration.sh: run me through netns.sh (a private network namespace)" >&2
  exit 1
fi
WORK=$(mktemp -d)
PIDS=""
cleanup() {
  for p in $PIDS; do kill "$p" 2>/dev/null; done
  for p in $PIDS; do wait "$p" 2>/dev/null; done
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

start_fake() {  # start_fake ADDRESS SERIAL: starts a fake camera; its pid goes into FAKE_PID and PIDS
  "$FAKE" -i "$1" -s "$2" >"$WORK/fake-$2.log" 2>&1 &
  FAKE_PID=$!
  PIDS="$PIDS $FAKE_PID"
  i=0
  until ss -Hlun | grep -q "$1:3956"; do
    i=$((i + 1))
    [ $i -gt 100 ] && fail "the fake camera on $1 did not open UDP port 3956 in 5 s"
    sleep 0.05
  done
}

start_fake 127.0.0.1 GV01
FAKE1=$FAKE_PID
start_fake 127.0.0.2 GV02
FAKE2=$FAKE_PID

if [ "$MODE" = record ]; then
  t0=$(date +%s.%N)
  "$MMC" capture --camera 127.0.0.1 --camera 127.0.0.2 --fps 30 --duration 1 --width 320 --height 240 --out "$WORK/out" -q \
    >"$WORK/capture.log" 2>&1 || { cat "$WORK/capture.log"; fail "mmc capture failed"; }
  t1=$(date +%s.%N)
  cat "$WORK/capture.log"
  python3 - "$WORK/out" <<'EOF' || fail "the recorded files do not pass the checks"
import csv, json, os, statistics, struct, sys
out = sys.argv[1]
fps = 30.0
for cam in ("cam1", "cam2"):
    rows = list(csv.DictReader(open(os.path.join(out, cam + ".csv"))))
    n = len(rows)
    assert 27 <= n <= 34, f"{cam}: {n} frames in 1 s at 30 fps"
    ids = [int(r["frame_id"]) for r in rows]
    for a, b in zip(ids, ids[1:]):
        assert b == a % 65535 + 1, f"{cam}: id {b} after {a}"
    for key in ("device_timestamp_ns", "host_timestamp_ns"):
        t = [int(r[key]) for r in rows]
        assert all(b > a for a, b in zip(t, t[1:])), f"{cam}: {key} not increasing"
    t = [int(r["device_timestamp_ns"]) for r in rows]
    period = statistics.median(b - a for a, b in zip(t, t[1:])) * 1e-9
    assert abs(period * fps - 1) < 0.10, f"{cam}: median period {period * 1e3:.2f} ms"
    assert all(r["fate"] == "written" for r in rows), f"{cam}: frames not written"
    assert [int(r["video_frame"]) for r in rows] == list(range(n)), f"{cam}: video frame numbers"
    # The AVI's index (idx1) lists one video chunk per frame.
    data = open(os.path.join(out, cam + ".avi"), "rb").read()
    i = data.rfind(b"idx1")
    assert i > 0, f"{cam}.avi: no idx1 index"
    size = struct.unpack("<I", data[i + 4:i + 8])[0]
    chunks = [data[j:j + 4] for j in range(i + 8, i + 8 + size, 16)]
    video = sum(c[2:4] in (b"dc", b"db") for c in chunks)
    assert video == n, f"{cam}.avi: {video} video chunks, {n} frames"
    print(f"{cam}: {n} frames, ids {ids[0]}..{ids[-1]}, median period {period * 1e3:.3f} ms, {video} in the video")
report = json.load(open(os.path.join(out, "sync.json")))
assert report["session_frames"] >= 27, report["session_frames"]
assert report["complete_session_frames"] == report["session_frames"], "session frames without every camera"
for cam in report["per_camera"]:
    assert cam["missing_session_frames"] == 0 and cam["dropped"] == 0 and cam["incomplete"] == 0, cam
    assert cam["ptp_at_start"]["role"] == "Unavailable", cam["ptp_at_start"]
    assert not cam["lost"], cam
print(f"sync: {report['session_frames']} session frames, spread median {report['spread_median_ms']:.3f} ms, "
      f"worst {report['spread_max_ms']:.3f} ms ({report['timebase']} timestamps)")
EOF
  awk "BEGIN { printf \"mmc capture took %.2f s\\n\", $t1 - $t0 }"
  exit 0
fi

if [ "$MODE" = loss ]; then
  # 1. A camera dies while recording: control-lost comes after about 5 s; the capture reports it and ends on time.
  "$MMC" capture --camera 127.0.0.1 --camera 127.0.0.2 --fps 30 --duration 8 --out "$WORK/lost" -q \
    >"$WORK/lost.log" 2>&1 &
  CAPTURE=$!
  PIDS="$PIDS $CAPTURE"
  sleep 1.5
  kill "$FAKE2"
  wait "$FAKE2" 2>/dev/null
  t0=$(date +%s)
  wait "$CAPTURE"
  rc=$?
  t1=$(date +%s)
  cat "$WORK/lost.log"
  [ $rc -eq 1 ] || fail "mmc capture exited with $rc after losing a camera (expected 1)"
  # Recording ends 6.5 s after the kill; closing the lost camera (GVCP timeouts, Aravis's heartbeat thread) has
  # taken up to 8.5 s more on a loaded machine.
  [ $((t1 - t0)) -le 20 ] || fail "mmc capture took $((t1 - t0)) s to end after the loss"
  echo "mmc capture ended $((t1 - t0)) s after the camera was killed (recording ends 6.5 s after it)"
  grep -q "cam2 (127.0.0.2) was lost after" "$WORK/lost.log" || fail "the loss is not reported"
  grep -q "control lost" "$WORK/lost.log" || fail "the reason (control lost) is not given"
  python3 - "$WORK/lost" <<'EOF' || fail "the sync report does not show the loss"
import json, sys
r = json.load(open(sys.argv[1] + "/sync.json"))
c1, c2 = r["per_camera"]
assert not c1["lost"] and c1["received"] >= 200, c1
assert c2["lost"] and "control lost" in c2["lost_reason"], c2
assert 5.0 <= c2["lost_after_s"] <= 8.5, c2["lost_after_s"]   # killed at 1.5 s, heartbeat timeout about 5 s
assert c2["missing_session_frames"] >= 150, c2            # from 1.5 s to 8 s at 30 fps
print(f"cam2 lost after {c2['lost_after_s']:.1f} s ({c2['lost_reason']}); it misses "
      f"{c2['missing_session_frames']} of {r['session_frames']} session frames")
EOF
  # 2. A capture killed with SIGKILL keeps the camera controlled until its heartbeat timeout (about 3 s).
  start_fake 127.0.0.2 GV02
  "$MMC" capture --camera 127.0.0.1 --duration 30 --out "$WORK/killed" -q >/dev/null 2>&1 &
  KILLED=$!
  sleep 1
  kill -9 "$KILLED"
  wait "$KILLED" 2>/dev/null
  "$MMC" capture --camera 127.0.0.1 --duration 0.5 --control-wait 0 --out "$WORK/refused" -q >"$WORK/refused.log" 2>&1
  rc=$?
  cat "$WORK/refused.log"
  # Whether the camera is still held depends on how long opening took against the fake's 3 s heartbeat timeout,
  # so a refusal is checked for its message only; the capture that may wait for control must record.
  if [ $rc -ne 0 ]; then
    grep -q "heartbeat timeout" "$WORK/refused.log" || fail "the refusal does not explain the heartbeat timeout"
    echo "right after the killed capture: refused, with the heartbeat timeout explained"
  else
    echo "right after the killed capture: not refused (the fake had already released control)"
  fi
  "$MMC" capture --camera 127.0.0.1 --duration 0.5 --control-wait 5 --out "$WORK/waited" -q >"$WORK/waited.log" 2>&1 ||
    { cat "$WORK/waited.log"; fail "waiting for control did not work"; }
  echo "after the killed capture: recorded with --control-wait 5"
  exit 0
fi
fail "unknown mode $MODE (record or loss)"
