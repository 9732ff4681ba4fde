#pragma once
// Measurements of triangle meshes used by the tests, the benchmark and the verb's summary: enclosed volume, area,
// topology (closed, manifold, consistently oriented), and the distance between two surfaces.
#include <cstddef>
#include <limits>

#include <Eigen/Core>

#include "surface/mesh.h"

namespace mpsfx::surface {

// Signed volume by the divergence theorem, sum over triangles of a.(b x c)/6. Positive for a closed mesh whose
// normals point outward; a cavity (inward-facing inner shell) subtracts its volume, as it should.
double enclosed_volume(const TriangleMesh& m);
double surface_area(const TriangleMesh& m);

struct TopologyReport {
  std::size_t edges = 0;               // distinct undirected edges
  std::size_t boundary_edges = 0;      // used by one triangle: a hole
  std::size_t nonmanifold_edges = 0;   // used by three or more triangles
  std::size_t misoriented_edges = 0;   // used twice in the same direction: neighbours disagree on "outside"
  std::size_t degenerate_triangles = 0;  // a repeated vertex index
  long euler_characteristic = 0;       // V - E + F over referenced vertices; 2 per sphere-like shell
  // Every edge shared by exactly two triangles, traversed once in each direction.
  bool closed_manifold() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0 && degenerate_triangles == 0;
  }
};
TopologyReport check_topology(const TriangleMesh& m);

// Merges vertices closer than `tolerance` (grid hashing); for meshes emitted with split vertices per face
// (flat-shaded solids), whose closedness is a property of positions, not indices.
TriangleMesh weld_vertices(const TriangleMesh& m, float tolerance);

// Exact distance from a point to a triangle (Ericson, Real-Time Collision Detection, 5.1.5).
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c);

// Symmetric Hausdorff distance sampled at the vertices: max over the vertices of each mesh of the exact
// distance to the other mesh's triangles. Uses a uniform grid over the triangles, so it is fast for meshes of
// even size. An empty mesh against a non-empty one gives +infinity; two empty meshes 0.
double hausdorff_distance(const TriangleMesh& a, const TriangleMesh& b);

struct Box3 {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  bool empty() const { return !(min.x() <= max.x()); }
};
Box3 bounding_box(const TriangleMesh& m);

}  // namespace mpsfx::surface
