#pragma once
// Scenes and measurements shared by the surface-tension and bubble tests.
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene_fixtures.h"
#include "sim/validation/oscillation.h"

namespace mpsfx::test {

// A row of ../shared/refs/surface_tension_laplace_oscillation.csv.
struct TensionRef {
  int dim = 2, mode = 0;
  double sigma = 0, R = 0, rho_in = 0, rho_out = 0, dp = 0, omega = 0, period = 0;
};

// Rows whose case text starts with `case_prefix`.
inline std::vector<TensionRef> tension_refs(const std::string& case_prefix) {
  const std::string path = std::string(MPSFX_SOURCE_DIR) + "/../shared/refs/surface_tension_laplace_oscillation.csv";
  std::ifstream in(path);
  std::vector<TensionRef> out;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) { header = false; continue; }
    // The case text is quoted and contains commas; the numeric fields follow it.
    if (line[0] != '"') continue;
    const auto close = line.find('"', 1);
    const std::string name = line.substr(1, close - 1);
    if (name.rfind(case_prefix, 0) != 0) continue;
    std::stringstream ss(line.substr(close + 2));
    std::vector<double> v;
    for (std::string f; std::getline(ss, f, ',') && v.size() < 9;) v.push_back(std::stod(f));
    TensionRef r;
    r.dim = int(v[0]);
    r.sigma = v[1];
    r.R = v[2];
    r.rho_in = v[3];
    r.rho_out = v[4];
    r.dp = v[5];
    r.mode = int(v[6]);
    r.omega = v[7];
    r.period = v[8];
    out.push_back(r);
  }
  return out;
}

// A free 2D liquid drop (zero gravity, no walls) of density rho, viscosity mu, tension sigma. shape: "sphere"
// (radius R) or "box" (square of side 2R).
inline nlohmann::json drop_json(double l0, double R, double sigma, double rho, double mu, const std::string& model,
                                const std::string& shape = "sphere") {
  using nlohmann::json;
  const double L = 4 * R;
  json fluid = {{"material", "liquid"}};
  if (shape == "sphere") fluid["sphere"] = {{"center", {0.0, 0.0}}, {"radius", R}};
  else fluid["box"] = {{"min", {-R, -R}}, {"max", {R, R}}};
  return json{{"name", "drop"},
              {"dimension", 2},
              {"l0", l0},
              {"gravity", {0.0, 0.0}},
              {"domain", {{"min", {-L, -L}}, {"max", {L, L}}}},
              {"time", {{"end", 1.0}, {"fps", 10}}},
              {"materials", {{"liquid", {{"density", rho}, {"viscosity", mu}}}}},
              {"fluid", json::array({fluid})},
              {"solver", {{"pressure_source", "mixed"}, {"re_laplacian", 3.1}, {"max_velocity", 50.0 * std::sqrt(sigma / (rho * R))},
                          {"velocity_scale", std::sqrt(sigma / (rho * R))}}},
              {"surface_tension", {{"model", model}, {"sigma", sigma}}}};
}

// A 2D drop of fluid "inner" (radius R at the origin) inside fluid "outer" of the same density rho and viscosity
// mu in a closed square tank [-L, L]^2 (validation::two_fluid_drop_json).
inline nlohmann::json two_fluid_drop_json(double l0, double R, double L, double sigma, double rho, double mu,
                                          const std::string& model, const std::string& ppe) {
  return validation::two_fluid_drop_json(l0, R, L, sigma, rho, mu, rho, mu, model, ppe);
}

// Mean pressure of the fluid particles deeper than `depth` inside a drop centred at the origin of radius R.
template <int D>
double interior_pressure(const mps::Particles<D>& p, double R, double depth) {
  double s = 0;
  int n = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid && p.x[i].norm() < R - depth) { s += p.p[i]; ++n; }
  return n ? s / n : 0.0;
}

}  // namespace mpsfx::test
