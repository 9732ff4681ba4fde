#pragma once
// `mpsfx surface`: every selected frame of a particle cache -> DIR/mesh/<material>_NNNN.ply (binary PLY with
// vertex normals), DIR/levelset/<material>_NNNN.vdb (OpenVDB level-set FloatGrid named after the material) and
// DIR/mesh/solid_<name>_NNNN.ply for the scene's rigid walls. Fluid and elastic materials are surfaced; wall
// materials are not (their solids come from the scene's definitions). All files are written atomically.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "sim/cache/cache.h"
#include "surface/settings.h"

namespace mpsfx::surface {

struct SurfaceJobOptions {
  std::filesystem::path dir;             // holds cache/
  std::optional<Method> method;          // overrides the scene's surface.method
  std::optional<double> voxel;           // overrides surface.voxel (in l0)
  double memory_limit_bytes = 0.0;       // 0: 75% of the memory available when the job starts
  bool progress = true;
  // Receives warnings (one line each, e.g. a material without particles); default prints to stderr.
  std::function<void(const std::string&)> warn;
  // Called, one call at a time, after each frame's files are written (`mpsfx run` records them at once: an
  // interrupted stage keeps them).
  std::function<void(const FrameRecord&)> on_frame_written;
};

struct SurfaceJobReport {
  std::size_t frames = 0;
  std::size_t meshes = 0;         // material meshes written (empty ones included)
  std::size_t empty_meshes = 0;
  std::size_t solid_meshes = 0;
  std::size_t triangles = 0;      // over all material meshes
  std::size_t removed_files = 0;  // outputs of names the scene no longer has (remove_foreign_outputs)
  std::size_t frames_in_parallel = 1;
  double seconds = 0.0;
  SurfaceSettings settings;       // after overrides
  double calibration_offset = 0.0;  // levelset: erosion applied after the filters, m
  double calibration_radius = 0.0;  // mc: Zhu & Bridson r, m
};

// Surfaces `frames` (records of `manifest`). Throws InputError naming the frame's file and "frame N" for a
// missing, truncated or foreign frame file, a frame that disagrees with the manifest, or a voxel size whose
// grids would not fit in memory (checked from the manifest's counts before any grid is built, the calibration's
// included, and again from each frame's particles); std::invalid_argument for settings the method cannot honour. Frames finished
// before an error keep their complete files; no file is ever partly written.
SurfaceJobReport run_surface_job(const Manifest& manifest, const std::vector<FrameRecord>& frames,
                                 const SurfaceJobOptions& options);

// Deletes DIR/mesh/<name>_NNNN.ply, DIR/mesh/solid_<name>_NNNN.ply and DIR/levelset/<name>_NNNN.vdb whose name
// (file-safe, as below) is not among `fluids` / `solids`: meshes of a material or wall removed from the scene,
// which the renderer would otherwise still draw. Other files are left alone. Counts per name in `removed`;
// returns the total. run_surface_job calls it first, with the names of the cache's scene.
// Also removes those of known names for frames after `last_frame` (an earlier, longer run's), counted in
// `removed_after`.
std::size_t remove_foreign_outputs(const std::filesystem::path& dir, const std::set<std::string>& fluids,
                                   const std::set<std::string>& solids, std::map<std::string, std::size_t>& removed,
                                   int last_frame = std::numeric_limits<int>::max(),
                                   std::size_t* removed_after = nullptr);

// Output names: DIR/mesh/<name>_NNNN.ply, DIR/levelset/<name>_NNNN.vdb, DIR/mesh/solid_<name>_NNNN.ply.
// Characters other than letters, digits, '-' and '_' in a name become '_'.
std::filesystem::path mesh_path(const std::filesystem::path& dir, const std::string& material, int frame);
std::filesystem::path level_set_path(const std::filesystem::path& dir, const std::string& material, int frame);
std::filesystem::path solid_path(const std::filesystem::path& dir, const std::string& solid, int frame);

}  // namespace mpsfx::surface
