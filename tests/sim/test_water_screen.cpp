// Gas leaving through the free surface (sim/mps/water_screen.cpp, step 4 "escape"), on hand-made particle sets:
// the solver's number density and free-surface test run on them, then the water screen's after_step decides.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "sim/mps/water_screen.h"

namespace mpsfx::mps {
namespace {

constexpr double kL0 = 1e-3;
constexpr std::uint16_t kWater = 0, kAir = 1;

// A block of water on a square lattice (x in [0, 40) l0, y in [0, 40) l0) with a disk of air of radius R l0 at
// (cx, cy) l0 in place of the water; lattice sites within `hole` l0 of the disk's centre (but the centre itself)
// are left empty, so the gas particle at the centre has a low number density and fails the free-surface test.
Particles<2> bubble_block(double cx, double cy, double R, double hole) {
  Particles<2> p;
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector2d x((i + 0.5) * kL0, (j + 0.5) * kL0);
      const double r = (x - Eigen::Vector2d(cx * kL0, cy * kL0)).norm() / kL0;
      const bool in_disk = r < R, in_water = j < 40;
      if (!in_disk && !in_water) continue;  // above the water: the atmosphere, no particles
      if (in_disk && r > 1e-9 && r < hole) continue;
      p.push_back(x, Eigen::Vector2d::Zero(), ParticleType::Fluid, in_disk ? kAir : kWater);
    }
  return p;
}

struct Outcome {
  bool centre_exposed = false;
  std::size_t escaped = 0;
  bool centre_escaped = false;
  double lowest_escaped_y = 1e9;  // in l0
};

Outcome run_escape(Particles<2> particles, double cx, double cy) {
  std::vector<MaterialProps> mats(2);
  mats[kWater].name = "water";
  mats[kWater].density = 1000.0;
  mats[kAir].name = "air";
  mats[kAir].density = 1.2;
  mats[kAir].gas = true;
  SolverSettings s;
  MpsSolver<2> solver(std::move(particles), mats, s, Eigen::Vector2d(0, -9.81), Eigen::Vector2d(-0.01, -0.01),
                      Eigen::Vector2d(0.05, 0.06), kL0);
  solver.build_neighbors();
  solver.compute_number_density();
  solver.detect_surface();
  const auto& p = solver.particles();
  std::size_t centre = p.size();
  for (std::size_t i = 0; i < p.size(); ++i)
    if ((p.x[i] - Eigen::Vector2d(cx * kL0, cy * kL0)).norm() < 1e-9) centre = i;
  EXPECT_LT(centre, p.size());
  WaterScreenSettings ws;
  ws.gas = {0, 1};
  ws.liquid = {1, 0};
  ws.sigma = 0.0728;
  ws.rupture = WaterScreenSettings::Rupture::None;
  WaterScreen<2> screen(ws, kL0);
  screen.after_step(solver);
  Outcome o;
  o.centre_exposed = solver.exposed_flags()[centre] != 0;
  o.escaped = screen.escaped();
  const auto& removed = solver.pending_removal();
  o.centre_escaped = centre < removed.size() && removed[centre];
  for (std::size_t i = 0; i < removed.size(); ++i)
    if (removed[i]) o.lowest_escaped_y = std::min(o.lowest_escaped_y, p.x[i][1] / kL0);
  return o;
}

// A bubble wider than 2 r_e deep in the water: the gas at its middle has no liquid within r_e, and where a gap
// opens around it (here made by hand) it fails the free-surface test. It is not next to the atmosphere — gas and
// 16 l0 of water are above it — so it must stay. (At l0 / 4, bubble_fine.json counted 6 such particles as escaped
// 28 mm under the surface before the open-sky condition, 2026-12-17.)
TEST(WaterScreenEscape, ExposedGasDeepInAWideBubbleStays) {
  const Outcome o = run_escape(bubble_block(20.5, 15.5, 8.0, 1.5), 20.5, 15.5);
  EXPECT_TRUE(o.centre_exposed) << "the set-up must expose the middle gas particle, or the test proves nothing";
  EXPECT_FALSE(o.centre_escaped);
  EXPECT_EQ(o.escaped, 0u);
}

// A bubble reaching above the water's surface (its top half in the open): the exposed gas at its top, with no
// liquid near it and nothing above it, is in the atmosphere and leaves; the gap in its middle (gas above it) stays.
TEST(WaterScreenEscape, GasOpenToTheSkyLeaves) {
  const Outcome o = run_escape(bubble_block(20.5, 40.5, 6.0, 1.5), 20.5, 40.5);
  EXPECT_TRUE(o.centre_exposed);
  EXPECT_FALSE(o.centre_escaped);
  EXPECT_GT(o.escaped, 0u);
  EXPECT_GT(o.lowest_escaped_y, 40.0) << "only gas above the water's surface is in the open";
}

}  // namespace
}  // namespace mpsfx::mps
