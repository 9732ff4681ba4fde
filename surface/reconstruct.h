#pragma once
// One frame's particles -> one closed surface per material, by either method, with interfaces between
// materials and the 2D slab handled the same way for both.
//
// Per material:  levelset: ParticlesToLevelSet (radius from l0) -> LevelSetFilter passes -> calibration offset
//                mc:       Zhu & Bridson 2005 field on a sparse grid (calibrated particle radius)
// then:          split where it meets other materials (grid_ops.h): a water mesh gets a cavity where the air
//                is, and its wall is the bubble's surface
//                2D only: clipped to the slab |z| <= depth/2 (the particles were extruded along z)
//                mesh: volumeToMesh (levelset) or our Marching Cubes (mc); level set: the grid itself
//                (levelset) or meshToLevelSet of the mesh (mc, whose field is not a distance)
//
// Calibration: the pipeline is run once on a flat, laterally large lattice block of spacing l0, and the offset
// (levelset) or particle radius (mc) is chosen so that block's top surface lies on its cell faces, l0/2 above
// the top particle layer, as the cache's cell-centred fluid blocks are defined (a block's volume is exactly
// its box). Without it, spheres of radius l0 would make every fluid about 0.35 l0 too thick.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "surface/grid.h"
#include "surface/mesh.h"
#include "surface/settings.h"

namespace mpsfx::surface {

struct MaterialParticles {
  std::string name;
  std::vector<Eigen::Vector3f> positions;  // m; 2D frames: z = 0
};

struct Calibration {
  double levelset_offset = 0.0;   // m the filtered level set is eroded by (negative: dilated)
  double zhu_bridson_radius = 0.0;  // m, the r of the mc field
  double measured_height = 0.0;   // block top above its top particle layer before correction, l0
};

struct MaterialSurface {
  std::string name;
  TriangleMesh mesh;
  FloatGrid::Ptr level_set;     // narrow-band signed distance (half-width 3 voxels), voxel_transform(dx)
  std::size_t particles = 0;    // in the cache (before 2D extrusion)
};

// Grids that would not fit in the memory allowed. Thrown before any grid is built, so it comes at once (a
// voxel far too small for the fluid would otherwise fill memory for hours).
class MemoryLimitError : public std::runtime_error {
public:
  MemoryLimitError(double needed_bytes, double allowed_bytes, const std::string& what);
  double needed() const { return needed_; }
  double allowed() const { return allowed_; }

private:
  double needed_, allowed_;
};

// Bytes of memory the system reports available (MemAvailable), or 0 if unknown.
double available_memory_bytes();

// Estimated peak memory (bytes) to surface one material of `count` particles (before the 2D extrusion) at these
// settings. The sparse grids cover the fluid's volume (count l0^3, in 2D times the extruded layers) grown by what
// the method reaches beyond the particles; the estimate takes the most compact shape of that volume, a cube, so
// it is a lower bound of the fluid's real footprint up to the per-voxel costs (measured peaks: docs/surface.md).
// Needs nothing but the settings: it is checked before the calibration and before every frame.
double estimate_surface_bytes(const SurfaceSettings& settings, double l0, int dimension, std::size_t count);

class Reconstructor {
public:
  // dimension 2 or 3; l0 the cache's particle spacing (m). Runs the calibration (a few ms to a second) after
  // checking that its grids fit in memory_limit_bytes (0: 75% of the memory available now); the same limit
  // applies to every reconstruct(). Throws MemoryLimitError before building any grid that would not fit.
  Reconstructor(const SurfaceSettings& settings, double l0, int dimension, double memory_limit_bytes = 0.0);

  const SurfaceSettings& settings() const { return s_; }
  const Calibration& calibration() const { return cal_; }
  double voxel_size() const { return dx_; }   // m
  double l0() const { return l0_; }
  int dimension() const { return dim_; }
  double slab_margin() const { return margin_; }  // m the 2D extrusion reaches beyond each slab face

  double memory_limit() const { return limit_; }  // bytes

  // Surfaces every material (in the given order). Materials without particles give an empty mesh and level
  // set. Throws std::invalid_argument for settings the grid cannot honour (e.g. radius < 1.5 voxels) and for
  // positions the grid cannot index (non-finite, or beyond 2^30 voxels from the origin), MemoryLimitError
  // (before any grid work) when the materials' grids together would exceed the memory limit.
  std::vector<MaterialSurface> reconstruct(const std::vector<MaterialParticles>& materials) const;

  // The 3D particles a material is surfaced from: the positions themselves in 3D; in 2D, copies at z = j l0
  // for |z| <= depth/2 + slab_margin().
  std::vector<Eigen::Vector3f> particles_3d(const std::vector<Eigen::Vector3f>& positions) const;

private:
  FloatGrid::Ptr material_grid(const std::vector<Eigen::Vector3f>& pts) const;  // before interfaces and slab
  void calibrate();

  SurfaceSettings s_;
  double l0_, dx_, margin_ = 0.0, limit_ = 0.0;
  int dim_;
  Calibration cal_;
};

// How far (l0) the filters can move information: sizes the calibration block and the 2D extrusion.
double filter_reach(const std::vector<FilterOp>& ops);
// How far (m) a material's grids reach beyond its particles: the method's support, the filters' reach and two
// voxels; the calibration block's half-width and the 2D extrusion's margin beyond the slab faces.
double support_margin(const SurfaceSettings& settings, double l0);

}  // namespace mpsfx::surface
