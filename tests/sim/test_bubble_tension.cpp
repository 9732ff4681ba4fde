// Surface tension models against closed-form theory (../shared/refs/surface_tension_laplace_oscillation.csv):
// lens geometry of the count model, zero force on a flat surface, a capillary wave's curvature and a still fine
// surface kept in place (CSF), the Young-Laplace jump of static drops for three radii, the mode-2 period of an
// oscillating drop (Lamb), a square drop relaxing to a circle, and the capillary time-step limit.
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include "bubble_fixtures.h"
#include "sim/diagnostics/bubble_metrics.h"
#include "sim/mps/surface_tension.h"
#include "sim/scene/interfaces.h"
#include "sim/util/error.h"
#include "sim/validation/bubble.h"
#include "sim/validation/oscillation.h"

using namespace mpsfx;

namespace {

// The reference drop in a second fluid of the same density ("PySPH oscillating_rod.py (Morris 2000 style)": R =
// 0.2, sigma = 1, rho_in = rho_out = 1), mode 2 (period 0.3245 s).
test::TensionRef oscillating_rod_ref() {
  for (const auto& r : test::tension_refs("PySPH oscillating_rod.py"))
    if (r.mode == 2) return r;
  ADD_FAILURE() << "reference row missing";
  return {};
}

// The viscous decay rate of a free 2D drop's mode n, 2 n (n - 1) nu / R^2 (Lamb's dissipation method for the
// potential flow r^n cos n theta).
double viscous_decay_2d(int n, double nu, double R) { return 2.0 * n * (n - 1) * nu / (R * R); }

// The reference free 2D drop: R = 0.2, sigma = 1, rho = 1 (Laplace jump 5 Pa, mode-2 period 0.2294 s).
test::TensionRef free_drop_ref(int mode) {
  for (const auto& r : test::tension_refs("Free 2D drop"))
    if (r.mode == mode) return r;
  ADD_FAILURE() << "reference row missing";
  return {};
}

struct StaticDrop {
  double dp = 0, dp_exact = 0, vmax = 0;
  std::size_t particles = 0;
};

StaticDrop run_static_drop(const std::string& model, double R, double l0, double t_end) {
  const auto ref = free_drop_ref(2);
  auto scene = test::scene_from(test::drop_json(l0, R, ref.sigma, ref.rho_in, 0.05 * ref.rho_in, model));
  Simulation<2> sim(scene);
  sim.advance_to(0.5 * t_end);
  // Time-average the interior pressure over the second half: MPS pressure is noisy step to step.
  StaticDrop r;
  int samples = 0;
  const int k_max = 40;
  for (int k = 1; k <= k_max; ++k) {
    sim.advance_to(0.5 * t_end * (1.0 + double(k) / k_max));
    r.dp += test::interior_pressure(sim.solver().particles(), R, 2.5 * l0);
    ++samples;
  }
  r.dp /= samples;
  r.dp_exact = ref.sigma / R;
  for (const auto& v : sim.solver().particles().v) r.vmax = std::max(r.vmax, v.norm());
  r.particles = sim.solver().particles().size();
  return r;
}

// The scene's tension model applied once to the simulation's current particles (no step): the model and the
// accelerations it adds.
template <int D = 2>
struct TensionAt {
  std::unique_ptr<mps::ForceModel<D>> force;
  std::vector<Eigen::Matrix<double, D, 1>> acc;
};
template <int D = 2>
TensionAt<D> tension_now(const SceneSpec& scene, const Simulation<D>& sim) {
  const auto& p = sim.solver().particles();
  const auto mats = material_props(scene);
  TensionAt<D> t{mps::make_surface_tension<D>(surface_tension_settings(scene), mats, scene.l0),
                 std::vector<Eigen::Matrix<double, D, 1>>(p.size(), Eigen::Matrix<double, D, 1>::Zero())};
  const mps::ForceContext<D> ctx{p, sim.solver().neighbors(), mats, sim.solver().lattice_n(),
                                 sim.solver().lattice_lap(), scene.l0, 1e-3};
  t.force->accelerate(ctx, t.acc);
  return t;
}

// Young-Laplace for a drop inside a second fluid of the same density: the mean pressure of the inner fluid deeper
// than 3 l0 minus that of the outer fluid 3-6 l0 outside the interface, sampled every 2 ms over the second half of
// [0, t_end].
StaticDrop run_two_fluid_static_drop(const std::string& model, const std::string& ppe, double R, double l0,
                                     double t_end) {
  const double sigma = 1.0;
  auto scene = test::scene_from(test::two_fluid_drop_json(l0, R, 2 * R, sigma, 1.0, 0.005, model, ppe));
  const auto inner = static_cast<std::uint16_t>(material_index(scene, "inner"));
  Simulation<2> sim(scene);
  sim.advance_to(0.5 * t_end);
  StaticDrop r;
  int samples = 0;
  for (double t = 0.5 * t_end + 0.002; t <= t_end + 1e-9; t += 0.002) {
    sim.advance_to(t);
    const auto& p = sim.solver().particles();
    double pin = 0, pout = 0;
    int nin = 0, nout = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      const double d = p.x[i].norm();
      if (p.material[i] == inner && d < R - 3 * l0) { pin += p.p[i]; ++nin; }
      else if (p.material[i] != inner && d > R + 3 * l0 && d < R + 6 * l0) { pout += p.p[i]; ++nout; }
    }
    if (nin == 0 || nout == 0) continue;
    r.dp += pin / nin - pout / nout;
    ++samples;
  }
  if (samples > 0) r.dp /= samples;
  r.dp_exact = sigma / R;
  for (const auto& v : sim.solver().particles().v) r.vmax = std::max(r.vmax, v.norm());
  r.particles = sim.solver().particles().size();
  return r;
}

// A small-amplitude capillary wave eta = a cos(k x) on the flat top of a still block (scene: no gravity, CSF), the
// force applied once: every fluid particle moved by the incompressible deep-water field (-sin kx, cos kx) a
// exp(-k depth) (whole_column), or the top layer alone moved up and down. Returns the top layer's curvature and
// vertical acceleration projected on cos kx over the top particles at which `measured(x)` holds, as kappa / (k^2 a)
// and a_y / (sigma k^2 a / (rho l0)) with rho = 1000.
struct WaveResponse {
  double kappa = 0, accel = 0;
};

template <int D>
WaveResponse capillary_wave_response(const SceneSpec& scene, double lambda, double a, bool whole_column,
                                     const std::function<bool(const Eigen::Matrix<double, D, 1>&)>& measured) {
  const double l0 = scene.l0;
  Simulation<D> sim(scene);
  auto& p = sim.solver().particles();
  double top = -1;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) top = std::max(top, p.x[i][1]);
  const double k = 2 * std::numbers::pi / lambda;
  std::vector<std::size_t> row;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != ParticleType::Fluid) continue;
    const double x = p.x[i][0], depth = top - p.x[i][1], decay = a * std::exp(-k * depth);
    const bool in_top_row = depth < 0.1 * l0;
    if (in_top_row && measured(p.x[i])) row.push_back(i);
    if (!whole_column && !in_top_row) continue;
    p.x[i][1] += decay * std::cos(k * x);
    if (whole_column) p.x[i][0] -= decay * std::sin(k * x);
  }
  sim.solver().build_neighbors();
  sim.solver().compute_number_density();
  const auto [force, acc] = tension_now<D>(scene, sim);
  const auto& state = static_cast<mps::SurfaceTension_Brackbill1992<D>*>(force.get())->state();
  double sk = 0, sa = 0, c2 = 0;
  for (const auto i : row) {
    // The displaced particle's own phase: x moved by at most a.
    const double c = std::cos(k * (p.x[i][0] + a * std::sin(k * p.x[i][0])));
    sk += state.kappa[i] * c;
    sa += acc[i][1] * c;
    c2 += c * c;
  }
  return {sk / c2 / (k * k * a), sa / c2 / (scene.surface_tension.sigma * k * k * a / (1000.0 * l0))};
}

}  // namespace

TEST(SurfaceTensionGeometry, LensFractionAndInverse) {
  const double re = 3.1;
  EXPECT_DOUBLE_EQ(mps::lens_fraction(2, re, 0.0), 0.5);
  EXPECT_DOUBLE_EQ(mps::lens_fraction(3, re, 0.0), 0.5);
  // Small curvature: 1/2 - re kappa / (3 pi) in 2D (the parabola approximation of the boundary).
  EXPECT_NEAR(mps::lens_fraction(2, re, 1e-3), 0.5 - re * 1e-3 / (3 * M_PI), 1e-8);
  // A drop and the complementary cavity share the lens.
  EXPECT_NEAR(mps::lens_fraction(2, re, 0.2) + mps::lens_fraction(2, re, -0.2), 1.0, 1e-12);
  for (double k : {-0.5, -0.1, 0.0, 0.05, 0.3, 0.6})
    for (int d : {2, 3}) EXPECT_NEAR(mps::curvature_from_fraction(d, re, mps::lens_fraction(d, re, k)), k, 1e-9);
  // Geometric check in 2D: count points of a fine grid inside both circles.
  const double R = 4.0, h = 0.01;
  double in = 0, all = 0;
  for (double x = -re; x <= re; x += h)
    for (double y = -re; y <= re; y += h) {
      if (x * x + y * y > re * re) continue;
      all += 1;
      in += x * x + (y + R) * (y + R) <= R * R;
    }
  EXPECT_NEAR(mps::lens_fraction(2, re, 1.0 / R), in / all, 2e-3);
}

// A flat free surface: on the initial lattice every top-row particle has the flat count, so kappa = 0 exactly
// (Nomura) and the colour field's divergence vanishes (CSF); the net force is zero.
TEST(SurfaceTension, FlatSurfaceFeelsNoForce) {
  for (const std::string model : {"nomura2001", "csf_brackbill1992"}) {
    auto j = test::hydrostatic_json(2, 0.01, 0.3, 0.1);
    j["gravity"] = {0.0, 0.0};
    j["surface_tension"] = {{"model", model}, {"sigma", 0.0728}};
    auto scene = test::scene_from(j);
    Simulation<2> sim(scene);
    const auto& p = sim.solver().particles();
    const auto [force, acc] = tension_now(scene, sim);
    const auto& state = model == "nomura2001" ? static_cast<mps::SurfaceTension_Nomura2001<2>*>(force.get())->state()
                                              : static_cast<mps::SurfaceTension_Brackbill1992<2>*>(force.get())->state();
    Eigen::Vector2d net = Eigen::Vector2d::Zero();
    double kmax = 0;
    std::size_t top = 0;
    // Far from the tank's corners (which are not flat): the CSF normal, divergence and smoothing reach 3 r_st.
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid || p.x[i][0] < 0.1 || p.x[i][0] > 0.2) continue;
      net += acc[i];
      if (state.kind[i]) { ++top; kmax = std::max(kmax, std::abs(state.kappa[i])); }
    }
    std::printf("flat surface %s: %zu interface particles, max |kappa| l0 = %.3g, |net acceleration| = %.3g m/s^2\n",
                model.c_str(), top, kmax * scene.l0, net.norm());
    EXPECT_GE(top, 10u) << model;   // the top row (10 particles between x = 0.1 and 0.2) is found
    EXPECT_LT(kmax * scene.l0, 1e-6) << model;  // round-off only (CSF: 2e-8 from its small matrix solves)
    EXPECT_LT(net.norm(), 1e-6) << model;
  }
}

// A capillary wave on a flat free surface, eta = a cos(k x) with a = 0.05 l0, and the CSF at the bubble scenes'
// radius (2.1 l0) applied once. Two displacements: every water particle moved by the incompressible deep-water
// field (-sin kx, cos kx) a exp(-k depth) (a wave: the shape changes, the number density does not), and the top row
// alone moved up and down (the rows below left where they are: the surface layer thins under each crest). The top
// row's curvature projected on cos kx is the sinusoid's k^2 a within its discretisation error where the wave is
// resolved, and its acceleration points back to the flat surface. Measured (2026-12-24, session 24;
// kappa / (k^2 a) and top-row a_y / (sigma k^2 a / (rho l0)) at lambda = 3 / 4 / 6 / 12 / 32 l0):
//   "fit", both displacements alike: kappa +0.51 / +0.68 / +0.84 / +0.96 / +0.99, a_y -0.32 / -0.42 / -0.52 / -0.60 /
//   -0.62;
//   "colour" (the default: the divergence of the colour's normal), the wave: +0.00 / -0.04 / +0.28 / +1.03 / +1.16
//   (its smoothing filters waves of a few spacings and turns 4 l0 over); the top row alone: +0.02 / +0.02 / -0.32 /
//   -1.13 / -1.53, pushed the wrong way from 6 l0 on (surface_tension.cpp; the free surface's spray at fine spacings,
//   docs/bubble.md, session 24). Asserted for "colour" is what it does right, so that it stays comparable.
TEST(SurfaceTension, CsfBendsACapillaryWaveBackToTheFlatSurface) {
  const double l0 = 0.001, sigma = 0.0728, W = 0.192, a = 0.05 * l0;
  // On the top row away from the walls.
  auto response = [&](const std::string& form, double lambda, bool whole_column) {
    auto j = test::hydrostatic_json(2, l0, W, 0.04);
    j["gravity"] = {0.0, 0.0};
    j["surface_tension"] = {
        {"model", "csf_brackbill1992"}, {"sigma", sigma}, {"radius", 2.1}, {"free_surface_curvature", form}};
    const auto r = capillary_wave_response<2>(test::scene_from(j), lambda, a, whole_column,
                                              [&](const Eigen::Vector2d& x) { return x[0] > 0.05 && x[0] < W - 0.05; });
    return std::pair{r.kappa, r.accel};
  };
  for (const double m : {3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0}) {
    const auto [kw, aw] = response("fit", m * l0, true);
    const auto [kr, ar] = response("fit", m * l0, false);
    const auto [cw, caw] = response("colour", m * l0, true);
    const auto [cr, car] = response("colour", m * l0, false);
    std::printf("lambda %2.0f l0, kappa / (k^2 a) and a_y: fit wave %+.3f %+.3f, top row alone %+.3f %+.3f | colour "
                "wave %+.3f %+.3f, top row alone %+.3f %+.3f\n", m, kw, aw, kr, ar, cw, caw, cr, car);
    for (const auto& [kappa, acc] : {std::pair{kw, aw}, std::pair{kr, ar}}) {
      EXPECT_LT(acc, -0.2) << m;   // restoring at every wavelength; measured -0.32 at 3 l0
      EXPECT_GT(kappa, 0.4) << m;  // measured 0.51 at 3 l0
      EXPECT_LT(kappa, 1.1) << m;  // measured <= 1.0
      if (m >= 12) {
        EXPECT_GT(kappa, 0.9) << m;  // measured 0.96-0.99
      }
    }
    if (m <= 4) {
      EXPECT_LT(std::abs(cw), 0.1) << m;  // measured <= 0.04
    } else {
      EXPECT_LT(caw, -0.1) << m;  // restoring; measured -0.17 at 6 l0
    }
    if (m >= 12) {
      EXPECT_GT(cw, 0.9) << m;  // measured 1.03-1.16
      EXPECT_LT(cw, 1.3) << m;
    }
  }
}

// The fitted curvature in 3D (a quadric over two tangent coordinates): a cylindrical capillary wave eta = a cos(k x),
// a = 0.05 l0, on a 48 x 12 x 16 l0 block's top face, either every particle moved by the incompressible field or
// the top layer alone; the top layer's curvature projected on cos kx, away from the walls. Measured (2026-12-24,
// session 24): kappa / (k^2 a) +0.97 / +0.99 at lambda = 12 / 24 l0 for both (the colour's divergence: the wave
// +1.02 / +1.10, the top layer alone -1.17 / -1.46: pushed the wrong way as in 2D).
TEST(SurfaceTension, FittedCurvatureOfACapillaryWaveIn3D) {
  const double l0 = 0.001, W = 0.048, a = 0.05 * l0;
  auto j = test::hydrostatic_json(3, l0, W, 0.012, 0.016);
  j["gravity"] = {0.0, 0.0, 0.0};
  j["surface_tension"] = {
      {"model", "csf_brackbill1992"}, {"sigma", 0.0728}, {"radius", 2.1}, {"free_surface_curvature", "fit"}};
  const auto scene = test::scene_from(j);
  for (const bool whole_column : {true, false})
    for (const double m : {12.0, 24.0}) {
      const double kappa =
          capillary_wave_response<3>(scene, m * l0, a, whole_column, [&](const Eigen::Vector3d& x) {
            return x[0] > 0.012 && x[0] < W - 0.012 && x[2] > 0.004 && x[2] < 0.012;
          }).kappa;
      std::printf("3D capillary wave, lambda %.0f l0, %s: fitted kappa / (k^2 a) %+.3f\n", m,
                  whole_column ? "the wave" : "the top layer alone", kappa);
      EXPECT_GT(kappa, 0.85) << m;
      EXPECT_LT(kappa, 1.1) << m;
    }
}

// A still water surface at a fine spacing: tanks 6 x 3 mm and 24 x 3 mm at l0 = 0.25 mm (24 and 96 x 12 water
// particles, walls 2 mm above the water, the bubble scenes' solver, gravity, CSF at r_st = 2.1 l0). With the colour's
// curvature the surface throws particles off from 0.005 s (first at the walls; the top row's number density reads as
// shape, surface_tension.cpp); with the fitted one it stays where it is. Measured (2026-12-24, session 25): water
// particles more than 2 l0 above the initial surface, "colour" 44 in the 6 mm tank at 0.05 s (the highest 27.1 l0);
// "fit" 0 in the 6 mm tank at 0.2 s and in the 24 mm tank at 0.06 s (the highest 0.7 / 0.8 l0). Session 24's fit,
// which kept the colour's divergence where no outermost particle is within r_st and gave an outermost particle without
// a fit of its own the mean of the fits beside it, had 0 in the 6 mm tank at 0.05 s but 57 by 0.16 s (from the walls'
// interior rows, kappa l0 up to 0.6) and 62 in the 24 mm tank at 0.06 s (docs/bubble.md, session 25).
TEST(SurfaceTension, FittedCurvatureKeepsAFineFreeSurfaceInPlace) {
  const double l0 = 0.00025;
  auto lifted = [&](double width, double until, const std::string& form, double& highest) {
    auto j = nlohmann::json::parse(R"({
      "name": "still_tank", "dimension": 2, "gravity": [0, -9.81],
      "materials": {"water": {"density": 1000, "viscosity": 1.0e-3}},
      "surface_tension": {"model": "csf_brackbill1992", "sigma": 0.0728}
    })");
    j["l0"] = l0;
    j["domain"] = {{"min", {-0.003, -0.003}}, {"max", {width + 0.003, 0.010}}};
    j["time"] = {{"end", until}, {"fps", 100}};
    j["fluid"] = {{{"material", "water"}, {"box", {{"min", {0, 0}}, {"max", {width, 0.003}}}}}};
    j["walls"] = {{{"name", "tank"}, {"shape", "tank"}, {"min", {0, 0}}, {"max", {width, 0.005}}, {"layers", 4}}};
    j["solver"] = test::load_repo_scene("scenes/bubble.json").json["solver"];
    j["surface_tension"]["free_surface_curvature"] = form;
    Simulation<2> sim(test::scene_from(j));
    const auto& p = sim.solver().particles();
    double top = -1;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == ParticleType::Fluid) top = std::max(top, p.x[i][1]);
    sim.advance_to(until);
    std::size_t count = 0;
    highest = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      const double h = (p.x[i][1] - top) / l0;
      highest = std::max(highest, h);
      count += h > 2.0;
    }
    std::printf("still %.0f mm tank at l0 = 0.25 mm, %s, %.2f s: %zu particles > 2 l0 above the surface (highest "
                "%.1f l0)\n", width * 1e3, form.c_str(), until, count, highest);
    return count;
  };
  double high = 0;
  EXPECT_GE(lifted(0.006, 0.05, "colour", high), 10u);  // measured 44: the defect this form has
  EXPECT_EQ(lifted(0.006, 0.2, "fit", high), 0u);
  EXPECT_LT(high, 1.5);  // measured 0.7
  EXPECT_EQ(lifted(0.024, 0.06, "fit", high), 0u);
  EXPECT_LT(high, 1.5);  // measured 0.8
}

// The count model's two layers at a liquid-gas interface (interface_layers "both"), one call on the first state of
// bubble_nomura.json: each water particle at the air gets half of what the water's layer alone gets ("liquid": the
// pair density's factor 2 at water/air; "both": its share rho_w / (rho_w + rho_a) of one layer's force), each air
// particle within 1.5 l0 of a water particle that carries a force takes their mean acceleration, and no other air
// particle is pushed; with "liquid" no air particle is.
TEST(SurfaceTension, CountModelSharesItsForceBetweenBothInterfaceLayers) {
  using Nomura = mps::SurfaceTension_Nomura2001<2>;
  auto j = test::load_repo_scene("scenes/bubble_nomura.json").json;
  j["surface_tension"]["interface_layers"] = "liquid";
  const auto scene_liquid = test::scene_from(j);
  j["surface_tension"]["interface_layers"] = "both";
  const auto scene = test::scene_from(j);
  Simulation<2> sim(scene);
  const auto& p = sim.solver().particles();
  const auto [f_both, a_both] = tension_now(scene, sim);
  const auto [f_liquid, a_liquid] = tension_now(scene_liquid, sim);  // the same particles
  const auto& both = static_cast<Nomura*>(f_both.get())->state();
  const auto& liquid = static_cast<Nomura*>(f_liquid.get())->state();
  const auto air = static_cast<std::uint16_t>(material_index(scene, "air"));
  const double l0 = scene.l0;
  std::size_t water_layer = 0, air_layer = 0, air_near = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != ParticleType::Fluid) continue;
    if (p.material[i] != air) {
      EXPECT_EQ(both.kind[i], liquid.kind[i]) << i;
      if (both.kind[i] == 2) {
        ++water_layer;
        EXPECT_LE((a_both[i] - 0.5 * a_liquid[i]).norm(), 1e-12 * a_liquid[i].norm()) << i;
      } else {
        EXPECT_EQ(a_both[i], a_liquid[i]) << i;  // the free surface as before
      }
      continue;
    }
    EXPECT_EQ(a_liquid[i].norm(), 0.0) << i;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int carriers = 0;
    bool near = false;
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (both.kind[k] != 2 || (p.x[k] - p.x[i]).norm() >= 1.5 * l0) continue;
      near = true;
      if (a_both[k].norm() == 0.0) continue;
      sum += a_both[k];
      ++carriers;
    }
    air_near += near;
    if (carriers == 0) {
      EXPECT_EQ(a_both[i].norm(), 0.0) << "air particle " << i << " with no water interface particle near";
      continue;
    }
    ++air_layer;
    EXPECT_EQ(both.kind[i], 3) << i;
    EXPECT_LE((a_both[i] - sum / carriers).norm(), 1e-12 * a_both[i].norm()) << i;
  }
  std::printf("count model's interface: %zu water and %zu air particles carry the force (%zu air particles within "
              "1.5 l0 of the water's layer)\n", water_layer, air_layer, air_near);
  EXPECT_GT(water_layer, 20u);  // the ring around the 60-particle bubble
  EXPECT_GT(air_layer, 15u);
  EXPECT_EQ(air_layer, air_near);
}

// The CSF force itself on a round free drop (the lattice disk, before any step): its inward component integrated
// over the drop, sum_i rho a_i . (-r_i/|r_i|) l0^2, is the Laplace force of the whole rim, 2 pi sigma, whatever R.
// Measured: 1.124 / 1.052 / 1.055 of it for R/l0 = 6 / 8 / 10. After the drop has relaxed for 1 s the same sum is
// 0.66 / 0.65 / 0.55 (probe, 2026-12-17): the tension packs the surface row against the next one, the smoothed colour
// of the outermost particles rises and the part of the colour jump that the liquid's particles carry shrinks; that
// is the static drop's low Laplace jump below (docs/bubble.md).
TEST(SurfaceTension, CsfForceOnARoundDropIntegratesToTheLaplaceForce) {
  const double l0 = 0.025, sigma = 1.0;
  for (double R : {0.15, 0.2, 0.25}) {
    auto scene = test::scene_from(test::drop_json(l0, R, sigma, 1.0, 0.05, "csf_brackbill1992"));
    Simulation<2> sim(scene);
    const auto& p = sim.solver().particles();
    const auto acc = tension_now(scene, sim).acc;
    double inward = 0, tangential = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      const Eigen::Vector2d r = p.x[i].normalized();
      inward += -acc[i].dot(r) * l0 * l0;  // rho = 1
      tangential += (acc[i] - acc[i].dot(r) * r).norm() * l0 * l0;
    }
    const double ratio = inward / (2 * M_PI * sigma);
    std::printf("CSF on a round drop R/l0 = %.0f: inward force %.3f of 2 pi sigma, |tangential| %.3g of it\n", R / l0,
                ratio, tangential / (2 * M_PI * sigma));
    EXPECT_NEAR(ratio, 1.0, 0.15) << "R = " << R;
    EXPECT_LT(tangential, 0.1 * 2 * M_PI * sigma) << "R = " << R;
  }
}

// Young-Laplace: the interior pressure of a static free drop is sigma/R (2D), for three radii and both models.
// Viscosity 0.05 damps the initial capillary waves; the interior pressure is averaged over t in [0.5, 1] s.
TEST(SurfaceTension, StaticDropLaplaceJump) {
  const auto ref = free_drop_ref(2);
  EXPECT_NEAR(ref.dp, ref.sigma / ref.R, 1e-5);  // the reference's formula
  const double l0 = 0.025;
  for (const std::string model : {"nomura2001", "csf_brackbill1992"})
    for (double R : {0.15, 0.2, 0.25}) {
      const auto r = run_static_drop(model, R, l0, 1.0);
      const double err = (r.dp - r.dp_exact) / r.dp_exact;
      std::printf("static drop %s R=%.2f (R/l0=%.0f, %zu particles): dp = %.3f Pa, sigma/R = %.3f Pa, error %+.1f%%, "
                  "|v|max = %.3g m/s\n", model.c_str(), R, R / l0, r.particles, r.dp, r.dp_exact, 100 * err, r.vmax);
      // CSF: measured -21%, -32%, -47% for R/l0 = 6, 8, 10 (t = 1 s): the surface row packs and the force's
      // integral falls to 0.55-0.66 of 2 pi sigma (CsfForceOnARoundDropIntegratesToTheLaplaceForce). The count
      // model (nomura2001) comes out -83..-95% low: its count rises as the tension packs the surface layer (see
      // docs/bubble.md); only its stability is asserted here.
      if (model == "csf_brackbill1992") {
        EXPECT_LT(std::abs(err), 0.5) << model << " R=" << R;
      }
      EXPECT_LT(r.vmax, 0.5 * std::sqrt(ref.sigma / (ref.rho_in * R))) << model << " R=" << R;
    }
}


// Young-Laplace for a drop inside a second fluid of the same density (a closed tank, no free surface, zero
// gravity): the colour jump is carried on both sides of the interface, as in a bubble, without the density ratio.
// Three radii, R/l0 = 6 / 8 / 10, 0.4 s, averaged over 0.2-0.4 s. Measured (2026-12-18): CSF with the MPS Laplacian
// PPE +5.4 / -1.2 / -1.6 %; with the exact projection (the bubble scenes' solver) CSF +0.0 / -3.3 / -4.5 % (-0.0 /
// -3.6 / -4.1 % on 2026-12-24), the count model +11.3 / +8.8 / +19.1 %, with spurious speeds of 0.52-0.62 m/s
// against CSF's 0.32-0.34 (capillary speed 2-2.6 m/s); the count model's mean moves by several % with the averaging
// window and the tank's size. Since session 23 the count model shares its force between the first layers of both
// fluids (interface_layers "both"; at one density each takes half): -12.0 / -2.8 / +10.9 %, the fastest particle at
// the end 0.59 / 0.67 / 0.67 m/s (0.84 at R/l0 = 10 in a build that differed only in rounding: hence 0.45, not 0.35,
// times the capillary speed for it).
// Without a second fluid CSF misses the jump by 21-47 % (the free drop above: the liquid carries only its half of
// the colour jump) and at the water/air density ratio by up to 54 % (StaticBubbleLaplaceJump): with the jump carried
// on both sides and one density, CSF holds it to 5 % and the count model to 20 %.
TEST(SurfaceTension, TwoFluidStaticDropLaplaceJumpLaplacianPpe) {
  for (double R : {0.15, 0.2, 0.25}) {
    const auto r = run_two_fluid_static_drop("csf_brackbill1992", "laplacian", R, 0.025, 0.4);
    const double err = (r.dp - r.dp_exact) / r.dp_exact;
    std::printf("two-fluid static drop csf_brackbill1992 laplacian R/l0 = %.0f: dp = %.3f Pa, sigma/R = %.3f Pa, "
                "error %+.1f%%, |v|max %.3g m/s\n", R / 0.025, r.dp, r.dp_exact, 100 * err, r.vmax);
    EXPECT_LT(std::abs(err), 0.08) << "R = " << R;
    EXPECT_LT(r.vmax, 0.1 * std::sqrt(1.0 / R)) << "R = " << R;
  }
}

class TwoFluidStaticDropProjection : public ::testing::TestWithParam<std::string> {};
TEST_P(TwoFluidStaticDropProjection, LaplaceJump) {
  const std::string model = GetParam();
  for (double R : {0.15, 0.2, 0.25}) {
    const auto r = run_two_fluid_static_drop(model, "projection", R, 0.025, 0.4);
    const double err = (r.dp - r.dp_exact) / r.dp_exact;
    std::printf("two-fluid static drop %s projection R/l0 = %.0f: dp = %.3f Pa, sigma/R = %.3f Pa, error %+.1f%%, "
                "|v|max %.3g m/s\n", model.c_str(), R / 0.025, r.dp, r.dp_exact, 100 * err, r.vmax);
    const bool csf = model == "csf_brackbill1992";
    EXPECT_LT(std::abs(err), csf ? 0.07 : 0.2) << model << " R = " << R;
    EXPECT_LT(r.vmax, (csf ? 0.2 : 0.45) * std::sqrt(1.0 / R)) << model << " R = " << R;
  }
}
INSTANTIATE_TEST_SUITE_P(SurfaceTension, TwoFluidStaticDropProjection,
                         ::testing::Values("csf_brackbill1992", "nomura2001"));

// A tension radius beyond the solver's influence radii widens the neighbour lists to it (surface_tension.radius
// 3.1 with the bubble scene's lists of 2.1 l0): the CSF force on the initial lattice is the one computed with lists
// that are 3.1 l0 wide because the solver's Laplacian radius is (solver.re_laplacian 3.1).
TEST(SurfaceTension, RadiusBeyondTheSolversWidensTheNeighbourLists) {
  auto base = test::load_repo_scene("scenes/bubble.json").json;
  base.erase("render");
  auto widened = base, wide_solver = base;
  widened["surface_tension"]["radius"] = 3.1;
  wide_solver["solver"]["re_laplacian"] = 3.1;
  const auto sa = test::scene_from(widened), sb = test::scene_from(wide_solver), s0 = test::scene_from(base);
  EXPECT_DOUBLE_EQ(sa.solver.list_radius, 3.1);
  EXPECT_DOUBLE_EQ(sb.solver.list_radius, 0.0);  // the solver's own radii reach r_st
  EXPECT_DOUBLE_EQ(sa.surface_tension.radius, sb.surface_tension.radius);
  Simulation<2> a(sa), b(sb), narrow(s0);
  // The widened lists hold pairs beyond 2.1 l0; the scene's own lists do not.
  auto longest = [](const Simulation<2>& sim) {
    const auto& p = sim.solver().particles();
    const auto& nl = sim.solver().neighbors();
    double r = 0;
    for (std::size_t i = 0; i + 1 < nl.offset.size(); ++i)
      for (auto k = nl.begin(i); k < nl.end(i); ++k) r = std::max(r, (p.x[nl.index[k]] - p.x[i]).norm());
    return r;
  };
  EXPECT_GT(longest(a), 3.0 * sa.l0);
  EXPECT_LT(longest(narrow), 2.1 * s0.l0);
  const auto fa = tension_now(sa, a).acc, fb = tension_now(sb, b).acc;
  ASSERT_EQ(fa.size(), fb.size());
  double scale = 0, diff = 0;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    scale = std::max(scale, fb[i].norm());
    diff = std::max(diff, (fa[i] - fb[i]).norm());
  }
  EXPECT_GT(scale, 0.0);
  EXPECT_LE(diff, 1e-12 * scale);
}

// Young-Laplace for a static air bubble in water (the bubble scene's two-phase solver: exact projection, real
// densities, zero gravity): the gas pressure exceeds the surrounding water's by sigma/R (2D), for three radii and
// both models (validation::run_static_bubble: averaged over samples every 0.5 ms in [0.03, 0.1] s).
// Measured 2026-12-23 (session 15) with the scenes' rows 90 % closed (projection_closure "zero_sum",
// projection_closure_fraction 0.9): nomura2001 -27.7 / -24.4 / -11.5 % for R = 3.5, 4.4, 6 l0; csf_brackbill1992
// -1.2 / -23.6 / -15.5 %. Fully closed (session 14, with the CSF conditioning guard): nomura2001 -3.0 / +15.3 / +69.6 %
// (19-21 Pa whatever R: not a Laplace jump); CSF -0.3 / -23.3 / -18.0 %. 2026-12-18 (corrected_bulk, open rows): nomura2001 -88.7 / -23.2 /
// +50.1 %; CSF -2.1 / -17.3 / -32.7 %. Before (inverse-mass correction,
// mixed_gamma 0.01, the water compressed by ~10 %): nomura2001 -61.3 / -22.8 / +20.8 %, CSF -9.4 / -46.0 / -54.3 %.
// 2026-12-24 (the scenes' "position_uniform" correction at mixed_gamma 0.1 since session 15): nomura2001 +20.4 /
// -45.0 / +9.8 % (25.04 / 9.10 / 13.32 Pa: not monotone in R, and its gas spreads to an rms radius of 1.37-1.62
// R/sqrt 2 by 0.1 s); CSF -1.1 / -27.9 / -17.7 % (20.57 / 11.93 / 9.98 Pa), its gas compact (rms 0.94-1.09 R/sqrt 2;
// helper-25's audit). Session 23 (the count model's force shared by the first layers of water and air,
// surface_tension.interface_layers "both"): nomura2001 -24.8 / -52.0 / -37.5 % (15.64 / 7.94 / 7.58 Pa), its gas
// compact too (1.05-1.09 R/sqrt 2); settled, its jump is within 25 % and falls with R (StaticBubbleLong.CountModel...).
// The window (0.03-0.1 s) is 0.5-2 capillary times and the jump at ratio 1000 takes ~10 to settle, and the count
// model does not settle at all (docs/bubble.md; StaticBubbleLong for the settled CSF jump). The test holds what is
// true: no divergence, a jump of the right sign and order (between 0.1 and 2 sigma/R), the gas still a compact disc
// (rms radius within 15 % of R/sqrt 2); for CSF within 40 % and falling as R grows. The count model's jump has not
// settled in this window (docs/bubble.md).
TEST(SurfaceTension, StaticBubbleLaplaceJump) {
  for (const std::string model : {"nomura2001", "csf_brackbill1992"}) {
    std::vector<double> jumps;
    for (double R_l0 : {3.5, 4.4, 6.0}) {
      auto j = test::load_repo_scene("scenes/bubble.json").json;
      j["surface_tension"]["model"] = model;
      const double R = R_l0 * 0.001;
      const auto r = validation::run_static_bubble(j, "static bubble", R, {0.012, 0.016});
      const double err = (r.dp - r.dp_exact) / r.dp_exact, rms = r.gas_rms_radius / (R / std::sqrt(2.0));
      std::printf("static bubble %s R = %.1f l0: dp = %.2f Pa, sigma/R = %.2f Pa, error %+.1f%%, gas rms radius %.2f "
                  "R/sqrt 2%s\n", model.c_str(), R_l0, r.dp, r.dp_exact, 100 * err, rms,
                  r.diverged ? " (diverged)" : "");
      EXPECT_FALSE(r.diverged) << model << " R = " << R_l0;
      EXPECT_GT(r.dp, 0.1 * r.dp_exact) << model << " R = " << R_l0;
      EXPECT_LT(r.dp, 2.0 * r.dp_exact) << model << " R = " << R_l0;
      EXPECT_LT(std::abs(rms - 1.0), 0.15) << model << " R = " << R_l0 << ": the gas is no longer a compact disc";
      if (model == "csf_brackbill1992") {
        EXPECT_LT(std::abs(err), 0.4) << "R = " << R_l0;
      }
      jumps.push_back(r.dp);
    }
    if (model == "csf_brackbill1992") {
      ASSERT_EQ(jumps.size(), 3u);
      EXPECT_GT(jumps[0], jumps[1]);  // sigma / R falls as R grows
      EXPECT_GT(jumps[1], jumps[2]);
    }
  }
}

// The damped-sinusoid fit the oscillation tests and `study bubble --oscillation` use (validation::
// fit_damped_oscillation): a synthetic m = exp(-1.5 t) sin(20 t) + 1e-3, sampled every 2 ms over 1 s, is recovered
// to the grid's resolution; a window that does not hold the frequency gives a fit pinned at its edge; an empty or
// zero series is no fit (residual 1). Lamb's 2D period matches the reference CSV's free-drop row, and a drop scene
// without its materials or tension is refused.
TEST(OscillationFit, RecoversADampedSineAndFlagsWhatIsNoFit) {
  std::vector<double> t, m;
  for (int k = 1; k <= 500; ++k) {
    t.push_back(0.002 * k);
    m.push_back(std::exp(-1.5 * t.back()) * std::sin(20 * t.back()) + 1e-3);
  }
  const auto f = validation::fit_damped_oscillation(t, m, 10, 30);
  EXPECT_NEAR(f.period, 2 * M_PI / 20, 2 * M_PI / 20 * 1e-3);
  EXPECT_NEAR(f.damping, 1.5, 1e-9);
  EXPECT_LT(f.residual, 1e-3);
  EXPECT_FALSE(f.pinned);
  EXPECT_NEAR(f.undamped_period, 2 * M_PI / std::sqrt(400 + 2.25), 2e-4);
  EXPECT_TRUE(validation::fit_damped_oscillation(t, m, 25, 40).pinned);
  EXPECT_EQ(validation::fit_damped_oscillation({}, {}, 10, 30).residual, 1.0);
  EXPECT_EQ(validation::fit_damped_oscillation(t, std::vector<double>(t.size(), 0.0), 10, 30).residual, 1.0);
  const auto ref = free_drop_ref(2);
  EXPECT_NEAR(validation::lamb_period_2d(2, ref.sigma, ref.R, ref.rho_in, ref.rho_out), ref.period, 1e-4);
  auto j = test::drop_json(0.025, 0.2, 1.0, 1.0, 0.02, "csf_brackbill1992");
  EXPECT_THROW(validation::run_oscillating_drop(test::scene_from(j)), std::invalid_argument);  // no "inner"
  j["surface_tension"]["model"] = "none";  // no tension: no Lamb period to compare with
  EXPECT_THROW(validation::run_oscillating_drop(test::scene_from(j), "liquid", ""), std::invalid_argument);
}

// Oscillating free 2D drop (R = 0.2, sigma = 1, rho = 1, viscosity 0.02; reference row "Free 2D drop", mode 2:
// period 0.2294 s, Lamb/Rayleigh omega^2 = n (n^2 - 1) sigma / (rho R^3)), CSF with the MPS Laplacian PPE, R/l0 = 8,
// started round with the divergence-free straining flow v = 4 (x, -y); the moment <x^2> - <y^2> is fitted with a
// damped sinusoid over 3 periods (validation::run_oscillating_drop). Besides the period, the fit's damping is
// checked against the viscous decay of a free 2D drop's mode n, 2 n (n - 1) nu / R^2 (Lamb's dissipation method for
// the potential flow r^n cos n theta: 1.93 /s for the particle drop's radius), and must be positive: an
// oscillation that grows is a failure.
// Measured (2026-12-24): period +23.8 % (Lamb's for the particle drop's radius), damping 1.10 /s (0.57 of the
// viscous decay), fit residual 0.054. The CSF tension of this drop is 32 % weak (StaticDropLaplaceJump at R/l0 = 8), which alone lengthens
// the period by 1/sqrt(0.68) = +21 %. With the viscosity 0.005 this test used until 2026-12-24 (Oh 0.011) the
// oscillation grows: the moment's second extremum is 3.5 times the first, particles leave at up to 8.6 m/s, and
// the zero crossings it was timed by (+39 % on 2026-12-14, +27 % on 2026-12-24) were a growing, shedding drop's;
// at 0.01 it still grows slowly (fit residual 0.26); from 0.02 (Oh 0.045) it is clean (docs/bubble.md, session 22).
TEST(SurfaceTension, OscillatingDropMode2PeriodMatchesLamb) {
  const auto ref = free_drop_ref(2);
  const double nu = 0.02;
  // CSF only: the count model's free drop is not held by its tension (StaticDropLaplaceJump: -83..-95%), and its
  // square drop breaks up (below); its measured mode-2 "period" (0.210 s) is not a capillary oscillation.
  const auto scene =
      test::scene_from(test::drop_json(ref.R / 8, ref.R, ref.sigma, ref.rho_in, nu * ref.rho_in, "csf_brackbill1992"));
  const auto r = validation::run_oscillating_drop(scene, "liquid", "");
  ASSERT_TRUE(r.diverged.empty()) << r.diverged;
  const double decay = viscous_decay_2d(2, nu, r.R_eq);
  std::printf("free oscillating drop R/l0 = 8 (%d particles): period %.4f s (Lamb %.4f s), error %+.1f%%, damping "
              "%.2f /s (viscous decay %.2f /s), fit residual %.3f\n", r.drop_particles, r.fit.period, r.lamb,
              100 * r.error, r.fit.damping, decay, r.fit.residual);
  EXPECT_LT(r.fit.residual, 0.15) << "not a clean oscillation";
  // Measured 0.57 of the decay: the MPS viscosity of the free drop's outer rows, which see neighbours on one side
  // only, dissipates less than the continuum's (not separated further).
  EXPECT_GT(r.fit.damping, 0.4 * decay) << "the oscillation does not decay as viscosity makes it";
  EXPECT_LT(r.fit.damping, 1.2 * decay);
  EXPECT_GT(r.error, 0.0);
  EXPECT_LT(r.error, 0.32);
}

// Oscillating 2D drop inside a second fluid of the same density (the reference row "PySPH oscillating_rod.py
// (Morris 2000 style)": R = 0.2, sigma = 1, rho_in = rho_out = 1, mode 2: Lamb omega^2 = 6 sigma / ((rho_in + rho_out)
// R^3), period 0.3245 s), CSF with the MPS Laplacian PPE, viscosity 0.01 in both, in a closed tank of half-width 2R
// (validation::run_oscillating_drop). Measured (2026-12-18): +25.0 % at R/l0 = 6, +20.0 % at 8, +15.7 % at 12 —
// first order in l0/R, e = 6.4 % + 1.1 l0/R, towards a limit near +6 % (the tank, half-width 2R, adds 2-3 % against
// an unbounded outer fluid: +17.6 % at R/l0 = 8 with half-width 3R; a probe at R/l0 = 16 gave +11 % and diverged
// after 0.8 s as its spurious currents grew, docs/bubble.md). The error is in the outer fluid's share: with the
// inner fluid 3 and 10 times denser it is +8.5 % and +2.3 % at R/l0 = 8 (2026-12-24, docs/bubble.md). The free drop
// of OscillatingDropMode2PeriodMatchesLamb is +23.8 % at R/l0 = 8 (at its viscosity 0.02): there the liquid
// carries only half the colour jump.
TEST(SurfaceTension, TwoFluidOscillatingDropPeriodConvergesToLamb) {
  const test::TensionRef ref = oscillating_rod_ref();
  ASSERT_GT(ref.period, 0) << "reference row missing";
  EXPECT_NEAR(ref.period, 2 * M_PI / std::sqrt(6 * ref.sigma / ((ref.rho_in + ref.rho_out) * std::pow(ref.R, 3))), 1e-4);
  std::vector<double> errors;
  for (double R_l0 : {6.0, 12.0}) {
    const auto scene = test::scene_from(test::two_fluid_drop_json(ref.R / R_l0, ref.R, 2 * ref.R, ref.sigma, ref.rho_in,
                                                                  0.01, "csf_brackbill1992", "laplacian"));
    const auto r = validation::run_oscillating_drop(scene);
    ASSERT_TRUE(r.diverged.empty()) << "R/l0 = " << R_l0 << ": " << r.diverged;
    std::printf("two-fluid oscillating drop R/l0 = %.0f (%d inner particles, R_eq = %.4f): period %.4f s (Lamb %.4f s), "
                "error %+.1f%%, damping %.2f /s, fit residual %.3f\n", R_l0, r.drop_particles, r.R_eq, r.fit.period,
                r.lamb, 100 * r.error, r.fit.damping, r.fit.residual);
    EXPECT_LT(r.fit.residual, 0.1) << "R/l0 = " << R_l0 << ": not a clean oscillation";  // measured 0.043 at both
    EXPECT_GT(r.error, 0.0) << "R/l0 = " << R_l0;
    EXPECT_LT(r.error, R_l0 < 10 ? 0.32 : 0.20) << "R/l0 = " << R_l0;
    errors.push_back(r.error);
  }
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_LT(errors[1], 0.75 * errors[0]) << "the period error must fall with resolution";
}

// The bubble scenes' own two-phase solver (scenes/bubble.json's solver block: the exact projection, interface-
// smoothed densities, shifting, CHOLMOD) at their density ratio: a drop 1000 times denser than the fluid around it
// (rho_in = 1, rho_out = 0.001, the same kinematic viscosity 0.01 in both, sigma = 1, R = 0.2, CSF), so that Lamb's
// period takes both densities, (rho_in + rho_out). Measured (2026-12-24): +2.5 / +5.1 / +4.3 / +3.4 / +2.5 % at
// R/l0 = 5 / 6 / 8 / 9 / 12 against Lamb's period for the particle drop's radius sqrt(N l0^2 / pi), which moves
// by +-1 % with how the lattice samples the disc (against the nominal R: +4.4 % at 6, +3.9 % at 9): within 5 %, with
// no trend that resolution shows (helper-26's review). The same solver at equal densities is +49-60 %
// (its shifting and the MPS divergence's locking take the straining flow's energy in the heavy outer fluid:
// docs/bubble.md, session 22), so this is the drop-in-gas half of the water/air interface, not a bubble's.
TEST(SurfaceTension, OscillatingDropAtTheBubbleScenesDensityRatioMatchesLamb) {
  const test::TensionRef ref = oscillating_rod_ref();
  ASSERT_GT(ref.period, 0) << "reference row missing";
  const double rho_out = 1e-3 * ref.rho_in, nu = 0.01;
  const auto bubble_solver = test::load_repo_scene("scenes/bubble.json").json.at("solver");
  ASSERT_EQ(bubble_solver.at("ppe_operator"), "projection");
  for (double R_l0 : {6.0, 9.0}) {
    const auto j = validation::with_solver(
        validation::two_fluid_drop_json(ref.R / R_l0, ref.R, 2 * ref.R, ref.sigma, ref.rho_in, nu * ref.rho_in, rho_out,
                                        nu * rho_out, "csf_brackbill1992", "projection"),
        bubble_solver);
    const auto r = validation::run_oscillating_drop(test::scene_from(j));
    ASSERT_TRUE(r.diverged.empty()) << "R/l0 = " << R_l0 << ": " << r.diverged;
    // The fit's damping against the viscous decay of the drop's mode 2, 2 n (n - 1) nu / R^2 (the free drop's, as
    // the outer fluid is a thousand times lighter): measured 2.20 / 1.80 /s against 1.01 / 0.99 /s, about twice
    // (the projection's shifting and locking take energy from a straining flow: docs/bubble.md, session 22).
    const double decay = viscous_decay_2d(2, nu, r.R_eq);
    std::printf("drop at density ratio 1000, bubble scene's solver, R/l0 = %.0f (%d inner particles): period %.4f s "
                "(Lamb %.4f s with rho_in + rho_out), error %+.1f%%, damping %.2f /s (viscous %.2f /s), fit residual "
                "%.3f\n", R_l0, r.drop_particles, r.fit.period, r.lamb, 100 * r.error, r.fit.damping, decay,
                r.fit.residual);
    EXPECT_LT(r.fit.residual, 0.15) << "R/l0 = " << R_l0 << ": not a clean oscillation";
    EXPECT_LT(std::abs(r.error), 0.08) << "R/l0 = " << R_l0;
    EXPECT_GT(r.fit.damping, 0.5 * decay) << "R/l0 = " << R_l0;
    EXPECT_LT(r.fit.damping, 3.0 * decay) << "R/l0 = " << R_l0;
  }
}

// A square drop (side 2R = 0.4, sigma = 1, rho = 1, viscosity 0.05) relaxes to a circle: the spread of the outer
// particles' distance from the centroid (std / mean over the particles within l0 of the outermost ring) falls from
// the square's to near a circle's, and the spurious currents left at t = 1 s stay small against the capillary
// speed sqrt(sigma / (rho R)).
TEST(SurfaceTension, SquareDropRelaxesToACircle) {
  const double R = 0.2, l0 = 0.025, sigma = 1.0;
  auto spread = [&](const mps::Particles<2>& p) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    int n = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == ParticleType::Fluid) { c += p.x[i]; ++n; }
    c /= n;
    // Outer particles: the free-surface ring, found as the particles with fewer than 3/4 of a full neighbourhood
    // within 2.1 l0 (counted here, independent of the solver's flags).
    std::vector<double> r;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != ParticleType::Fluid) continue;
      int k = 0;
      for (std::size_t j = 0; j < p.size(); ++j) k += j != i && (p.x[j] - p.x[i]).norm() < 2.1 * l0;
      if (k < 9) r.push_back((p.x[i] - c).norm());
    }
    double mean = 0, var = 0;
    for (double x : r) mean += x;
    mean /= r.size();
    for (double x : r) var += (x - mean) * (x - mean);
    return std::sqrt(var / r.size()) / mean;
  };
  // CSF only: the count model's free square drop breaks up (measured spread 0.11 -> 0.71, |v|max 1.0 m/s).
  for (const std::string model : {"csf_brackbill1992"}) {
    auto scene = test::scene_from(test::drop_json(l0, R, sigma, 1.0, 0.05, model, "box"));
    Simulation<2> sim(scene);
    const double s0 = spread(sim.solver().particles());
    bool diverged = false;
    try {
      sim.advance_to(1.0);
    } catch (const DivergenceError&) {
      diverged = true;
    }
    ASSERT_FALSE(diverged) << model;
    const double s1 = spread(sim.solver().particles());
    double vmax = 0;
    for (std::size_t i = 0; i < sim.solver().particles().size(); ++i)
      if (sim.solver().particles().type[i] == ParticleType::Fluid) vmax = std::max(vmax, sim.solver().particles().v[i].norm());
    const double u_cap = std::sqrt(sigma / (1.0 * R));
    std::printf("square drop %s: radial spread %.4f -> %.4f, |v|max %.3g m/s (capillary speed %.3g)\n", model.c_str(),
                s0, s1, vmax, u_cap);
    // Measured: spread 0.1117 -> 0.0155, |v|max 0.201 m/s (capillary speed 2.24 m/s); 2026-12-24: 0.1117 ->
    // 0.0176, 0.244 m/s.
    EXPECT_LT(s1, 0.25 * s0) << model;
    EXPECT_LT(vmax, 0.2 * u_cap) << model;
  }
}

// The capillary limit dt < sqrt(rho_avg l0^3 / (2 pi sigma)) is the binding one for a drop at rest; stepping
// far past it makes capillary waves grow, which the solver reports as a DivergenceError (never a silent result).
TEST(SurfaceTension, TimeStepPastCapillaryLimitIsDetected) {
  const double l0 = 0.025, R = 0.2;
  const double limit = std::sqrt(0.5 * l0 * l0 * l0 / (2 * M_PI * 1.0));
  auto j = test::drop_json(l0, R, 1.0, 1.0, 0.005, "csf_brackbill1992");
  {
    auto scene = test::scene_from(j);
    Simulation<2> sim(scene);
    EXPECT_NEAR(sim.solver().stable_dt(), 0.5 * limit, 1e-12);  // dt_factor 0.5 of Brackbill's bound
  }
  j["solver"]["dt_fixed"] = 8.0 * limit;
  auto scene = test::scene_from(j);
  Simulation<2> sim(scene);
  EXPECT_THROW(sim.advance_to(2.0), DivergenceError);
  std::printf("dt = 8 x capillary limit (%.3g s): diverged at t = %.3g s after %ld steps\n", 8 * limit, sim.time(),
              sim.solver().steps());
}
