#pragma once
// A triangle mesh as the surface layer produces it: shared vertices, one unit normal per vertex, triangles wound
// counter-clockwise seen from outside (right-hand normal points out of the material). Nothing here knows OpenVDB.
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace mpsfx::surface {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions;  // m
  std::vector<Eigen::Vector3f> normals;    // unit, one per position; empty until compute_vertex_normals()
  std::vector<std::array<std::uint32_t, 3>> triangles;

  std::size_t vertex_count() const { return positions.size(); }
  std::size_t triangle_count() const { return triangles.size(); }
  bool empty() const { return triangles.empty(); }

  // Area-weighted average of the incident face normals (Max 1999 weighs by angle; area weighting is what
  // the right-hand rule of a closed mesh makes consistent and it is cheap). Unreferenced vertices get (0,0,0).
  void compute_vertex_normals();
  // Appends `other`, re-indexing its triangles. Normals are kept only if both have them.
  void append(const TriangleMesh& other);
  // Applies an affine transform (row-major 4x4, last row 0 0 0 1) to positions and its inverse transpose to
  // normals. A transform with negative determinant (a mirror) also reverses the winding so "outside" stays out.
  void transform(const Eigen::Matrix4d& m);
  // Drops triangles with a repeated vertex index and vertices no triangle uses.
  void remove_unreferenced_and_degenerate();
};

}  // namespace mpsfx::surface
