#pragma once
// Scenes built in code for the validation tests, and observers of a running simulation.
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/scene/scene.h"
#include "sim/simulation.h"

namespace mpsfx::test {

inline SceneSpec scene_from(const nlohmann::json& j, const std::string& label = "test-scene") {
  return parse_scene(Params::from_json(j, label));
}

inline SceneSpec load_repo_scene(const std::string& rel) { return load_scene(std::string(MPSFX_SOURCE_DIR) + "/" + rel); }

// Water column of width w and depth h in a tank (2D or 3D; depth extent d in z for 3D).
inline nlohmann::json hydrostatic_json(int dim, double l0, double w, double h, double d = 0.0) {
  using nlohmann::json;
  auto v = [&](double x, double y, double z) { return dim == 2 ? json::array({x, y}) : json::array({x, y, z}); };
  return json{{"name", "hydrostatic"},
              {"dimension", dim},
              {"l0", l0},
              {"gravity", v(0, -9.81, 0)},
              {"domain", {{"min", v(-0.1, -0.1, -0.1)}, {"max", v(w + 0.1, 2 * h + 0.1, d + 0.1)}}},
              {"time", {{"end", 1.0}, {"fps", 10}}},
              {"materials", {{"water", {{"density", 1000}, {"viscosity", 1e-3}}}}},
              {"fluid", json::array({{{"material", "water"}, {"box", {{"min", v(0, 0, 0)}, {"max", v(w, h, d)}}}}})},
              {"walls", json::array({{{"name", "tank"}, {"shape", "tank"}, {"min", v(0, 0, 0)}, {"max", v(w, 2 * h, d)}}})},
              {"solver", json::object()}};
}

// A small 2D dam break (200 particles): quick scenes for stability and command-line tests.
inline nlohmann::json small_dambreak_json() {
  return nlohmann::json::parse(R"({
    "name": "small_dambreak", "dimension": 2, "l0": 0.01,
    "domain": {"min": [-0.05, -0.05], "max": [0.65, 0.8]},
    "time": {"end": 0.3, "fps": 20},
    "materials": {"water": {"density": 1000, "viscosity": 1e-3}},
    "fluid": [{"material": "water", "box": {"min": [0, 0], "max": [0.1, 0.2]}}],
    "walls": [{"name": "tank", "shape": "tank", "min": [0, 0], "max": [0.6, 0.7]}],
    "solver": {}
  })");
}

// Martin & Moyce front Z = x/a and residual height H = h/(2a) (or h/a for n = 1) from the particles.
template <int D>
double front_position(const mps::Particles<D>& p, double l0) {
  double xf = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid) xf = std::max(xf, p.x[i][0]);
  return xf + 0.5 * l0;
}

template <int D>
double column_height(const mps::Particles<D>& p, double l0) {
  double h = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid && p.x[i][0] < l0) h = std::max(h, p.x[i][1]);
  return h + 0.5 * l0;
}

}  // namespace mpsfx::test
