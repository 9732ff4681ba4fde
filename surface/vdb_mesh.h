#pragma once
// Grid <-> mesh conversions and level-set files, all through OpenVDB (instantiated in vdb_mesh.cpp only).
#include <filesystem>
#include <map>
#include <string>

#include "surface/grid.h"
#include "surface/mesh.h"

namespace mpsfx::surface {

// openvdb::tools::volumeToMesh of the zero level set; quads split along their shorter diagonal, winding made
// counter-clockwise seen from outside (OpenVDB emits the opposite), vertex normals computed.
TriangleMesh level_set_to_mesh(const FloatGrid& grid, double adaptivity);

// Narrow-band level set (half-width kHalfWidth) of a closed mesh: openvdb::tools::meshToLevelSet.
FloatGrid::Ptr mesh_to_level_set(const TriangleMesh& mesh, double dx);

// Writes `grid` (renamed `name`, class level set) to a .vdb file atomically, with string metadata.
void write_level_set(const std::filesystem::path& file, const FloatGrid& grid, const std::string& name,
                     const std::map<std::string, std::string>& metadata);
// Reads the first float grid of a .vdb file; throws InputError naming the file if there is none.
FloatGrid::Ptr read_level_set(const std::filesystem::path& file);

}  // namespace mpsfx::surface
