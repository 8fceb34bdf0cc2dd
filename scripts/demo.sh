#!/usr/bin/env bash
# Sets up a Debian 12 machine, builds the mmc tool and runs the main job on the built-in data.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh" mmc
build="${MMC_BUILD_DIR:-$root/build}"
cd "$root"
"$build/tools/mmc" demo "$@"
