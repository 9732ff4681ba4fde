// The paper's bubble (scenes/bubble.json: water/air at their real densities, 756 + 60 particles) with and without
// surface tension: it rises near the speed of a 2D cap bubble, stays mostly one body through the rise, and bursts
// at the free surface; every gas particle is either still in the water or counted as escaped.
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
// R the cap's radius of curvature, taken here as the equivalent radius 4.37 mm of the 60-particle bubble (it is
// only mildly flattened at this resolution): U = 0.108 m/s. Hence the wide tolerance (30%).
// The rise is chaotic at this resolution (60 gas particles): a 5 % change of the time step moves the CSF bubble's
// smallest largest-cluster (t <= 0.2 s) from 58 to 56 or 52 and its rise from 0.089 to 0.074 or 0.080 m/s. So each
// scene runs at Courant 0.19, 0.20 and 0.21 and the assertions are on what holds across the three, measured
// 2026-12-18 (t <= 0.2 s: the smallest largest cluster; time means of the cluster count and the circularity, the
// square root of the gas covariance's eigenvalue ratio; the rise over 0.06-0.18 s):
//   CSF (bubble.json)        largest >= 56 / 58 / 52, clusters 1.62 / 1.90 / 2.33, circularity 0.842 / 0.906 / 0.852,
//                            rise 0.074 / 0.089 / 0.080 m/s, burst 0.265 / 0.244 / 0.265 s
//   no tension               largest >= 55 / 55 / 50, clusters 1.95 / 2.62 / 3.05, circularity 0.880 / 0.774 / 0.801,
//                            rise 0.078 / 0.088 / 0.081, burst 0.263 / 0.249 / 0.260
//   count model (nomura)     largest >= 42 / 40 / 53, clusters 4.62 / 3.19 / 2.14, circularity 0.732 / 0.778 / 0.836,
//                            rise 0.111 / 0.096 / 0.077, burst 0.274 / 0.262 / 0.269
// What holds in every run: the bubble rises, stays mostly one body (never fewer than 40 of 60 in the largest
// cluster), bursts at the surface, and its gas is conserved or counted. On average tension keeps the bubble rounder
// and in fewer pieces than none (circularity 0.867 against 0.818, 1.95 against 2.54 clusters), but single runs
// overlap: at this resolution the difference is a tendency, not the paper's clear break-up (docs/bubble.md). The
// count model sheds the most (its smallest largest cluster 45 on average against CSF's 55). Over eight Courant
// numbers (0.18-0.215) the separation is only ~1.5 standard errors (circularity 0.860 +- 0.04 against 0.823 +- 0.05,
// clusters 2.31 +- 0.6 against 2.76 +- 0.7; the rise 0.088 m/s in both): if an unrelated change flips the two
// contrast checks below, look at a larger ensemble before anything else.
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

Ensemble run_ensemble(const std::string& file) {
  const double R = 0.001 * std::sqrt(60.0 / M_PI);
  Ensemble e;
  for (double c : {0.19, 0.20, 0.21}) {
    e.runs.push_back(run_rise(file, c));
    const auto& s = e.runs.back();
    // Bursts once the bubble has reached the surface (34 mm; the bubble's top within about its radius of it).
    EXPECT_GT(s.burst_time, 0.15) << file << " C = " << c;
    EXPECT_GT(s.burst_height, 0.034 - 2.5 * R) << file << " C = " << c;
    // After the burst the gas leaves through the surface: by 0.3 s 35-58 of 60 with CSF or none, 9-32 with the
    // count model (whose bubble bursts later).
    EXPECT_GT(s.escaped, 5u) << file << " C = " << c;
    EXPECT_GE(s.min_largest, 40u) << file << " C = " << c;  // mostly one body until it nears the surface
  }
  const double U = validation::collins_rise_velocity(9.81, R);
  EXPECT_NEAR(e.mean(&RiseSummary::rise), U, 0.3 * U) << file;
  return e;
}
}  // namespace

TEST(BubbleRise, RisesAndBurstsAtTheSurfaceAndTensionKeepsItRounderThanNone) {
  const auto csf = run_ensemble("scenes/bubble.json");
  const auto none = run_ensemble("scenes/bubble_no_tension.json");
  std::printf("ensemble means: CSF circularity %.3f, clusters %.2f, largest >= %.1f; no tension %.3f, %.2f, %.1f\n",
              csf.mean(&RiseSummary::mean_circularity), csf.mean(&RiseSummary::mean_clusters), csf.mean_min_largest(),
              none.mean(&RiseSummary::mean_circularity), none.mean(&RiseSummary::mean_clusters),
              none.mean_min_largest());
  EXPECT_GT(csf.mean(&RiseSummary::mean_circularity), none.mean(&RiseSummary::mean_circularity));
  EXPECT_LT(csf.mean(&RiseSummary::mean_clusters), none.mean(&RiseSummary::mean_clusters));
  EXPECT_GE(csf.mean_min_largest(), 54.0);  // measured 55.3
}

TEST(BubbleRise, CountModelRisesAndBurstsButShedsMost) {
  const auto nomura = run_ensemble("scenes/bubble_nomura.json");
  EXPECT_LE(nomura.mean_min_largest(), 50.0);  // measured 45.0 (CSF 55.3)
}
