// Stability where the method is known to fail: a fixed time step far above the Courant limit must be detected
// and reported (DivergenceError naming step, time, particles and quantity); the same scene with the adaptive
// step must stay stable. Also: bad scene input is rejected with file, JSON path and reason.
#include <gtest/gtest.h>

#include <filesystem>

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
  };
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
