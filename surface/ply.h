#pragma once
// Binary PLY (Turk 1994; little-endian, version 1.0) for triangle meshes with vertex normals.
// Written: vertex {float x, y, z, nx, ny, nz}, face {list uchar int vertex_indices}, plus "comment" lines.
// Read: any binary_little_endian or ascii PLY whose vertex element has float/double x, y, z (optionally nx, ny,
// nz; other properties are skipped) and whose faces are triangles; that covers what Blender, Houdini and
// MeshLab write. Anything else is an InputError naming the file and the reason.
#include <filesystem>
#include <string>
#include <vector>

#include "surface/mesh.h"

namespace mpsfx::surface {

// Writes atomically (temporary file + rename): a reader never sees half a mesh. Normals are written as
// stored; if `m.normals` is empty they are computed first.
void write_ply(const std::filesystem::path& file, const TriangleMesh& m, const std::vector<std::string>& comments = {});

// The mesh and the header's comment lines.
struct PlyFile {
  TriangleMesh mesh;
  std::vector<std::string> comments;
};
PlyFile read_ply(const std::filesystem::path& file);

}  // namespace mpsfx::surface
