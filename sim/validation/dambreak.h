#pragma once
// The 2D dam-break validation (Martin & Moyce 1952), shared by the tests and `mpsfx study dambreak`.
#include <filesystem>
#include <string>
#include <vector>

#include "sim/scene/scene.h"
#include "sim/simulation.h"
#include "sim/validation/reference_curve.h"

namespace mpsfx::validation {

struct DamBreakMetrics {
  double a = 0.0;                 // column width, m
  double n2 = 2.0;                // height / width
  double front_rms = 0.0;         // RMS of Z = x/a over the tabulated T
  double height_rms = 0.0;        // RMS of the residual column height H
  double front_rms_shifted = 0.0; // diagnostic: RMS after the best time shift (a lead/lag, not a shape error)
  double best_shift_T = 0.0;
  std::size_t particles_start = 0, particles_end = 0;
  double interior_n_min = 0.0, interior_n_max = 0.0;  // mean n/n0 of interior fluid particles, over time
  RunStats stats;
  bool diverged = false;
  std::string diagnosis;
  std::vector<double> t, Z, H;    // sampled every 5 ms
};

// The residual column's top from the heights of the particles at the wall: from the lowest up, as long as no gap
// wider than max_gap opens (0 when there are none). run_dambreak uses 4 l0: the wall's first particle layer stretches as the
// column slides down (gaps of 2.0-2.1 l0 at a/l0 = 30; a 2 l0 limit cut the column at a sixth of its height once),
// while a drop flying past is far above it. The highest particle near the wall was sometimes such a drop: one
// thrown back from the far wall put H at 2.75 for 0.05 s of the study's mixed-source a/l0 = 15 run and its height
// RMS at 0.62 (0.052 with this rule).
double column_top(std::vector<double> ys, double max_gap);

// Runs a 2D dam-break scene (first fluid block = the column at the left wall) until the references end, and
// compares with M&M: n2 = 2 uses *_n2_front.csv / *_n2_height.csv, n2 = 1 the square-column file.
DamBreakMetrics run_dambreak(const SceneSpec& scene, const std::filesystem::path& refs_dir);

}  // namespace mpsfx::validation
