// trace_fastest SCENE.json T_END [OVERRIDES.json]: steps a 3D scene to T_END and prints, every step, the fastest
// fluid particle (id, position, velocity, n/n0, pressure, neighbours and how many of them are walls), the
// number of fluid particles faster than 6 m/s, the fastest particle that has a neighbour within r_e, and the
// particles guarded or removed. The measurement behind docs/performance.md ("the corner jet"). OVERRIDES is a
// JSON object merged into the scene (e.g. '{"solver": {"pressure_source": "mixed"}}').
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "sim/scene/scene.h"
#include "sim/simulation.h"
#include "sim/util/params.h"

using namespace mpsfx;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: trace_fastest SCENE.json T_END ['{json merged into the scene}']\n");
    return 2;
  }
  try {
    std::ifstream in(argv[1]);
    std::stringstream text;
    text << in.rdbuf();
    nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, true, true);
    if (argc > 3) j.merge_patch(nlohmann::json::parse(argv[3]));
    const SceneSpec scene = parse_scene(Params::from_json(j, argv[1]));
    if (scene.dimension != 3) throw std::runtime_error("trace_fastest runs 3D scenes");
    Simulation<3> sim(scene);
    const auto& s = sim.solver();
    const auto& p = s.particles();
    const double n0 = s.lattice_n().n0, re2 = s.lattice_n().re * s.lattice_n().re;
    long step = 0;
    std::printf("step t dt vmax id x y z vx vy vz n/n0 p neighbours walls over6 vmax_connected guarded removed\n");
    sim.on_step = [&](const mps::StepStats& st) {
      ++step;
      const auto& nl = s.neighbors();
      std::size_t best = 0, over = 0;
      double vbest = -1, vconn = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.type[i] != ParticleType::Fluid) continue;
        const double v = p.v[i].norm();
        if (v > vbest) { vbest = v; best = i; }
        over += v > 6.0;
        bool connected = false;
        for (auto k = nl.begin(i); k < nl.end(i) && !connected; ++k)
          connected = (p.x[nl.index[k]] - p.x[i]).squaredNorm() < re2;
        if (connected) vconn = std::max(vconn, v);
      }
      int walls = 0;
      for (auto k = nl.begin(best); k < nl.end(best); ++k) walls += p.type[nl.index[k]] != ParticleType::Fluid;
      const auto& x = p.x[best];
      const auto& v = p.v[best];
      std::printf("%ld %.5f %.3e %.3f %u %.4f %.4f %.4f %.3f %.3f %.3f %.3f %.0f %zu %d %zu %.3f %zu %zu\n", step,
                  sim.time(), st.dt, vbest, p.id[best], x[0], x[1], x[2], v[0], v[1], v[2], p.n[best] / n0, p.p[best],
                  nl.count(best), walls, over, vconn, st.guarded, st.removed);
    };
    sim.advance_to(std::atof(argv[2]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trace_fastest: %s\n", e.what());
    return 1;
  }
  return 0;
}
