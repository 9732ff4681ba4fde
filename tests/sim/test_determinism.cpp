// Results do not depend on the thread count (issue "MPS core": a fixed thread count gives bit-identical results;
// the brief: results never depend on N). Every parallel pass writes only its own particle's entries or sums in fixed
// blocks joined in a fixed order (the CG's dot products, the reductions over particles), and the AVX2 kernels equal
// the portable loops bit for bit; this runs whole steps of the three solver set-ups the scenes use on one and two
// threads and compares every position, velocity and pressure exactly.
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "scene_fixtures.h"

namespace {

template <int D>
struct State {
  std::vector<Eigen::Matrix<double, D, 1>> x, v;
  std::vector<double> p;
  long steps = 0;
};

template <int D>
State<D> run(const mpsfx::SceneSpec& scene, double until, int threads) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  mpsfx::Simulation<D> sim(scene);
  State<D> s;
  s.steps = sim.advance_to(until).steps;
  const auto& p = sim.solver().particles();
  s.x = p.x;
  s.v = p.v;
  s.p = p.p;
  return s;
}

template <int D>
void expect_identical(const mpsfx::SceneSpec& spec, const std::string& scene, double until) {
  const State<D> one = run<D>(spec, until, 1), two = run<D>(spec, until, 2);
  ASSERT_GT(one.steps, 10) << scene;
  ASSERT_EQ(one.steps, two.steps) << scene;
  ASSERT_EQ(one.x.size(), two.x.size()) << scene;
  for (std::size_t i = 0; i < one.x.size(); ++i) {
    ASSERT_EQ(one.x[i], two.x[i]) << scene << " particle " << i;
    ASSERT_EQ(one.v[i], two.v[i]) << scene << " particle " << i;
    ASSERT_EQ(one.p[i], two.p[i]) << scene << " particle " << i;
  }
}

template <int D>
void expect_identical(const std::string& scene, double until) {
  expect_identical<D>(mpsfx::test::load_repo_scene(scene), scene, until);
}

}  // namespace

// 3D: Laplacian PPE, cg_aggregation, the AVX2 neighbour search and number density.
TEST(Determinism, DamBreak3DIsBitIdenticalOnOneAndTwoThreads) {
  expect_identical<3>("scenes/dambreak_3d.json", 0.15);
}
// 2D: the Laplacian PPE with its own radius (3.1 l0), cg_aggregation.
TEST(Determinism, DamBreak2DIsBitIdenticalOnOneAndTwoThreads) {
  expect_identical<2>("scenes/dambreak_2d.json", 0.1);
}
// Water/air: the projection, CHOLMOD, surface tension, particle shifting.
TEST(Determinism, BubbleIsBitIdenticalOnOneAndTwoThreads) { expect_identical<2>("scenes/bubble.json", 0.01); }

// The count model's passes (its liquid-gas interface shares the force with the gas's first layer since session 23).
TEST(Determinism, CountModelBubbleIsBitIdenticalOnOneAndTwoThreads) {
  expect_identical<2>("scenes/bubble_nomura.json", 0.01);
}

// CSF with the curvature fitted on the free surface (surface_tension.free_surface_curvature "fit").
TEST(Determinism, FittedFreeSurfaceCurvatureIsBitIdenticalOnOneAndTwoThreads) {
  auto j = mpsfx::test::load_repo_scene("scenes/bubble.json").json;
  j["surface_tension"]["free_surface_curvature"] = "fit";
  expect_identical<2>(mpsfx::test::scene_from(j), "scenes/bubble.json with fit", 0.01);
}
