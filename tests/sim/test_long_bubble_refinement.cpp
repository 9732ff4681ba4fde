// Long validation (ctest -L long): the bubble at half the paper's spacing (l0 = 0.5 mm, 248 gas particles, Courant
// 0.1). With the density source in the velocity (projection_density "velocity", the scenes' default until
// 2026-12-17) the projection diverges within 0.015 s: the part of the source outside the range of D asks for
// unbounded pressure. Correcting the density by a regularised displacement instead ("position") runs, and the bubble
// stays one body (the scenes now use it). Measured (2026-12-14, 1 thread): velocity DivergenceError at t = 0.015 s;
// position survives 0.04 s with 247 of 248 gas particles in the largest cluster at 0.03 s (164 s of stepping for
// 0.04 s). Since 2026-12-18 the scenes correct the density by the uniform displacement ("position_uniform") at
// mixed_gamma 0.1; the velocity source is tested with the 0.01 it was measured with (at 0.1 it diverges sooner), and
// the inverse-mass "position" at 0.1 diverges here too (t = 0.022 s, a particle at 19 m/s).
#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/validation/bubble.h"

using namespace mpsfx;

namespace {
// The scene at half spacing; `mode` and `gamma` replace its density correction where given.
SceneSpec refined(const std::string& mode = "", double gamma = 0) {
  auto j = test::load_repo_scene("scenes/bubble.json").json;
  j.erase("render");
  j["l0"] = 0.0005;
  j["solver"]["courant"] = 0.1;
  if (!mode.empty()) j["solver"]["projection_density"] = mode;
  if (gamma > 0) j["solver"]["mixed_gamma"] = gamma;
  return test::scene_from(j);
}
}  // namespace

TEST(BubbleRefinementLong, DensityByPositionKeepsHalfSpacingStable) {
  const auto v = validation::run_bubble_rise(refined("velocity", 0.01), 0.03);
  EXPECT_TRUE(v.diverged) << "the velocity-source projection now survives at l0 = 0.5 mm: update this test";
  const auto p = validation::run_bubble_rise(refined(), 0.03);  // the scene's own correction
  ASSERT_FALSE(p.diverged) << p.diagnosis;
  ASSERT_FALSE(p.frames.empty());
  const auto& last = p.frames.back();
  EXPECT_EQ(last.gas_particles, 248u);
  EXPECT_GE(last.largest, 240u);
  EXPECT_GT(last.centroid[1], p.frames.front().centroid[1]);  // rising
}
