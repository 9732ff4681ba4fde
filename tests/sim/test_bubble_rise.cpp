// The paper's bubble (scenes/bubble.json: water/air at their real densities, 756 + 60 particles) with and without
// surface tension: it rises at the speed of a 2D cap bubble, stays one body through most of the rise, and bursts
// at the free surface; every gas particle is either still in the water or counted as escaped.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/diagnostics/bubble_metrics.h"
#include "sim/scene/interfaces.h"
#include "sim/util/error.h"

using namespace mpsfx;

namespace {

struct Rise {
  std::vector<BubbleMetrics> frames;  // every 0.01 s
  double burst_time = -1, burst_height = 0;
  std::size_t escaped = 0;
};

Rise run_bubble(const std::string& file, double until) {
  auto scene = test::load_repo_scene(file);
  Simulation<2> sim(scene);
  const auto gas = gas_materials(scene);
  Rise r;
  for (int f = 0; f * 0.01 <= until + 1e-9; ++f) {
    if (f > 0) sim.advance_to(f * 0.01);
    auto m = measure_bubbles(sim.solver().particles(), gas, scene.l0, scene.bubble.cluster_link * scene.l0);
    m.time = sim.time();
    m.escaped_total = sim.water_screen()->escaped();
    if (r.burst_time < 0 && sim.water_screen()->burst_time() >= 0) {
      r.burst_time = sim.water_screen()->burst_time();
      r.burst_height = r.frames.back().centroid[1];  // the frame before the burst
    }
    r.escaped = sim.water_screen()->escaped();
    r.frames.push_back(m);
  }
  return r;
}

// Mean rise velocity of the largest cluster between two frame times.
double rise_velocity(const Rise& r, double t0, double t1) {
  const auto& a = r.frames[std::size_t(std::lround(t0 / 0.01))];
  const auto& b = r.frames[std::size_t(std::lround(t1 / 0.01))];
  return (b.centroid[1] - a.centroid[1]) / (b.time - a.time);
}

}  // namespace

// Reference: a 2D (cylindrical) cap bubble rises at U = 0.52 sqrt(g R) (Collins 1965, J. Fluid Mech. 22:763),
// R the cap's radius of curvature, taken here as the equivalent radius 4.37 mm of the 60-particle bubble (it is
// only mildly flattened at this resolution): U = 0.108 m/s. Hence the wide tolerance (30%).
// Measured (2026-12-14): 0.110 m/s with tension, 0.104 m/s without (t = 0.06..0.18 s); burst at 0.23 s with the
// centroid at 29 mm under a surface at 34 mm; the largest cluster kept >= 53 of 60 gas particles until 0.15 s:
// single gas particles peel off the bubble's rear (satellites). Tension does not keep them on at this
// resolution: the no-tension bubble sheds about as many (the paper's "one cluster until the burst" is not reached).
TEST(BubbleRise, RisesAtCapBubbleSpeedAndBurstsAtTheSurface) {
  const double R = 0.001 * std::sqrt(60.0 / M_PI), U = 0.52 * std::sqrt(9.81 * R);
  for (const std::string file : {"scenes/bubble.json", "scenes/bubble_no_tension.json"}) {
    Rise r;
    ASSERT_NO_THROW(r = run_bubble(file, 0.3)) << file;
    const double u = rise_velocity(r, 0.06, 0.18);
    std::printf("%s: rise velocity %.4f m/s (Collins %.4f), burst at t = %.3f s, height %.4f m, escaped %zu\n",
                file.c_str(), u, U, r.burst_time, r.burst_height, r.escaped);
    for (const auto& m : r.frames)
      std::printf("  t = %.2f: clusters %d, largest %zu, gas %zu, height %.4f\n", m.time, m.clusters, m.largest,
                  m.gas_particles, m.centroid[1]);
    EXPECT_NEAR(u, U, 0.3 * U) << file;
    // Bursts once the bubble has reached the surface (34 mm; the bubble's top within about its radius of it).
    EXPECT_GT(r.burst_time, 0.15) << file;
    EXPECT_GT(r.burst_height, 0.034 - 2.5 * R) << file;
    for (const auto& m : r.frames) {
      EXPECT_EQ(m.gas_particles + m.escaped_total, 60u) << file << " t = " << m.time;  // gas is conserved or counted
      if (m.time < 0.15) {
        EXPECT_GE(m.largest, 50u) << file << " t = " << m.time;  // one body through the first half of the rise
      }
    }
    EXPECT_GT(r.frames.back().escaped_total, 20u) << file;  // by 0.3 s most of the gas has left through the surface
  }
}
