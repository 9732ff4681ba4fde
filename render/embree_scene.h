#pragma once
// Embree 3 plumbing shared by the path tracer and the preview's sanity checks: one device, one BVH per frame.
// Internal to render/ (.cpp files only): it pulls in the Embree headers.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <embree3/rtcore.h>
#include <Eigen/Core>

#include "render/frame_scene.h"
#include "render/render_config.h"

namespace mpsfx::render {

class EmbreeDevice {
public:
  // threads: 0 = Embree's default; isa: "" (best available) or an Embree ISA name ("sse4.2", "avx2", "avx512").
  EmbreeDevice(int threads, const std::string& isa);
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDevice get() const { return device_; }

private:
  RTCDevice device_ = nullptr;
};

// A unit vector in three signed 16-bit fixed-point components (resolution 3e-5): the shading normals' storage,
// half the memory of floats, so more of a large mesh's normals stay in cache for the incoherent rays.
struct PackedNormal {
  std::int16_t c[3];
  static PackedNormal pack(const Eigen::Vector3f& n) {
    PackedNormal p;
    for (int i = 0; i < 3; ++i)
      p.c[i] = static_cast<std::int16_t>(std::lrint(std::clamp(n[i], -1.0f, 1.0f) * 32767.0f));
    return p;
  }
  Eigen::Vector3f unpack() const {
    return Eigen::Vector3f(static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])) *
           (1.0f / 32767.0f);
  }
};

// What a hit's geometry ID refers to.
struct GeomData {
  enum Kind : std::uint8_t { Mesh, Floor, Light } kind = Mesh;
  int material = -1;  // RenderConfig::materials index (meshes and floor)
  int light = -1;     // RenderConfig::lights index
  int mesh = -1;      // FrameScene::meshes index
  const Eigen::Vector3f* positions = nullptr;
  const Eigen::Vector3f* normals = nullptr;  // null: flat shading
  const std::array<PackedNormal, 3>* corner_normals = nullptr;  // per triangle, its vertices' normals (unit)
  const std::array<std::uint32_t, 3>* triangles = nullptr;
};

class SceneBvh {
public:
  // Meshes of `scene`, plus the floor and the area lights when `with_emitters_and_floor`.
  SceneBvh(const EmbreeDevice& device, const FrameScene& scene, const RenderConfig& cfg, bool with_emitters_and_floor,
           RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM);
  ~SceneBvh();
  SceneBvh(const SceneBvh&) = delete;
  SceneBvh& operator=(const SceneBvh&) = delete;

  RTCScene scene() const { return scene_; }
  const GeomData& geom(unsigned id) const { return geoms_[id]; }
  float epsilon() const { return epsilon_; }  // ray offset from surfaces, m
  double build_seconds() const { return build_seconds_; }

  // Indices of the closed meshes that contain p (ray-crossing parity voted over 14 directions).
  std::vector<int> meshes_containing(const Eigen::Vector3f& p) const;

private:
  RTCScene scene_ = nullptr;
  std::vector<GeomData> geoms_;
  std::vector<Eigen::Vector3f> floor_pos_, floor_nrm_, light_pos_;
  // Vertex normals gathered per triangle: one cache line per shading normal instead of three scattered loads.
  std::vector<std::vector<std::array<PackedNormal, 3>>> corner_normals_;
  std::vector<std::array<std::uint32_t, 3>> quad_tris_;
  float epsilon_ = 1e-4f;
  double build_seconds_ = 0.0;
};

// Media the camera starts in (dielectric meshes containing it, by material index, lowest priority first).
// Throws InputError naming the frame if the camera is inside an opaque mesh.
std::vector<int> camera_media(const SceneBvh& bvh, const FrameScene& scene, const RenderConfig& cfg,
                              std::vector<std::string>* warnings);

// Flush-to-zero and denormals-are-zero for the current thread while in scope (Embree's advice for every thread
// that traces); restores the previous mode.
class DenormalsOff {
public:
  DenormalsOff();
  ~DenormalsOff();

private:
  unsigned saved_;
};

}  // namespace mpsfx::render
