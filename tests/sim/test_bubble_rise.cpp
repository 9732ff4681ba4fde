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
// divergence and "position_uniform" density correction at mixed_gamma 0.1 (t <= 0.2 s: the smallest largest
// cluster and the time-mean cluster count; rise over 0.06-0.18 s; gas particles still in the water at 0.3 s):
//   CSF (bubble.json)        largest >= 48 / 43 / 49, clusters 3.67 / 3.71 / 3.57, rise 0.114 / 0.115 / 0.108 m/s,
//                            burst 0.228 / 0.216 / 0.224 s, gas left 10 / 9 / 10
//   no tension               largest >= 30 / 31 / 35, clusters 2.48 / 4.10 / 3.71, rise 0.105 / 0.126 / 0.080,
//                            burst 0.268 / 0.208 / 0.251, gas left 44 / 29 / 42
//   count model (nomura)     largest >= 50 / 38 / 34, clusters 2.67 / 5.29 / 4.10, rise 0.090 / 0.099 / 0.109,
//                            burst 0.237 / 0.242 / 0.215, gas left 9 / 28 / 21
// A realization of the same scenes that differed only in rounding (the density correction's matrix without its 1e-5
// compressibility term) gave CSF largest >= 48 / 52 / 37 and gas left 8 / 7 / 13, no tension 41 / 43 / 27 and 59 / 58 /
// 44, the count model 39 / 17 / 31: the checks below hold in both. The cluster counts do not tell tension from none:
// CSF sheds one- and two-particle satellites from its rear, the untensioned bubble splits into large pieces near the
// surface whose gas then stays in the water. Nor does the rise (0.112 against 0.103 m/s here, 0.112 against 0.088 in
// the other realization). With the MPS divergence in every row ("mps", the scenes until 2026-12-18) both bubbles stayed
// nearly whole (largest 54.6 and 53.4 of 60 on average over eight Courant numbers), rose at 0.088 m/s and burst alike:
// the divergence's locking held the gas together with or without tension; and with the inverse-mass density correction
// at mixed_gamma 0.01 the water was compressed by 11-16 % (docs/bubble.md).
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
  // The water stays incompressible: its mean number density away from the surface. Measured 2026-12-18 with
  // "position_uniform" and mixed_gamma 0.1: peaks 1.042-1.049 in these nine runs; with the inverse-mass
  // displacement and 0.01 (the scenes until 2026-12-18) the caches' water peaked at 1.11-1.16 (docs/bubble.md).
  EXPECT_LE(s.liquid_density_peak, 1.06) << file << " C = " << courant;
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
  bool bursts = true;             // bursts at the surface
  bool leaves = true;             // and by 0.3 s at most 15 of its 60 gas particles are left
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
      EXPECT_GE(s.escaped, 45u) << file << " C = " << c;  // nearly gone: 50-51 of 60 escaped
    }
    EXPECT_GE(s.min_largest, x.min_largest) << file << " C = " << c;
  }
  return e;
}
}  // namespace

TEST(BubbleRise, WithTensionItRisesBurstsAndLeavesWithoutItBreaksUpAndStays) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  const auto csf = run_ensemble("scenes/bubble.json", {.bursts = true, .leaves = true, .min_largest = 35});
  const auto none = run_ensemble("scenes/bubble_no_tension.json", {.bursts = false, .leaves = false});
  std::printf("ensemble means: CSF rise %.4f m/s, largest >= %.1f, clusters %.2f; no tension %.4f, %.1f, %.2f\n",
              csf.mean(&RiseSummary::rise), csf.mean_min_largest(), csf.mean(&RiseSummary::mean_clusters),
              none.mean(&RiseSummary::rise), none.mean_min_largest(), none.mean(&RiseSummary::mean_clusters));
  EXPECT_NEAR(csf.mean(&RiseSummary::rise), U, 0.15 * U);  // measured +3.7 %
  for (const auto& r : none.runs) EXPECT_LE(r.escaped, 35u);  // most of its gas still in the water: 16-31 escaped
  for (const auto& r : none.runs) EXPECT_LT(r.min_largest, 45u);  // broken up: 30-35 (CSF 43-49)
  EXPECT_LT(none.mean_min_largest(), csf.mean_min_largest() - 5.0);  // measured 32.0 against 46.7
}

TEST(BubbleRise, CountModelBurstsAtTheSurfaceAndShedsMoreThanCsf) {
  const auto nomura = run_ensemble("scenes/bubble_nomura.json", {.bursts = true, .leaves = false});
  EXPECT_LE(nomura.mean_min_largest(), 45.0);  // measured 40.7 (CSF 46.7; the other realization 29.0 and 45.7)
}
