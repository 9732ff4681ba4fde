// MPS solver benchmarks on the 3D dam break (scenes/dambreak_3d.json: l0 = 0.05 m, 8k fluid particles;
// scenes/dambreak_3d_fine.json: l0 = 0.025 m, 64k). Each state is taken after 0.1 s of flow, so pressure,
// free surface and neighbour lists are those of a flowing state; the fluid is still close to its lattice then, and
// phases whose cost grows with disorder (branch prediction, matrix growth) were 2-3x dearer later in the run until
// session 16 (docs/performance.md): BM_OneSecond is the figure the targets are stated in. Counters:
//   particle_steps/s  fluid particles x steps per second (the whole step) or particles/s for a phase
//   bytes/particle    particle storage + solver scratch (grid, neighbour lists, PPE) per particle
//   ppe_share         (assembly + solve) / whole step, measured over the BM_Step iterations
// Full runs (1 s of simulated time): BM_OneSecond, and `mpsfx simulate scenes/dambreak_3d_fine.json`.
// BM_BubbleStep: one step of the main job's 2D bubble (scenes/bubble.json).
#include <map>
#include <memory>

#include <benchmark/benchmark.h>

#include "sim/scene/scene.h"
#include "sim/simulation.h"

using namespace mpsfx;

namespace {

const char* scene_file(int which) {
  return which == 0 ? MPSFX_SOURCE_DIR "/scenes/dambreak_3d.json" : MPSFX_SOURCE_DIR "/scenes/dambreak_3d_fine.json";
}

// One warmed-up simulation per (scene, linear solver), shared by the benchmarks of this process. An empty solver
// name keeps the scene's own (what `mpsfx simulate` runs).
Simulation<3>& warmed(int which, const std::string& solver = "") {
  static std::map<std::pair<int, std::string>, std::unique_ptr<Simulation<3>>> cache;
  auto& slot = cache[{which, solver}];
  if (!slot) {
    SceneSpec s = load_scene(scene_file(which));
    if (!solver.empty()) s.solver.linear_solver = solver;
    slot = std::make_unique<Simulation<3>>(s);
    slot->advance_to(0.1);
  }
  return *slot;
}

std::size_t fluid_count(const mps::Particles<3>& p) {
  std::size_t n = 0;
  for (auto t : p.type) n += t == ParticleType::Fluid;
  return n;
}

void set_memory_counters(benchmark::State& st, const mps::MpsSolver<3>& s) {
  const auto& p = s.particles();
  const double per_particle = sizeof(double) * (3 + 3 + 1 + 1) + 1 + 2 + 4;
  st.counters["bytes/particle"] =
      (per_particle * static_cast<double>(p.size()) + static_cast<double>(s.scratch_bytes())) /
      static_cast<double>(fluid_count(p));
  st.counters["fluid"] = static_cast<double>(fluid_count(p));
}

void BM_NeighborSearch(benchmark::State& st) {
  auto& sim = warmed(static_cast<int>(st.range(0)));
  auto& s = sim.solver();
  for (auto _ : st) s.build_neighbors();
  st.counters["particles/s"] = benchmark::Counter(static_cast<double>(fluid_count(s.particles())) * st.iterations(),
                                                  benchmark::Counter::kIsRate);
  set_memory_counters(st, s);
}

void BM_PpeAssembly(benchmark::State& st) {
  auto& sim = warmed(static_cast<int>(st.range(0)));
  auto& s = sim.solver();
  s.build_neighbors();
  s.compute_number_density();
  s.detect_surface();
  const double dt = s.stable_dt();
  for (auto _ : st) s.assemble_ppe(dt);
  st.counters["particles/s"] = benchmark::Counter(static_cast<double>(fluid_count(s.particles())) * st.iterations(),
                                                  benchmark::Counter::kIsRate);
}

void BM_PpeSolve(benchmark::State& st, int which, const std::string& solver) {
  auto& sim = warmed(which, solver);
  auto& s = sim.solver();
  s.build_neighbors();
  s.compute_number_density();
  s.detect_surface();
  const double dt = s.stable_dt();
  const std::vector<double> p0 = s.particles().p;  // the warm start every iteration gets
  long iterations = 0;
  for (auto _ : st) {
    st.PauseTiming();
    s.particles().p = p0;
    s.assemble_ppe(dt);
    st.ResumeTiming();
    const auto r = s.solve_ppe();
    iterations += r.iterations;
  }
  s.particles().p = p0;
  st.counters["cg_iterations"] = static_cast<double>(iterations) / static_cast<double>(st.iterations());
  st.counters["particles/s"] = benchmark::Counter(static_cast<double>(fluid_count(s.particles())) * st.iterations(),
                                                  benchmark::Counter::kIsRate);
}

void BM_Step(benchmark::State& st) {
  auto& sim = warmed(static_cast<int>(st.range(0)));
  auto& s = sim.solver();
  double ppe = 0, total = 0;
  for (auto _ : st) {
    const auto r = s.step(s.stable_dt());
    ppe += r.t_assembly + r.t_solve;
    total += r.total();
  }
  st.counters["particle_steps/s"] = benchmark::Counter(
      static_cast<double>(fluid_count(s.particles())) * st.iterations(), benchmark::Counter::kIsRate);
  st.counters["ppe_share"] = total > 0 ? ppe / total : 0.0;
  set_memory_counters(st, s);
}

// 1 s of simulated time from rest: the figure the performance target is stated in (stepping time only).
void BM_OneSecond(benchmark::State& st) {
  for (auto _ : st) {
    Simulation<3> sim(load_scene(scene_file(static_cast<int>(st.range(0)))));
    const RunStats r = sim.advance_to(1.0);
    st.SetIterationTime(r.wall_seconds);
    st.counters["steps"] = static_cast<double>(r.steps);
    st.counters["ppe_share"] = r.ppe_share();
    st.counters["particle_steps/s"] = r.particle_steps / r.wall_seconds;
  }
}

// One step of the README's main job (scenes/bubble.json: 2D water and air, the exact projection with CHOLMOD and
// the position correction, CSF tension), on the state after 0.05 s: two CHOLMOD factorisations a step.
void BM_BubbleStep(benchmark::State& st) {
  static std::unique_ptr<Simulation<2>> sim;
  if (!sim) {
    sim = std::make_unique<Simulation<2>>(load_scene(MPSFX_SOURCE_DIR "/scenes/bubble.json"));
    sim->advance_to(0.05);
  }
  auto& s = sim->solver();
  double ppe = 0, total = 0;
  for (auto _ : st) {
    const auto r = s.step(s.stable_dt());
    ppe += r.t_assembly + r.t_solve;
    total += r.total();
  }
  std::size_t fluid = 0;
  for (auto t : s.particles().type) fluid += t == ParticleType::Fluid;
  st.counters["particle_steps/s"] =
      benchmark::Counter(static_cast<double>(fluid) * st.iterations(), benchmark::Counter::kIsRate);
  st.counters["ppe_share"] = total > 0 ? ppe / total : 0.0;
}

}  // namespace

BENCHMARK(BM_NeighborSearch)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PpeAssembly)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, iccg_8k, 0, std::string("iccg"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cg_jacobi_8k, 0, std::string("cg_jacobi"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cg_aggregation_8k, 0, std::string("cg_aggregation"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cholmod_8k, 0, std::string("cholmod"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, iccg_60k, 1, std::string("iccg"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cg_jacobi_60k, 1, std::string("cg_jacobi"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cg_aggregation_60k, 1, std::string("cg_aggregation"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PpeSolve, cholmod_60k, 1, std::string("cholmod"))->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Step)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BubbleStep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OneSecond)->Arg(0)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
