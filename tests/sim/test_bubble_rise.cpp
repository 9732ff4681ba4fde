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
// what holds in every run or on the three runs' means. Measured 2026-12-23 with the scenes' MPS divergence with
// closed rows ("zero_sum") and "position_uniform" at mixed_gamma 0.1 (t <= 0.2 s: the smallest largest cluster and
// the time-mean cluster count; rise over 0.06-0.18 s; gas escaped by 0.3 s):
//   CSF (bubble.json)        largest >= 11 / 16 / 9, clusters 6.33 / 6.57 / 6.33, rise 0.105 / 0.127 / 0.130 m/s,
//                            burst 0.199 / 0.198 / 0.173 s at 26.8-28.7 mm, escaped 32 / 38 / 37
//   no tension               largest >= 8 / 15 / 16, clusters 7.81 / 6.00 / 6.43, rise -0.003 / 0.014 / -0.009,
//                            escaped 2 / 0 / 14
//   count model (nomura)     largest >= 9 / 8 / 4, clusters 15.5 / 17.1 / 15.0, rise 0.126 / 0.126 / 0.112,
//                            burst 0.197 / 0.202 / 0.199 s, escaped 23 / 24 / 11
// At this resolution (R = 4.4 l0) every bubble splits from 0.07-0.09 s, once a water jet from below has crossed it;
// the cluster counts do not tell tension from none here, the rise and the escape do. At l0 = 0.5 mm the tensioned
// bubble keeps >= 197 of its 248 gas particles in one body until it bursts and the untensioned one splits as here
// (BubbleRefinementLong, ctest -L long). Before the closure (until 2026-12-23) the projection did not carry the water
// over the bubble (it fell freely from the third step, the gas compressed by 15 %), and the bubble held together
// (CSF largest >= 43-49) as the compressed gas rose at Collins' speed (+3.7 %); the water's mean n/n0 then peaked at
// 1.04-1.05, now 1.006-1.013 (docs/bubble.md).
namespace {
struct RiseSummary {
  double rise = 0, burst_time = 0, burst_height = 0;
  std::size_t min_largest = 60, escaped = 0;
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
    s.mean_clusters += m.clusters;
    s.mean_circularity += m.circularity;
    ++n;
  }
  s.mean_clusters /= std::max(n, 1);
  s.mean_circularity /= std::max(n, 1);
  std::printf("%s C = %.2f: rise %.4f m/s, burst %.3f s at %.4f m, escaped %zu; t <= 0.2 s: largest >= %zu, mean "
              "clusters %.2f, mean circularity %.3f; water n/n0 <= %.4f\n", file.c_str(), courant, s.rise,
              s.burst_time, s.burst_height, s.escaped, s.min_largest, s.mean_clusters, s.mean_circularity,
              s.liquid_density_peak);
  // The water stays incompressible: its mean number density away from the surface. Measured 2026-12-23: peaks
  // 1.0065-1.013 in these nine runs (1.042-1.049 before the closure; with the inverse-mass displacement and 0.01, the
  // scenes until 2026-12-18, 1.11-1.16: docs/bubble.md).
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
    for (const auto& r : runs) s += double(r.min_largest);
    return s / runs.size();
  }
};

struct Expect {
  bool bursts = true;             // bursts at the surface
  bool leaves = true;             // and by 0.3 s at least 25 of its 60 gas particles have escaped
  std::size_t min_largest = 0;    // in every run, t <= 0.2 s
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
      EXPECT_GE(s.escaped, 25u) << file << " C = " << c;  // measured 32-38 of 60 (CSF)
    }
    EXPECT_GE(s.min_largest, x.min_largest) << file << " C = " << c;
  }
  return e;
}
}  // namespace

TEST(BubbleRise, WithTensionItRisesBurstsAndLeavesWithoutItBreaksUpAndStays) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  const auto csf = run_ensemble("scenes/bubble.json", {.bursts = true, .leaves = true});
  const auto none = run_ensemble("scenes/bubble_no_tension.json", {.bursts = false, .leaves = false});
  std::printf("ensemble means: CSF rise %.4f m/s, largest >= %.1f, clusters %.2f, escaped %.1f; no tension %.4f, %.1f, "
              "%.2f, %.1f\n", csf.mean(&RiseSummary::rise), csf.mean_min_largest(),
              csf.mean(&RiseSummary::mean_clusters), csf.mean_escaped(), none.mean(&RiseSummary::rise),
              none.mean_min_largest(), none.mean(&RiseSummary::mean_clusters), none.mean_escaped());
  // Collins' U is for the cap's radius of curvature, taken as the equivalent radius; measured +12 %.
  EXPECT_NEAR(csf.mean(&RiseSummary::rise), U, 0.3 * U);
  EXPECT_LT(none.mean(&RiseSummary::rise), 0.5 * csf.mean(&RiseSummary::rise));  // stalls: measured 0.001 m/s
  for (const auto& r : none.runs) EXPECT_LE(r.escaped, 20u);       // its gas stays in the water: 0-14 escaped
  for (const auto& r : none.runs) EXPECT_LT(r.min_largest, 45u);   // broken up: 8-16
  EXPECT_LT(none.mean_escaped(), 0.5 * csf.mean_escaped());        // measured 5.3 against 35.7
}

// The paper's count model bursts at the surface like CSF but sheds more: measured 15.0-17.1 clusters on average
// before 0.2 s against CSF's 6.3-6.6.
TEST(BubbleRise, CountModelBurstsAtTheSurfaceAndShedsMoreThanCsf) {
  const auto nomura = run_ensemble("scenes/bubble_nomura.json", {.bursts = true, .leaves = false});
  EXPECT_GE(nomura.mean(&RiseSummary::mean_clusters), 10.0);
}
