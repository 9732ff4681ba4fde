// Renderer throughput on one 100k-triangle sphere filling a 1280x720 frame (every primary ray hits it).
//
//   BM_RawIntersect        rtcIntersect1 with one coherent primary ray per pixel centre, no shading: the
//                          reference rate of this BVH on this machine.
//   BM_PathTraced/<mat>    the full path tracer (NEE + MIS, sky and area light, floor), rays of every kind per second
//                          of tracing (BVH build excluded; it is reported apart).
//   BM_PathTracedVsRaw/<mat>  both in one iteration on one BVH-building renderer: the ratio the issue's target
//                          (>= 0.6) is about, as the counter "ratio" (wall clock) and "ratio_cpu" (process CPU
//                          time, BVH build subtracted: steadier when other work shares the cores).
//   BM_GlFrame/<mat>/<msaa>  the OSMesa preview: frames per second drawn and read back (mesh uploaded once).
//
// Run: build/bench/bench_render --benchmark_counters_tabular=true   (LP_NUM_THREADS sets llvmpipe's threads)
#include <benchmark/benchmark.h>

#include <ctime>

#include <nlohmann/json.hpp>

#include "render/gl_renderer.h"
#include "render/mesh.h"
#include "render/path_tracer.h"
#include "render/render_config.h"

using namespace mpsfx;
using namespace mpsfx::render;

namespace {

const char* kMaterials[] = {"tissue", "water", "metal"};

// CPU seconds of the whole process (all threads): on a machine shared with other work, rays per CPU-second
// compare two measurements better than rays per wall-second.
double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Sphere of radius 1 seen from 1.6: its angular radius (38.7 deg) exceeds the frame's half diagonal (36.6 deg).
RenderConfig bench_config(const std::string& material, int spp, int gl_samples) {
  const std::string json = R"({"spp": )" + std::to_string(spp) + R"(, "gl_samples": )" + std::to_string(gl_samples) +
                           R"(, "camera": {"position": [0, 0, 1.6], "target": [0, 0, 0], "fov": 40,
      "size": [1280, 720]}, "materials": {"ball": {"preset": ")" + material + R"("}}})";
  SceneInfo info;
  info.materials = {{"ball", "fluid"}};
  info.domain = Eigen::AlignedBox3f(Eigen::Vector3f(-1.2f, -1.2f, -1.2f), Eigen::Vector3f(1.2f, 1.2f, 1.2f));
  return parse_render_config(Params::from_json(nlohmann::json::parse(json), "bench"), info);
}

FrameScene bench_scene(const RenderConfig& cfg) {
  FrameScene fs;
  SceneMesh sm;
  sm.label = "sphere";
  sm.material = cfg.material_of("ball");
  sm.mesh = make_sphere({0, 0, 0}, 1.0f, 224, 224);  // 99 904 triangles
  fs.meshes.push_back(std::move(sm));
  fs.floor_height = -1.0f;
  return fs;
}

void BM_RawIntersect(benchmark::State& state) {
  const RenderConfig cfg = bench_config("tissue", 1, 1);
  const FrameScene fs = bench_scene(cfg);
  PathTracer pt;
  std::uint64_t rays = 0, hits = 0;
  for (auto _ : state) {
    const TraceStats s = pt.raw_primary_rays(cfg, fs, 4);
    state.SetIterationTime(s.trace_seconds);
    rays += s.camera_rays;
    hits += s.primary_hits;
  }
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["hit_fraction"] = static_cast<double>(hits) / static_cast<double>(rays);
  state.counters["triangles"] = static_cast<double>(fs.meshes[0].mesh.triangles.size());
}
BENCHMARK(BM_RawIntersect)->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_PathTraced(benchmark::State& state) {
  const RenderConfig cfg = bench_config(kMaterials[state.range(0)], 1, 1);
  const FrameScene fs = bench_scene(cfg);
  PathTracer pt;
  std::uint64_t rays = 0;
  double build = 0.0;
  int n = 0;
  for (auto _ : state) {
    TraceStats s;
    benchmark::DoNotOptimize(pt.render(cfg, fs, &s));
    state.SetIterationTime(s.trace_seconds);
    rays += s.rays();
    build += s.build_seconds;
    ++n;
  }
  state.SetLabel(kMaterials[state.range(0)]);
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
  state.counters["rays/pixel"] = static_cast<double>(rays) / n / (1280.0 * 720.0);
  state.counters["bvh_build_ms"] = 1e3 * build / n;
}
BENCHMARK(BM_PathTraced)->DenseRange(0, 2)->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_PathTracedVsRaw(benchmark::State& state) {
  const RenderConfig cfg = bench_config(kMaterials[state.range(0)], 1, 1);
  const FrameScene fs = bench_scene(cfg);
  PathTracer pt;
  double raw_rays = 0, raw_s = 0, raw_cpu = 0, pt_rays = 0, pt_s = 0, pt_cpu = 0;
  for (auto _ : state) {
    // Each BVH build happens before its timer starts (inside the call, excluded from trace_seconds); the CPU
    // clock brackets the whole call, so it includes the build: subtract the build's CPU time estimate by timing a
    // build-only pass (raw with zero passes).
    const double c0 = process_cpu_seconds();
    const TraceStats b = pt.raw_primary_rays(cfg, fs, 0);
    const double c1 = process_cpu_seconds();
    const TraceStats r = pt.raw_primary_rays(cfg, fs, 2);
    const double c2 = process_cpu_seconds();
    TraceStats s;
    benchmark::DoNotOptimize(pt.render(cfg, fs, &s));
    const double c3 = process_cpu_seconds();
    const double build_cpu = c1 - c0;
    raw_rays += static_cast<double>(r.camera_rays);
    raw_s += r.trace_seconds;
    raw_cpu += (c2 - c1) - build_cpu;
    pt_rays += static_cast<double>(s.rays());
    pt_s += s.trace_seconds;
    pt_cpu += (c3 - c2) - build_cpu;
    benchmark::DoNotOptimize(b);
  }
  state.SetLabel(kMaterials[state.range(0)]);
  state.counters["raw_Mrays/s"] = raw_rays / raw_s * 1e-6;
  state.counters["pt_Mrays/s"] = pt_rays / pt_s * 1e-6;
  state.counters["ratio"] = (pt_rays / pt_s) / (raw_rays / raw_s);
  state.counters["ratio_cpu"] = (pt_rays / pt_cpu) / (raw_rays / raw_cpu);
}
BENCHMARK(BM_PathTracedVsRaw)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->MinTime(4.0);

void BM_GlFrame(benchmark::State& state) {
  const RenderConfig cfg = bench_config(kMaterials[state.range(0)], 1, static_cast<int>(state.range(1)));
  const FrameScene fs = bench_scene(cfg);
  GlRenderer gl;
  gl.render(cfg, fs);  // shader compilation and first-use JIT happen here, not in the timed loop
  const int repeats = 10;
  double frames = 0;
  for (auto _ : state) {
    GlStats s;
    benchmark::DoNotOptimize(gl.render_repeated(cfg, fs, repeats, &s));
    state.SetIterationTime(s.draw_seconds);
    frames += repeats;
  }
  state.SetLabel(std::string(kMaterials[state.range(0)]) + ", msaa " + std::to_string(state.range(1)) + ", " +
                 gl.renderer_string());
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GlFrame)->ArgsProduct({{0, 1}, {1, 4}})->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
