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
#include <limits>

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
// projection_closure_fraction f < 1 applies f times the correction on the pairs touching an interface particle (one
// with a particle of another fluid within re_gradient; the bubble scenes: 0.9, docs/bubble.md), so a part of the MPS
// push is left there and only there. The same cell made of two fluids of one density (x < 0.5 and x > 0.5),
// classified after 0.1 s of the flow: measured (2026-12-23) largest push at interface particles 0.475 with f = 0.9
// (the open rows' 6.5 everywhere), and 1.4e-11 at particles with no other fluid within 3 re_gradient.
TEST(ProjectionClosure, ZeroSumRowsLetAUniformPressurePushNothing) {
  struct Push { double worst = 0.0, interface = 0.0, far = 0.0; };
  auto push = [](const std::string& closure, double fraction = 1.0) {
    auto j = taylor_green_json("mps", "position", closure);
    if (fraction < 1.0) {
      j["solver"]["projection_closure_fraction"] = fraction;
      j["materials"]["liquid2"] = j["materials"]["liquid"];
      j["fluid"] = nlohmann::json::parse(R"([{"material": "liquid", "box": {"min": [0, 0], "max": [0.5, 1]}},
                                             {"material": "liquid2", "box": {"min": [0.5, 0], "max": [1, 1]}}])");
    }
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
    const auto& q = sim.solver().particles();
    // The distance from each fluid particle to the nearest fluid particle of the other material.
    auto other = [&](std::size_t i) {
      double d2 = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < q.size(); ++k)
        if (q.type[k] == ParticleType::Fluid && q.material[k] != q.material[i])
          d2 = std::min(d2, (q.x[k] - q.x[i]).squaredNorm());
      return std::sqrt(d2);
    };
    const double re = 2.1 * 0.05;
    Push r;
    for (std::size_t i = 0; i < q.size(); ++i)
      if (vi[i] >= 0) {
        const double v = Eigen::Vector2d(col.segment<2>(Eigen::Index(vi[i]) * 2)).norm() / scale;
        r.worst = std::max(r.worst, v);
        const double d = other(i);
        if (d < re) r.interface = std::max(r.interface, v);
        if (d > 3 * re) r.far = std::max(r.far, v);
      }
    return r;
  };
  const Push none = push("none"), zero_sum = push("zero_sum"), partial = push("zero_sum", 0.9);
  std::printf("largest |D^T 1| / mean |D entry| after 0.1 s: none %.3g, zero_sum %.3g; two fluids at fraction 0.9: "
              "interface particles %.3g, farther than 3 re from the other fluid %.3g\n", none.worst, zero_sum.worst,
              partial.interface, partial.far);
  EXPECT_GT(none.worst, 0.05);  // the lattice has been strained: the MPS rows no longer sum to zero
  EXPECT_LT(zero_sum.worst, 1e-9);
  // At the interface a part of the open rows' push of the order of 1 - f; away from it none.
  EXPECT_GT(partial.interface, 0.03 * none.worst);
  EXPECT_LT(partial.interface, 0.3 * none.worst);
  EXPECT_LT(partial.far, 1e-9);
}
