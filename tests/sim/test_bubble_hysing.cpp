// The 2D rising-bubble benchmark of Hysing et al. (2009), test case 1 (scenes/rising_bubble_hysing.json: density
// and viscosity ratios 10, Re = 35, Eo = 10, 3 time units), against its published reference: the largest rise
// velocity of the bubble's centre of mass 0.2417 and its height 1.0813 at t = 3. At two resolutions (R = 5 and
// 7.07 l0) the errors must shrink and the finer one must be close; `mpsfx study bubble --scene
// scenes/rising_bubble_hysing.json --convergence 3 ...` adds R = 10 l0 and the observed order (docs/bubble.md).
// Measured (2026-12-17): l0 = 0.05: largest 0.2844 (+17.7%), height 1.1887 (+9.9%); l0 = 0.0354: 0.2600 (+7.6%),
// 1.1220 (+3.8%). At l0 = 0.025 (the study) 0.2591 (+7.2%), 1.1265 (+4.2%): converged to a limit ~7% fast.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "scene_fixtures.h"
#include "sim/validation/bubble.h"

using namespace mpsfx;

TEST(HysingRisingBubble, ApproachesTheBenchmarkUnderRefinement) {
  const double v_ref = 0.2417, y_ref = 1.0813;
  auto j = test::load_repo_scene("scenes/rising_bubble_hysing.json").json;
  std::vector<double> ev, ey;
  for (double l0 : {0.05, 0.05 / std::sqrt(2.0)}) {
    j["l0"] = l0;
    const auto r = validation::run_bubble_rise(test::scene_from(j), 3.0, 0.05, 0.5, 3.0);
    ASSERT_FALSE(r.diverged) << "l0 = " << l0 << ": " << r.diagnosis;
    std::printf("Hysing test case 1, l0 = %.4f: largest rise velocity %.4f (reference %.4f, %+.1f%%), height at "
                "t = 3 %.4f (reference %.4f, %+.1f%%), %ld steps\n", l0, r.max_rise_velocity, v_ref,
                100 * (r.max_rise_velocity - v_ref) / v_ref, r.final_gas_height, y_ref,
                100 * (r.final_gas_height - y_ref) / y_ref, r.steps);
    EXPECT_EQ(r.frames.back().gas_particles, r.frames.front().gas_particles);  // a closed column: no gas leaves
    ev.push_back(std::abs(r.max_rise_velocity - v_ref) / v_ref);
    ey.push_back(std::abs(r.final_gas_height - y_ref) / y_ref);
  }
  EXPECT_LT(ev[1], ev[0]);
  EXPECT_LT(ey[1], ey[0]);
  EXPECT_LT(ev[1], 0.12);  // measured 7.6%
  EXPECT_LT(ey[1], 0.06);  // measured 3.8%
}

// The exact projection (the water/air scenes' operator) on the same benchmark, R = 5 l0: with the MPS divergence it
// locks (sim/mps/projection.cpp) and the bubble rises far too slowly; with the shape-corrected divergence in the
// liquid's rows ("corrected_liquid") it is within 10 % of the reference.
// Measured (2026-12-17, l0 = 0.05, 600 steps each, ~22 s of stepping): MPS divergence largest rise velocity 0.0879
// (-63.7 %), height at t = 3 0.6657 (-38.4 %); corrected_liquid 0.2352 (-2.7 %), 1.0344 (-4.3 %). The run is
// chaotic at the level of rounding: the same formulas with the gas rows' products in another order gave 0.2493
// (+3.1 %), 1.0812 (-0.0 %), hence tolerances of 10 % and 8 %. At l0 = 0.0354 (not run here, 77 s; that other
// rounding): 0.2239 (-7.4 %), 1.0206 (-5.6 %).
// Most of the MPS divergence's lag is its open rows, not the strain locking: with projection_closure "zero_sum" (rows
// summing to zero, so a uniform pressure pushes nothing) the MPS divergence gives 0.2656 (+9.9 %), 1.1514 (+6.5 %)
// (2026-12-23, with CSF's conditioning guard; 0.2651 / 1.1596 before it).
TEST(HysingRisingBubble, CorrectedProjectionRisesAtTheBenchmarkSpeed) {
  const double v_ref = 0.2417, y_ref = 1.0813;
  auto j = test::load_repo_scene("scenes/rising_bubble_hysing.json").json;
  j["solver"]["ppe_operator"] = "projection";
  j["solver"]["projection_density"] = "position";
  struct Config { const char* divergence; const char* closure; };
  const Config configs[] = {{"mps", "none"}, {"corrected_liquid", "none"}, {"mps", "zero_sum"}};
  double v[3], y[3];
  int k = 0;
  for (const auto& c : configs) {
    j["solver"]["projection_divergence"] = c.divergence;
    j["solver"]["projection_closure"] = c.closure;
    const auto r = validation::run_bubble_rise(test::scene_from(j), 3.0, 0.05, 0.5, 3.0);
    ASSERT_FALSE(r.diverged) << c.divergence << " " << c.closure << ": " << r.diagnosis;
    std::printf("Hysing test case 1, projection, divergence %s, closure %s: largest rise velocity %.4f (%+.1f%%), "
                "height at t = 3 %.4f (%+.1f%%), %ld steps\n", c.divergence, c.closure, r.max_rise_velocity,
                100 * (r.max_rise_velocity - v_ref) / v_ref, r.final_gas_height,
                100 * (r.final_gas_height - y_ref) / y_ref, r.steps);
    EXPECT_EQ(r.frames.back().gas_particles, r.frames.front().gas_particles);
    v[k] = r.max_rise_velocity;
    y[k++] = r.final_gas_height;
  }
  EXPECT_LT(v[0], 0.5 * v_ref);                      // the locking
  EXPECT_LT(std::abs(v[1] - v_ref) / v_ref, 0.10);
  EXPECT_LT(std::abs(y[1] - y_ref) / y_ref, 0.08);
  // The MPS divergence with closed rows: not locked (measured +9.9 %, +6.5 %; the Laplacian PPE +17.7 %, +9.9 % at
  // this resolution).
  EXPECT_LT(std::abs(v[2] - v_ref) / v_ref, 0.15);
  EXPECT_LT(std::abs(y[2] - y_ref) / y_ref, 0.11);
}

// The water/air scenes' own solver block (scenes/bubble.json's, read from the scene: the exact projection with the
// MPS divergence, rows closed but for a tenth on the interface's pairs, the "position_uniform" correction, shifting,
// CHOLMOD) on the same benchmark at R = 5 l0, the only rise reference those settings are checked against in ctest
// (scenes/rising_bubble_hysing_projection.json, in the study, holds the earlier fully closed form). Measured
// (2026-12-24, helper-25's probe): largest rise velocity 0.2216 (-8.3 %), height at t = 3 1.0030 (-7.2 %); one run,
// and single runs scatter by ~4 % (above), hence 12 % and 11 %.
TEST(HysingRisingBubble, TheWaterAirScenesSolverRisesNearTheBenchmark) {
  const double v_ref = 0.2417, y_ref = 1.0813;
  auto j = test::load_repo_scene("scenes/rising_bubble_hysing.json").json;
  j["solver"] = test::load_repo_scene("scenes/bubble.json").json.at("solver");
  ASSERT_EQ(j["solver"]["ppe_operator"], "projection");
  const auto r = validation::run_bubble_rise(test::scene_from(j), 3.0, 0.05, 0.5, 3.0);
  ASSERT_FALSE(r.diverged) << r.diagnosis;
  std::printf("Hysing test case 1, bubble.json's solver: largest rise velocity %.4f (%+.1f%%), height at t = 3 %.4f "
              "(%+.1f%%), %ld steps\n", r.max_rise_velocity, 100 * (r.max_rise_velocity - v_ref) / v_ref,
              r.final_gas_height, 100 * (r.final_gas_height - y_ref) / y_ref, r.steps);
  EXPECT_EQ(r.frames.back().gas_particles, r.frames.front().gas_particles);
  EXPECT_LT(std::abs(r.max_rise_velocity - v_ref) / v_ref, 0.12);
  EXPECT_LT(std::abs(r.final_gas_height - y_ref) / y_ref, 0.11);
}
