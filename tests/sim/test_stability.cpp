// Stability where the method is known to fail: a fixed time step far above the Courant limit must be detected
// and reported (DivergenceError naming step, time, particles and quantity); the same scene with the adaptive
// step must stay stable. Also: bad scene input is rejected with file, JSON path and reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <filesystem>
#include <utility>

#include "scene_fixtures.h"
#include "sim/util/error.h"

using namespace mpsfx;

namespace {
SceneSpec small_dambreak(double dt_fixed) {
  auto j = test::small_dambreak_json();
  if (dt_fixed > 0) j["solver"]["dt_fixed"] = dt_fixed;
  return test::scene_from(j);
}
}  // namespace

TEST(Stability, FixedStepFarAboveCourantIsDetected) {
  // Courant limit here: C l0 / v ~ 0.2 * 0.01 / 2 = 1e-3 s. A 20x larger fixed step must blow up, be caught.
  Simulation<2> sim(small_dambreak(0.02));
  try {
    sim.advance_to(0.3);
    FAIL() << "a time step 20x above the Courant limit was not detected";
  } catch (const DivergenceError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("step "), std::string::npos) << msg;
    EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
    EXPECT_TRUE(msg.find("id ") != std::string::npos || msg.find("Poisson") != std::string::npos ||
                msg.find("left the domain") != std::string::npos) << msg;
  }
}

TEST(Stability, AdaptiveStepStaysStable) {
  Simulation<2> sim(small_dambreak(0.0));
  const std::size_t n = sim.solver().particles().size();
  EXPECT_NO_THROW(sim.advance_to(0.3));
  EXPECT_EQ(sim.solver().particles().size(), n);
  double vmax = 0;
  const auto& p = sim.solver().particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) vmax = std::max(vmax, p.v[i].norm());
  EXPECT_LT(vmax, 2.0 * std::sqrt(2 * 9.81 * 0.2));  // bounded by the free-fall speed of the column
}

// spray_courant: a drop with nothing within the lists' radius h (3.1 l0 here) takes its own Courant number, so it
// does not set the step of the resting water; and it cannot land closer to the water than
// h - (spray_courant + courant) l0 = 2.1 l0 in the step in which it arrives. Under courant_rule "closing" the
// absolute cap (default 0.6) plays that part: two particles not yet in each other's lists close by at most
// 2 * 0.6 l0 in a step, so the drop lands no closer than h - 1.2 l0.
TEST(Stability, SprayTakesItsOwnCourantNumberAndLandsNoCloserThanTheRuleAllows) {
  auto scene_json = [](double spray, bool closing) {
    auto j = test::hydrostatic_json(2, 0.01, 0.1, 0.1);
    j["name"] = "spray";
    j["walls"][0]["max"] = {0.6, 0.2};
    j["domain"]["max"] = {0.7, 0.3};
    // One particle at (0.405, 0.055), flying at the water's right face at 10 m/s.
    j["fluid"].push_back({{"material", "water"}, {"box", {{"min", {0.4, 0.05}}, {"max", {0.4101, 0.0601}}}},
                          {"velocity", {-10.0, 0.0}}});
    if (closing) j["solver"]["courant_rule"] = "closing";
    else j["solver"]["spray_courant"] = spray;
    return j;
  };
  const double l0 = 0.01, courant = 0.2, v = 10.0;
  long steps_off = 0;
  for (const auto& [spray, closing] : {std::pair{0.0, false}, std::pair{0.8, false}, std::pair{0.6, true}}) {
    Simulation<2> sim(test::scene_from(scene_json(spray, closing)));
    auto& s = sim.solver();
    const auto& p = s.particles();
    std::size_t drop = p.size();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == ParticleType::Fluid && p.x[i][0] > 0.3) { ASSERT_EQ(drop, p.size()) << "one drop"; drop = i; }
    ASSERT_LT(drop, p.size());
    const std::uint32_t id = p.id[drop];
    // The resting water alone would take courant l0 / sqrt(2 g H) = 1.4 ms (velocity_scale); the drop decides.
    // Closing rule: the velocities span 10 m/s (the drop against the resting water and walls): 2 * 0.6 l0 / 10.
    const double dt0 = closing ? 2 * spray * l0 / v : (spray > 0 ? spray : courant) * l0 / v;
    EXPECT_NEAR(s.stable_dt(), dt0, 1e-12) << "spray_courant " << spray;
    long steps = 0;
    double first_contact = -1;  // the drop's distance to the nearest particle when one is first within h
    while (s.time() < 0.035) {
      s.step(s.stable_dt());
      ++steps;
      // Particles are reordered every few steps.
      const std::size_t k = static_cast<std::size_t>(std::find(p.id.begin(), p.id.end(), id) - p.id.begin());
      ASSERT_LT(k, p.size()) << "the drop left the domain at t = " << s.time();
      double dmin = 1e9;
      for (std::size_t i = 0; i < p.size(); ++i)
        if (i != k) dmin = std::min(dmin, (p.x[i] - p.x[k]).norm());
      if (first_contact < 0 && dmin < 3.1 * l0) first_contact = dmin;
    }
    std::printf("%s %.1f: %ld steps to 0.035 s; nearest particle %.2f l0 when first within h\n",
                closing ? "closing rule, absolute_courant" : "spray_courant", spray, steps, first_contact / l0);
    ASSERT_GT(first_contact, 0) << "the drop reached the water";
    const double bound = closing ? 3.1 - 2 * spray : 3.1 - (spray > 0 ? spray : courant) - courant;
    EXPECT_GE(first_contact, bound * l0 - 1e-9);
    if (spray == 0) steps_off = steps;
    else EXPECT_LT(steps, steps_off / 2) << "the drop's flight no longer sets the step";
  }
}

// courant_rule "closing": the step follows how fast pairs in the lists close on each other, not how fast the
// fluid moves. Two neighbours l0 apart approaching at w each close at the rate 2w/l0, so dt = courant l0 / (2w);
// adding a uniform velocity U to the whole fluid (no walls within reach, no gravity) leaves that step unchanged
// until the cap binds: 2 absolute_courant l0 over the velocities' spread, the diagonal of their box, here from
// the resting walls' (0, 0) to the fluid's (+-w, U): hypot(2w, U). The speed rule's step falls as U grows.
TEST(Stability, ClosingRuleIsGalileanInvariantUpToItsAbsoluteCap) {
  const double l0 = 0.01, courant = 0.4, w = 1.0;
  auto dt_for = [&](const char* rule, double U) {
    auto j = test::hydrostatic_json(2, l0, 0.1, 0.1);
    j["gravity"] = {0.0, 0.0};
    j["fluid"][0]["box"] = {{"min", {0.3, 0.3}}, {"max", {0.4, 0.4}}};  // 10 x 10, > h from every wall
    j["walls"][0]["max"] = {0.7, 0.7};
    j["domain"]["max"] = {0.8, 0.8};
    j["solver"]["courant"] = courant;
    j["solver"]["courant_rule"] = rule;
    Simulation<2> sim(test::scene_from(j));
    auto& p = sim.solver().particles();
    // The two fluid particles nearest the block's centre along x: (0.345, 0.345) and (0.355, 0.345).
    std::size_t a = p.size(), b = p.size();
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      if ((p.x[i] - Eigen::Vector2d(0.345, 0.345)).norm() < 1e-6) a = i;
      if ((p.x[i] - Eigen::Vector2d(0.355, 0.345)).norm() < 1e-6) b = i;
    }
    EXPECT_LT(a, p.size());
    EXPECT_LT(b, p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == ParticleType::Fluid) p.v[i] = Eigen::Vector2d(0.0, U);
    if (a < p.size() && b < p.size()) {
      p.v[a][0] += w;
      p.v[b][0] -= w;
    }
    return sim.solver().stable_dt();
  };
  const double closing_dt = courant * l0 / (2 * w);
  EXPECT_NEAR(dt_for("closing", 0.0), closing_dt, 1e-12);
  EXPECT_NEAR(dt_for("closing", 2.0), closing_dt, 1e-12);  // cap 1.2 l0 / hypot(2, 2) w = 4.2e-3 s: not binding
  EXPECT_NEAR(dt_for("closing", 10.0), 2 * 0.6 * l0 / std::hypot(2 * w, 10.0), 1e-12);  // the cap binds
  EXPECT_NEAR(dt_for("speed", 0.0), courant * l0 / w, 1e-12);
  EXPECT_NEAR(dt_for("speed", 2.0), courant * l0 / std::hypot(2.0, w), 1e-12);
}

// The closing rule's cap must keep two particles that are not in each other's lists apart by the collision
// distance (absolute_courant <= (h/l0 - collision_distance) / 2), and spray_courant belongs to the speed rule.
TEST(Stability, ClosingRuleRejectsACapBeyondTheListsReachAndSprayCourant) {
  auto error_for = [](const nlohmann::json& solver) -> std::string {
    auto j = test::small_dambreak_json();
    for (const auto& [k, v] : solver.items()) j["solver"][k] = v;
    try {
      test::scene_from(j, "closing.json");
    } catch (const InputError& e) {
      return e.where() + ": " + e.what();
    }
    return "";
  };
  EXPECT_EQ(error_for({{"courant_rule", "closing"}}), "");
  EXPECT_EQ(error_for({{"courant_rule", "closing"}, {"absolute_courant", 1.29}}), "");  // 2D: cap (3.1 - 0.5) / 2 = 1.3
  const std::string beyond = error_for({{"courant_rule", "closing"}, {"absolute_courant", 1.31}});
  EXPECT_NE(beyond.find("/solver/absolute_courant"), std::string::npos) << beyond;
  EXPECT_NE(error_for({{"courant_rule", "closing"}, {"absolute_courant", 0.0}}).find("/solver/absolute_courant"),
            std::string::npos);
  const std::string spray = error_for({{"courant_rule", "closing"}, {"spray_courant", 0.8}});
  EXPECT_NE(spray.find("/solver/spray_courant"), std::string::npos) << spray;
  EXPECT_NE(spray.find("speed"), std::string::npos) << spray;
  EXPECT_NE(error_for({{"courant_rule", "fastest"}}).find("/solver/courant_rule"), std::string::npos);
  const std::string cap_alone = error_for({{"absolute_courant", 0.5}});  // the speed rule has no cap
  EXPECT_NE(cap_alone.find("/solver/absolute_courant"), std::string::npos) << cap_alone;
  EXPECT_NE(cap_alone.find("closing"), std::string::npos) << cap_alone;
}

// step_toward chooses the step inside the step, in the pass that computes the viscous accelerations: the same
// steps and states, bit for bit, as stable_dt() followed by step() (the path Simulation used before), for both rules.
TEST(Stability, StepTowardEqualsStableDtThenStep) {
  for (const char* rule : {"speed", "closing"}) {
    auto j = test::small_dambreak_json();
    j["solver"]["courant_rule"] = rule;
    Simulation<2> a(test::scene_from(j)), b(test::scene_from(j));
    const double t_end = 0.1;
    while (a.solver().time() < t_end - 1e-12) {
      const double left = t_end - a.solver().time();
      const double dt_stable = b.solver().stable_dt();
      const double k = std::ceil(left / dt_stable - 1e-9);
      const auto sa = a.solver().step_toward(left);
      const auto sb = b.solver().step(k <= 1.0 ? left : left / k);
      ASSERT_EQ(sa.dt, sb.dt) << rule << " at t = " << a.solver().time();
    }
    const auto& pa = a.solver().particles();
    const auto& pb = b.solver().particles();
    ASSERT_EQ(pa.size(), pb.size());
    for (std::size_t i = 0; i < pa.size(); ++i) {
      ASSERT_EQ(pa.x[i], pb.x[i]) << rule << " particle " << i;
      ASSERT_EQ(pa.v[i], pb.v[i]) << rule << " particle " << i;
      ASSERT_EQ(pa.p[i], pb.p[i]) << rule << " particle " << i;
    }
    EXPECT_GT(a.solver().steps(), 20) << rule;
  }
}

// A non-finite velocity makes the stable step zero or NaN: step_toward stops with a diagnosis instead of looping.
TEST(Stability, NonFiniteStableStepIsADivergence) {
  Simulation<2> sim(small_dambreak(0.0));
  auto& p = sim.solver().particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) { p.v[i][0] = std::numeric_limits<double>::infinity(); break; }
  try {
    sim.advance_to(0.01);
    FAIL() << "an infinite velocity was stepped";
  } catch (const DivergenceError& e) {
    EXPECT_NE(std::string(e.what()).find("stable time step"), std::string::npos) << e.what();
  }
}

TEST(Stability, ClusterWithoutAFreeSurfaceIsPinnedOnceAndStaysAtRest) {
  // Water inside a block of air, far from every wall, no gravity: gas is never a Dirichlet row and the water,
  // surrounded by gas, never reads as a free surface, so with no compressibility term the pressure Poisson matrix
  // would be singular (pressure defined up to a constant). pin_isolated_clusters() pins one particle of the
  // cluster to p = 0: CHOLMOD factorises, and the fluid, with nothing driving it, stays at rest.
  const auto j = nlohmann::json::parse(R"({
    "name": "pinned_cluster", "dimension": 2, "l0": 0.01, "gravity": [0, 0],
    "domain": {"min": [-0.45, -0.45], "max": [0.45, 0.45]}, "time": {"end": 0.05, "fps": 100},
    "materials": {"water": {"density": 1000, "viscosity": 1e-3}, "air": {"density": 1.2, "viscosity": 1.8e-5}},
    "fluid": [{"material": "air", "box": {"min": [-0.1, -0.1], "max": [0.1, 0.1]}},
              {"material": "water", "sphere": {"center": [0, 0], "radius": 0.05}}],
    "walls": [{"name": "tank", "shape": "tank", "min": [-0.4, -0.4], "max": [0.4, 0.4]}],
    "solver": {"pressure_source": "mixed", "ppe_operator": "laplacian", "ppe_density": "pair_mean",
               "compressibility": 0, "linear_solver": "cholmod"},
    "bubble": {"gas": "air", "liquid": "water", "rupture": "none", "escape": false}
  })");
  Simulation<2> sim(test::scene_from(j));
  const auto& p = sim.solver().particles();
  for (int k = 1; k <= 5; ++k) {
    ASSERT_NO_THROW(sim.advance_to(0.002 * k));
    std::size_t dirichlet = 0, water = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      dirichlet += sim.solver().surface_flags()[i] != 0;
      water += p.material[i] == 1;
    }
    EXPECT_EQ(dirichlet, 1u) << "t = " << 0.002 * k << ": one pinned row for the one cluster";
    EXPECT_GT(water, 50u);
  }
  double vmax = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) vmax = std::max(vmax, p.v[i].norm());
  EXPECT_LT(vmax, 1e-3);  // m/s: nothing drives the flow
}

TEST(SceneInput, ErrorsNameFileFieldAndReason) {
  auto base = nlohmann::json::parse(R"({
    "dimension": 2, "l0": 0.01, "domain": {"min": [0, 0], "max": [1, 1]}, "time": {"end": 1},
    "materials": {"water": {"density": 1000}},
    "fluid": [{"material": "water", "box": {"min": [0.1, 0.1], "max": [0.2, 0.2]}}]
  })");
  EXPECT_NO_THROW(test::scene_from(base));
  struct Case { std::function<void(nlohmann::json&)> edit; std::string where, reason; };
  const std::vector<Case> cases = {
      {[](auto& j) { j["materials"]["water"]["densty"] = 1; }, "/materials/water/densty", "unknown key"},
      {[](auto& j) { j["l0"] = -0.01; }, "/l0", "must be > 0"},
      {[](auto& j) { j["l0"] = "small"; }, "/l0", "expected a number"},
      {[](auto& j) { j.erase("time"); }, "/time", "required"},
      {[](auto& j) { j["dimension"] = 4; }, "/dimension", "must be"},
      {[](auto& j) { j["solver"]["linear_solver"] = "magic"; }, "/solver/linear_solver", "unknown choice"},
      {[](auto& j) { j["fluid"][0]["material"] = "oil"; }, "/fluid/0/material", "no material"},
      {[](auto& j) { j["fluid"][0]["box"]["max"] = {0.0, 0.2}; }, "/fluid/0/box/max", "must exceed"},
      {[](auto& j) { j["gravity"] = {0, -9.81, 0}; }, "/gravity", "expected 2 numbers"},
      {[](auto& j) { j["extra"] = 1; }, "/extra", "unknown key"},
      {[](auto& j) { j["l0"] = 1e-6; }, "/l0", "too small"},
      {[](auto& j) { j["l0"] = 0.5; }, "/l0", "would hold no particle"},
      {[](auto& j) { j["dimension"] = 2.5; }, "/dimension", "fractional"},
      // The default output folder is out/<name>: ".." would be the folder beside out/.
      {[](auto& j) { j["name"] = ".."; }, "/name", "not \".\" or \"..\""},
      {[](auto& j) { j["name"] = "a/b"; }, "/name", "without '/'"},
      {[](auto& j) { j["name"] = "x\n!touch INJ #"; }, "/name", "control characters"},
      // Two walls of one name: one's particles, mesh and guard would be taken for the other's.
      {[](auto& j) {
         j["walls"] = nlohmann::json::parse(R"([{"name": "t", "shape": "tank", "min": [0, 0], "max": [0.5, 0.5]},
                                                 {"name": "t", "shape": "box", "min": [0.3, 0], "max": [0.35, 0.1]}])");
       }, "/walls/1/name", "another wall is named \"t\""},
      // Names become file names ('.' becomes '_'): two that share one would overwrite each other's meshes, and a
      // fluid's "solid_" mesh would be rendered as a wall.
      {[](auto& j) { j["materials"]["a.b"]["density"] = 1; j["materials"]["a_b"]["density"] = 1; },
       "/materials/a_b", "would be named \"a_b_NNNN\", as those of \"a.b\""},
      {[](auto& j) { j["materials"]["solid_tank"]["density"] = 1; }, "/materials/solid_tank", "may not begin with"},
      // A misspelt key of the bubble block is named as such, not as the gas it leaves missing (one fluid here).
      {[](auto& j) { j["bubble"] = {{"gass", "water"}}; }, "/bubble/gass", "unknown key"},
      {[](auto& j) {
         j["walls"] = nlohmann::json::parse(R"([{"name": "t.1", "shape": "tank", "min": [0, 0], "max": [0.5, 0.5]},
                                                 {"name": "t_1", "shape": "box", "min": [0.3, 0], "max": [0.35, 0.1]}])");
       }, "/walls/1/name", "as those of \"wall t.1\""},
  };
  // What these rules must still accept: a whole number written as 2.0.
  {
    auto j = base;
    j["dimension"] = 2.0;
    EXPECT_NO_THROW(test::scene_from(j));
  }
  for (const auto& c : cases) {
    auto j = base;
    c.edit(j);
    try {
      test::scene_from(j, "bad.json");
      ADD_FAILURE() << "accepted: " << c.where;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "bad.json");
      EXPECT_EQ(e.where(), c.where) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.reason), std::string::npos) << e.what();
    }
  }
}

TEST(SceneInput, FluidMustStartInsideEveryTank) {
  // A tank's guard puts a fluid particle found outside it onto its face: fluid that starts outside would be stacked
  // on a few spots and blow up in the first steps. Judged on the particles the scene makes (sites the wall layers
  // take are walls; above an open rim no guard acts), so a block reaching into the wall or standing above the rim
  // is fine.
  auto base = nlohmann::json::parse(R"({
    "dimension": 2, "l0": 0.01, "domain": {"min": [-0.1, -0.1], "max": [1, 1]}, "time": {"end": 1},
    "materials": {"water": {"density": 1000}},
    "fluid": [{"material": "water", "box": {"min": [0.1, 0.1], "max": [0.2, 0.2]}}]
  })");
  auto with_tank = [&](const char* tank, const char* fluid_min = nullptr, const char* fluid_max = nullptr) {
    auto j = base;
    j["walls"] = nlohmann::json::array({nlohmann::json::parse(tank)});
    if (fluid_min) j["fluid"][0]["box"]["min"] = nlohmann::json::parse(fluid_min);
    if (fluid_max) j["fluid"][0]["box"]["max"] = nlohmann::json::parse(fluid_max);
    return test::scene_from(j, "tank.json");
  };
  auto error_of = [](const SceneSpec& s) -> std::string {
    try {
      (void)build_particles<2>(s);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  // Beyond the side wall, and above a closed lid.
  EXPECT_NE(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0, 0], "max": [0.15, 0.5]})")).find(
                "tank.json: /fluid/0: reaches outside tank \"t\" along x"),
            std::string::npos);
  EXPECT_NE(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0, 0], "max": [0.5, 0.15], "open_top": false})"))
                .find("along y"),
            std::string::npos);
  // Fine: above an open rim (even beside the tank), into the wall layers (they take those sites), on the faces.
  EXPECT_EQ(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0, 0], "max": [0.5, 0.15]})")), "(no error)");
  EXPECT_EQ(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0.3, 0], "max": [0.5, 0.05]})")), "(no error)");
  EXPECT_EQ(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0, 0], "max": [0.5, 0.5]})", "[-0.02, 0]")),
            "(no error)");
  EXPECT_EQ(error_of(with_tank(R"({"name": "t", "shape": "tank", "min": [0.1, 0.1], "max": [0.2, 0.5]})")), "(no error)");
  // Outside the domain: the block is named by its index, as for a tank.
  auto j = base;
  j["fluid"].push_back(j["fluid"][0]);
  j["fluid"][1]["box"]["max"] = {1.2, 0.2};
  EXPECT_NE(error_of(test::scene_from(j, "dom.json")).find("dom.json: /fluid/1: reaches outside /domain"),
            std::string::npos);
}

TEST(SceneInput, RepositoryScenesParse) {
  // Every scene in scenes/ (a new validation rule must not reject one of ours).
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(MPSFX_SOURCE_DIR) + "/scenes")) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW(load_scene(e.path().string())) << e.path();
    ++n;
  }
  EXPECT_GE(n, 9);
}

TEST(SceneInput, ParticleCountsOfTheDamBreakScenes) {
  const auto s2 = test::load_repo_scene("scenes/dambreak_2d.json");
  const auto p2 = build_particles<2>(s2);
  std::size_t fluid = 0;
  for (auto t : p2.type) fluid += t == ParticleType::Fluid;
  EXPECT_EQ(fluid, 30u * 60u);  // the column is exactly a/l0 x 2a/l0 cells
  const auto s3 = test::load_repo_scene("scenes/dambreak_3d.json");
  const auto p3 = build_particles<3>(s3);
  fluid = 0;
  for (auto t : p3.type) fluid += t == ParticleType::Fluid;
  EXPECT_EQ(fluid, 8000u);
}
