// The paper's bubble (scenes/bubble.json: water/air at their real densities, 756 + 60 particles) with and without
// surface tension: with it the bubble rises near the speed of a 2D cap bubble, bursts at the free surface and two
// thirds of its gas leaves; without it the bubble splits during the rise into pieces that rise more slowly, reach
// the surface later, and let less of their gas out. Every gas particle is either still in the water or counted as
// escaped.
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
// divergence with closed rows (projection_closure "zero_sum"), 90 % closed on the pairs at the water/air interface
// (projection_closure_fraction 0.9), and "position_uniform" at mixed_gamma 0.1 (the smallest largest cluster during
// the rise, t <= 0.15 s, and until the burst; the time-mean cluster count for t <= 0.2 s; the largest cluster's rise
// over 0.06-0.18 s; gas escaped by 0.3 s):
//   CSF (bubble.json)        largest >= 41 / 44 / 44 in the rise and 41 / 42 / 44 until the burst; clusters 5.1 /
//                            4.6 / 5.9; rise 0.126 / 0.122 / 0.131 m/s; burst 0.187 / 0.197 / 0.179 s at 27.7-28.3 mm;
//                            escaped 42 / 46 / 40
//   no tension               largest >= 17 / 24 / 25 in the rise; clusters 4.3 / 3.4 / 6.3; burst 0.254 / 0.229 /
//                            0.203 s, when a piece reaches the surface; escaped 9 / 23 / 19
//   count model (nomura)     largest >= 26 / 18 / 31 in the rise, clusters 12.6 / 13.2 / 9.5, rise 0.137 / 0.092 /
//                            0.127, burst 0.179 / 0.223 / 0.196 s, escaped 29 / 16 / 36 (the force on the water's
//                            layer alone; with both layers since session 23: CountModelHolds... below)
// With tension the bubble rises as a cap that sheds a few gas particles from its trailing edges and keeps more than
// two thirds of its gas in one body until it bursts at the surface; without tension a water jet from below splits it
// at 0.06-0.09 s into pieces that rise on their own and reach the surface later. With the rows fully closed
// (fraction 1, the scenes from 2026-12-23 to session 15) the jet split the tensioned bubble too (largest >= 9-16
// until 0.2 s): nothing kept the two phases from interpenetrating (the static bubble's gas spread into the water,
// StaticBubbleLong), while with open rows the projection did not carry the water over the bubble (it fell freely
// from the third step; BubbleStability.*; docs/bubble.md). With the fraction applied to every pair, not only the
// interface's, the tensioned bubble kept 40-43 through the rise but 27-43 until the burst, and the untensioned one
// stalled (rise 0.003-0.017 m/s). At l0 = 0.5 mm see BubbleRefinementLong (ctest -L long).
namespace {
struct RiseSummary {
  double rise = 0, burst_time = 0, burst_height = 0;
  double gas_rise = 0;  // of all the gas's centre of mass, 0.06-0.18 s (the largest cluster's jumps as it sheds)
  std::size_t min_largest = 60, escaped = 0;
  std::size_t min_largest_rise = 60;   // t <= 0.15 s: the rise, before the bubble reaches the surface
  std::size_t min_largest_burst = 60;  // until the burst (t < burst_time, t <= 0.2 s)
  double mean_clusters = 0, mean_circularity = 0;
  double liquid_density_peak = 0;  // the water's largest mean n/n0 away from its free surface
};

// patch: a JSON merge patch on the scene (RFC 7386).
RiseSummary run_rise(const std::string& file, double courant, const nlohmann::json& patch) {
  auto scene = test::load_repo_scene(file);
  scene.json.merge_patch(patch);
  scene.json["solver"]["courant"] = courant;
  const auto r = validation::run_bubble_rise(test::scene_from(scene.json, file), 0.3);
  EXPECT_FALSE(r.diverged) << file << " C = " << courant << ": " << r.diagnosis;
  RiseSummary s;
  s.rise = r.rise_velocity;
  s.gas_rise = r.gas_rise_velocity;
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
  std::printf("%s C = %.2f: rise %.4f m/s (all the gas %.4f), burst %.3f s at %.4f m, escaped %zu; largest >= %zu "
              "(t <= 0.15 s), >= %zu (until the burst), >= %zu (t <= 0.2 s); mean clusters %.2f, mean circularity "
              "%.3f; water n/n0 <= %.4f\n", file.c_str(), courant, s.rise, s.gas_rise, s.burst_time, s.burst_height,
              s.escaped, s.min_largest_rise, s.min_largest_burst, s.min_largest, s.mean_clusters, s.mean_circularity,
              s.liquid_density_peak);
  // The water stays incompressible: its mean number density away from the surface. Measured 2026-12-23 (session 15):
  // peaks 1.004-1.006 in these nine runs (1.0065-1.013 with the rows fully closed; 1.042-1.049 before the closure;
  // with the inverse-mass displacement and 0.01, the scenes until 2026-12-18, 1.11-1.16: docs/bubble.md).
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
  std::size_t min_largest_rise = 0;   // in every run, t <= 0.15 s
  std::size_t min_largest_burst = 0;  // in every run, until the burst
};

Ensemble run_ensemble(const std::string& file, const Expect& x,
                      const nlohmann::json& patch = nlohmann::json::object()) {
  const double R = 0.001 * std::sqrt(60.0 / M_PI);
  Ensemble e;
  for (double c : {0.19, 0.20, 0.21}) {
    e.runs.push_back(run_rise(file, c, patch));
    const auto& s = e.runs.back();
    if (x.bursts) {
      // Bursts once the bubble has reached the surface (34 mm; the bubble's top within about its radius of it).
      EXPECT_GT(s.burst_time, 0.15) << file << " C = " << c;
      EXPECT_GT(s.burst_height, 0.034 - 2.5 * R) << file << " C = " << c;
    }
    if (x.leaves) {
      EXPECT_GE(s.escaped, 25u) << file << " C = " << c;  // measured 40-46 of 60 (CSF)
    }
    EXPECT_GE(s.min_largest_rise, x.min_largest_rise) << file << " C = " << c;
    EXPECT_GE(s.min_largest_burst, x.min_largest_burst) << file << " C = " << c;
  }
  return e;
}
}  // namespace

TEST(BubbleRise, WithTensionItRisesAsOneBodyAndBurstsWithoutItBreaksUp) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  // With tension one body (>= 60 % of the gas) through the rise and until the burst in every run: measured 41-44.
  const auto csf = run_ensemble("scenes/bubble.json",
                                {.bursts = true, .leaves = true, .min_largest_rise = 36, .min_largest_burst = 36});
  const auto none = run_ensemble("scenes/bubble_no_tension.json", {.bursts = false, .leaves = false});
  std::printf("ensemble means: CSF rise %.4f m/s (all the gas %.4f), largest in the rise >= %.1f, clusters %.2f, "
              "escaped %.1f, burst %.3f s; no tension %.4f (%.4f), %.1f, %.2f, %.1f, %.3f s\n",
              csf.mean(&RiseSummary::rise), csf.mean(&RiseSummary::gas_rise), csf.mean_min_largest(),
              csf.mean(&RiseSummary::mean_clusters), csf.mean_escaped(), csf.mean(&RiseSummary::burst_time),
              none.mean(&RiseSummary::rise), none.mean(&RiseSummary::gas_rise), none.mean_min_largest(),
              none.mean(&RiseSummary::mean_clusters), none.mean_escaped(), none.mean(&RiseSummary::burst_time));
  // Collins' U is for the cap's radius of curvature, taken as the equivalent radius. The rise is the centre of mass
  // of all the gas: the largest cluster's centroid jumps up as the trailing gas sheds (+17 % for CSF), and for the
  // untensioned bubble it follows whichever fragment is largest (measured 2026-12-24, helper-25's audit: all the gas
  // 0.0987 / 0.1074 / 0.1046 m/s with CSF, mean -3.8 % of U, against the largest cluster's 0.126 / 0.122 / 0.131;
  // without tension 0.57-0.68 U, and the largest cluster's 0.0115-0.144 m/s). Until 2026-12-24 the check was the
  // largest cluster's mean within 30 %, which the untensioned scene passed too (-17 %).
  EXPECT_NEAR(csf.mean(&RiseSummary::gas_rise), U, 0.1 * U);
  for (const auto& r : csf.runs) EXPECT_GT(r.gas_rise, 0.85 * U);
  for (const auto& r : none.runs) EXPECT_LT(r.gas_rise, 0.75 * U);  // its pieces rise more slowly
  for (const auto& r : none.runs) EXPECT_LE(r.min_largest_rise, 30u);  // split in the rise: 17-25 of 60
  for (const auto& r : none.runs) EXPECT_GE(r.mean_clusters, 3.0);      // in pieces: 3.4-6.3 clusters
  for (const auto& r : csf.runs) EXPECT_LE(r.mean_clusters, 7.0);       // a body and a few satellites: 4.6-5.9
  // The pieces reach the surface later (a run where none does has burst_time -1), and less of their gas leaves.
  for (std::size_t k = 0; k < none.runs.size(); ++k) {
    if (none.runs[k].burst_time > 0) {
      EXPECT_GT(none.runs[k].burst_time, csf.runs[k].burst_time) << k;
    }
  }
  EXPECT_LT(none.mean_escaped(), 0.6 * csf.mean_escaped());  // measured 17.0 against 42.7
}

// The paper's count model bursts at the surface and, with the force shared by the first layers of water and air
// (surface_tension.interface_layers "both", the default since 2026-12-24), holds the bubble together as CSF does;
// with the water's layer alone (the count model until then) the air's layer was pushed off into the water by the
// Laplace jump's pressure gradient and the bubble shed (surface_tension.cpp). Measured 2026-12-24 (session 23),
// Courant 0.19 / 0.20 / 0.21: both layers largest >= 41 / 32 / 44 in the rise and 35 / 32 / 41 until the burst,
// clusters 3.86 / 4.90 / 4.24, all the gas rising at 0.1004 / 0.0796 / 0.0971 m/s (mean -14 % of Collins' U),
// burst 0.192 / 0.190 / 0.205 s at 28.4-30.2 mm; the liquid's layer alone (bit for bit the count model before)
// largest >= 26 / 18 / 31 in the rise, clusters 12.62 / 13.19 / 9.48, the gas at 0.0789 / 0.0573 / 0.0855 m/s.
TEST(BubbleRise, CountModelHoldsTheBubbleTogetherWhenBothInterfaceLayersCarryTheForce) {
  const double U = validation::collins_rise_velocity(9.81, 0.001 * std::sqrt(60.0 / M_PI));
  const auto both = run_ensemble("scenes/bubble_nomura.json",
                                 {.bursts = true, .leaves = false, .min_largest_rise = 22, .min_largest_burst = 22});
  const auto liquid = run_ensemble("scenes/bubble_nomura.json", {.bursts = true, .leaves = false},
                                   {{"surface_tension", {{"interface_layers", "liquid"}}}});
  std::printf("count model: both layers clusters %.2f, largest in the rise >= %.1f; the liquid's layer alone %.2f, "
              ">= %.1f\n", both.mean(&RiseSummary::mean_clusters), both.mean_min_largest(),
              liquid.mean(&RiseSummary::mean_clusters), liquid.mean_min_largest());
  for (const auto& r : both.runs) EXPECT_LE(r.mean_clusters, 7.0);  // as CSF: a body and a few satellites
  EXPECT_NEAR(both.mean(&RiseSummary::gas_rise), U, 0.2 * U);
  EXPECT_GE(liquid.mean(&RiseSummary::mean_clusters), 7.0);          // it sheds
  EXPECT_LT(both.mean(&RiseSummary::mean_clusters), 0.5 * liquid.mean(&RiseSummary::mean_clusters));
}
