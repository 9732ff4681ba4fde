// Long validation (ctest -L long): Young-Laplace for a static air bubble in water, given the time to settle.
// The default suite's StaticBubbleLaplaceJump averages over 0.03-0.1 s in the open tank: at the water/air density
// ratio the jump needs ~10 capillary times sqrt(rho R^3 / sigma) (0.02-0.05 s here) to settle, and at zero gravity
// the free surface splashes up the walls. Here the tank is closed at the water's top (no free surface), the jump is
// averaged over 0.5-1.0 s, and the inside pressure is that of the gas deeper than 2 l0 (the interface particles
// carry the smoothed densities). CSF with r_st = 3.1 l0 (surface_tension.radius; the neighbour lists are widened
// from the solver's 2.1 l0 to it). Measured (2026-12-18, session 12, with the scenes' uniform density correction
// at mixed_gamma 0.1): -31.7 / -2.2 / -9.2 % for R = 3.5 / 4.4 / 6 l0. With the inverse-mass correction at 0.01
// (the scenes until then): -12.5 / -2.1 / +0.5 %, and -5.3 / -33.2 / -64.1 % with the scene's own r_st = 2.1 l0
// (docs/bubble.md). Tolerance 12 % for each radius since 2026-12-24 (remeasured +3.0 / -6.5 / -6.8 %; 20 % before,
// 35 % for the smallest until session 15).
// Since 2026-12-23 the scenes close the projection's rows (projection_closure "zero_sum"). Fully closed
// (projection_closure_fraction 1) the settled jump in this closed tank was far too low: -73.9 / -67.8 / -58.2 % (the
// same without shifting, -74.8 % at R = 4.4; the velocity source diverges), because the gas spreads into the water
// (rms radius 3.2 -> 6.3 mm by 1 s; open rows 3.1 -> 3.5): the open rows' uniform-pressure push had kept the phases
// apart (docs/bubble.md). Since session 15 the scenes close 90 % of the rows' sums on the pairs at the water/air
// interface (projection_closure_fraction 0.9), and the push left there keeps the gas together: measured (2026-12-23,
// session 15) +3.0 / -6.5 / -6.8 % with the gas at 0.97 / 1.02 / 1.14 R/sqrt(2) at 1 s (fully closed 2.03 at R =
// 4.4; 24-27 s of stepping per radius); with the fraction on every pair +8.1 / -3.4 / -7.3 % (1.15 / 1.08 / 1.18);
// with the rows open -4.9 / -2.4 / -7.3 % (1.19 / 1.14 / 1.23). The full closure's defect is asserted at R = 4.4,
// so that a change that repairs it (or breaks the fraction's repair) shows here.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/validation/bubble.h"

using namespace mpsfx;

namespace {
// Settled: averaged over 0.5-1.0 s in the closed tank, the gas deeper than 2 l0.
validation::StaticBubbleOptions settled() {
  validation::StaticBubbleOptions opt;
  opt.from = 0.5;
  opt.until = 1.0;
  opt.deep = 2.0;
  opt.closed = true;
  return opt;
}
}  // namespace

TEST(StaticBubbleLong, SettledLaplaceJumpForThreeRadii) {
  const auto opt = settled();
  for (const auto& [R_l0, tolerance] : {std::pair{3.5, 0.12}, std::pair{4.4, 0.12}, std::pair{6.0, 0.12}}) {
    auto j = test::load_repo_scene("scenes/bubble.json").json;
    ASSERT_EQ(j["surface_tension"]["model"], "csf_brackbill1992");
    ASSERT_EQ(j["solver"]["projection_closure"], "zero_sum");
    j["surface_tension"]["radius"] = 3.1;
    const auto r = validation::run_static_bubble(j, "static bubble", R_l0 * 0.001, {0.012, 0.016}, opt);
    const double err = (r.dp - r.dp_exact) / r.dp_exact;
    std::printf("settled static bubble csf_brackbill1992 r_st = 3.1 l0, closure fraction %.2f, R = %.1f l0: dp = %.2f "
                "Pa, sigma/R = %.2f Pa, error %+.1f%% (%d samples, %.1f s), gas rms radius %.2f mm (compact %.2f)\n",
                j["solver"]["projection_closure_fraction"].get<double>(), R_l0, r.dp, r.dp_exact, 100 * err,
                r.samples, r.wall_seconds, 1e3 * r.gas_rms_radius, 1e3 * R_l0 * 0.001 / std::sqrt(2.0));
    EXPECT_LT(r.gas_rms_radius, 1.25 * R_l0 * 0.001 / std::sqrt(2.0)) << "R = " << R_l0;  // the gas stays together
    ASSERT_FALSE(r.diverged) << "R = " << R_l0 << ": " << r.diagnosis;
    EXPECT_GT(r.samples, 900) << "R = " << R_l0;
    EXPECT_LT(std::abs(err), tolerance) << "R = " << R_l0;
  }
}

TEST(StaticBubbleLong, FullyClosedRowsLetTheGasSpread) {
  const auto opt = settled();
  auto j = test::load_repo_scene("scenes/bubble.json").json;
  j["solver"]["projection_closure_fraction"] = 1.0;
  j["surface_tension"]["radius"] = 3.1;
  const auto r = validation::run_static_bubble(j, "static bubble", 4.4 * 0.001, {0.012, 0.016}, opt);
  const double err = (r.dp - r.dp_exact) / r.dp_exact;
  std::printf("settled static bubble, rows fully closed, R = 4.4 l0: dp = %.2f Pa, sigma/R = %.2f Pa, error %+.1f%%, "
              "gas rms radius %.2f mm (compact 3.11)\n", r.dp, r.dp_exact, 100 * err, 1e3 * r.gas_rms_radius);
  ASSERT_FALSE(r.diverged) << r.diagnosis;
  EXPECT_LT(err, -0.4) << "the fully closed rows' settled Laplace jump is now right: update this test and "
                          "docs/bubble.md";
  EXPECT_GT(r.gas_rms_radius, 1.6 * 0.0044 / std::sqrt(2.0)) << "the gas no longer spreads: update this test";
}

// The paper's count model (nomura2001) settled in the same closed tank, r_st = 3.1 l0. With the force shared by the
// first layers of water and air (surface_tension.interface_layers "both", the default since 2026-12-24) the gas
// stays a compact disc and the jump falls with R: measured (session 23) -14.5 / -10.8 / -6.7 % for R = 3.5 / 4.4 / 6
// l0, gas rms radius 0.97 / 1.10 / 1.14 R/sqrt 2; with the capillary dt_factor 0.475 or 0.525 instead of 0.5
// -20.1 / -12.9 / -16.4 % and -16.9 / -24.1 / -23.0 % (a bias of about -17 %, the jump falling with R in every run;
// at the scenes' r_st = 2.1 +3.7 / +10.4 / +17.7 %). With the water's layer alone (the count model before) the air's
// layer is pushed into the water by the jump's pressure gradient: the gas spread to 1.83 / 2.36 / 2.02 R/sqrt 2 and
// the jump read +64 / +103 / +12 % (asserted at R = 4.4 l0).
TEST(StaticBubbleLong, CountModelSettledLaplaceJumpForThreeRadii) {
  const auto opt = settled();
  auto count_model = [](const std::string& layers) {
    auto j = test::load_repo_scene("scenes/bubble.json").json;
    j["surface_tension"]["model"] = "nomura2001";
    j["surface_tension"]["radius"] = 3.1;
    j["surface_tension"]["interface_layers"] = layers;
    return j;
  };
  std::vector<double> jumps;
  for (double R_l0 : {3.5, 4.4, 6.0}) {
    const auto j = count_model("both");
    const double R = R_l0 * 0.001;
    const auto r = validation::run_static_bubble(j, "static bubble", R, {0.012, 0.016}, opt);
    const double err = (r.dp - r.dp_exact) / r.dp_exact, rms = r.gas_rms_radius / (R / std::sqrt(2.0));
    std::printf("settled static bubble nomura2001 r_st = 3.1 l0, R = %.1f l0: dp = %.2f Pa, sigma/R = %.2f Pa, error "
                "%+.1f%% (%d samples, %.1f s), gas rms radius %.2f R/sqrt 2\n", R_l0, r.dp, r.dp_exact, 100 * err,
                r.samples, r.wall_seconds, rms);
    ASSERT_FALSE(r.diverged) << "R = " << R_l0 << ": " << r.diagnosis;
    EXPECT_GT(r.samples, 900) << "R = " << R_l0;
    EXPECT_LT(std::abs(err), 0.3) << "R = " << R_l0;
    EXPECT_LT(rms, 1.35) << "R = " << R_l0 << ": the gas no longer stays together";
    jumps.push_back(r.dp);
  }
  EXPECT_GT(jumps[0], jumps[1]);
  EXPECT_GT(jumps[1], jumps[2]);

  const auto r = validation::run_static_bubble(count_model("liquid"), "static bubble", 0.0044, {0.012, 0.016}, opt);
  const double rms = r.gas_rms_radius / (0.0044 / std::sqrt(2.0));
  std::printf("settled static bubble nomura2001, the water's layer alone, R = 4.4 l0: dp = %.2f Pa, gas rms radius "
              "%.2f R/sqrt 2\n", r.dp, rms);
  EXPECT_GT(rms, 1.5) << "the gas no longer spreads with the force on the water's layer alone: update this test";
}
