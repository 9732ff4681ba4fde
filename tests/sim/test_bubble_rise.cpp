// The paper's bubble (scenes/bubble.json: water/air at their real densities, 756 + 60 particles) with and without
// surface tension: with it the bubble rises near the speed of a 2D cap bubble, stays mostly one body, bursts at the
// free surface and leaves; without it the bubble breaks up and its gas stays in the water. Every gas particle is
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
// largest cluster by up to 10 particles. So each scene runs at Courant 0.19, 0.20 and 0.21 and the assertions are on
// what holds in every run or on the three runs' means. Measured 2026-12-18 with the scenes' "corrected_bulk"
// divergence (t <= 0.2 s: the smallest largest cluster and the time-mean cluster count; rise over 0.06-0.18 s; gas
// particles still in the water at 0.3 s):
//   CSF (bubble.json)        largest >= 55 / 46 / 51, clusters 2.29 / 3.57 / 2.10, rise 0.113 / 0.112 / 0.117 m/s,
//                            burst 0.201 / 0.199 / 0.194 s, gas left 5 / 1 / 2
//   no tension               largest >= 43 / 39 / 38, clusters 2.76 / 2.33 / 2.67, rise 0.080 / 0.104 / 0.084,
//                            burst 0.245 / 0.248 / 0.272, gas left 45 / 39 / 43
//   count model (nomura)     largest >= 26 / 28 / 23, clusters 6.33 / 4.76 / 5.14, rise 0.115 / 0.082 / 0.128,
//                            burst 0.227 / 0.290 / 0.213, gas left 34 / 46 / 35
// Over eight Courant numbers (0.18-0.215): CSF largest >= 41-55 (mean 48.9), rise 0.115 m/s, gas left 1-6; no tension
// largest >= 21-49 (38.5), rise 0.085, gas left 30-60. The cluster counts do not tell the two apart (time means
// 2.59 and 2.48): CSF sheds one- and two-particle satellites from its rear, the untensioned bubble splits into large
// pieces near the surface whose gas then spreads into the water. With the MPS divergence in every row ("mps", the
// scenes until 2026-12-18) both bubbles stayed nearly whole (largest 54.6 and 53.4 of 60 on average), rose at
// 0.088 m/s and burst alike: the divergence's locking held the gas together with or without tension
// (docs/bubble.md).
namespace {
struct RiseSummary {
  double rise = 0, burst_time = 0, burst_height = 0;
  std::size_t min_largest = 60, escaped = 0;
  double mean_clusters = 0, mean_circularity = 0;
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
              "clusters %.2f, mean circularity %.3f\n", file.c_str(), courant, s.rise, s.burst_time, s.burst_height,
              s.escaped, s.min_largest, s.mean_clusters, s.mean_circularity);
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
  double mean_min_largest() const {
    double s = 0;
    for (const auto& r : runs) s += double(r.min_largest);
    return s / runs.size();
  }
};

struct Expect {
  bool bursts_and_leaves = true;  // bursts at the surface; by 0.3 s at most 10 of its 60 gas particles left
  std::size_t min_largest = 0;    // in every run, t <= 0.2 s
};

Ensemble run_ensemble(const std::string& file, const Expect& x) {
  const double R = 0.001 * std::sqrt(60.0 / M_PI);
  Ensemble e;
  for (double c : {0.19, 0.20, 0.21}) {
    e.runs.push_back(run_rise(file, c));
    const auto& s = e.runs.back();
    if (x.bursts_and_leaves) {
      // Bursts once the bubble has reached the surface (34 mm; the bubble's top within about its radius of it).
      EXPECT_GT(s.burst_time, 0.15) << file << " C = " << c;
      EXPECT_GT(s.burst_height, 0.034 - 2.5 * R) << file << " C = " << c;
      EXPECT_GE(s.escaped, 50u) << file << " C = " << c;  // the bubble is gone: 54-59 of 60 escaped
    }
    EXPECT_GE(s.min_largest, x.min_largest) << file << " C = " << c;
  }
  return e;
}
}  // namespace

TEST(BubbleRise, WithTensionItRisesBurstsAndLeavesWithoutItBreaksUpAndStays) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  const auto csf = run_ensemble("scenes/bubble.json", {.bursts_and_leaves = true, .min_largest = 40});
  const auto none = run_ensemble("scenes/bubble_no_tension.json", {.bursts_and_leaves = false});
  std::printf("ensemble means: CSF rise %.4f m/s, largest >= %.1f, clusters %.2f; no tension %.4f, %.1f, %.2f\n",
              csf.mean(&RiseSummary::rise), csf.mean_min_largest(), csf.mean(&RiseSummary::mean_clusters),
              none.mean(&RiseSummary::rise), none.mean_min_largest(), none.mean(&RiseSummary::mean_clusters));
  EXPECT_NEAR(csf.mean(&RiseSummary::rise), U, 0.15 * U);  // measured +5.6 % (eight runs: +6.7 %)
  for (const auto& r : none.runs) EXPECT_LE(r.escaped, 40u);  // most of its gas still in the water at 0.3 s
  EXPECT_LT(none.mean_min_largest(), csf.mean_min_largest() - 5.0);  // measured 40.0 against 50.7
  EXPECT_LT(none.mean(&RiseSummary::rise), csf.mean(&RiseSummary::rise));  // 0.089 against 0.114 m/s
}

TEST(BubbleRise, CountModelShedsMostAndItsGasStays) {
  const auto nomura = run_ensemble("scenes/bubble_nomura.json", {.bursts_and_leaves = false});
  EXPECT_LE(nomura.mean_min_largest(), 35.0);  // measured 25.7 (CSF 50.7)
  for (const auto& r : nomura.runs) EXPECT_LE(r.escaped, 40u);  // 14-26 escaped by 0.3 s
}
