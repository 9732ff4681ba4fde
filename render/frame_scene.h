#pragma once
// What one frame shows: the meshes of DIR/mesh/ for that frame, each with its material.
//
// File names: <material>_NNNN.<ext> for surfaced materials and solid_<name>_NNNN.<ext> for rigid solids, with
// ext ply (or obj/stl) and NNNN the frame index (4 or more digits). A solid with a single file is static and
// shown in every frame; every other name that has meshes for some frames must have one for each frame rendered.
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "render/mesh.h"
#include "render/render_config.h"

namespace mpsfx::render {

struct MeshFile {
  std::string name;  // material or solid name (without "solid_")
  bool solid = false;
  int frame = 0;
  std::filesystem::path path;
};

struct MeshDirectory {
  std::filesystem::path dir;
  std::map<int, std::vector<MeshFile>> by_frame;
  std::map<std::string, std::vector<int>> frames_of;  // name -> frames that have a mesh for it
  std::set<std::string> solids, fluids;
  bool is_static(const std::string& name) const;      // a solid with a single file
};

// InputError if the directory is missing or holds no mesh file at all.
MeshDirectory scan_mesh_dir(const std::filesystem::path& mesh_dir);

// Both files exist and `a` was last written strictly before `b`.
bool is_older(const std::filesystem::path& a, const std::filesystem::path& b);

// Stale outputs, found before any work. For each of `frames` with meshes and each fluid mesh of it (not a solid's:
// walls are meshed from the scene), with `other(frame)` an existing file: when `other_is_output` is false, the mesh
// must not be older than that input (a cache frame: the simulation was run again since it was surfaced); when true,
// that output must not be older than the mesh (a frame image: surfaced again since it was rendered). InputError
// naming the stale file, the newer one and `redo`. Equal times pass (file systems with coarse clocks).
void check_not_stale(const MeshDirectory& meshes, const std::vector<int>& frames,
                     const std::function<std::filesystem::path(int)>& other, bool other_is_output,
                     const std::string& redo);

struct SceneMesh {
  std::string label;  // file name, for messages
  int material = -1;  // RenderConfig::materials index
  bool solid = false;
  TriMesh mesh;
};

struct FrameScene {
  int frame = 0;
  std::vector<SceneMesh> meshes;  // non-empty meshes only
  std::vector<std::string> warnings;
  float floor_height = 0.0f;
};

// Loads the frame's meshes. Errors (InputError naming the frame and the file): a frame with no meshes, a name
// missing for this frame, an unreadable mesh, a mesh whose material the config does not know. Empty meshes are
// left out with a warning naming the frame and file.
FrameScene load_frame(const MeshDirectory& dir, int frame, const RenderConfig& cfg);

// Resolves the floor's automatic height for a frame: the lowest point of its meshes, less 0.1% of their extent.
float floor_height_for(const FrameScene& scene, const RenderConfig& cfg);

}  // namespace mpsfx::render
