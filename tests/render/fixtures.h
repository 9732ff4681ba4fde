#pragma once
// Shared helpers of the render tests: scenes built from analytic meshes, temporary directories, pixel averages.
#include <filesystem>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "render/frame_scene.h"
#include "render/image.h"
#include "render/mesh.h"
#include "render/render_config.h"

namespace mpsfx::render::test {

// A fresh, empty directory under the system temporary directory, removed on destruction.
class TempDir {
public:
  explicit TempDir(const std::string& tag) {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("mpsfx_render_" + tag + "_" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

private:
  std::filesystem::path path_;
};

// Parses a render block against the given materials (name, kind) and solids.
inline RenderConfig config(const std::string& render_json, std::vector<SceneInfo::Named> materials,
                           std::vector<std::string> solids = {}) {
  SceneInfo info;
  info.materials = std::move(materials);
  info.solids = std::move(solids);
  const Params p = Params::from_json(nlohmann::json::parse(render_json), "test.json");
  return parse_render_config(p, info);
}

inline void add_mesh(FrameScene& fs, const RenderConfig& cfg, const std::string& material, TriMesh mesh,
                     bool solid = false) {
  SceneMesh sm;
  sm.label = material + ".ply";
  sm.material = cfg.material_of(material);
  sm.solid = solid;
  sm.mesh = std::move(mesh);
  fs.meshes.push_back(std::move(sm));
}

// Mean of channel c over the pixel rectangle [x0, x1) x [y0, y1).
inline double mean(const Image& img, int x0, int y0, int x1, int y1, int c) {
  double s = 0.0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) s += img.at(x, y)[c];
  return s / static_cast<double>((x1 - x0) * (y1 - y0));
}

inline DisplayImage display(const Image& img, double exposure = 0.0) {
  DisplayImage d;
  d.width = img.width;
  d.height = img.height;
  const auto bytes = to_srgb8(img, exposure);
  d.rgb.resize(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) d.rgb[i] = bytes[i] / 255.0f;
  return d;
}

}  // namespace mpsfx::render::test
