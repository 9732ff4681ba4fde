#pragma once
// The scene's "render" block, checked (unknown keys are errors) and completed with defaults: camera, lights (area
// lights and a sky), one material per scene material and solid, the floor, and sampling settings.
// scenes/SCHEMA.md, section "render block", documents every key.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "render/camera.h"
#include "render/material.h"
#include "sim/util/params.h"

namespace mpsfx::render {

// A one-sided rectangular emitter facing `normal`, uniform radiance.
struct AreaLight {
  Eigen::Vector3f center, normal, u, v;  // u, v: unit edge directions
  float width = 1.0f, height = 1.0f;
  Rgb radiance{1.0f, 1.0f, 1.0f};        // W / (m^2 sr) per channel
  float area() const { return width * height; }
  Eigen::Vector3f corner(int i) const;   // 0..3, counter-clockwise seen from the lit side
};

// Environment light: radiance by direction, blending horizon -> zenith with the direction's height, and a
// uniform ground colour below the horizon.
struct Sky {
  bool enabled = false;
  Rgb zenith{0.0f, 0.0f, 0.0f}, horizon{0.0f, 0.0f, 0.0f}, ground{0.0f, 0.0f, 0.0f};
  Rgb radiance(const Eigen::Vector3f& d) const {
    if (d.y() < 0.0f) return ground;
    return horizon + (zenith - horizon) * d.y();
  }
};

struct Floor {
  bool enabled = false;
  bool auto_height = true;  // true: just under the lowest point of the frame's meshes
  float height = 0.0f;      // y of the plane, m, when not automatic
  float extent = 20.0f;  // half size of the square, m
  int material = -1;     // index into RenderConfig::materials
};

struct RenderConfig {
  std::string renderer = "embree";  // "embree" or "gl"
  Camera camera;
  std::vector<AreaLight> lights;
  Sky sky;
  Floor floor;
  std::vector<Material> materials;
  std::map<std::string, int> material_index;  // scene material or solid name -> materials[]
  int spp = 64;
  int max_depth = 12;
  int rr_depth = 4;           // Russian roulette starts after this many bounces
  float max_radiance = 0.0f;  // per-sample clamp of path contributions (0: none; biased when set)
  double exposure = 0.0;      // EV applied when writing PNG/EXR
  std::uint64_t seed = 0;
  float ray_epsilon = 0.0f;   // 0: chosen from the scene size
  // Caustics (light reaching a diffuse surface only via perfectly specular reflection or refraction).
  // false (default, like a renderer's "caustics off"): shadow rays pass smooth dielectric interfaces with Fresnel
  // transmission and Beer–Lambert absorption, refraction ignored, and a path that met a smooth surface after a
  // diffuse or glossy bounce no longer collects light from emitters (no double counting). Clean direct light under
  // water and behind glass at low sample counts. true: unbiased path tracing; light through or off smooth surfaces
  // arrives only along sampled paths (noisy with small lights).
  bool caustics = false;
  double movie_fps = 0.0;     // frame rate of the movie; 0: the simulation's output rate (real time)
  int gl_samples = 1;         // MSAA samples of the OpenGL preview (1: none; 4 costs llvmpipe about 4x)

  int material_of(const std::string& name) const;  // -1 when unknown
};

// What the render block is read against: the materials the simulation declared and the solids that have meshes.
struct SceneInfo {
  struct Named {
    std::string name, kind;
  };
  std::vector<Named> materials;  // from the cache manifest (kind: fluid, wall, elastic, ...)
  std::vector<std::string> solids;  // DIR/mesh/solid_<name>_NNNN.ply names without a manifest material
  std::optional<Eigen::AlignedBox3f> domain;  // the simulation domain (frames the default camera)
  int dimension = 3;
};

// Domain and dimension from a scene JSON's top level (read without claiming the simulator's keys).
void read_scene_extent(const nlohmann::json& scene, SceneInfo& info);

// Parses `render` (an object or empty). InputError names the file and JSON path of anything wrong.
RenderConfig parse_render_config(const Params& render, const SceneInfo& info);
// The movie's frame rate: the scene's render.movie_fps if set (checked by parse_render_config), else sim_fps.
double movie_fps(const nlohmann::json& scene, double sim_fps);

// Command-line overrides, applied after parsing; checked like the JSON keys.
void check_image_size(int width, int height, const std::string& where);
void check_spp(int spp, const std::string& where);

}  // namespace mpsfx::render
