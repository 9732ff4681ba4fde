// Surface reconstruction throughput: particles per second for each method on a dam-break-like water column
// (surface::jittered_column: a lattice of spacing l0, twice as tall as wide, positions jittered by up to 0.1 l0
// as a solver leaves them), at ~100k and ~1M particles, 2 threads, voxel 0.5 l0 (the setting) and 0.6 l0
// (the default). One iteration is everything `mpsfx surface` does to one material of one frame after reading
// it: rasterize / sample the field, filter, calibration offset, mesh, and the level set it writes. The stage
// benchmarks split the levelset method's time. Calibration (once per job) is timed on its own.
//   build/bench/bench_surface --benchmark_counters_tabular=true
// Target (issue 3): levelset >= 1 M particles/s per core; the `per_core` counter is particles/s / threads.
#include <benchmark/benchmark.h>

#include <cmath>

#include <tbb/global_control.h>

#include "surface/levelset_particles.h"
#include "surface/mesh_measure.h"
#include "surface/quality.h"
#include "surface/reconstruct.h"
#include "surface/vdb_mesh.h"

using namespace mpsfx::surface;

namespace {

constexpr double kL0 = 0.01;
constexpr int kThreads = 2;

// m x 2m x m particles, m = round(cbrt(n / 2)): 37 x 74 x 37 = 101k, 79 x 158 x 79 = 986k.
std::vector<Eigen::Vector3f> column(std::size_t n_target) { return jittered_column(n_target, kL0, 0.1); }

SurfaceSettings settings(Method m, double voxel = 0.5) {
  SurfaceSettings s;
  s.method = m;
  s.voxel = voxel;
  return s;
}

void report(benchmark::State& state, std::size_t particles) {
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(particles));
  state.counters["particles"] = static_cast<double>(particles);
  state.counters["per_core"] = benchmark::Counter(static_cast<double>(state.iterations()) * double(particles) / kThreads,
                                                  benchmark::Counter::kIsRate);
}

// Args: method (0 levelset, 1 mc), particle count, voxel in thousandths of l0.
void BM_Reconstruct(benchmark::State& state) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, kThreads);
  const Method m = state.range(0) == 0 ? Method::LevelSet : Method::MarchingCubes;
  const auto pts = column(static_cast<std::size_t>(state.range(1)));
  const Reconstructor rec(settings(m, double(state.range(2)) / 1000.0), kL0, 3);
  std::size_t tris = 0;
  double volume = 0.0;
  for (auto _ : state) {
    auto out = rec.reconstruct({{"water", pts}});
    tris = out[0].mesh.triangle_count();
    volume = enclosed_volume(out[0].mesh);
    benchmark::DoNotOptimize(out);
  }
  report(state, pts.size());
  state.counters["triangles"] = static_cast<double>(tris);
  state.counters["vol_per_cell"] = volume / (double(pts.size()) * kL0 * kL0 * kL0);  // < 1: rounded edges
}

// The levelset method's stages on the same column at 0.5 l0. Args: stage (0 rasterize, 1 filters, 2 mesh),
// count. The rest of an iteration of BM_Reconstruct is the calibration offset (one more band pass) and copies.
void BM_LevelSetStage(benchmark::State& state) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, kThreads);
  const auto pts = column(static_cast<std::size_t>(state.range(1)));
  const SurfaceSettings s = settings(Method::LevelSet);
  const double dx = s.voxel * kL0;
  const FloatGrid::Ptr raw = rasterize_particles(pts, s.levelset.radius * kL0, dx);
  FloatGrid::Ptr filtered = raw->deepCopy();
  apply_filters(*filtered, s.levelset.filters, kL0, s.levelset.renormalization);
  for (auto _ : state) {
    switch (state.range(0)) {
      case 0: benchmark::DoNotOptimize(rasterize_particles(pts, s.levelset.radius * kL0, dx)); break;
      case 1: {
        state.PauseTiming();
        FloatGrid::Ptr g = raw->deepCopy();
        state.ResumeTiming();
        apply_filters(*g, s.levelset.filters, kL0, s.levelset.renormalization);
        break;
      }
      default: benchmark::DoNotOptimize(level_set_to_mesh(*filtered, s.levelset.adaptivity)); break;
    }
  }
  report(state, pts.size());
  state.counters["active_voxels"] = static_cast<double>(raw->activeVoxelCount());
}

// The per-job calibration (a small lattice block through the whole pipeline). Arg: method.
void BM_Calibration(benchmark::State& state) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, kThreads);
  const Method m = state.range(0) == 0 ? Method::LevelSet : Method::MarchingCubes;
  for (auto _ : state) benchmark::DoNotOptimize(Reconstructor(settings(m), kL0, 3));
}

}  // namespace

BENCHMARK(BM_Reconstruct)
    ->ArgsProduct({{0, 1}, {100000, 1000000}, {500, 600}})
    ->ArgNames({"method", "n", "voxel_milli"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_LevelSetStage)
    ->ArgsProduct({{0, 1, 2}, {100000, 1000000}})
    ->ArgNames({"stage", "n"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Calibration)->Arg(0)->Arg(1)->ArgName("method")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
