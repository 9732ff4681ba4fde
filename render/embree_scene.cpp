#include "render/embree_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include <pmmintrin.h>
#include <xmmintrin.h>

#include <fmt/format.h>

#include "render/sampling.h"
#include "sim/util/error.h"

namespace mpsfx::render {

DenormalsOff::DenormalsOff() : saved_(_mm_getcsr()) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}
DenormalsOff::~DenormalsOff() { _mm_setcsr(saved_); }

EmbreeDevice::EmbreeDevice(int threads, const std::string& isa) {
  std::string config;
  if (threads > 0) config += fmt::format("threads={}", threads);
  if (!isa.empty()) config += (config.empty() ? "" : ",") + ("isa=" + isa);
  device_ = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!device_) throw std::runtime_error("Embree: cannot create a device (config \"" + config + "\")");
}

EmbreeDevice::~EmbreeDevice() { rtcReleaseDevice(device_); }

static unsigned attach_triangles(RTCDevice dev, RTCScene scene, const Eigen::Vector3f* pos, std::size_t nv,
                                 const std::array<std::uint32_t, 3>* tris, std::size_t nt) {
  RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree-allocated buffers are padded for its 16-byte vertex loads.
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
  auto* ix = static_cast<std::uint32_t*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), nt));
  if (!v || !ix) {
    rtcReleaseGeometry(g);
    throw std::runtime_error("Embree: cannot allocate geometry buffers");
  }
  for (std::size_t i = 0; i < nv; ++i)
    for (int c = 0; c < 3; ++c) v[3 * i + c] = pos[i][c];
  for (std::size_t i = 0; i < nt; ++i)
    for (int c = 0; c < 3; ++c) ix[3 * i + c] = tris[i][c];
  rtcCommitGeometry(g);
  const unsigned id = rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
  return id;
}

SceneBvh::SceneBvh(const EmbreeDevice& device, const FrameScene& fs, const RenderConfig& cfg, bool with_extras,
                   RTCBuildQuality quality) {
  const auto t0 = std::chrono::steady_clock::now();
  scene_ = rtcNewScene(device.get());
  rtcSetSceneBuildQuality(scene_, quality);
  Eigen::AlignedBox3f box;
  auto add = [&](GeomData gd, const Eigen::Vector3f* pos, std::size_t nv, const std::array<std::uint32_t, 3>* tris,
                 std::size_t nt) {
    gd.positions = pos;
    gd.triangles = tris;
    const unsigned id = attach_triangles(device.get(), scene_, pos, nv, tris, nt);
    if (id >= geoms_.size()) geoms_.resize(id + 1);
    geoms_[id] = gd;
  };
  corner_normals_.reserve(fs.meshes.size());  // stable storage: GeomData keeps pointers into it
  for (std::size_t i = 0; i < fs.meshes.size(); ++i) {
    const auto& m = fs.meshes[i].mesh;
    GeomData gd;
    gd.kind = GeomData::Mesh;
    gd.material = fs.meshes[i].material;
    gd.mesh = static_cast<int>(i);
    gd.normals = m.normals.size() == m.positions.size() ? m.normals.data() : nullptr;
    if (gd.normals) {
      auto& cn = corner_normals_.emplace_back(m.triangles.size());
      for (std::size_t t = 0; t < m.triangles.size(); ++t)
        for (int c = 0; c < 3; ++c) cn[t][c] = PackedNormal::pack(unit(m.normals[m.triangles[t][c]]));
      gd.corner_normals = cn.data();
    }
    add(gd, m.positions.data(), m.positions.size(), m.triangles.data(), m.triangles.size());
    box.extend(m.bounds());
  }
  quad_tris_ = {{0, 1, 2}, {0, 2, 3}};
  if (with_extras) {
    if (cfg.floor.enabled) {
      const float e = cfg.floor.extent, y = fs.floor_height;
      // Counter-clockwise seen from above, so the face normal is +y.
      floor_pos_ = {{-e, y, e}, {e, y, e}, {e, y, -e}, {-e, y, -e}};
      GeomData gd;
      gd.kind = GeomData::Floor;
      gd.material = cfg.floor.material;
      add(gd, floor_pos_.data(), 4, quad_tris_.data(), 2);
    }
    light_pos_.reserve(4 * cfg.lights.size());  // stable storage: GeomData keeps pointers into it
    for (std::size_t l = 0; l < cfg.lights.size(); ++l) {
      for (int c = 0; c < 4; ++c) light_pos_.push_back(cfg.lights[l].corner(c));
      GeomData gd;
      gd.kind = GeomData::Light;
      gd.light = static_cast<int>(l);
      add(gd, light_pos_.data() + 4 * l, 4, quad_tris_.data(), 2);
    }
  }
  rtcCommitScene(scene_);
  if (cfg.ray_epsilon > 0.0f) {
    epsilon_ = cfg.ray_epsilon;
  } else {
    // Float positions carry ~1e-7 relative error; offset rays well above that but far below feature sizes.
    const float scale = box.isEmpty() ? 1.0f : std::max({box.max().cwiseAbs().maxCoeff(), box.min().cwiseAbs().maxCoeff(),
                                                        box.diagonal().norm()});
    epsilon_ = 2e-5f * std::max(scale, 1e-3f);
  }
  build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

SceneBvh::~SceneBvh() { rtcReleaseScene(scene_); }

std::vector<int> SceneBvh::meshes_containing(const Eigen::Vector3f& p) const {
  DenormalsOff ftz;
  std::vector<Eigen::Vector3f> dirs;
  for (int a = 0; a < 3; ++a)
    for (float s : {-1.0f, 1.0f}) {
      Eigen::Vector3f d = Eigen::Vector3f::Zero();
      d[a] = s;
      dirs.push_back(d);
    }
  for (float x : {-1.0f, 1.0f})
    for (float y : {-1.0f, 1.0f})
      for (float z : {-1.0f, 1.0f}) dirs.push_back(Eigen::Vector3f(x, y + 0.01f * x, z - 0.013f * y).normalized());
  std::map<int, int> votes;  // mesh -> number of directions with an odd crossing count
  for (const auto& d : dirs) {
    std::map<int, int> crossings;
    float tnear = 0.0f;
    for (int guard = 0; guard < 10000; ++guard) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      RTCRayHit rh{};
      rh.ray.org_x = p.x();
      rh.ray.org_y = p.y();
      rh.ray.org_z = p.z();
      rh.ray.dir_x = d.x();
      rh.ray.dir_y = d.y();
      rh.ray.dir_z = d.z();
      rh.ray.tnear = tnear;
      rh.ray.tfar = std::numeric_limits<float>::infinity();
      rh.ray.mask = 0xffffffffu;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene_, &ctx, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
      const GeomData& g = geoms_[rh.hit.geomID];
      if (g.kind == GeomData::Mesh) ++crossings[g.mesh];
      tnear = std::nextafter(rh.ray.tfar, std::numeric_limits<float>::infinity()) + epsilon_;
    }
    for (const auto& [mesh, n] : crossings)
      if (n % 2 == 1) ++votes[mesh];
  }
  std::vector<int> inside;
  for (const auto& [mesh, n] : votes)
    if (2 * n > static_cast<int>(dirs.size())) inside.push_back(mesh);
  return inside;
}

std::vector<int> camera_media(const SceneBvh& bvh, const FrameScene& fs, const RenderConfig& cfg,
                              std::vector<std::string>* warnings) {
  std::vector<int> media;
  const Eigen::Vector3f& c = cfg.camera.position;
  for (int mesh : bvh.meshes_containing(c)) {
    const Material& m = cfg.materials[fs.meshes[mesh].material];
    if (!m.transmissive())
      throw InputError(fs.meshes[mesh].label, fmt::format("frame {}", fs.frame),
                       fmt::format("the camera at ({}, {}, {}) is inside this opaque mesh ('{}'); move the camera",
                                   c.x(), c.y(), c.z(), m.name));
    if (warnings)
      warnings->push_back(fmt::format("frame {}: the camera is inside {} ('{}'): rendering from within that medium",
                                      fs.frame, fs.meshes[mesh].label, m.name));
    media.push_back(fs.meshes[mesh].material);
  }
  std::stable_sort(media.begin(), media.end(),
                   [&](int a, int b) { return cfg.materials[a].priority < cfg.materials[b].priority; });
  return media;
}

}  // namespace mpsfx::render
