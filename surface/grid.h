#pragma once
// OpenVDB types shared by the surface layer's internals. Included only by surface/*.cpp and the surface tests:
// it pulls in openvdb.h (no tool templates). Every grid of one frame uses voxel_transform(dx), so grids of
// different materials line up voxel for voxel and CSG needs no resampling.
#include <openvdb/openvdb.h>

namespace mpsfx::surface {

using FloatGrid = openvdb::FloatGrid;

// Linear transform of voxel size dx whose voxel (0,0,0) is centred at the world origin.
inline openvdb::math::Transform::Ptr voxel_transform(double dx) {
  return openvdb::math::Transform::createLinearTransform(dx);
}

// Idempotent and thread-safe (OpenVDB guards it); every entry point that builds grids calls it.
inline void ensure_openvdb_initialized() { openvdb::initialize(); }

}  // namespace mpsfx::surface
