#include "render/frame_scene.h"

#include <algorithm>
#include <cctype>
#include <limits>

#include <fmt/format.h>

#include "sim/cache/cache.h"
#include "sim/util/error.h"

namespace fs = std::filesystem;

namespace mpsfx::render {

bool MeshDirectory::is_static(const std::string& name) const {
  auto it = frames_of.find(name);
  return solids.count(name) && it != frames_of.end() && it->second.size() == 1;
}

static bool parse_mesh_name(const fs::path& p, MeshFile& out) {
  std::string ext = p.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".ply" && ext != ".obj" && ext != ".stl") return false;
  const std::string stem = p.stem().string();
  if (stem.empty() || stem[0] == '.') return false;  // temporaries of atomic writes
  const std::size_t us = stem.rfind('_');
  if (us == std::string::npos || us == 0) return false;
  const auto frame = frame_index_of(stem, stem.substr(0, us + 1), "");  // 4 to 9 digits, as every frame file
  if (!frame) return false;
  out.frame = *frame;
  out.name = stem.substr(0, us);
  out.solid = out.name.rfind("solid_", 0) == 0 && out.name.size() > 6;
  if (out.solid) out.name = out.name.substr(6);
  out.path = p;
  return true;
}

MeshDirectory scan_mesh_dir(const fs::path& mesh_dir) {
  MeshDirectory d;
  d.dir = mesh_dir;
  std::error_code ec;
  if (!fs::is_directory(mesh_dir, ec))
    throw InputError(mesh_dir.string(), "", "mesh directory does not exist (run `mpsfx surface` first)");
  for (const auto& entry : fs::directory_iterator(mesh_dir, ec)) {
    if (!entry.is_regular_file()) continue;
    MeshFile f;
    if (!parse_mesh_name(entry.path(), f)) continue;
    d.by_frame[f.frame].push_back(f);
    d.frames_of[f.name].push_back(f.frame);
    (f.solid ? d.solids : d.fluids).insert(f.name);
  }
  if (ec) throw InputError(mesh_dir.string(), "", "cannot list mesh directory: " + ec.message());
  if (d.by_frame.empty())
    throw InputError(mesh_dir.string(), "", "no mesh files (<material>_NNNN.ply or solid_<name>_NNNN.ply)");
  for (auto& [frame, files] : d.by_frame)
    std::sort(files.begin(), files.end(), [](const MeshFile& a, const MeshFile& b) { return a.path < b.path; });
  for (auto& [name, frames] : d.frames_of) std::sort(frames.begin(), frames.end());
  return d;
}

bool is_older(const fs::path& a, const fs::path& b) {
  std::error_code ea, eb;
  const auto ta = fs::last_write_time(a, ea), tb = fs::last_write_time(b, eb);
  return !ea && !eb && ta < tb;
}

void check_not_stale(const MeshDirectory& meshes, const std::vector<int>& frames,
                     const std::function<fs::path(int)>& other, bool other_is_output, const std::string& redo) {
  for (const int frame : frames) {
    const auto it = meshes.by_frame.find(frame);
    if (it == meshes.by_frame.end()) continue;
    const fs::path o = other(frame);
    for (const MeshFile& m : it->second) {
      if (m.solid) continue;
      if (!other_is_output && is_older(m.path, o))
        throw InputError(m.path.string(), "",
                         fmt::format("is older than {} (the simulation was run again since this frame was "
                                     "surfaced); {}",
                                     o.string(), redo));
      if (other_is_output && is_older(o, m.path))
        throw InputError(o.string(), "",
                         fmt::format("is older than its mesh {} (surfaced again since this frame was rendered); {}",
                                     m.path.string(), redo));
    }
  }
}

FrameScene load_frame(const MeshDirectory& dir, int frame, const RenderConfig& cfg) {
  FrameScene scene;
  scene.frame = frame;
  const std::string where = fmt::format("frame {}", frame);
  std::vector<MeshFile> files;
  if (auto it = dir.by_frame.find(frame); it != dir.by_frame.end()) files = it->second;
  if (files.empty() || std::all_of(files.begin(), files.end(), [&](const MeshFile& f) { return dir.is_static(f.name); }))
    if (dir.by_frame.find(frame) == dir.by_frame.end())
      throw InputError(dir.dir.string(), where,
                       fmt::format("no mesh files for this frame (the directory has frames {}..{})",
                                   dir.by_frame.begin()->first, dir.by_frame.rbegin()->first));
  // Static solids join every frame; names with meshes elsewhere must be present here.
  for (const auto& [name, frames] : dir.frames_of) {
    if (std::any_of(files.begin(), files.end(), [&](const MeshFile& f) { return f.name == name; })) continue;
    if (dir.is_static(name)) {
      for (const auto& f : dir.by_frame.at(frames.front()))
        if (f.name == name) files.push_back(f);
      continue;
    }
    throw InputError(dir.dir.string(), where,
                     fmt::format("missing {}{}_{:04d}.ply ('{}' has meshes for frames {}..{})",
                                 dir.solids.count(name) ? "solid_" : "", name, frame, name, frames.front(),
                                 frames.back()));
  }
  if (files.empty()) throw InputError(dir.dir.string(), where, "no mesh files for this frame");
  for (const MeshFile& f : files) {
    const int mat = cfg.material_of(f.name);
    if (mat < 0)
      throw InputError(f.path.string(), where,
                       fmt::format("no material named '{}' (not in the cache manifest, not a solid)", f.name));
    SceneMesh sm;
    sm.label = f.path.filename().string();
    sm.material = mat;
    sm.solid = f.solid;
    sm.mesh = load_mesh(f.path);
    if (sm.mesh.empty()) {
      scene.warnings.push_back(fmt::format("{}: {}: empty mesh, nothing drawn for '{}'", where, f.path.string(), f.name));
      continue;
    }
    scene.meshes.push_back(std::move(sm));
  }
  if (scene.meshes.empty()) scene.warnings.push_back(where + ": every mesh is empty; the image shows the floor and sky only");
  scene.floor_height = floor_height_for(scene, cfg);
  return scene;
}

float floor_height_for(const FrameScene& scene, const RenderConfig& cfg) {
  if (!cfg.floor.auto_height) return cfg.floor.height;
  // A hair below the lowest point: a floor coplanar with a tank's bottom face would leave rays leaving the glass
  // to decide by rounding which of the two surfaces they meet.
  Eigen::AlignedBox3f box;
  for (const auto& m : scene.meshes) box.extend(m.mesh.bounds());
  if (box.isEmpty()) return cfg.floor.height;
  return box.min().y() - 1e-3f * box.diagonal().norm();
}

}  // namespace mpsfx::render
