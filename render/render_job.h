#pragma once
// `mpsfx render` as a library call: DIR/mesh/ -> DIR/frames/frame_NNNN.png (8-bit sRGB) and, on request,
// frame_NNNN.exr (linear half float). Every file is written atomically; a failing frame stops the sequence with
// an error naming it, leaving the frames before it complete.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/path_tracer.h"
#include "render/render_config.h"

namespace mpsfx::render {

struct RenderRequest {
  std::filesystem::path dir;     // reads dir/mesh, writes dir/frames
  nlohmann::json scene;          // the whole scene; its "render" block is read
  std::string scene_label;       // names the scene in errors (the scene file)
  std::vector<SceneInfo::Named> materials;  // the cache manifest's materials
  std::vector<int> frames;       // frame indices, in order
  // Command-line overrides of the render block.
  std::optional<std::string> renderer;
  std::optional<int> spp;
  std::optional<std::pair<int, int>> size;
  bool exr = false;
  bool progress = true;
  int threads = 0;               // Embree's worker count (the TBB limit is the caller's)
  std::string embree_isa;
  // The cache's last frame: frame images after it (an earlier, longer run's) are removed before rendering.
  std::optional<int> last_frame;
  // Called after each frame's files are written (`mpsfx run` records them at once: an interrupted stage keeps them).
  std::function<void(int frame)> on_frame_written;
};

struct RenderSummary {
  int frames = 0;
  std::string renderer;
  double seconds = 0.0;
  TraceStats rays;               // path tracer totals
  std::vector<std::string> warnings;
};

std::filesystem::path frames_dir(const std::filesystem::path& dir);  // dir/frames
std::filesystem::path frame_png(const std::filesystem::path& dir, int frame);  // dir/frames/frame_NNNN.png

// The scene's render block read against the manifest materials and the solids present in dir/mesh, with the
// request's overrides applied.
RenderConfig make_render_config(const RenderRequest& req, const struct MeshDirectory& meshes);
// The same check before any mesh exists (`mpsfx run` validates the block before simulating): solids are the
// names the surface stage will write.
RenderConfig make_render_config(const RenderRequest& req, const std::vector<std::string>& solids);

RenderSummary render_sequence(const RenderRequest& req);

}  // namespace mpsfx::render
