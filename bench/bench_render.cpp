// Renderer throughput on one 100k-triangle sphere filling a 1280x720 frame (every primary ray hits it).
//
//   BM_RawIntersect        rtcIntersect1 with one coherent primary ray per pixel centre, no shading: the
//                          reference rate of this BVH on this machine.
//   BM_PathTraced/<mat>    the full path tracer (NEE + MIS, sky and area light, floor), rays of every kind per second
//                          of tracing (BVH build excluded; it is reported apart).
//   BM_PathTracedVsRaw/<mat>  both in one iteration on one BVH-building renderer, the render bracketed by raw
//                          passes of about its length: the ratio the issue's target (>= 0.6) is about, as the
//                          counter "ratio" (wall clock) and "ratio_cpu" (process CPU time, BVH build subtracted).
//   BM_GlFrame/<mat>/<msaa>  the OSMesa preview: frames per second drawn and read back (mesh uploaded once).
//   BM_GlPlainDraw         the reference for it: one VBO drawn with a one-line shader into OSMesa's own buffer
//                          and read back, same mesh, size and camera (what "the plain draw" of the issue means).
//   BM_GlPreviewVsPlain/<mat>  both interleaved: the ratio preview / plain, as "ratio" (wall clock) and "ratio_cpu"
//                          (process CPU time of the draws), with each one's CPU ms per frame.
//
// Run: build/bench/bench_render --benchmark_counters_tabular=true   (LP_NUM_THREADS sets llvmpipe's threads)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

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
  std::uint64_t rays = 0, extension = 0, shadow = 0;
  double build = 0.0;
  int n = 0;
  for (auto _ : state) {
    TraceStats s;
    benchmark::DoNotOptimize(pt.render(cfg, fs, &s));
    state.SetIterationTime(s.trace_seconds);
    rays += s.rays();
    extension += s.extension_rays;
    shadow += s.shadow_rays;
    build += s.build_seconds;
    ++n;
  }
  state.counters["extension/pixel"] = static_cast<double>(extension) / n / (1280.0 * 720.0);
  state.counters["shadow/pixel"] = static_cast<double>(shadow) / n / (1280.0 * 720.0);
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
  int passes = 2;  // raw passes on each side of the render, grown until they take about as long as it does
  for (auto _ : state) {
    // The render is bracketed by two raw measurements of similar length, so a drift of the machine's speed during
    // the iteration (other work on the host) cancels to first order instead of landing on one side of the ratio.
    // Each BVH build happens before its timer starts (inside the call, excluded from trace_seconds); the CPU clock
    // brackets whole calls, so the build's CPU time is estimated by a build-only call (zero passes) and subtracted.
    const double c0 = process_cpu_seconds();
    const TraceStats b = pt.raw_primary_rays(cfg, fs, 0);
    const double c1 = process_cpu_seconds();
    const TraceStats r1 = pt.raw_primary_rays(cfg, fs, passes);
    const double c2 = process_cpu_seconds();
    TraceStats s;
    benchmark::DoNotOptimize(pt.render(cfg, fs, &s));
    const double c3 = process_cpu_seconds();
    const TraceStats r2 = pt.raw_primary_rays(cfg, fs, passes);
    const double c4 = process_cpu_seconds();
    const double build_cpu = c1 - c0;
    raw_rays += static_cast<double>(r1.camera_rays + r2.camera_rays);
    raw_s += r1.trace_seconds + r2.trace_seconds;
    raw_cpu += (c2 - c1) + (c4 - c3) - 2.0 * build_cpu;
    pt_rays += static_cast<double>(s.rays());
    pt_s += s.trace_seconds;
    pt_cpu += (c3 - c2) - build_cpu;
    const double per_pass = (r1.trace_seconds + r2.trace_seconds) / (2.0 * passes);
    passes = std::clamp(static_cast<int>(std::lround(0.5 * s.trace_seconds / per_pass)), 2, 64);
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

// The reference draw: one VBO, a one-line shader, OSMesa's own colour buffer, read back.
class PlainDraw {
public:
  PlainDraw(const RenderConfig& cfg, const TriMesh& m)
      : w_(cfg.camera.width), h_(cfg.camera.height), count_(static_cast<GLsizei>(m.triangles.size() * 3)) {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    ctx_ = OSMesaCreateContextAttribs(attribs, nullptr);
    buffer_.resize(static_cast<std::size_t>(w_) * h_ * 4);
    pixels_.resize(buffer_.size());
    if (!ctx_ || !make_current()) return;
    std::vector<float> vtx;
    for (std::size_t i = 0; i < m.positions.size(); ++i)
      for (const auto& v : {m.positions[i], m.normals[i]}) vtx.insert(vtx.end(), {v.x(), v.y(), v.z()});
    GLuint vao, vbo, ebo;
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(1, &vbo);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vtx.size() * 4), vtx.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 24, nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 24, reinterpret_cast<void*>(12));
    glGenBuffers(1, &ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.triangles.size() * 12), m.triangles.data(),
                 GL_STATIC_DRAW);
    const GLuint prog = glCreateProgram();
    glAttachShader(prog, shader(GL_VERTEX_SHADER,
                                "#version 330 core\nlayout(location=0) in vec3 p; layout(location=1) in vec3 n;"
                                "uniform mat4 mvp; out vec3 vn; void main(){vn=n; gl_Position=mvp*vec4(p,1);}"));
    glAttachShader(prog, shader(GL_FRAGMENT_SHADER,
                                "#version 330 core\nin vec3 vn; out vec4 o;"
                                "void main(){o=vec4(vec3(max(normalize(vn).z,0.0)),1);}"));
    glLinkProgram(prog);
    glUseProgram(prog);
    const Eigen::Matrix4f mvp = cfg.camera.projection_matrix(0.1f, 10.0f) * cfg.camera.view_matrix();
    glUniformMatrix4fv(glGetUniformLocation(prog, "mvp"), 1, GL_FALSE, mvp.data());
    glEnable(GL_DEPTH_TEST);
    glViewport(0, 0, w_, h_);
    frame();  // shader JIT
  }
  ~PlainDraw() {
    if (ctx_) OSMesaDestroyContext(ctx_);
  }
  bool ok() const { return ctx_ != nullptr; }
  bool make_current() { return OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, w_, h_); }
  void frame() {
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDrawElements(GL_TRIANGLES, count_, GL_UNSIGNED_INT, nullptr);
    glReadPixels(0, 0, w_, h_, GL_RGBA, GL_UNSIGNED_BYTE, pixels_.data());
  }

private:
  static GLuint shader(GLenum type, const char* src) {
    const GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &src, nullptr);
    glCompileShader(s);
    return s;
  }
  OSMesaContext ctx_ = nullptr;
  int w_, h_;
  GLsizei count_;
  std::vector<unsigned char> buffer_, pixels_;
};

void BM_GlPlainDraw(benchmark::State& state) {
  const RenderConfig cfg = bench_config("tissue", 1, 1);
  const FrameScene fs = bench_scene(cfg);
  PlainDraw plain(cfg, fs.meshes[0].mesh);
  if (!plain.ok()) {
    state.SkipWithError("OSMesa context");
    return;
  }
  double frames = 0;
  for (auto _ : state) {
    plain.frame();
    frames += 1;
  }
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GlPlainDraw)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

// Preview and plain draw interleaved in one loop, so both see the same machine load: the ratio is what the issue's
// target (30 frames/s where the plain draw reaches about 68) asks of the preview, >= 0.44.
void BM_GlPreviewVsPlain(benchmark::State& state) {
  const RenderConfig cfg = bench_config(kMaterials[state.range(0)], 1, 1);
  const FrameScene fs = bench_scene(cfg);
  PlainDraw plain(cfg, fs.meshes[0].mesh);
  GlRenderer gl;
  gl.render(cfg, fs);
  double plain_s = 0, preview_s = 0, plain_cpu = 0, preview_cpu = 0, frames = 0;
  const int repeats = 4;
  for (auto _ : state) {
    plain.make_current();
    const double c0 = process_cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < repeats; ++i) plain.frame();
    plain_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double c1 = process_cpu_seconds();
    GlStats st;
    benchmark::DoNotOptimize(gl.render_repeated(cfg, fs, repeats, &st));
    preview_s += st.draw_seconds;
    plain_cpu += c1 - c0;
    preview_cpu += st.draw_cpu_seconds;
    frames += repeats;
  }
  state.SetLabel(kMaterials[state.range(0)]);
  state.counters["plain_fps"] = frames / plain_s;
  state.counters["preview_fps"] = frames / preview_s;
  state.counters["ratio"] = plain_s / preview_s;
  // Process CPU time per frame (llvmpipe's threads included), steadier when other work shares the cores; the
  // preview's is measured around its draws only (GlStats::draw_cpu_seconds). Before 2026-12-15 it was the whole
  // call scaled by draw / (draw + upload), which charged the camera check's BVH build to the draws (water 74.6
  // instead of 67.2 ms per frame, tissue 36.1 instead of 29.0 in one run).
  state.counters["ratio_cpu"] = plain_cpu / preview_cpu;
  state.counters["plain_cpu_ms"] = 1e3 * plain_cpu / frames;
  state.counters["preview_cpu_ms"] = 1e3 * preview_cpu / frames;
}
BENCHMARK(BM_GlPreviewVsPlain)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
