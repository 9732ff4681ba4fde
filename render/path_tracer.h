#pragma once
// Unidirectional path tracer on Embree 3.
//
// Next-event estimation at every non-specular vertex (one light chosen uniformly among the area lights and the
// sky), combined with BSDF sampling by multiple importance sampling (power heuristic). Russian roulette after
// RenderConfig::rr_depth bounces. Nested dielectrics by priority with Beer–Lambert absorption along every segment
// inside a medium. Box-filtered pixels, tiles of 16x16 in parallel (TBB). Every random number comes from a
// counter-based generator keyed by (seed, pixel, sample), so an image is bit-identical for any thread count and
// tile order.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "render/frame_scene.h"
#include "render/image.h"
#include "render/render_config.h"

namespace mpsfx::render {

struct TraceStats {
  std::uint64_t camera_rays = 0, extension_rays = 0, shadow_rays = 0;
  std::uint64_t primary_hits = 0;     // raw_primary_rays only: rays that hit something
  std::uint64_t dropped_samples = 0;  // non-finite path contributions (counted, not added)
  double build_seconds = 0.0, trace_seconds = 0.0;
  std::uint64_t rays() const { return camera_rays + extension_rays + shadow_rays; }
};

struct EmbreeOptions {
  int threads = 0;   // Embree's own worker count (0: default); our tiles follow the TBB limit in force
  std::string isa;   // "" (best available) or an Embree ISA name, e.g. "avx2"
};

class PathTracer {
public:
  explicit PathTracer(const EmbreeOptions& options = {});
  ~PathTracer();
  PathTracer(const PathTracer&) = delete;
  PathTracer& operator=(const PathTracer&) = delete;

  // Builds the frame's BVH once and renders cfg.camera's image. Warnings (camera inside a medium) are appended.
  Image render(const RenderConfig& cfg, const FrameScene& scene, TraceStats* stats = nullptr,
               std::vector<std::string>* warnings = nullptr);

  // Benchmark reference: the raw rtcIntersect1 rate of the same scene's BVH (built as render() builds it), with
  // one coherent primary ray through each pixel centre, `passes` times, tiles in parallel. No shading.
  TraceStats raw_primary_rays(const RenderConfig& cfg, const FrameScene& scene, int passes);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpsfx::render
