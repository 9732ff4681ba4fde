// The exact projection's divergence (solver.projection_divergence, sim/mps/projection.cpp): the MPS divergence
// locks once the particles have been strained, the shape-corrected one does not.
//
// Taylor-Green cell: u = U (sin(pi x) cos(pi y), -cos(pi x) sin(pi y)) in the unit square with free-slip walls
// (its normal velocity vanishes on all four), one fluid, no gravity. Viscosity alone takes the kinetic energy down
// by exp(-4 pi^2 nu t) = 0.999 in 0.25 s at nu = 1e-3 m^2/s (the discrete viscosity of the slip box takes 2 %).
// Measured (2026-12-17, l0 = 0.05, U = 1, 0.25 s, 27-30 steps): MPS divergence 0.214 of the initial energy left
// (the pressure correction removed 76 %, viscosity 2 %); corrected 0.90 (pressure 8 %, viscosity 2 %).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "scene_fixtures.h"
#include "sim/simulation.h"

using namespace mpsfx;

namespace {
nlohmann::json taylor_green_json(const std::string& divergence, const std::string& density,
                                 const std::string& closure = "none") {
  auto j = nlohmann::json::parse(R"({
    "name": "taylor_green", "dimension": 2, "l0": 0.05, "gravity": [0, 0],
    "domain": {"min": [-0.3, -0.3], "max": [1.3, 1.3]},
    "time": {"end": 0.25, "fps": 20},
    "materials": {"liquid": {"density": 1000, "viscosity": 1}},
    "fluid": [{"material": "liquid", "box": {"min": [0, 0], "max": [1, 1]}}],
    "walls": [
      {"name": "bottom", "shape": "box", "min": [-0.2, -0.2], "max": [1.2, 0], "layers": 4, "slip": true},
      {"name": "top", "shape": "box", "min": [-0.2, 1], "max": [1.2, 1.2], "layers": 4, "slip": true},
      {"name": "left", "shape": "box", "min": [-0.2, 0], "max": [0, 1], "layers": 4, "slip": true},
      {"name": "right", "shape": "box", "min": [1, 0], "max": [1.2, 1], "layers": 4, "slip": true}],
    "solver": {"pressure_source": "mixed", "ppe_operator": "projection", "projection_density": "position",
               "re_laplacian": 3.1, "shifting": 0.1, "linear_solver": "cholmod", "velocity_scale": 1.0,
               "max_velocity": 10}
  })");
  j["solver"]["projection_divergence"] = divergence;
  j["solver"]["projection_density"] = density;
  j["solver"]["projection_closure"] = closure;
  return j;
}

double kinetic_energy(const mps::Particles<2>& p, double rho, double l0) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) e += 0.5 * rho * l0 * l0 * p.v[i].squaredNorm();
  return e;
}

// Kinetic energy left after 0.25 s, as a fraction of the initial one.
double taylor_green_energy_left(const std::string& divergence, const std::string& density = "position",
                                const std::string& closure = "none") {
  Simulation<2> sim(test::scene_from(taylor_green_json(divergence, density, closure)));
  auto& p = sim.solver().particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) {
      const double x = p.x[i][0], y = p.x[i][1];
      p.v[i] = Eigen::Vector2d(std::sin(M_PI * x) * std::cos(M_PI * y), -std::cos(M_PI * x) * std::sin(M_PI * y));
    }
  const double e0 = kinetic_energy(p, 1000.0, 0.05);
  sim.advance_to(0.25);
  return kinetic_energy(sim.solver().particles(), 1000.0, 0.05) / e0;
}
}  // namespace

TEST(ProjectionDivergence, CorrectedKeepsATaylorGreenCellsEnergyTheMpsFormLocks) {
  const double mps = taylor_green_energy_left("mps"), corrected = taylor_green_energy_left("corrected");
  const double closed = taylor_green_energy_left("mps", "position", "zero_sum");
  std::printf("Taylor-Green cell, energy left after 0.25 s: MPS divergence %.3f, corrected %.3f, MPS with closed rows "
              "%.3f\n", mps, corrected, closed);
  EXPECT_LT(mps, 0.35);        // measured 0.214: the locking
  EXPECT_GT(corrected, 0.85);  // measured 0.898
  // projection_closure "zero_sum" (below) removes most of it: measured 0.728 (2026-12-23). Part of what held the MPS
  // divergence back was its open rows (a uniform pressure pushing strained particles), not the strain locking alone.
  EXPECT_GT(closed, 0.6);
}

// One fluid and no gas: "corrected_liquid" corrects every row, so it is "corrected" bit for bit.
TEST(ProjectionDivergence, CorrectedLiquidWithoutGasIsCorrected) {
  EXPECT_EQ(taylor_green_energy_left("corrected_liquid"), taylor_green_energy_left("corrected"));
}

// Without gas no row has a gas neighbour either: "corrected_bulk" is "corrected" bit for bit. (With gas it is what
// the bubble scenes use: BubbleRise.* measure it.)
TEST(ProjectionDivergence, CorrectedBulkWithoutGasIsCorrected) {
  EXPECT_EQ(taylor_green_energy_left("corrected_bulk"), taylor_green_energy_left("corrected"));
}

// One density: M = rho I, so the inverse-mass displacement M^-1 D^T q with (D M^-1 D^T + eps diag) q = s dt and the
// uniform one D^T q with (D D^T + eps diag) q = s dt are the same displacement, up to rounding.
TEST(ProjectionDensity, PositionUniformIsPositionForOneDensity) {
  for (const char* divergence : {"mps", "corrected"}) {
    const double mass = taylor_green_energy_left(divergence, "position");
    const double uniform = taylor_green_energy_left(divergence, "position_uniform");
    EXPECT_NEAR(uniform, mass, 1e-9 * mass) << divergence;
  }
}

// projection_closure "zero_sum": on a strained arrangement the MPS rows no longer sum to zero, so the gradient -D^T
// of a uniform pressure pushes particles (by 2 p s_k, s_k the row's sum); at water/air that push let the ambient
// hydrostatic pressure kick the light gas, and the water above the bubble fell freely (docs/bubble.md). The closure
// removes it: -D^T 1 = 0 for every fluid particle of the Taylor-Green cell (all interior to the closed box), after the
// flow has strained the lattice. Measured (2026-12-23, after 0.1 s): largest |D^T 1| relative to the mean |entry| of D
// 6.5 without the closure, 1.5e-11 with it (the closure's relative 1e-12 on L's diagonal).
// projection_closure_fraction f scales the correction, so a fraction (1 - f) of the MPS rows' push is left (the bubble
// scenes keep a tenth: docs/bubble.md); measured after 0.1 s: 0.42 with f = 0.9 and 1.07 with 0.8, against the open
// rows' 6.5 (the runs' arrangements differ: the push is taken on each run's own state).
TEST(ProjectionClosure, ZeroSumRowsLetAUniformPressurePushNothing) {
  auto push = [](const std::string& closure, double fraction = 1.0) {
    auto j = taylor_green_json("mps", "position", closure);
    j["solver"]["projection_closure_fraction"] = fraction;
    Simulation<2> sim(test::scene_from(j));
    auto& p = sim.solver().particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == ParticleType::Fluid) {
        const double x = p.x[i][0], y = p.x[i][1];
        p.v[i] = Eigen::Vector2d(std::sin(M_PI * x) * std::cos(M_PI * y), -std::cos(M_PI * x) * std::sin(M_PI * y));
      }
    sim.advance_to(0.1);
    const auto& Dm = sim.solver().projection_divergence_matrix();
    const auto& vi = sim.solver().projection_velocity_index();
    EXPECT_GT(Dm.rows(), 0);
    const Eigen::VectorXd col = Dm.transpose() * Eigen::VectorXd::Ones(Dm.rows());
    double scale = 0.0;  // the mean magnitude of a row's own (diagonal) entries
    std::size_t count = 0;
    for (Eigen::Index r = 0; r < Dm.outerSize(); ++r)
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(Dm, r); it; ++it) {
        scale += std::abs(it.value());
        ++count;
      }
    scale /= double(count);
    double worst = 0.0;
    const auto& q = sim.solver().particles();
    for (std::size_t i = 0; i < q.size(); ++i)
      if (vi[i] >= 0) {
        const double v = Eigen::Vector2d(col.segment<2>(Eigen::Index(vi[i]) * 2)).norm() / scale;
        worst = std::max(worst, v);
      }
    return worst;
  };
  const double none = push("none"), zero_sum = push("zero_sum"), partial = push("zero_sum", 0.9),
               partial2 = push("zero_sum", 0.8);
  std::printf("largest |D^T 1| / mean |D entry| after 0.1 s: none %.3g, zero_sum %.3g, zero_sum at fraction 0.9 %.3g, "
              "0.8 %.3g\n", none, zero_sum, partial, partial2);
  EXPECT_GT(none, 0.05);  // the lattice has been strained: the MPS rows no longer sum to zero
  EXPECT_LT(zero_sum, 1e-9);
  // A fraction of the open rows' push of the order of 1 - f (each run strains the cell a little differently).
  EXPECT_GT(partial, 0.03 * none);
  EXPECT_LT(partial, 0.15 * none);
  EXPECT_GT(partial2, partial);
}
