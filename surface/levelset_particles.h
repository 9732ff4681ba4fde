#pragma once
// The `levelset` method's grid stages: particles -> narrow-band signed distance (openvdb::tools::
// ParticlesToLevelSet), smoothing (openvdb::tools::LevelSetFilter), offset, slab clip. All OpenVDB tool templates of
// these stages are instantiated in levelset_particles.cpp only.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "surface/grid.h"
#include "surface/settings.h"

namespace mpsfx::surface {

// Narrow-band half-width of every level set the layer produces, voxels (OpenVDB's recommended 3).
inline constexpr int kHalfWidth = 3;
// The smallest sphere radius, in voxels, ParticlesToLevelSet rasterizes (smaller ones it silently drops).
inline constexpr double kMinRadiusVoxels = 1.5;

struct RasterStats {
  std::size_t particles = 0;   // given
  std::size_t rasterized = 0;  // passed to ParticlesToLevelSet (the others are provably buried)
};

// Union of spheres of `radius` (m) around the points as a narrow-band level set of voxel size dx (m) and
// half-width kHalfWidth. With cull_buried, particles buried deeper than their stencil are not rasterized; the
// result is the same (tested). Throws std::invalid_argument if radius < kMinRadiusVoxels voxels (ParticlesToLevelSet
// would silently drop every particle).
FloatGrid::Ptr rasterize_particles(const std::vector<Eigen::Vector3f>& points, double radius, double dx,
                                   RasterStats* stats = nullptr, bool cull_buried = true);

// A narrow-band level set with the zero crossing of `approx` and true distances in its band (fast sweeping).
FloatGrid::Ptr to_signed_distance(const FloatGrid& approx);

// Runs the filter passes in order (sizes in l0 converted to voxels or iterations for this grid).
// Mean-curvature flow is phi_t = H |grad phi| with H the mean of the principal curvatures (OpenVDB's
// convention): a sphere obeys R^2 = R0^2 - 2 t.
void apply_filters(FloatGrid& grid, const std::vector<FilterOp>& ops, double l0,
                   Renormalization renorm = Renormalization::FirstOrder);
// The flow time (m^2) a mean_curvature or laplacian op really advances on a grid of voxel dx: whole filter
// iterations of dt = dx^2/3 (mean curvature) or dx^2/6 (Laplacian), the nearest count to the time asked, at
// least one. 0 for the other ops.
double flow_time(const FilterOp& op, double l0, double dx);
// Moves the zero level set by `distance` (m) along the outward normal (negative: inward).
void dilate_level_set(FloatGrid& grid, double distance, Renormalization renorm = Renormalization::FirstOrder);

// The zero crossing of `grid` on the vertical line through (x, z), searched in [y0, y1] (m). NaN if none.
double zero_crossing_height(const FloatGrid& grid, double x, double z, double y0, double y1);

// Clips a level set to the slab |z| <= half_depth (CSG intersection with a box covering the grid in x and y).
void clip_to_slab(FloatGrid& grid, double half_depth);

}  // namespace mpsfx::surface
