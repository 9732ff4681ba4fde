// mpsfx export DIR --format vtk [--frames A:B] [--threads N]: the particle cache as files other tools open.
// vtk: DIR/vtk/frame_NNNN.vtp (VTK XML PolyData, one per frame) and DIR/vtk/cache.pvd (a ParaView collection of
// the frames exported by this run, with their times). Frames are converted in parallel, each file atomically.
#include <atomic>
#include <cstdio>
#include <mutex>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "app/cli_common.h"
#include "sim/cache/cache.h"
#include "sim/cache/vtk_export.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/progress.h"

namespace fs = std::filesystem;

namespace mpsfx::cli {
namespace {

struct ExportOptions {
  std::string dir;
  std::string format;
  std::string frames;
  int threads = 0;
  bool quiet = false;
};

void export_vtk(const ExportOptions& opt) {
  const fs::path out_dir = opt.dir;
  const FrameRange range = parse_frame_range(opt.frames);
  const Manifest m = read_manifest(out_dir);
  const std::vector<FrameRecord> frames = select_frames(m, range, out_dir);
  const fs::path vtk_dir = out_dir / "vtk";
  // Every selected frame's header first (cheap): a missing or foreign frame, or one cut short (its grid's end is
  // past the file's), stops the export before any file or folder is made, rather than after some frames and
  // without their .pvd. (Damage inside the compressed data is found only when the frame is read, below.)
  for (const FrameRecord& r : frames) check_frame_header(cache_dir(out_dir) / r.file, r);
  const OutputDirLock lock(opt.dir);
  ensure_writable_dir(vtk_dir);
  const auto limit = limit_threads(opt.threads);

  Progress progress("export vtk", static_cast<double>(frames.size()), !opt.quiet);
  std::mutex progress_mutex;
  std::atomic<std::size_t> done{0};
  std::atomic<std::uintmax_t> bytes{0};
  // One frame per task: frames are large and independent; read_frame parallelizes inside a frame as well.
  tbb::parallel_for(std::size_t(0), frames.size(), std::size_t(1), [&](std::size_t k) {
    const FrameRecord& r = frames[k];
    const fs::path src = cache_dir(out_dir) / r.file;
    const ParticleFrame f = read_frame(src);
    if (f.frame != r.index || f.size() != r.total)
      throw InputError(src.string(), "",
                       fmt::format("holds frame {} with {} particles; the manifest lists frame {} with {}", f.frame,
                                   f.size(), r.index, r.total));
    const fs::path dst = vtk_dir / vtp_file_name(r.index);
    write_vtp(dst, f);
    bytes += fs::file_size(dst);
    const std::size_t n = ++done;
    std::lock_guard<std::mutex> lock(progress_mutex);
    progress.milestone(static_cast<double>(n), dst.filename().string());
  });

  std::vector<PvdEntry> entries;
  for (const auto& r : frames) entries.push_back({r.time, vtp_file_name(r.index)});
  const fs::path pvd = vtk_dir / "cache.pvd";
  write_pvd(pvd, entries);
  progress.finish(fmt::format("exported {} frames ({:.1f} MB) to {}; open {} in ParaView", frames.size(),
                              static_cast<double>(bytes.load()) / 1e6, vtk_dir.string(), pvd.string()));
}

}  // namespace

void add_export(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("export", "convert a particle cache for other tools (vtk: ParaView .vtp + .pvd)");
  auto opt = std::make_shared<ExportOptions>();
  cmd->add_option("DIR", opt->dir, "output directory of a simulation (holds cache/)")->required()
      ->check(non_empty_path());
  cmd->add_option("--format", opt->format, "output format")->required()->check(CLI::IsMember({"vtk"}));
  cmd->add_option("--frames", opt->frames, "frames A:B inclusive (A:, :B, A also work); default all")
      ->check(frame_range_syntax());
  add_threads_option(*cmd, opt->threads);
  add_quiet_flag(*cmd, opt->quiet);
  cmd->callback([opt, &exit_code] {
    if (opt->format == "vtk") export_vtk(*opt);
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
