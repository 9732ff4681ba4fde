// 2D dam break against Martin & Moyce (1952) (../shared/refs/dambreak_martin_moyce_*.csv): surge front
// Z = x/a vs T, residual column height, and conservation (particle count, interior number density).
#include <cstdio>

#include <gtest/gtest.h>

#include "scene_fixtures.h"
#include "sim/validation/dambreak.h"

using namespace mpsfx;

namespace {
void report(const char* what, const SceneSpec& s, const validation::DamBreakMetrics& m) {
  std::printf("%s (a = %.3f m, l0 = %.4f m = a/%.0f): front RMS dZ = %.3f (after best time shift %.2f: %.3f), "
              "height RMS dH = %.3f, interior mean n/n0 in [%.3f, %.3f], %ld steps\n",
              what, m.a, s.l0, m.a / s.l0, m.front_rms, m.best_shift_T, m.front_rms_shifted, m.height_rms,
              m.interior_n_min, m.interior_n_max, m.stats.steps);
}
}  // namespace

// Tolerances: measured values (docs/validation.md) plus margin. The simulated surge leads the experiment, as in
// most published particle and grid simulations of this case; the residual height agrees closely.
// The residual height follows the column from the floor up and ignores a drop above a gap (a spray particle
// passing the wall), however high it flies.
TEST(DamBreak, ColumnTopIgnoresDropsAboveAGap) {
  const double l0 = 0.01;
  EXPECT_EQ(validation::column_top({}, 2 * l0), 0.0);
  EXPECT_DOUBLE_EQ(validation::column_top({0.005, 0.015, 0.025, 0.035}, 2 * l0), 0.035);
  EXPECT_DOUBLE_EQ(validation::column_top({0.035, 0.005, 0.83, 0.025, 0.015}, 2 * l0), 0.035);  // unsorted, a drop
  EXPECT_DOUBLE_EQ(validation::column_top({0.005, 0.024, 0.043}, 2 * l0), 0.043);  // gaps up to max_gap bridge
  EXPECT_DOUBLE_EQ(validation::column_top({0.005, 0.0255}, 2 * l0), 0.005);        // a wider one does not
  EXPECT_DOUBLE_EQ(validation::column_top({0.005, 0.0255}, 4 * l0), 0.0255);
}

TEST(DamBreak, MartinMoyceTallColumn) {
  const auto scene = test::load_repo_scene("scenes/dambreak_2d.json");
  const auto m = validation::run_dambreak(scene, validation::default_refs_dir());
  report("dam break n^2 = 2", scene, m);
  ASSERT_FALSE(m.diverged) << m.diagnosis;
  EXPECT_EQ(m.particles_end, m.particles_start) << "particle count must be conserved in a closed tank";
  EXPECT_LT(m.front_rms, 0.40);
  EXPECT_LT(m.height_rms, 0.06);
  EXPECT_GT(m.interior_n_min, 0.97);
  EXPECT_LT(m.interior_n_max, 1.10);
}

TEST(DamBreak, MartinMoyceSquareColumn) {
  const auto scene = test::load_repo_scene("scenes/dambreak_2d_square.json");
  const auto m = validation::run_dambreak(scene, validation::default_refs_dir());
  report("dam break n^2 = 1", scene, m);
  ASSERT_FALSE(m.diverged) << m.diagnosis;
  EXPECT_EQ(m.particles_end, m.particles_start);
  EXPECT_LT(m.front_rms, 0.40);
  EXPECT_LT(m.height_rms, 0.08);
}
