// The paper's bubble (scenes/bubble.json: water/air at their real densities, 756 + 60 particles) with and without
// surface tension: with it the bubble rises near the speed of a 2D cap bubble, bursts at the free surface and about
// half its gas leaves; without it the bubble stalls in pieces and its gas stays in the water. Every gas particle is
// either still in the water or counted as escaped.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/diagnostics/bubble_metrics.h"
#include "sim/scene/interfaces.h"
#include "sim/util/error.h"
#include "sim/validation/bubble.h"

using namespace mpsfx;

// Reference: a 2D (cylindrical) cap bubble rises at U = 0.52 sqrt(g R) (Collins 1965, J. Fluid Mech. 22:763),
// R the cap's radius of curvature, taken here as the equivalent radius 4.37 mm of the 60-particle bubble: U =
// 0.108 m/s.
// The rise is chaotic at this resolution (60 gas particles): a 5 % change of the time step moves the smallest
// largest cluster by several particles. So each scene runs at Courant 0.19, 0.20 and 0.21 and the assertions are on
// what holds in every run or on the three runs' means. Measured 2026-12-23 (session 15) with the scenes' MPS
// divergence with rows 90 % closed (projection_closure "zero_sum", projection_closure_fraction 0.9) and
// "position_uniform" at mixed_gamma 0.1 (the smallest largest cluster during the rise, t <= 0.15 s, and until the
// burst; the time-mean cluster count for t <= 0.2 s; rise over 0.06-0.18 s; gas escaped by 0.3 s):
//   CSF (bubble.json)        largest >= 43 / 42 / 40 in the rise, 43 / 28 / 27 until the burst; clusters 4.2 / 4.9 /
//                            4.8; rise 0.119 / 0.128 / 0.137 m/s; burst 0.199 / 0.184 / 0.190 s at 27.5-28.7 mm;
//                            escaped 44 / 44 / 39
//   no tension               largest >= 17 / 17 / 26 in the rise; clusters 4.9 / 5.5 / 4.0; rise 0.003 / 0.017 /
//                            0.006; escaped 8 / 2 / 0
//   count model (nomura)     largest >= 6 / 16 / 20 (t <= 0.2 s), clusters 14.6 / 8.7 / 9.4, rise 0.149 / 0.140 /
//                            0.133, burst 0.198 / 0.188 / 0.202 s, escaped 26 / 36 / 25
// With tension the bubble rises as a cap that sheds a few gas particles from its trailing edges and keeps two thirds
// or more of its gas in one body until it reaches the surface; without tension a water jet from below splits it at
// 0.06-0.09 s and its pieces stay in the water. With the rows fully closed (fraction 1, the scenes from 2026-12-23 to
// session 15) the jet split the tensioned bubble too (largest >= 9-16 until 0.2 s): nothing kept the two phases from
// interpenetrating (the static bubble's gas spread into the water, StaticBubbleLong), while with open rows the
// projection did not carry the water over the bubble (it fell freely from the third step; BubbleStability.*;
// docs/bubble.md). At l0 = 0.5 mm see BubbleRefinementLong (ctest -L long).
namespace {
struct RiseSummary {
  double rise = 0, burst_time = 0, burst_height = 0;
  std::size_t min_largest = 60, escaped = 0;
  std::size_t min_largest_rise = 60;   // t <= 0.15 s: the rise, before the bubble reaches the surface
  std::size_t min_largest_burst = 60;  // until the burst (t < burst_time, t <= 0.2 s)
  double mean_clusters = 0, mean_circularity = 0;
  double liquid_density_peak = 0;  // the water's largest mean n/n0 away from its free surface
};

RiseSummary run_rise(const std::string& file, double courant) {
  auto scene = test::load_repo_scene(file);
  scene.json["solver"]["courant"] = courant;
  const auto r = validation::run_bubble_rise(test::scene_from(scene.json, file), 0.3);
  EXPECT_FALSE(r.diverged) << file << " C = " << courant << ": " << r.diagnosis;
  RiseSummary s;
  s.rise = r.rise_velocity;
  s.burst_time = r.burst_time;
  s.burst_height = r.burst_height;
  s.escaped = r.frames.empty() ? 0 : r.frames.back().escaped_total;
  s.liquid_density_peak = r.liquid_density_peak;
  int n = 0;
  for (const auto& m : r.frames) {
    EXPECT_EQ(m.gas_particles + m.escaped_total, 60u) << file << " t = " << m.time;  // gas is conserved or counted
    if (m.time > 0.2 + 1e-9) continue;
    s.min_largest = std::min(s.min_largest, m.largest);
    if (m.time <= 0.15 + 1e-9) s.min_largest_rise = std::min(s.min_largest_rise, m.largest);
    if (r.burst_time < 0 || m.time < r.burst_time) s.min_largest_burst = std::min(s.min_largest_burst, m.largest);
    s.mean_clusters += m.clusters;
    s.mean_circularity += m.circularity;
    ++n;
  }
  s.mean_clusters /= std::max(n, 1);
  s.mean_circularity /= std::max(n, 1);
  std::printf("%s C = %.2f: rise %.4f m/s, burst %.3f s at %.4f m, escaped %zu; largest >= %zu (t <= 0.15 s), >= %zu "
              "(until the burst), >= %zu (t <= 0.2 s); mean clusters %.2f, mean circularity %.3f; water n/n0 <= "
              "%.4f\n", file.c_str(), courant, s.rise, s.burst_time, s.burst_height, s.escaped, s.min_largest_rise,
              s.min_largest_burst, s.min_largest, s.mean_clusters, s.mean_circularity, s.liquid_density_peak);
  // The water stays incompressible: its mean number density away from the surface. Measured 2026-12-23: peaks
  // 1.005-1.008 in these nine runs (1.0065-1.013 with the rows fully closed ; 1.042-1.049 before the closure; with the inverse-mass displacement and 0.01,
  // the scenes until 2026-12-18, 1.11-1.16: docs/bubble.md).
  EXPECT_LE(s.liquid_density_peak, 1.03) << file << " C = " << courant;
  return s;
}

// The three runs of one scene, with the checks that hold in each.
struct Ensemble {
  std::vector<RiseSummary> runs;
  double mean(double RiseSummary::*f) const {
    double s = 0;
    for (const auto& r : runs) s += r.*f;
    return s / runs.size();
  }
  double mean_escaped() const {
    double s = 0;
    for (const auto& r : runs) s += double(r.escaped);
    return s / runs.size();
  }
  double mean_min_largest() const {
    double s = 0;
    for (const auto& r : runs) s += double(r.min_largest_rise);
    return s / runs.size();
  }
};

struct Expect {
  bool bursts = true;             // bursts at the surface
  bool leaves = true;             // and by 0.3 s at least 25 of its 60 gas particles have escaped
  std::size_t min_largest_rise = 0;  // in every run, t <= 0.15 s
};

Ensemble run_ensemble(const std::string& file, const Expect& x) {
  const double R = 0.001 * std::sqrt(60.0 / M_PI);
  Ensemble e;
  for (double c : {0.19, 0.20, 0.21}) {
    e.runs.push_back(run_rise(file, c));
    const auto& s = e.runs.back();
    if (x.bursts) {
      // Bursts once the bubble has reached the surface (34 mm; the bubble's top within about its radius of it).
      EXPECT_GT(s.burst_time, 0.15) << file << " C = " << c;
      EXPECT_GT(s.burst_height, 0.034 - 2.5 * R) << file << " C = " << c;
    }
    if (x.leaves) {
      EXPECT_GE(s.escaped, 25u) << file << " C = " << c;  // measured 39-44 of 60 (CSF)
    }
    EXPECT_GE(s.min_largest_rise, x.min_largest_rise) << file << " C = " << c;
  }
  return e;
}
}  // namespace

TEST(BubbleRise, WithTensionItRisesBurstsAndLeavesWithoutItBreaksUpAndStays) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  // With tension one body (>= 60 % of the gas) through the rise in every run: measured 40-43 of 60.
  const auto csf = run_ensemble("scenes/bubble.json", {.bursts = true, .leaves = true, .min_largest_rise = 36});
  const auto none = run_ensemble("scenes/bubble_no_tension.json", {.bursts = false, .leaves = false});
  std::printf("ensemble means: CSF rise %.4f m/s, largest in the rise >= %.1f, clusters %.2f, escaped %.1f; no tension %.4f, %.1f, "
              "%.2f, %.1f\n", csf.mean(&RiseSummary::rise), csf.mean_min_largest(),
              csf.mean(&RiseSummary::mean_clusters), csf.mean_escaped(), none.mean(&RiseSummary::rise),
              none.mean_min_largest(), none.mean(&RiseSummary::mean_clusters), none.mean_escaped());
  // Collins' U is for the cap's radius of curvature, taken as the equivalent radius; measured +12 %.
  EXPECT_NEAR(csf.mean(&RiseSummary::rise), U, 0.3 * U);
  EXPECT_LT(none.mean(&RiseSummary::rise), 0.5 * csf.mean(&RiseSummary::rise));  // stalls: measured 0.001 m/s
  for (const auto& r : none.runs) EXPECT_LE(r.escaped, 20u);          // its gas stays in the water: 0-8 escaped
  for (const auto& r : none.runs) EXPECT_LE(r.min_largest_rise, 30u); // split in the rise: 17-26 of 60
  for (const auto& r : csf.runs) EXPECT_LE(r.mean_clusters, 6.5);     // a body and a few satellites: 4.2-4.9
  EXPECT_LT(none.mean_escaped(), 0.5 * csf.mean_escaped());           // measured 3.3 against 42.3
}

// The paper's count model bursts at the surface like CSF but sheds more: measured 8.7-14.6 clusters on average
// before 0.2 s (mean 10.9) against CSF's 4.2-4.9.
TEST(BubbleRise, CountModelBurstsAtTheSurfaceAndShedsMoreThanCsf) {
  const auto nomura = run_ensemble("scenes/bubble_nomura.json", {.bursts = true, .leaves = false});
  EXPECT_GE(nomura.mean(&RiseSummary::mean_clusters), 7.0);
}
