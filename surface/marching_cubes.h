#pragma once
// Marching Cubes (Lorensen & Cline 1987) over a sparse OpenVDB grid, with our own case table.
//
// Why not openvdb::tools::volumeToMesh here: the `levelset` method already uses it, and it is a dual scheme (one
// vertex per cell, placed from the cell's edge crossings, quads across sign-changing edges, adaptive merging).
// The `mc` method is meant to be the primal alternative the issue names: vertices exactly on the grid edges by
// linear interpolation of the field, triangles from the 256-case table. The table is generated, not copied: on
// each cube face the crossing edges are joined so that inside corners are kept apart (the face's ambiguity is
// resolved by its four corner signs alone, so both cubes sharing a face agree and the mesh is watertight); the
// face segments link into loops around the cube, each fanned into triangles wound counter-clockwise seen from
// outside (phi >= 0 is outside).
#include <array>
#include <cstdint>
#include <vector>

#include "surface/grid.h"
#include "surface/mesh.h"

namespace mpsfx::surface {

struct MarchingCubesTable {
  // Cube corner c sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e joins corner edge_corner[e][0]
  // (the one with the smaller coordinate) to edge_corner[e][1] along axis edge_axis[e].
  std::array<std::array<int, 2>, 12> edge_corner{};
  std::array<int, 12> edge_axis{};
  // For each case (bit c set = corner c inside, phi < 0): triangles as triples of edge ids.
  std::array<std::vector<std::array<std::uint8_t, 3>>, 256> triangles;
};
const MarchingCubesTable& marching_cubes_table();

// Triangulates the zero level set of `field` (negative inside). Inactive voxels read as the background, which
// must be positive (outside). Vertex normals are area-weighted face normals. Deterministic for any thread count.
TriangleMesh marching_cubes(const FloatGrid& field);

}  // namespace mpsfx::surface
