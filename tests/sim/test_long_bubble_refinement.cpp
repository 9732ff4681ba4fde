// Long validation (ctest -L long): the bubble at half the paper's spacing (l0 = 0.5 mm, 248 gas particles, Courant
// 0.1). With the density source in the velocity (projection_density "velocity", the scenes' default until
// 2026-12-17) the projection diverges within 0.015 s: the part of the source outside the range of D asks for
// unbounded pressure. Correcting the density by a regularised displacement instead ("position") runs, and the bubble
// stays one body (the scenes now use it). Measured (2026-12-14, 1 thread): velocity DivergenceError at t = 0.015 s;
// position survives 0.04 s with 247 of 248 gas particles in the largest cluster at 0.03 s (164 s of stepping for
// 0.04 s). Since 2026-12-18 the scenes correct the density by the uniform displacement ("position_uniform") at
// mixed_gamma 0.1; the velocity source is tested with the 0.01 it was measured with (at 0.1 it diverges sooner), and
// the inverse-mass "position" at 0.1 diverges here too (t = 0.022 s, a particle at 19 m/s). The velocity source's
// divergence is checked without the scenes' zero-sum closure (since 2026-12-23), with which it survives.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/validation/bubble.h"

using namespace mpsfx;

namespace {
// The scene at half spacing; `mode` and `gamma` replace its density correction where given.
SceneSpec refined(const std::string& mode = "", double gamma = 0, double courant = 0.1,
                  const std::string& file = "scenes/bubble.json", const std::string& closure = "") {
  auto j = test::load_repo_scene(file).json;
  j.erase("render");
  if (!closure.empty()) j["solver"]["projection_closure"] = closure;
  j["l0"] = 0.0005;
  j["solver"]["courant"] = courant;
  if (!mode.empty()) j["solver"]["projection_density"] = mode;
  if (gamma > 0) j["solver"]["mixed_gamma"] = gamma;
  return test::scene_from(j);
}
}  // namespace

TEST(BubbleRefinementLong, DensityByPositionKeepsHalfSpacingStable) {
  const auto v = validation::run_bubble_rise(refined("velocity", 0.01, 0.1, "scenes/bubble.json", "none"), 0.03);
  EXPECT_TRUE(v.diverged) << "the velocity-source projection now survives at l0 = 0.5 mm: update this test";
  // With the rows closed (the scenes' projection_closure) the velocity source survives too (2026-12-23): what had
  // diverged was the gas kicked by the uniform part of the pressure, not only the source outside D's range.
  const auto vc = validation::run_bubble_rise(refined("velocity", 0.01), 0.03);
  EXPECT_FALSE(vc.diverged) << vc.diagnosis;
  const auto p = validation::run_bubble_rise(refined(), 0.03);  // the scene's own correction
  ASSERT_FALSE(p.diverged) << p.diagnosis;
  ASSERT_FALSE(p.frames.empty());
  const auto& last = p.frames.back();
  EXPECT_EQ(last.gas_particles, 248u);
  EXPECT_GE(last.largest, 240u);
  EXPECT_GT(last.centroid[1], p.frames.front().centroid[1]);  // rising
}

// With tension the bubble holds together at half spacing, without it it splits as at the paper's spacing (R = 8.8 l0
// here, 4.4 in bubble.json, where the tensioned bubble keeps 41-44 of 60 until its burst: BubbleRise). Measured
// (2026-12-23, session 15, the scenes' settings: rows closed but for 10 % at the water/air interface, Courant 0.2,
// 1 thread, 266 s for the test): CSF largest >= 208 of 248 until its burst at 0.214 s at the surface, 184 of its gas
// particles escaped by 0.25 s; no tension down to 49 by 0.19 s. (Fully closed rows: 197, burst 0.206 s, 187 escaped;
// no tension 49. Before the CSF's conditioning guard, sim/mps/surface_tension.cpp, the tensioned run diverged at
// 0.220 s in the splash after the burst: a free-surface water particle with three neighbours at 33 m/s; with a
// closure fraction it once failed at 0.211 s on a closure row without pairs, a lone gas particle, now left out of
// the closure: sim/mps/projection.cpp.)
TEST(BubbleRefinementLong, WithTensionTheHalfSpacingBubbleStaysOneBody) {
  const auto csf = validation::run_bubble_rise(refined("", 0, 0.2), 0.25);
  ASSERT_FALSE(csf.diverged) << csf.diagnosis;
  const auto none = validation::run_bubble_rise(refined("", 0, 0.2, "scenes/bubble_no_tension.json"), 0.19);
  ASSERT_FALSE(none.diverged) << none.diagnosis;
  std::size_t csf_min = 248, none_min = 248;
  for (const auto& m : csf.frames)
    if (m.time < csf.burst_time) csf_min = std::min(csf_min, m.largest);
  for (const auto& m : none.frames) none_min = std::min(none_min, m.largest);
  const std::size_t escaped = csf.frames.back().escaped_total;
  std::printf("l0 = 0.5 mm: largest cluster >= %zu of 248 until the CSF bubble's burst at %.3f s (%zu escaped by "
              "0.25 s); no tension >= %zu until 0.19 s\n", csf_min, csf.burst_time, escaped, none_min);
  EXPECT_GE(csf_min, 186u);   // three quarters; measured 208
  EXPECT_LT(none_min, 124u);  // measured 49
  EXPECT_GT(csf.burst_time, 0.15);
  EXPECT_GE(escaped, 124u);   // measured 184
}
