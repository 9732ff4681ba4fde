// The bubble scenes: the paper's particle counts, the new scene keys and their errors, bubble measurements,
// the per-frame CSV, and detection of failing two-phase configurations.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/diagnostics/bubble_metrics.h"
#include "sim/scene/interfaces.h"
#include "sim/util/error.h"

using namespace mpsfx;

TEST(BubbleScene, PaperParticleCounts) {
  const auto scene = test::load_repo_scene("scenes/bubble.json");
  const auto p = build_particles<2>(scene);
  const int water = material_index(scene, "water"), air = material_index(scene, "air");
  std::size_t nw = 0, na = 0, nwall = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != ParticleType::Fluid) ++nwall;
    else if (p.material[i] == water) ++nw;
    else if (p.material[i] == air) ++na;
  }
  EXPECT_EQ(nw, 756u);
  EXPECT_EQ(na, 60u);
  EXPECT_EQ(nwall, 416u);
  EXPECT_EQ(scene.surface_tension.model, "csf_brackbill1992");
  EXPECT_TRUE(scene.bubble.enabled);
  const auto nomura = test::load_repo_scene("scenes/bubble_nomura.json");
  EXPECT_EQ(nomura.surface_tension.model, "nomura2001");
  EXPECT_EQ(build_particles<2>(nomura).size(), p.size());
  const auto none = test::load_repo_scene("scenes/bubble_no_tension.json");
  EXPECT_EQ(none.surface_tension.model, "none");
  const auto fine = test::load_repo_scene("scenes/bubble_fine.json");
  EXPECT_NEAR(scene.l0 / fine.l0, 4.0, 1e-12);
  const auto pf = build_particles<2>(fine);
  std::size_t fw = 0, fa = 0, fwall = 0;
  for (std::size_t i = 0; i < pf.size(); ++i)
    (pf.type[i] != ParticleType::Fluid ? fwall : pf.material[i] == water ? fw : fa)++;
  EXPECT_EQ(fw, 12088u);
  EXPECT_EQ(fa, 968u);
  EXPECT_EQ(fwall, 1568u);
}

TEST(BubbleScene, KeysAreChecked) {
  auto j = test::drop_json(0.025, 0.2, 1.0, 1.0, 0.05, "nomura2001");
  auto expect_error = [&](nlohmann::json bad, const std::string& where) {
    try {
      test::scene_from(bad);
      ADD_FAILURE() << "accepted: " << where;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
    }
  };
  auto bad = j;
  bad["surface_tension"]["sigmaa"] = 1.0;
  expect_error(bad, "/surface_tension/sigmaa");
  bad = j;
  bad["surface_tension"]["model"] = "kondo";
  expect_error(bad, "/surface_tension/model");
  bad = j;
  bad["surface_tension"]["radius"] = 7.0;  // out of range (at most 6 l0; beyond the solver's radii it widens the lists)
  expect_error(bad, "/surface_tension/radius");
  bad = j;
  bad["surface_tension"]["interface_layers"] = "air";
  expect_error(bad, "/surface_tension/interface_layers");
  bad = j;
  bad["surface_tension"]["model"] = "csf_brackbill1992";  // CSF acts on both phases: the key would do nothing
  bad["surface_tension"]["interface_layers"] = "liquid";
  expect_error(bad, "/surface_tension/interface_layers");
  EXPECT_EQ(test::scene_from(j).surface_tension.interface_layers, "both");
  bad = j;  // the count model has no curvature to fit
  bad["surface_tension"]["free_surface_curvature"] = "fit";
  expect_error(bad, "/surface_tension/free_surface_curvature");
  bad = j;
  bad["surface_tension"]["model"] = "csf_brackbill1992";
  bad["surface_tension"]["free_surface_curvature"] = "quadric";
  expect_error(bad, "/surface_tension/free_surface_curvature");
  EXPECT_EQ(test::scene_from(j).surface_tension.free_surface_curvature, "colour");
  bad = j;
  bad["bubble"] = nlohmann::json::object();  // one fluid only: no gas
  expect_error(bad, "/bubble/gas");
  bad = j;
  bad["fluid"][0]["box"] = {{"min", {0.0, 0.0}}, {"max", {1.0, 1.0}}};  // both box and sphere
  expect_error(bad, "/fluid/0/box");
  bad = j;
  bad["solver"]["ppe_density"] = "harmonic";
  expect_error(bad, "/solver/ppe_density");
  bad = j;
  bad["solver"]["projection_closure_fraction"] = 1.5;  // a fraction of the closure: [0, 1]
  expect_error(bad, "/solver/projection_closure_fraction");
}

TEST(BubbleMetrics, ClustersAndShape) {
  mps::Particles<2> p;
  const double l0 = 0.001;
  // Two disks of lattice sites (radius 4.4 l0, 60 sites each) far apart, plus one liquid particle.
  for (double cx : {0.0, 0.05})
    for (int i = -6; i < 6; ++i)
      for (int k = -6; k < 6; ++k) {
        const Eigen::Vector2d x((i + 0.5) * l0, (k + 0.5) * l0);
        if (x.norm() <= 4.4 * l0) p.push_back(x + Eigen::Vector2d(cx, 0.02), Eigen::Vector2d::Zero(), ParticleType::Fluid, 1);
      }
  p.push_back(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d::Zero(), ParticleType::Fluid, 0);
  const std::vector<char> gas = {0, 1};
  const auto m = measure_bubbles(p, gas, l0, 1.5 * l0);
  EXPECT_EQ(m.gas_particles, 120u);
  EXPECT_EQ(m.clusters, 2);
  EXPECT_EQ(m.largest, 60u);
  EXPECT_NEAR(m.centroid[1], 0.02, 1e-12);
  EXPECT_NEAR(m.equivalent_diameter, 2 * std::sqrt(60 / M_PI) * l0, 1e-12);
  EXPECT_NEAR(m.circularity, 1.0, 1e-9);  // 4-fold symmetric: isotropic covariance
  // Stretch the first disk 2:1 in x: its covariance becomes diag(4s, s), circularity sqrt(1/4) = 1/2. Its 8
  // columns are now 2 l0 apart: separate clusters at link 1.5 l0, one cluster at link 2.5 l0.
  for (std::size_t i = 0; i < 60; ++i) p.x[i][0] = 2 * p.x[i][0];
  EXPECT_EQ(measure_bubbles(p, gas, l0, 1.5 * l0).clusters, 9);
  const auto s = measure_bubbles(p, gas, l0, 2.5 * l0);
  EXPECT_EQ(s.clusters, 2);
  EXPECT_EQ(s.largest, 60u);
  EXPECT_NEAR(s.circularity, 0.5, 1e-9);
}

// run_to_cache writes DIR/bubble_metrics.csv, one row per frame, for a scene with a "bubble" block.
TEST(BubbleScene, MetricsCsvBesideTheCache) {
  auto scene = test::load_repo_scene("scenes/bubble.json");
  const auto dir = std::filesystem::temp_directory_path() / "mpsfx_test_bubble_csv";
  std::filesystem::remove_all(dir);
  RunOptions opt;
  opt.out_dir = dir;
  opt.until = 0.02;
  opt.progress = false;
  try {
    run_to_cache(scene, opt);
  } catch (const DivergenceError&) {
    // The frames written before a divergence keep their rows; the file must still be complete.
  }
  std::ifstream in(dir / "bubble_metrics.csv");
  ASSERT_TRUE(in.good());
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header, bubble_metrics_header());
  // Frame 0: one bubble of 60 air particles at (12, 6) l0, diameter 2 sqrt(60/pi) l0.
  EXPECT_EQ(first.substr(0, first.find(',')), "0");
  EXPECT_NE(first.find(",0.012,0.006,0.00874039,1,1,60,60,0,"), std::string::npos) << first;
  std::filesystem::remove_all(dir);
}

// Density-ratio sweep on the bubble without tension, for the PPE operator (the MPS Laplacian or the exact
// projection) and its density weighting (pair_mean with interface smoothing, or each particle's own density):
// each run either survives 0.03 s or stops with a DivergenceError (never NaN in the state, never another error).
// The projection is run with both of its density restorations: projection_density "position_uniform" with the
// scenes' mixed_gamma 0.1 (their default since 2026-12-18) and "velocity" with 0.01 (a velocity source of 0.1
// diverges: docs/bubble.md); the Laplacian PPE keeps 0.01 too.
// Measured (2026-12-17): laplacian + pair_mean survives ratios 1 and 10 and diverges at 100 and 1000 (~0.02 s);
// projection + pair_mean survives all four in either mode; projection + own densities with the velocity source
// diverges at 1000 (0.024 s) and with the position correction survives. 2026-12-18 with "position_uniform":
// the same outcomes (see the printed table). 2026-12-23: with the rows closed (projection_closure "zero_sum", the
// scenes' default now, used in every projection run here but one) the velocity source with own densities survives
// ratio 1000 too; without the closure it still diverges. (Session 15: the same outcomes with the scenes' rows 90 %
// closed, projection_closure_fraction 0.9, which these runs inherit.)
TEST(BubbleStability, DensityRatioSweepIsDetected) {
  auto base = test::load_repo_scene("scenes/bubble_no_tension.json").json;
  base.erase("bubble");
  struct Config { std::string op, density, mode; double gamma; std::string closure = "zero_sum"; };
  const std::vector<Config> configs = {{"laplacian", "pair_mean", "", 0.01, "none"},
                                       {"projection", "pair_mean", "position_uniform", 0.1},
                                       {"projection", "own", "velocity", 0.01, "none"},
                                       {"projection", "pair_mean", "velocity", 0.01},
                                       {"projection", "own", "position_uniform", 0.1},
                                       {"projection", "own", "velocity", 0.01}};
  std::vector<std::vector<double>> survived_until(configs.size());
  for (std::size_t c = 0; c < configs.size(); ++c)
    for (double ratio : {1.0, 10.0, 100.0, 1000.0}) {
      auto j = base;
      j["materials"]["air"]["density"] = 1000.0 / ratio;
      j["solver"]["ppe_operator"] = configs[c].op;
      j["solver"]["ppe_density"] = configs[c].density;
      if (!configs[c].mode.empty()) j["solver"]["projection_density"] = configs[c].mode;
      j["solver"]["projection_closure"] = configs[c].closure;
      j["solver"]["mixed_gamma"] = configs[c].gamma;
      if (configs[c].op == "laplacian") {  // the Laplacian operator's own settings (as before the projection)
        j["solver"]["re_laplacian"] = 3.1;
        j["solver"]["shifting"] = 0.0;
      }
      auto scene = test::scene_from(j);
      Simulation<2> sim(scene);
      std::string outcome = "survived";
      try {
        sim.advance_to(0.03);
      } catch (const DivergenceError& e) {
        outcome = "diverged";
      }
      if (outcome == "survived") {
        for (const auto& x : sim.solver().particles().x) ASSERT_TRUE(x.allFinite());
      }
      std::printf("density ratio %6.0f, %-10s + %-9s %-16s %-8s: %s at t = %.4f s (%ld steps)\n", ratio,
                  configs[c].op.c_str(), configs[c].density.c_str(), configs[c].mode.c_str(),
                  configs[c].closure.c_str(), outcome.c_str(),
                  sim.time(), sim.solver().steps());
      if (ratio == 1.0) {
        EXPECT_EQ(outcome, "survived") << configs[c].op << " " << configs[c].density;
      }
      survived_until[c].push_back(sim.time());
    }
  // The default (projection + pair_mean, position_uniform, closed rows) survives every ratio, as do the velocity mode
  // with smoothed densities and the position mode with the particles' own; the Laplacian PPE fails at water/air, and
  // so does the velocity mode with the particles' own densities when the rows are open (closure "none"): with them
  // closed it survives (2026-12-23).
  for (std::size_t c : {1u, 3u, 4u, 5u})
    for (std::size_t k = 0; k < 4; ++k) EXPECT_DOUBLE_EQ(survived_until[c][k], 0.03) << c << " ratio index " << k;
  EXPECT_LT(survived_until[0][3], 0.03);
  EXPECT_LT(survived_until[2][3], 0.03);
}

// Gas of a bubble is never a Dirichlet (p = 0) particle: with its 1/rho coefficients ~800x the water's, one gas
// particle pinned to p = 0 pins the whole bubble and collapses it (measured before this rule: the bubble's mean
// pressure fell from 872 Pa to 5 Pa in one step at t = 0.0122 s). Early in the rise the bubble holds the
// hydrostatic pressure of its depth, rho_w g (H - y_c) = 1000 * 9.81 * (0.034 - 0.006) = 274.7 Pa.
TEST(BubbleStability, GasIsNeverDirichletAndHoldsHydrostaticPressure) {
  // The rule matters most for the MPS Laplacian PPE (the projection's pressure is not a smooth field particle by
  // particle), whose spreading interface also exercises it.
  auto j = test::load_repo_scene("scenes/bubble_no_tension.json").json;
  j["solver"] = {{"pressure_source", "mixed"}, {"re_laplacian", 3.1}, {"ppe_operator", "laplacian"}, {"linear_solver", "iccg"}};
  auto scene = test::scene_from(j);
  Simulation<2> sim(scene);
  const auto& solver = sim.solver();
  const auto& p = solver.particles();
  const auto& mats = solver.materials();
  std::size_t gas = 0, exposed = 0, dirichlet = 0;
  double psum = 0.0;
  auto survey = [&] {
    gas = exposed = dirichlet = 0;
    psum = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid || !mats[p.material[i]].gas) continue;
      ++gas;
      psum += p.p[i];
      exposed += solver.exposed_flags()[i];
      dirichlet += solver.surface_flags()[i];
    }
  };
  sim.advance_to(0.003);
  survey();
  ASSERT_EQ(gas, 60u);
  EXPECT_NEAR(psum / double(gas), 1000.0 * 9.81 * (0.034 - 0.006), 0.05 * 274.7);
  // With the Laplacian PPE, by t = 0.014 s the bubble's interface has spread and some gas particles fail
  // the free-surface test; none of them may become Dirichlet.
  try {
    while (sim.time() < 0.0145 && exposed == 0) {
      sim.advance_to(sim.time() + 2e-4);
      survey();
    }
  } catch (const DivergenceError&) {
  }
  EXPECT_GT(exposed, 0u) << "the rule was not exercised";
  EXPECT_EQ(dirichlet, 0u);
}

// The water over an air bubble must stand under gravity. With the MPS rows (projection_closure "none") it did not
// at water/air: once the gas left the lattice (from step 3) a uniform pressure pushed every particle whose row no
// longer summed to zero, the gas 833x lighter than water was kicked by the hydrostatic pressure it sits in, and the
// projection stopped carrying the column. The scenes close their rows fully except at the water/air interface, where
// 90 % is closed (projection_closure_fraction 0.9: the rest keeps the phases apart, StaticBubbleLong and BubbleRise).
// Measured (2026-12-23, session 15, bubble.json; none / the scene / full closure), the water in a band across the
// tank 14 mm under the surface, sampled every 1 ms: pressure at 2 ms -2 / 138 / 138 Pa and averaged over 10-40 ms
// 220 / 132 / 143 Pa against rho g (H - y) = 137 Pa; the largest mean vertical velocity of all the fluid over 0-40 ms
// (water and gas, equal particle volumes: 0 for an incompressible column on a closed floor) 0.080 / 0.0026 / 0.0015
// m/s, against free fall's g t = 0.196 at 20 ms; the gas's n/n0 at 20 ms 1.16 / 1.01 / 1.02. (With the fraction
// applied to every pair the column sagged for a few ms: 0.0105 m/s, 67 Pa at 2 ms.)
// The per-particle pressure level is a soft mode (with rows closed round the bubble a uniform offset there moves
// little), so the check is on the late average and on the velocity, not on one early sample.
TEST(BubbleStability, WaterOverAnAirBubbleStaysHydrostatic) {
  struct Column { double p_mid_2ms = 0, p_mid_late = 0, vy_max = 0, gas_n_20ms = 0; };
  auto column = [](const std::string& closure, double fraction) {
    auto j = test::load_repo_scene("scenes/bubble.json").json;
    j["solver"]["projection_closure"] = closure;
    if (fraction > 0) j["solver"]["projection_closure_fraction"] = fraction;
    Simulation<2> sim(test::scene_from(j));
    const auto& p = sim.solver().particles();
    const auto& mats = sim.solver().materials();
    Column c{};
    int late = 0;
    for (int ms = 1; ms <= 40; ++ms) {
      sim.advance_to(0.001 * ms);
      double pm = 0.0, vy = 0.0, gn = 0.0;
      std::size_t nm = 0, nf = 0, ng = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.type[i] != ParticleType::Fluid) continue;
        vy += p.v[i][1];
        ++nf;
        if (mats[p.material[i]].gas) {
          gn += p.n[i];
          ++ng;
        } else if (std::abs(p.x[i][1] - 0.020) < 0.0025) {
          pm += p.p[i];  // a band across the tank over the bubble
          ++nm;
        }
      }
      pm /= double(nm);
      c.vy_max = std::max(c.vy_max, std::abs(vy / double(nf)));
      if (ms == 2) c.p_mid_2ms = pm;
      if (ms >= 10) { c.p_mid_late += pm; ++late; }
      if (ms == 20) c.gas_n_20ms = gn / double(ng) / sim.solver().lattice_n().n0;
    }
    c.p_mid_late /= late;
    return c;
  };
  const double hydro = 1000.0 * 9.81 * (0.034 - 0.020), fall = 9.81 * 0.02;
  const Column none = column("none", 0), scene = column("zero_sum", 0), full = column("zero_sum", 1.0);
  std::printf("none / scene (closure fraction 0.9 at the interface) / full closure: pressure at y = 20 mm, 2 ms %.1f "
              "/ %.1f / %.1f Pa, 10-40 ms %.1f / %.1f / %.1f Pa (hydrostatic %.1f); largest mean fluid |vy| over "
              "0-40 ms %.4f / %.4f / %.4f m/s (free fall at 20 ms %.3f); gas n/n0 at 20 ms %.3f / %.3f / %.3f\n",
              none.p_mid_2ms, scene.p_mid_2ms, full.p_mid_2ms, none.p_mid_late, scene.p_mid_late, full.p_mid_late,
              hydro, none.vy_max, scene.vy_max, full.vy_max, fall, none.gas_n_20ms, scene.gas_n_20ms, full.gas_n_20ms);
  for (const Column* c : {&scene, &full}) {
    EXPECT_NEAR(c->p_mid_2ms, hydro, 0.05 * hydro);  // hydrostatic from the start
    EXPECT_NEAR(c->p_mid_late, hydro, 0.15 * hydro);
    EXPECT_LT(c->vy_max, 0.03 * fall);
    EXPECT_LT(c->gas_n_20ms, 1.08);
  }
  // The defect the closure removes: the column falls.
  EXPECT_LT(none.p_mid_2ms, 0.5 * hydro);
  EXPECT_GT(none.vy_max, 0.25 * fall);
}
