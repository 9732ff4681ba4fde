#pragma once
// The scene's "surface" block, typed (see scenes/SCHEMA.md, section "surface block"). Lengths given "in l0" are
// multiples of the cache's particle spacing, so one block suits every resolution of a scene; the few absolute
// lengths are in metres.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/util/params.h"

namespace mpsfx::surface {

enum class Method { LevelSet, MarchingCubes };
std::string method_name(Method m);           // "levelset", "mc"
std::optional<Method> parse_method(const std::string& s);

// One smoothing pass of the level-set method (openvdb::tools::LevelSetFilter), sized physically so the result
// hardly depends on the voxel size: widths and offsets in l0, flow times in l0^2.
struct FilterOp {
  enum class Kind { Dilate, Erode, MeanCurvature, Laplacian, Gaussian, Mean, Median };
  Kind kind = Kind::MeanCurvature;
  double amount = 0.0;  // distance (dilate/erode, l0), time (mean_curvature/laplacian, l0^2), width (l0)
};
std::string filter_name(FilterOp::Kind k);

// Re-normalisation after every filter pass (LevelSetTracker): first-order upwind, one iteration (fast), or
// OpenVDB's default HJWENO5 with three iterations (4-5x slower filters; flow rates exact to ~1%, where first
// order makes mean-curvature flow about 12% too fast and offsets about 1% short; see docs/surface.md).
enum class Renormalization { FirstOrder, Weno5 };

struct LevelSetSettings {
  double radius = 1.0;       // particle sphere radius, l0 (>= 0.87 so a lattice's spheres overlap)
  std::vector<FilterOp> filters = default_filters();
  Renormalization renormalization = Renormalization::FirstOrder;
  double adaptivity = 0.0;   // openvdb::tools::volumeToMesh adaptivity in [0, 1]; 0 = uniform quads
  static std::vector<FilterOp> default_filters();
};

struct MarchingCubesSettings {
  double kernel_radius = 1.5;  // Zhu & Bridson 2005 kernel support R, l0
};

struct SurfaceSettings {
  Method method = Method::LevelSet;
  // Voxel size, l0. Not 0.5: a voxel that divides l0 (1/2, 1/3, 1/4) lines the voxels up with a lattice of
  // particles (every simulation's first frame, water at rest), so the lattice's bumps, l0 apart, alias
  // coherently over a whole face and its height depends on where the lattice sits: by 0.08 l0 for the
  // levelset method at 0.5 with the earlier filters (the chart's alignment spread). At 0.6 (5 voxels per 3 l0)
  // the phases differ from voxel to voxel and average out (0.016 l0), at less cost than 0.5.
  double voxel = 0.6;
  double slab_depth = 0.0;         // 2D caches: slab depth, m (0 = 20 l0)
  double solid_thickness = 0.0;    // wall thickness of emitted tanks, m (0 = 2 l0)
  bool calibrate = true;           // place a flat lattice's surface on its cell faces (see reconstruct.h)
  LevelSetSettings levelset;
  MarchingCubesSettings mc;

  // Reads the "surface" object of a scene (may be empty); unknown keys are errors naming the JSON path.
  // `l0` resolves the defaults given in l0.
  static SurfaceSettings from_params(const Params& surface_block, double l0);
};

// Every field, resolved (defaults written out): equal JSON, equal settings. `mpsfx run` records it, so a block that
// spells out a default is not taken for a change.
nlohmann::json to_json(const SurfaceSettings& s);

// Why the level-set method cannot run with these settings (its spheres span fewer than kMinRadiusVoxels voxels,
// which ParticlesToLevelSet would drop), or empty when it can or the method is another. `mpsfx surface` and the
// check `mpsfx run` makes before simulating both ask it.
std::string levelset_resolution_problem(const SurfaceSettings& s);

}  // namespace mpsfx::surface
