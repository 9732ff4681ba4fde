#!/usr/bin/env bash
# Deliberately refreshes the golden images in tests/golden/ from the current renderers (never run by CI): the
# analytic scenes (tests/render/test_golden.cpp) and the pipeline goldens made from the stored particle cache
# tests/data/tiny_cache through `mpsfx surface` and `mpsfx render` (tests/app/test_golden_pipeline.cpp), and the
# bubble goldens simulated from scenes/bubble.json (tests/app/test_golden_bubble.cpp).
# Review the new images before committing them, e.g. `git show HEAD:tests/golden/X.png > /tmp/old.png` and
# `build/app/mpsfx imgdiff /tmp/old.png tests/golden/X.png --heatmap /tmp/diff.png`. Usage: scripts/update_goldens.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-${BUILD_DIR:-build}}
cmake --build "$BUILD_DIR" -j "${JOBS:-2}" --target tests_render tests_app
MPSFX_UPDATE_GOLDEN=1 "$BUILD_DIR"/tests/tests_render --gtest_filter='Scenes/Golden.MatchesTheStoredImage/*'
MPSFX_UPDATE_GOLDEN=1 "$BUILD_DIR"/tests/app/tests_app --gtest_filter='StoredCache/PipelineGolden.MatchesTheStoredImage/*:BubbleGolden.RiseAndBurstMatchTheStoredImages'
git status --short tests/golden/
