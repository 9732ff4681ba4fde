#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job on the default scene: `mpsfx run` (simulate -> surface
# -> render -> movie, each stage skipped while up to date); output lands in out/<scene>/ (movie.mp4, frames/).
# Usage: scripts/main.sh [SCENE.json] [extra mpsfx run arguments, e.g. --renderer gl --size 1280x720 --force]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
SCENE=${1:-scenes/bubble.json}
shift || true
BUILD_DIR=${BUILD_DIR:-build}
"$BUILD_DIR"/app/mpsfx run "$SCENE" "$@"
