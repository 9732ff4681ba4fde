#include "sim/validation/oscillation.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

#include "sim/simulation.h"
#include "sim/util/error.h"

namespace mpsfx::validation {

double lamb_period_2d(int n, double sigma, double R, double rho_in, double rho_out) {
  const double w2 = (double(n) * n * n - n) * sigma / ((rho_in + rho_out) * R * R * R);
  return 2 * std::numbers::pi / std::sqrt(w2);
}

DampedFit fit_damped_oscillation(const std::vector<double>& t, const std::vector<double>& m, double w_lo,
                                 double w_hi) {
  constexpr int kW = 1500, kG = 200;
  DampedFit best;
  double signal = 0;
  for (double v : m) signal += v * v;
  if (t.empty() || t.size() != m.size() || !(signal > 0)) return best;
  const std::size_t n = t.size();
  // exp(-g t) for every g of the grid once; sin and cos once per w.
  std::vector<double> decay((kG + 1) * n), sn(n), cs(n);
  for (int ig = 0; ig <= kG; ++ig)
    for (std::size_t k = 0; k < n; ++k) decay[ig * n + k] = std::exp(-0.05 * ig * t[k]);
  double best_r = std::numeric_limits<double>::max();
  int best_w = -1;
  for (int iw = 0; iw <= kW; ++iw) {
    const double w = w_lo + (w_hi - w_lo) * iw / double(kW);
    for (std::size_t k = 0; k < n; ++k) {
      sn[k] = std::sin(w * t[k]);
      cs[k] = std::cos(w * t[k]);
    }
    for (int ig = 0; ig <= kG; ++ig) {
      const double* e = &decay[ig * n];
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < n; ++k) {
        const Eigen::Vector3d f(e[k] * sn[k], e[k] * cs[k], 1.0);
        A += f * f.transpose();
        b += f * m[k];
      }
      const Eigen::Vector3d c = A.ldlt().solve(b);
      double r = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double f = e[k] * (c[0] * sn[k] + c[1] * cs[k]) + c[2];
        r += (f - m[k]) * (f - m[k]);
      }
      if (r < best_r) {
        best_r = r;
        best_w = iw;
        const double g = 0.05 * ig;
        best = {2 * std::numbers::pi / w, g, std::sqrt(r / signal), 2 * std::numbers::pi / std::sqrt(w * w + g * g),
                false};
      }
    }
  }
  best.pinned = best_w == 0 || best_w == kW;
  return best;
}

double mode2_moment(const mps::Particles<2>& p, int material) {
  auto in = [&](std::size_t i) {
    return p.type[i] == ParticleType::Fluid && (material < 0 || p.material[i] == material);
  };
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (in(i)) {
      c += p.x[i];
      ++n;
    }
  if (n == 0) return 0.0;
  c /= n;
  double m = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (in(i)) {
      const Eigen::Vector2d d = p.x[i] - c;
      m += d.x() * d.x() - d.y() * d.y();
    }
  return m / n;
}

nlohmann::json two_fluid_drop_json(double l0, double R, double L, double sigma, double rho_in, double mu_in,
                                   double rho_out, double mu_out, const std::string& model, const std::string& ppe) {
  using nlohmann::json;
  const double u_cap = std::sqrt(sigma / (rho_in * R));
  json solver = {{"pressure_source", "mixed"}, {"re_laplacian", 3.1}, {"max_velocity", 50.0 * u_cap},
                 {"velocity_scale", u_cap}, {"ppe_operator", ppe}};
  if (ppe == "projection") {
    solver["shifting"] = 0.1;
    solver["projection_density"] = "position";
    solver["linear_solver"] = "cholmod";
  }
  return json{{"name", "two_fluid_drop"},
              {"dimension", 2},
              {"l0", l0},
              {"gravity", {0.0, 0.0}},
              {"domain", {{"min", {-1.5 * L, -1.5 * L}}, {"max", {1.5 * L, 1.5 * L}}}},
              {"time", {{"end", 1.0}, {"fps", 10}}},
              {"materials", {{"outer", {{"density", rho_out}, {"viscosity", mu_out}}},
                             {"inner", {{"density", rho_in}, {"viscosity", mu_in}}}}},
              {"fluid",
               json::array({json{{"material", "outer"}, {"box", {{"min", {-L, -L}}, {"max", {L, L}}}}},
                            json{{"material", "inner"}, {"sphere", {{"center", {0.0, 0.0}}, {"radius", R}}}}})},
              {"walls", json::array({json{{"name", "box"}, {"shape", "tank"}, {"min", {-L, -L}}, {"max", {L, L}},
                                          {"open_top", false}}})},
              {"solver", solver},
              {"surface_tension", {{"model", model}, {"sigma", sigma}, {"liquid", "outer"}}}};
}

nlohmann::json with_solver(nlohmann::json drop, const nlohmann::json& solver) {
  nlohmann::json s = solver;
  s["max_velocity"] = drop.at("solver").at("max_velocity");
  s["velocity_scale"] = drop.at("solver").at("velocity_scale");
  drop["solver"] = std::move(s);
  return drop;
}

DropOscillation run_oscillating_drop(const SceneSpec& scene, const std::string& drop, const std::string& around,
                                     double eps) {
  const int inner = material_index(scene, drop);
  if (inner < 0 || (!around.empty() && material_index(scene, around) < 0))
    throw std::invalid_argument("run_oscillating_drop: the scene has no material \"" + (inner < 0 ? drop : around) +
                                "\"");
  const double sigma = scene.surface_tension.model == "none" ? 0.0 : scene.surface_tension.sigma;
  if (!(sigma > 0) || !std::isfinite(sigma))
    throw std::invalid_argument("run_oscillating_drop: the scene's surface tension must be positive");
  const double rho_in = scene.materials[inner].density;
  const double rho_out = around.empty() ? 0.0 : scene.materials[material_index(scene, around)].density;
  Simulation<2> sim(scene);
  auto& p = sim.solver().particles();
  DropOscillation r;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid && p.material[i] == inner) {
      p.v[i] = eps * Eigen::Vector2d(p.x[i].x(), -p.x[i].y());
      ++r.drop_particles;
    }
  if (r.drop_particles == 0) throw std::invalid_argument("run_oscillating_drop: no particles of \"" + drop + "\"");
  r.R_eq = std::sqrt(r.drop_particles * scene.l0 * scene.l0 / std::numbers::pi);
  r.lamb = lamb_period_2d(2, sigma, r.R_eq, rho_in, rho_out);
  std::vector<double> ts, ms;
  try {
    while (sim.time() < 3 * r.lamb) {
      r.wall_seconds += sim.advance_to(sim.time() + 0.002).wall_seconds;
      ts.push_back(sim.time());
      ms.push_back(mode2_moment(p, inner));
    }
  } catch (const DivergenceError& e) {
    r.diverged = e.what();
    r.diverged_at = sim.time();
    return r;
  }
  const double w = 2 * std::numbers::pi / r.lamb;
  r.fit = fit_damped_oscillation(ts, ms, 0.5 * w, 1.5 * w);
  r.error = (r.fit.period - r.lamb) / r.lamb;
  r.undamped_error = (r.fit.undamped_period - r.lamb) / r.lamb;
  return r;
}

}  // namespace mpsfx::validation
