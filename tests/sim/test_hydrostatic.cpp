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

template <int D>
HydroResult run_hydrostatic(double l0, double w, double h, double d, double t_end, const char* source) {
  auto j = test::hydrostatic_json(D, l0, w, h, d);
  j["solver"]["pressure_source"] = source;
  auto scene = test::scene_from(j);
  Simulation<D> sim(scene);
  const std::size_t n_start = sim.solver().particles().size();
  // Average the pressure over the last 0.5 s: MPS pressure is noisy step to step.
  sim.advance_to(t_end - 0.5);
  const auto& p = sim.solver().particles();
  std::vector<double> sum(p.size(), 0.0);
  int samples = 0;
  for (int k = 1; k <= 50; ++k) {
    sim.advance_to(t_end - 0.5 + 0.01 * k);
    // Sum by stable id so reordering does not mix particles.
    for (std::size_t i = 0; i < p.size(); ++i) sum[p.id[i]] += p.p[i];
    ++samples;
  }
  EXPECT_EQ(p.size(), n_start) << "particles were lost";
  const double rho = 1000, g = 9.81;
  double num = 0, den = 0, dev2 = 0, v2 = 0;
  HydroResult r;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != ParticleType::Fluid) continue;
    const double y = p.x[i][1];
    if (y > h - 3 * l0) continue;  // the surface layer is Dirichlet by construction
    const double exact = rho * g * (h - y);
    const double err = sum[p.id[i]] / samples - exact;
    num += err * err;
    den += exact * exact;
    dev2 += (p.p[i] - exact) * (p.p[i] - exact);  // instantaneous: the noise
    v2 += p.v[i].squaredNorm();
    ++r.count;
  }
  r.vrms = std::sqrt(v2 / r.count) / std::sqrt(g * h);
  r.rel_l2 = std::sqrt(num / den);
  r.noise = std::sqrt(dev2 / r.count) / (rho * g * h);
  return r;
}

}  // namespace

// Bounds are the measured values (docs/validation.md) with ~50% margin; standard MPS pressure is known to be noisy.
void report(const char* what, const HydroResult& r) {
  std::printf("%s: relative L2 error of time-averaged p = %.4f, instantaneous noise = %.4f rho g H, spurious "
              "velocity rms = %.4f sqrt(gH) (%zu particles)\n", what, r.rel_l2, r.noise, r.vrms, r.count);
}

TEST(Hydrostatic, Column2DStandardSource) {
  const auto r = run_hydrostatic<2>(0.01, 0.3, 0.4, 0.0, 1.5, "standard");
  report("hydrostatic 2D standard l0=0.01 H=0.4", r);
  EXPECT_LT(r.rel_l2, 0.12);
  EXPECT_LT(r.noise, 0.75);  // the number-density source's known pressure oscillation
  EXPECT_LT(r.vrms, 0.12);
}

TEST(Hydrostatic, Column2DMixedSource) {
  const auto r = run_hydrostatic<2>(0.01, 0.3, 0.4, 0.0, 1.5, "mixed");
  report("hydrostatic 2D mixed l0=0.01 H=0.4", r);
  EXPECT_LT(r.rel_l2, 0.12);
  EXPECT_LT(r.noise, 0.25);
  EXPECT_LT(r.vrms, 0.08);
}

TEST(Hydrostatic, Column3D) {
  const auto r = run_hydrostatic<3>(0.02, 0.2, 0.3, 0.2, 1.2, "standard");
  report("hydrostatic 3D standard l0=0.02 H=0.3", r);
  EXPECT_LT(r.rel_l2, 0.08);
  EXPECT_LT(r.noise, 0.15);
  EXPECT_LT(r.vrms, 0.12);
}
