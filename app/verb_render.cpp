// mpsfx render DIR [--renderer embree|gl] [--spp N] [--frames A:B] [--size WxH] [--exr] [--threads N]
// DIR/mesh/ (from `mpsfx surface`) -> DIR/frames/frame_NNNN.png, and frame_NNNN.exr with --exr, using the scene's
// "render" block from DIR/cache/manifest.json. Options override the block.
#include <cstdio>
#include <cstdlib>

#include <fmt/format.h>

#include "app/cli_common.h"
#include "render/render_job.h"
#include "sim/cache/cache.h"
#include "sim/util/error.h"

namespace fs = std::filesystem;

namespace mpsfx::cli {
namespace {

struct RenderOptions {
  std::string dir, renderer, frames, size, isa;
  int spp = 0;
  bool exr = false, quiet = false;
  int threads = 0;
};

}  // namespace

void add_render(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("render", "render DIR/mesh to DIR/frames/frame_NNNN.png (Embree path tracer or "
                                           "OSMesa preview)");
  auto opt = std::make_shared<RenderOptions>();
  cmd->add_option("DIR", opt->dir, "output directory of a simulation (holds cache/ and mesh/)")->required()
      ->check(non_empty_path());
  cmd->add_option("--renderer", opt->renderer, "embree (path tracer) or gl (OpenGL preview); default: the scene's")
      ->check(CLI::IsMember({"embree", "gl"}));
  cmd->add_option("--spp", opt->spp, "samples per pixel of the path tracer; default: the scene's")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--frames", opt->frames, "frames A:B inclusive (A:, :B, A also work); default all")
      ->check(frame_range_syntax());
  cmd->add_option("--size", opt->size, "image size WIDTHxHEIGHT; default: the scene's camera size")
      ->check(image_size_syntax());
  cmd->add_flag("--exr", opt->exr, "also write linear half-float EXR frames");
  cmd->add_option("--embree-isa", opt->isa, "force an Embree ISA (sse2, sse4.2, avx, avx2, avx512); default: best available")
      ->check(CLI::IsMember({"sse2", "sse4.2", "avx", "avx2", "avx512"}));
  add_threads_option(*cmd, opt->threads);
  add_quiet_flag(*cmd, opt->quiet, "warnings and the ray statistics stay");
  cmd->callback([opt, &exit_code] {
    const fs::path dir = opt->dir;
    const Manifest m = read_manifest(dir);
    warn_if_unfinished(m, dir, "render");
    const std::vector<FrameRecord> frames = select_frames(m, parse_frame_range(opt->frames), dir);
    const OutputDirLock lock(dir);
    render::RenderRequest req;
    req.dir = dir;
    req.scene = m.scene;
    req.scene_label = m.scene_file.empty() ? (cache_dir(dir) / "manifest.json").string() : m.scene_file;
    for (const auto& mat : m.materials) req.materials.push_back({mat.name, mat.kind});
    for (const auto& f : frames) req.frames.push_back(f.index);
    if (!m.frames.empty()) req.last_frame = m.frames.back().index;
    if (!opt->renderer.empty()) req.renderer = opt->renderer;
    if (opt->spp != 0) req.spp = opt->spp;
    if (!opt->size.empty()) req.size = parse_image_size(opt->size);
    req.exr = opt->exr;
    req.progress = !opt->quiet;
    req.threads = opt->threads;
    req.embree_isa = opt->isa;
    // llvmpipe reads its thread count when the first OpenGL context of the process is created.
    if (opt->threads > 0) ::setenv("LP_NUM_THREADS", std::to_string(opt->threads).c_str(), 1);
    const auto limit = limit_threads(opt->threads);
    const render::RenderSummary s = render::render_sequence(req);
    if (s.renderer == "embree" && s.rays.trace_seconds > 0)
      std::fprintf(stderr, "render: %.1f Mrays/s (%llu rays), BVH builds %.2f s\n",
                   static_cast<double>(s.rays.rays()) / s.rays.trace_seconds * 1e-6,
                   static_cast<unsigned long long>(s.rays.rays()), s.rays.build_seconds);
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
