#include "surface/surface_job.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include "sim/scene/scene.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/params.h"
#include "sim/util/progress.h"
#include "surface/levelset_particles.h"
#include "surface/mesh_measure.h"
#include "surface/ply.h"
#include "surface/reconstruct.h"
#include "surface/solids.h"
#include "surface/vdb_mesh.h"

namespace fs = std::filesystem;

namespace mpsfx::surface {

namespace {

bool surfaced_kind(const std::string& kind) { return kind != "wall"; }

// The name in an output file name "<name>_NNNN.<ext>" (4 to 9 digits) and its frame, or "" if it is not one of ours.
std::string output_name(const fs::path& p, const char* ext, int* frame = nullptr) {
  const std::string file = p.filename().string();
  const std::size_t us = p.stem().string().rfind('_');
  if (file.empty() || file[0] == '.' || us == std::string::npos || us == 0) return "";
  const auto k = frame_index_of(file, file.substr(0, us + 1), ext);
  if (!k) return "";
  if (frame) *frame = *k;
  return file.substr(0, us);
}

}  // namespace

std::size_t remove_foreign_outputs(const fs::path& dir, const std::set<std::string>& fluids,
                                   const std::set<std::string>& solids, std::map<std::string, std::size_t>& removed,
                                   int last_frame, std::size_t* removed_after) {
  std::size_t n = 0;
  auto sweep = [&](const fs::path& sub, const char* ext, bool meshes) {
    std::error_code ec;
    if (!fs::is_directory(sub, ec)) return;
    std::vector<std::pair<fs::path, std::string>> doomed;
    for (const auto& e : fs::directory_iterator(sub, ec)) {
      if (!e.is_regular_file()) continue;
      int frame = 0;
      const std::string name = output_name(e.path(), ext, &frame);
      if (name.empty()) continue;
      const bool known = fluids.count(name) || (meshes && name.rfind("solid_", 0) == 0 && solids.count(name.substr(6)));
      if (known && frame <= last_frame) continue;
      doomed.emplace_back(e.path(), known ? std::string() : name);
    }
    for (const auto& [path, name] : doomed) {
      if (!fs::remove(path, ec)) continue;
      ++n;
      if (name.empty()) { if (removed_after) ++*removed_after; }
      else ++removed[name];
    }
  };
  sweep(dir / "mesh", ".ply", true);
  sweep(dir / "levelset", ".vdb", false);
  return n;
}

fs::path mesh_path(const fs::path& dir, const std::string& material, int frame) {
  return dir / "mesh" / fmt::format("{}_{:04d}.ply", file_safe_name(material), frame);
}
fs::path level_set_path(const fs::path& dir, const std::string& material, int frame) {
  return dir / "levelset" / fmt::format("{}_{:04d}.vdb", file_safe_name(material), frame);
}
fs::path solid_path(const fs::path& dir, const std::string& solid, int frame) {
  return dir / "mesh" / fmt::format("solid_{}_{:04d}.ply", file_safe_name(solid), frame);
}

SurfaceJobReport run_surface_job(const Manifest& manifest, const std::vector<FrameRecord>& frames,
                                 const SurfaceJobOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  auto warn = opt.warn ? opt.warn : [](const std::string& s) { std::fprintf(stderr, "mpsfx: warning: %s\n", s.c_str()); };
  const fs::path manifest_file = cache_dir(opt.dir) / "manifest.json";
  if (!(manifest.l0 > 0)) throw InputError(manifest_file.string(), "/l0", "must be positive to size the voxels");

  // Settings: the scene's surface block, then the command line.
  const Params scene = Params::from_json(manifest.scene.is_object() ? manifest.scene : nlohmann::json::object(),
                                         manifest.scene_file.empty() ? manifest_file.string() : manifest.scene_file);
  SurfaceSettings settings = SurfaceSettings::from_params(scene.child_or_empty("surface"), manifest.l0);
  if (opt.method) settings.method = *opt.method;
  if (opt.voxel) {
    if (!(*opt.voxel > 0 && *opt.voxel <= 4)) throw InputError("--voxel", fmt::format("{}", *opt.voxel), "must be in (0, 4] (a fraction of l0)");
    settings.voxel = *opt.voxel;
  }
  // The level-set rasterizer needs spheres of at least kMinRadiusVoxels: say so here, naming the setting, rather than
  // from inside the first frame.
  if (const std::string reason = levelset_resolution_problem(settings); !reason.empty()) {
    if (opt.voxel) throw InputError("--voxel", fmt::format("{}", *opt.voxel), reason);
    throw InputError(scene.file(), "/surface/voxel", reason);
  }

  // Which materials are surfaced; solids from the scene.
  std::vector<std::size_t> surfaced;
  for (std::size_t i = 0; i < manifest.materials.size(); ++i)
    if (surfaced_kind(manifest.materials[i].kind)) surfaced.push_back(i);
  const auto solids = solids_from_scene(scene.raw(), scene.file(), manifest.dimension, settings.slab_depth);
  std::vector<TriangleMesh> solid_meshes;
  for (const auto& s : solids) solid_meshes.push_back(solid_mesh(s, settings.solid_thickness));

  // Memory, before any grid is built (the calibration included): the largest selected frame, from the
  // manifest's counts, must fit; then as many frames run at once as fit, up to the threads TBB may use.
  const double limit = opt.memory_limit_bytes > 0 ? opt.memory_limit_bytes : 0.75 * available_memory_bytes();
  const auto frame_bytes = [&](const FrameRecord& r) {
    double bytes = 0.0;
    for (std::size_t m : surfaced)
      if (m < r.per_material.size())
        bytes += estimate_surface_bytes(settings, manifest.l0, manifest.dimension, r.per_material[m]);
    return bytes;
  };
  const FrameRecord* biggest = nullptr;
  double per_frame = 0.0;
  for (const auto& r : frames)
    if (const double b = frame_bytes(r); !biggest || b > per_frame) {
      biggest = &r;
      per_frame = b;
    }
  const auto too_big = [&](double need, double allowed) {
    return fmt::format("a voxel of {:g} l0 needs about {:.3g} GB ({:.3g} GB allowed); use a larger --voxel or "
                       "--max-memory", settings.voxel, need / 1e9, allowed / 1e9);
  };
  if (biggest && limit > 0 && per_frame > limit)
    throw InputError((cache_dir(opt.dir) / biggest->file).string(), fmt::format("frame {}", biggest->index),
                     too_big(per_frame, limit));
  const std::size_t threads = static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
  std::size_t in_flight = limit > 0 ? static_cast<std::size_t>(std::max(1.0, std::floor(limit / std::max(per_frame, 1.0)))) : 1;
  in_flight = std::clamp<std::size_t>(in_flight, 1, std::max<std::size_t>(1, std::min(threads, frames.size())));

  // Each frame in flight gets its share of the limit; the calibration runs alone, before them.
  const Reconstructor rec = [&] {
    try {
      return Reconstructor(settings, manifest.l0, manifest.dimension, limit > 0 ? limit / double(in_flight) : 0.0);
    } catch (const MemoryLimitError& e) {
      throw InputError(manifest_file.string(), "surface", std::string(e.what()) + "; use a larger --voxel");
    }
  }();

  ensure_writable_dir(opt.dir / "mesh");
  ensure_writable_dir(opt.dir / "levelset");

  SurfaceJobReport report;
  {
    std::set<std::string> fluids, solid_names;
    for (std::size_t m : surfaced) fluids.insert(file_safe_name(manifest.materials[m].name));
    for (const auto& s : solids) solid_names.insert(file_safe_name(s.name));
    std::map<std::string, std::size_t> removed;
    std::size_t after = 0;
    const int last = manifest.frames.empty() ? -1 : manifest.frames.back().index;
    report.removed_files = remove_foreign_outputs(opt.dir, fluids, solid_names, removed, last, &after);
    for (const auto& [name, count] : removed)
      warn(fmt::format("{}: removed {} mesh/level-set file(s) of '{}', which this cache's scene no longer has",
                       opt.dir.string(), count, name));
    if (after > 0)
      warn(fmt::format("{}: removed {} mesh/level-set file(s) of frames after the cache's last, {} (an earlier, "
                       "longer run's)", opt.dir.string(), after, last));
  }
  report.settings = settings;
  report.frames_in_parallel = in_flight;
  report.calibration_offset = rec.calibration().levelset_offset;
  report.calibration_radius = rec.calibration().zhu_bridson_radius;

  Progress progress(fmt::format("surface {}", method_name(settings.method)), double(frames.size()), opt.progress);
  std::mutex mutex;  // progress, warnings, report
  std::set<std::string> warned_empty, warned_sliver;
  // A surface enclosing less than this fraction of its particles' volume (count x l0^D, times the slab's depth in
  // 2D) is reported: a body of water keeps its volume to a few per cent (docs/surface.md).
  constexpr double kSliverFraction = 0.05;
  std::map<std::string, std::size_t> empty_count;
  std::size_t done = 0;

  auto process = [&](const FrameRecord& r) {
    const fs::path file = cache_dir(opt.dir) / r.file;
    const std::string where = fmt::format("frame {}", r.index);
    ParticleFrame f;
    try {
      f = read_frame(file);
    } catch (const InputError& e) {
      throw InputError(e.file(), where + (e.where().empty() ? "" : ", " + e.where()), e.reason());
    }
    if (f.frame != r.index)
      throw InputError(file.string(), where, fmt::format("the file holds frame {}, the manifest says {}", f.frame, r.index));
    if (f.dimension != manifest.dimension)
      throw InputError(file.string(), where, fmt::format("the file is {}D, the manifest {}D", f.dimension, manifest.dimension));

    std::vector<MaterialParticles> mats(surfaced.size());
    std::vector<int> slot(manifest.materials.size(), -1);
    for (std::size_t k = 0; k < surfaced.size(); ++k) {
      slot[surfaced[k]] = static_cast<int>(k);
      mats[k].name = manifest.materials[surfaced[k]].name;
    }
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::size_t m = f.material[i];
      if (m >= manifest.materials.size())
        throw InputError(file.string(), where, fmt::format("particle {} has material {}, but the manifest lists {} materials", i, m, manifest.materials.size()));
      if (slot[m] >= 0) mats[slot[m]].positions.push_back(f.position[i]);
    }
    std::vector<MaterialSurface> surfaces;
    try {
      surfaces = rec.reconstruct(mats);
    } catch (const std::invalid_argument& e) {
      throw InputError(file.string(), where, e.what());
    } catch (const MemoryLimitError& e) {  // the file holds more particles than the manifest says
      throw InputError(file.string(), where, too_big(e.needed(), e.allowed()));
    } catch (const std::bad_alloc&) {
      throw InputError(file.string(), where, fmt::format("out of memory at a voxel of {} l0; use a larger --voxel", settings.voxel));
    }

    std::size_t tris = 0, empties = 0;
    for (const auto& s : surfaces) {
      if (s.particles == 0 || s.mesh.triangle_count() == 0) {
        ++empties;
        std::lock_guard<std::mutex> lock(mutex);
        ++empty_count[s.name];
        if (warned_empty.insert(s.name).second)
          warn(s.particles == 0
                   ? fmt::format("{}: {}: material '{}' has no particles; its mesh and level set are empty (warned "
                                 "once per material)", file.string(), where, s.name)
                   : fmt::format("{}: {}: material '{}' has {} particles but no surface (too few or too scattered "
                                 "to survive the smoothing); its mesh is empty (warned once per material)",
                                 file.string(), where, s.name, s.particles));
      } else {
        // What survives of a few particles can be a sliver rather than nothing: a lone particle of a 2D cache is a
        // row of spheres along the slab, which mean-curvature flow thins (a cylinder's mean curvature is half a
        // sphere's) but does not remove. Said, so that a tiny mesh is not taken for the particles' shape.
        const double own = double(s.particles) * std::pow(manifest.l0, manifest.dimension) *
                           (manifest.dimension == 2 ? settings.slab_depth : 1.0);
        const double kept = enclosed_volume(s.mesh);
        if (own > 0 && kept < kSliverFraction * own) {
          std::lock_guard<std::mutex> lock(mutex);
          if (warned_sliver.insert(s.name).second)
            warn(fmt::format("{}: {}: material '{}' has {} particles but its surface encloses {:.2g} % of their "
                             "volume (too few or too scattered to survive the smoothing; what is left is a sliver; "
                             "warned once per material)",
                             file.string(), where, s.name, s.particles, 100.0 * kept / own));
        }
      }
      const std::vector<std::string> comments = {
          "mpsfx surface", fmt::format("material {}", s.name), fmt::format("frame {} time {}", r.index, f.time),
          fmt::format("method {} voxel {} l0", method_name(settings.method), settings.voxel),
          fmt::format("particles {}", s.particles)};
      write_ply(mesh_path(opt.dir, s.name, r.index), s.mesh, comments);
      write_level_set(level_set_path(opt.dir, s.name, r.index), *s.level_set, s.name,
                      {{"mpsfx_material", s.name},
                       {"mpsfx_frame", std::to_string(r.index)},
                       {"mpsfx_time", fmt::format("{}", f.time)},
                       {"mpsfx_method", method_name(settings.method)}});
      tris += s.mesh.triangle_count();
    }
    for (std::size_t k = 0; k < solids.size(); ++k) {
      TriangleMesh m = solid_meshes[k];
      m.transform(solid_transform(manifest, r.index, solids[k].name));
      write_ply(solid_path(opt.dir, solids[k].name, r.index), m,
                {"mpsfx solid", fmt::format("solid {}", solids[k].name), fmt::format("frame {} time {}", r.index, f.time)});
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (opt.on_frame_written) opt.on_frame_written(r);
    report.frames += 1;
    report.meshes += surfaces.size();
    report.empty_meshes += empties;
    report.solid_meshes += solids.size();
    report.triangles += tris;
    progress.milestone(double(++done), fmt::format("frame {} ({} triangles)", r.index, tris));
  };

  // No exception may leave a pipeline stage: TBB would cancel the task group, and the cancellation reaches the
  // parallel loops inside OpenVDB tools running on the other frames in flight (their group is nested in it),
  // which are not written to survive it (a cancelled tools::dilateActiveValues crashed in stealNodes). So
  // each frame's error is kept, no new frame starts after one, the frames in flight finish (their files are
  // complete), and the error of the earliest failing frame is rethrown once the pipeline has drained.
  std::exception_ptr error;
  std::size_t error_at = frames.size();
  std::atomic<bool> failed{false};
  std::size_t next = 0;
  tbb::parallel_pipeline(
      in_flight,
      tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                          [&](tbb::flow_control& fc) -> std::size_t {
                                            if (next >= frames.size() || failed.load()) fc.stop();
                                            return next++;
                                          }) &
          tbb::make_filter<std::size_t, void>(tbb::filter_mode::parallel, [&](std::size_t k) {
            if (k >= frames.size()) return;
            try {
              process(frames[k]);
            } catch (...) {
              std::lock_guard<std::mutex> lock(mutex);
              if (k < error_at) {
                error_at = k;
                error = std::current_exception();
              }
              failed = true;
            }
          }));
  if (error) std::rethrow_exception(error);

  for (const auto& [name, n] : empty_count)
    if (n > 1) warn(fmt::format("material '{}' had an empty mesh in {} frames", name, n));
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish(fmt::format("{} frames, {} meshes ({} triangles){} in {}", report.frames, report.meshes + report.solid_meshes,
                              report.triangles, report.empty_meshes ? fmt::format(", {} empty", report.empty_meshes) : "",
                              (opt.dir / "mesh").string()));
  return report;
}

}  // namespace mpsfx::surface
