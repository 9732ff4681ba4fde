// Hydrostatic column: after settling, p = rho g (H - y) (../shared/refs/hydrostatic_water_column.csv, setup B
// form). Reports the relative L2 error and the noise; asserts bounds.
#include <cstdio>

#include <gtest/gtest.h>

#include "scene_fixtures.h"

using namespace mpsfx;

namespace {

struct HydroResult {
  double rel_l2 = 0, noise = 0, vrms = 0;
  std::size_t count = 0;
};

// The pressure is sampled after every step of the last 0.5 s: the mean per particle (by stable id) against
// rho g (H - y) at its final height gives the relative L2 error, and every step's deviation of every compared particle
// enters the noise. A sample every 0.01 s instead (50 of the ~750 steps), and the noise of the last one alone, made
// both figures a draw from a chaotic signal: over the solver tolerance (1e-8, 1e-10, 1e-12, CHOLMOD) and two orders
// of the PPE's rows, the 2D columns gave L2 errors of 0.043-0.133 and single-instant noises of 0.08-0.51, against
// 0.052-0.064 and 0.22-0.44 measured this way (docs/validation.md; that probe stepped in 0.01 s chunks, this test
// in one: 0.061 / 0.22, 0.055 / 0.35 and, in 3D, 0.053 / 0.089 on 2026-12-24).
template <int D>
HydroResult run_hydrostatic(double l0, double w, double h, double d, double t_end, const char* source) {
  auto j = test::hydrostatic_json(D, l0, w, h, d);
  j["solver"]["pressure_source"] = source;
  auto scene = test::scene_from(j);
  Simulation<D> sim(scene);
  const std::size_t n_start = sim.solver().particles().size();
  sim.advance_to(t_end - 0.5);
  const auto& p = sim.solver().particles();
  const double rho = 1000, g = 9.81;
  auto compared = [&](std::size_t i) { return p.type[i] == ParticleType::Fluid && p.x[i][1] <= h - 3 * l0; };
  std::vector<double> sum(p.size(), 0.0);  // by stable id, so reordering does not mix particles
  long steps = 0, dev_count = 0;
  double dev2 = 0;
  sim.on_step = [&](const mps::StepStats&) {
    ++steps;
    for (std::size_t i = 0; i < p.size(); ++i) {
      sum[p.id[i]] += p.p[i];
      if (!compared(i)) continue;  // the surface layer is Dirichlet by construction
      const double dev = p.p[i] - rho * g * (h - p.x[i][1]);
      dev2 += dev * dev;
      ++dev_count;
    }
  };
  sim.advance_to(t_end);
  EXPECT_EQ(p.size(), n_start) << "particles were lost";
  EXPECT_GT(steps, 100);
  double num = 0, den = 0, v2 = 0;
  HydroResult r;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!compared(i)) continue;
    const double exact = rho * g * (h - p.x[i][1]);
    const double err = sum[p.id[i]] / static_cast<double>(steps) - exact;
    num += err * err;
    den += exact * exact;
    v2 += p.v[i].squaredNorm();
    ++r.count;
  }
  r.vrms = std::sqrt(v2 / r.count) / std::sqrt(g * h);
  r.rel_l2 = std::sqrt(num / den);
  r.noise = std::sqrt(dev2 / static_cast<double>(dev_count)) / (rho * g * h);
  return r;
}

}  // namespace

// Bounds: the largest value measured over the perturbations above (docs/validation.md) with ~25-30 % margin. Standard
// MPS pressure is known to be noisy; the mixed source is not quieter here (0.34-0.43 against 0.23-0.27).
void report(const char* what, const HydroResult& r) {
  std::printf("%s: relative L2 error of time-averaged p = %.4f, noise (RMS over the steps) = %.4f rho g H, spurious "
              "velocity rms = %.4f sqrt(gH) (%zu particles)\n", what, r.rel_l2, r.noise, r.vrms, r.count);
}

TEST(Hydrostatic, Column2DStandardSource) {
  const auto r = run_hydrostatic<2>(0.01, 0.3, 0.4, 0.0, 1.5, "standard");
  report("hydrostatic 2D standard l0=0.01 H=0.4", r);
  EXPECT_LT(r.rel_l2, 0.08);  // measured 0.052-0.064
  EXPECT_LT(r.noise, 0.35);   // 0.23-0.27: the number-density source's known pressure oscillation
  EXPECT_LT(r.vrms, 0.1);     // 0.068-0.075
}

TEST(Hydrostatic, Column2DMixedSource) {
  const auto r = run_hydrostatic<2>(0.01, 0.3, 0.4, 0.0, 1.5, "mixed");
  report("hydrostatic 2D mixed l0=0.01 H=0.4", r);
  EXPECT_LT(r.rel_l2, 0.08);  // measured 0.052-0.059
  EXPECT_LT(r.noise, 0.55);   // 0.34-0.43
  EXPECT_LT(r.vrms, 0.055);   // 0.040-0.042
}

TEST(Hydrostatic, Column3D) {
  const auto r = run_hydrostatic<3>(0.02, 0.2, 0.3, 0.2, 1.2, "standard");
  report("hydrostatic 3D standard l0=0.02 H=0.3", r);
  EXPECT_LT(r.rel_l2, 0.065);  // measured 0.050-0.053
  EXPECT_LT(r.noise, 0.14);    // 0.089-0.107
  EXPECT_LT(r.vrms, 0.07);     // 0.054
}
