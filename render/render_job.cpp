#include "render/render_job.h"

#include <chrono>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "render/frame_scene.h"
#include "render/gl_renderer.h"
#include "render/image.h"
#include "sim/cache/cache.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/progress.h"

namespace fs = std::filesystem;

namespace mpsfx::render {

fs::path frames_dir(const fs::path& dir) { return dir / "frames"; }

fs::path frame_png(const fs::path& dir, int frame) { return frames_dir(dir) / fmt::format("frame_{:04d}.png", frame); }

RenderConfig make_render_config(const RenderRequest& req, const MeshDirectory& meshes) {
  return make_render_config(req, std::vector<std::string>(meshes.solids.begin(), meshes.solids.end()));
}

RenderConfig make_render_config(const RenderRequest& req, const std::vector<std::string>& solids) {
  SceneInfo info;
  info.materials = req.materials;
  info.solids = solids;
  read_scene_extent(req.scene, info);
  const Params scene = Params::from_json(req.scene, req.scene_label);
  RenderConfig cfg = parse_render_config(scene.child_or_empty("render"), info);
  if (req.renderer) {
    if (*req.renderer != "embree" && *req.renderer != "gl")
      throw InputError("--renderer", *req.renderer, "unknown renderer; expected \"embree\" or \"gl\"");
    cfg.renderer = *req.renderer;
  }
  if (req.spp) {
    check_spp(*req.spp, "--spp");
    cfg.spp = *req.spp;
  }
  if (req.size) {
    check_image_size(req.size->first, req.size->second, "--size");
    cfg.camera.width = req.size->first;
    cfg.camera.height = req.size->second;
  }
  return cfg;
}

RenderSummary render_sequence(const RenderRequest& req) {
  const MeshDirectory meshes = scan_mesh_dir(req.dir / "mesh");
  const RenderConfig cfg = make_render_config(req, meshes);
  if (req.frames.empty()) throw InputError(req.dir.string(), "", "no frames to render");
  // Before any frame is rendered: every frame has meshes, none older than its cache frame.
  for (const int frame : req.frames)
    if (!meshes.by_frame.count(frame))
      throw InputError(meshes.dir.string(), fmt::format("frame {}", frame),
                       fmt::format("no mesh files for this frame (run `mpsfx surface {} --frames {}`)",
                                   req.dir.string(), frame));
  check_not_stale(meshes, req.frames, [&](int f) { return cache_dir(req.dir) / frame_file_name(f); }, false,
                  fmt::format("run `mpsfx surface {}` first", req.dir.string()));
  const fs::path out = frames_dir(req.dir);
  ensure_writable_dir(out);
  if (req.last_frame) {
    const std::size_t n = remove_frame_files_after(out, "frame_", ".png", *req.last_frame) +
                          remove_frame_files_after(out, "frame_", ".exr", *req.last_frame);
    if (n > 0)
      spdlog::warn("{}: removed {} frame image(s) after the cache's last frame, {} (an earlier, longer run's)",
                   out.string(), n, *req.last_frame);
  }

  RenderSummary summary;
  summary.renderer = cfg.renderer;
  std::unique_ptr<PathTracer> tracer;
  std::unique_ptr<GlRenderer> gl;
  if (cfg.renderer == "gl") gl = std::make_unique<GlRenderer>();
  else tracer = std::make_unique<PathTracer>(EmbreeOptions{req.threads, req.embree_isa});

  Progress progress(fmt::format("render ({}, {}x{}{})", cfg.renderer, cfg.camera.width, cfg.camera.height,
                                cfg.renderer == "gl" ? std::string() : fmt::format(", {} spp", cfg.spp)),
                    static_cast<double>(req.frames.size()), req.progress);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < req.frames.size(); ++i) {
    const int frame = req.frames[i];
    const FrameScene scene = load_frame(meshes, frame, cfg);
    std::vector<std::string> warnings = scene.warnings;
    Image img;
    if (gl) {
      img = gl->render(cfg, scene, nullptr, &warnings);
    } else {
      TraceStats st;
      img = tracer->render(cfg, scene, &st, &warnings);
      summary.rays.camera_rays += st.camera_rays;
      summary.rays.extension_rays += st.extension_rays;
      summary.rays.shadow_rays += st.shadow_rays;
      summary.rays.dropped_samples += st.dropped_samples;
      summary.rays.build_seconds += st.build_seconds;
      summary.rays.trace_seconds += st.trace_seconds;
      if (st.dropped_samples > 0)
        warnings.push_back(fmt::format("frame {}: {} non-finite path samples were dropped", frame, st.dropped_samples));
    }
    for (const auto& w : warnings) spdlog::warn("{}", w);
    summary.warnings.insert(summary.warnings.end(), warnings.begin(), warnings.end());
    write_png(frame_png(req.dir, frame), img, cfg.exposure);
    if (req.exr) write_exr(out / fmt::format("frame_{:04d}.exr", frame), img, cfg.exposure);
    if (req.on_frame_written) req.on_frame_written(frame);
    ++summary.frames;
    progress.milestone(static_cast<double>(i + 1), fmt::format("frame {}", frame));
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish(fmt::format("{} frame(s) in {}", summary.frames, out.string()));
  return summary;
}

}  // namespace mpsfx::render
