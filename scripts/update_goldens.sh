#!/usr/bin/env bash
# Deliberately refreshes the golden images in tests/golden/ from the current renderers (never run by CI).
# Review the new images (e.g. `build/app/mpsfx imgdiff OLD NEW --heatmap diff.png` against `git show HEAD:...`)
# before committing them. Usage: scripts/update_goldens.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-${BUILD_DIR:-build}}
cmake --build "$BUILD_DIR" -j "${JOBS:-2}" --target tests_render
MPSFX_UPDATE_GOLDEN=1 "$BUILD_DIR"/tests/tests_render --gtest_filter='Scenes/Golden.MatchesTheStoredImage/*'
git status --short tests/golden/
