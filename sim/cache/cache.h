#pragma once
// The particle cache: DIR/cache/frame_NNNN.vdb (OpenVDB point data, compressed, one file per output frame)
// plus DIR/cache/manifest.json. All files are written atomically (temporary name + rename).
//
// VDB attributes: "P" (position), "v" (velocity, float3), "pressure", "n" (number density), "material" (int16),
// "type" (int8 stored as int16), "id" (int32), plus every ParticleFrame::scalars entry under its own name, and
// "mpsfx_index" (int32, the particle's position in the written order) when the ids are not increasing.
// The points grid is named "particles"; file metadata holds "mpsfx_frame", "mpsfx_time", "mpsfx_dimension"
// (and the format tag, count, scalar names, order key and voxel size). docs/cache.md describes it in full.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/cache/frame.h"

namespace mpsfx {

struct MaterialInfo {
  std::string name;
  std::string kind;  // "fluid", "elastic", "wall" ... as the scene declares it
  double density = 0.0;
};

struct FrameRecord {
  int index = 0;
  double time = 0.0;
  std::string file;                    // relative to DIR/cache
  std::vector<std::size_t> per_material;  // particle count per material index
  std::size_t total = 0;
};

struct Manifest {
  std::string scene_name;
  std::string scene_file;   // path as given on the command line
  std::string scene_hash;   // hex digest of the scene file's bytes
  nlohmann::json scene;     // the whole scene JSON, so later stages need nothing else
  int dimension = 3;
  double l0 = 0.0;          // particle spacing, m
  double fps = 0.0;
  std::string units = "SI (m, s, kg, Pa)";
  std::vector<MaterialInfo> materials;
  std::vector<FrameRecord> frames;
  nlohmann::json extra;     // per-stage metadata (solver statistics, diagnostics)
};

std::filesystem::path cache_dir(const std::filesystem::path& out_dir);  // DIR/cache
std::string frame_file_name(int index);                                 // frame_NNNN.vdb
// The frame index of a file named <prefix>NNNN<ext> (4 to 9 digits), e.g. ("frame_0012.vdb", "frame_", ".vdb") -> 12.
std::optional<int> frame_index_of(const std::string& file_name, std::string_view prefix, std::string_view ext);
// Removes the files <prefix>NNNN<ext> in `dir` with NNNN > last: frames of an earlier, longer run that no manifest
// lists any more. Returns how many.
std::size_t remove_frame_files_after(const std::filesystem::path& dir, std::string_view prefix, std::string_view ext,
                                     int last);

// How write_frame stores a frame. The defaults suit the solver's output; see docs/cache.md for the format.
struct FrameWriteOptions {
  // Particle spacing, m. It sets the point grid's voxel size (2 l0 in 3D, 3 l0 in 2D: about 8 particles per
  // voxel). 0 = estimate the spacing from the bounding box and the particle count. Only storage efficiency
  // depends on it: positions are stored as float32 offsets inside their voxel, accurate to ~1e-7 voxel.
  double l0 = 0.0;
  // Velocity as IEEE half (relative error <= 2^-11 per component, the usual choice for motion blur and
  // colouring); false keeps float32. A frame whose velocity exceeds the half range (65504 m/s) is stored as
  // float32 regardless. All other float attributes are float32.
  bool half_velocity = true;
};

// Creates the file's folder if needed. Throws std::invalid_argument for a frame that cannot be stored (non-finite position, 2D frame with z != 0,
// a scalar with a reserved or invalid name) and std::logic_error for inconsistent array lengths.
void write_frame(const std::filesystem::path& file, const ParticleFrame& f, const FrameWriteOptions& opt = {});
// Throws InputError naming the file on a missing, empty, truncated or foreign file. Particles come back in the
// order they were written.
ParticleFrame read_frame(const std::filesystem::path& file);

// What a frame file declares about itself, read from the file metadata only (cheap: no particle data).
struct FrameHeader {
  int dimension = 3;
  int frame = 0;
  double time = 0.0;
  std::size_t count = 0;
  std::vector<std::string> scalars;  // names of the extra attributes, sorted
  double voxel_size = 0.0;           // of the point grid, m
};
FrameHeader read_frame_header(const std::filesystem::path& file);
// read_frame_header, checked against the frame's manifest record: the same index, time and particle count, or an
// InputError naming the file (a file of another run or another frame). For info and export, before any data.
FrameHeader check_frame_header(const std::filesystem::path& file, const FrameRecord& record);

void write_manifest(const std::filesystem::path& out_dir, const Manifest& m);
Manifest read_manifest(const std::filesystem::path& out_dir);

// Hex digest (FNV-1a 64) of a file's bytes, for the manifest's scene_hash.
std::string hash_file(const std::filesystem::path& file);

// OpenVDB writes a random UUID into every file's header (36 characters after the magic number, the versions and a
// flag byte), so the same grids written twice give different bytes. This replaces it, in a file just written, by
// one made from a hash of the rest of the file: equal contents, equal files (a cache can be checked with cmp or a
// checksum), and different contents still get different ids. Throws InputError if the header is not OpenVDB's.
void make_vdb_id_from_contents(const std::filesystem::path& file);

}  // namespace mpsfx
