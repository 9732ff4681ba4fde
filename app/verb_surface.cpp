// mpsfx surface DIR [--method levelset|mc] [--voxel FRACTION_OF_L0] [--frames A:B] [--threads N]
//                   [--max-memory GB]
// Per frame and material: DIR/mesh/<material>_NNNN.ply and DIR/levelset/<material>_NNNN.vdb; per rigid wall
// of the scene: DIR/mesh/solid_<name>_NNNN.ply. Defaults come from the scene's "surface" block (see
// scenes/SCHEMA.md); the flags override them. Frames run in parallel as far as memory allows.
#include <fmt/format.h>

#include "app/cli_common.h"
#include "sim/cache/cache.h"
#include "sim/util/error.h"
#include "surface/surface_job.h"

namespace mpsfx::cli {
namespace {

struct SurfaceOptions {
  std::string dir;
  std::string method;
  double voxel = 0.0;
  std::string frames;
  int threads = 0;
  double max_memory_gb = 0.0;
  bool quiet = false;
};

void run(const SurfaceOptions& o) {
  const std::filesystem::path dir = o.dir;
  const FrameRange range = parse_frame_range(o.frames);
  const Manifest m = read_manifest(dir);
  warn_if_unfinished(m, dir, "surface");
  const std::vector<FrameRecord> frames = select_frames(m, range, dir);
  const OutputDirLock lock(dir);
  const auto limit = limit_threads(o.threads);
  surface::SurfaceJobOptions job;
  job.dir = dir;
  if (!o.method.empty()) job.method = surface::parse_method(o.method);
  if (o.voxel > 0) job.voxel = o.voxel;
  job.memory_limit_bytes = o.max_memory_gb * 1e9;
  job.progress = !o.quiet;
  const auto report = surface::run_surface_job(m, frames, job);
  if (report.settings.method == surface::Method::LevelSet)
    std::fprintf(stderr, "surface: levelset radius %.3g l0, voxel %.3g l0, calibration erosion %.4f l0\n",
                 report.settings.levelset.radius, report.settings.voxel, report.calibration_offset / m.l0);
  else
    std::fprintf(stderr, "surface: mc (Zhu & Bridson 2005) kernel %.3g l0, voxel %.3g l0, calibrated radius %.4f l0\n",
                 report.settings.mc.kernel_radius, report.settings.voxel, report.calibration_radius / m.l0);
}

}  // namespace

void add_surface(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("surface", "particle cache -> per-frame meshes (PLY) and level sets (VDB) per material");
  auto opt = std::make_shared<SurfaceOptions>();
  cmd->add_option("DIR", opt->dir, "output directory of a simulation (holds cache/)")->required()
      ->check(non_empty_path());
  cmd->add_option("--method", opt->method, "levelset (ParticlesToLevelSet + filters) or mc (Zhu-Bridson + Marching Cubes); default from the scene")
      ->check(CLI::IsMember({"levelset", "mc"}));
  cmd->add_option("--voxel", opt->voxel, "voxel size as a fraction of l0; default from the scene (0.6)")
      ->check(number_in(1e-6, 4.0));
  cmd->add_option("--frames", opt->frames, "frames A:B inclusive (A:, :B, A also work); default all")
      ->check(frame_range_syntax());
  cmd->add_option("--max-memory", opt->max_memory_gb, "memory the grids may use, GB (0, the default: 75% of available)")
      ->check(number_in(0.0, 1e6));
  add_threads_option(*cmd, opt->threads);
  add_quiet_flag(*cmd, opt->quiet, "the line with the settings used stays");
  cmd->callback([opt, &exit_code] {
    run(*opt);
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
