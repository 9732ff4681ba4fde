#pragma once
// Triangle meshes as the renderers consume them, and their files.
//
// PLY is read by our own strict reader (binary little-endian or ASCII; any scalar property types; faces as a
// list of any count/index type, polygons fanned into triangles). Why not Assimp for PLY: Assimp 5.2 accepted a
// truncated binary PLY, a header without any body and out-of-range face indices without an error (checked when
// this was written), and this layer must turn every broken file into an error naming it. OBJ and STL (hand-made
// tool meshes) go through Assimp, with the same validation afterwards.
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mpsfx::render {

struct TriMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  // per vertex, unit length; same size as positions
  std::vector<std::array<std::uint32_t, 3>> triangles;

  bool empty() const { return triangles.empty() || positions.empty(); }
  Eigen::AlignedBox3f bounds() const;
  void append(const TriMesh& other);
};

// Throws InputError naming the file: missing, unsupported format, truncated, malformed header, non-finite
// coordinates, face indices out of range. A file with zero vertices or zero faces loads as an empty mesh.
// Missing or degenerate normals are replaced by area-weighted vertex normals.
TriMesh load_mesh(const std::filesystem::path& file);

// Binary little-endian PLY: float x y z nx ny nz, faces as uchar count + int indices. Atomic.
void write_ply(const std::filesystem::path& file, const TriMesh& mesh);

// Area-weighted vertex normals from the triangles (unit length; +y for isolated vertices).
void compute_vertex_normals(TriMesh& mesh);

// Analytic shapes for tests, goldens and benchmarks; normals are exact (sphere) or flat per face (box).
TriMesh make_sphere(const Eigen::Vector3f& center, float radius, int rings, int segments);
TriMesh make_box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
// An open-top tank: floor slab and four wall slabs of thickness t around the inner box lo..hi.
TriMesh make_tank(const Eigen::Vector3f& inner_lo, const Eigen::Vector3f& inner_hi, float t);

}  // namespace mpsfx::render
