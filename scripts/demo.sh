#!/usr/bin/env bash
# Sets up a Debian 12 machine, builds the mmc tool and runs the main job on the built-in data: the full-body model's
# forward kinematics, then a synthetic gait-lab session (10 cameras, MOVI-87 keypoints, a second person, noise) whose
# 3D trajectories are reconstructed with the B-spline fit, the subject's body and joint angles are fitted to them
# (mmc fit), and everything is scored against its truth. Everything is written under
# build/demo/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh" mmc_tool
build="${MMC_BUILD_DIR:-$root/build}"
mmc="$build/tools/mmc"
out="$build/demo"
cd "$root"
"$mmc" demo "$@"
rm -rf "$out/session"
mkdir -p "$out"
echo
echo "== mmc synth: a 10 s synthetic session with ground truth"
"$mmc" synth --out "$out/session"
echo
echo "== mmc reconstruct: its noisy 2D keypoints to 3D trajectories (cubic B-spline fit over the whole trial)"
"$mmc" reconstruct --calibration "$out/session/calibration.toml" --keypoints "$out/session/movi87/keypoints.npz" \
  --method spline --out "$out/reconstructed.trc"
echo
echo "== mmc fit: body scales, marker offsets and joint angles fitted to the reconstructed trajectories"
"$mmc" fit --out "$out/fit" "$out/reconstructed.trc"
echo
echo "== mmc eval: the reconstruction and the fitted body against the truth"
"$mmc" eval --truth "$out/session" --markers "$out/reconstructed.trc" --motion "$out/fit/reconstructed.mot" \
  --subject "$out/fit/subject.toml" --json "$out/eval.json"
