#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "mpsfx/code_sim.h"  // generated (cmake/CodeIdentity.cmake)
#include "sim/cache/cache.h"
#include "sim/diagnostics/bubble_metrics.h"
#include "sim/scene/interfaces.h"
#include "sim/simulation.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/progress.h"

namespace mpsfx {

namespace {

template <int D>
RunResult run_dim(const SceneSpec& scene, const RunOptions& opt) {
  namespace fs = std::filesystem;
  const fs::path cdir = cache_dir(opt.out_dir);
  Simulation<D> sim(scene);  // first: a scene whose particles are refused (outside a tank) leaves no cache folder
  ensure_writable_dir(cdir);
  Manifest man;
  man.scene_name = scene.name;
  man.scene_file = scene.file;
  man.scene_hash = fs::exists(scene.file) ? hash_file(scene.file) : "";
  man.scene = scene.json;
  man.extra["code_sim"] = MPSFX_CODE_SIM;  // which simulator made the cache (`mpsfx run` redoes it on a change)
  man.dimension = D;
  man.l0 = scene.l0;
  man.fps = scene.fps;
  for (const auto& m : scene.materials) man.materials.push_back({m.name, m.kind, m.density});

  RunResult res;
  for (auto t : sim.solver().particles().type) (t == ParticleType::Fluid ? res.fluid_particles : res.wall_particles)++;
  // Frames lie on the scene's frame grid. --until between two frames runs on to the next one (never stops short
  // of the time asked for), and past the scene's end stops at its last frame; either way the result says so.
  const int last_scene_frame = static_cast<int>(std::floor(scene.end_time * scene.fps + 1e-9));
  int last_frame = last_scene_frame;
  if (opt.until >= 0) {
    last_frame = std::min(last_scene_frame, static_cast<int>(std::ceil(opt.until * scene.fps - 1e-9)));
    const double t_last = last_frame / scene.fps;
    if (std::abs(t_last - opt.until) > 1e-9 * std::max(1.0, opt.until))
      res.note = opt.until > t_last
                     ? fmt::format("--until {:g} s is past the scene's end: stopped at its last frame, {:g} s",
                                   opt.until, t_last)
                     : fmt::format("--until {:g} s lies between frames ({:g} per s): simulated on to the next "
                                   "frame, {:g} s",
                                   opt.until, scene.fps, t_last);
  }
  const double end = last_frame / scene.fps;
  const int nframes = last_frame + 1;
  Progress prog(fmt::format("simulate {}", scene.name), end, opt.progress);

  ParticleFrame frame;
  // Scenes with a "bubble" block: one row of DIR/bubble_metrics.csv per frame, rewritten atomically each frame.
  std::vector<BubbleMetrics> bubble_rows;
  const std::vector<char> gas = gas_materials(scene);
  auto record_bubble = [&]() {
    if (!sim.water_screen()) return;
    BubbleMetrics m = measure_bubbles(sim.solver().particles(), gas, scene.l0, scene.bubble.cluster_link * scene.l0,
                                      &sim.solver().pending_removal());
    m.time = sim.time();
    m.escaped_total = sim.water_screen()->escaped();
    m.burst_time = sim.water_screen()->burst_time();
    bubble_rows.push_back(m);
    write_file_atomically(opt.out_dir / "bubble_metrics.csv", bubble_metrics_csv(bubble_rows));
  };
  auto write = [&](int k) {
    record_bubble();
    // Fluid that left the domain in the last step is removed at the start of the next (SCHEMA.md): a frame holds
    // only what the run goes on with, so the last frame before a divergence has no runaway particle in it.
    const auto& solver = sim.solver();
    std::vector<char> keep(solver.particles().size(), 1);
    bool leaving = false;
    for (std::size_t i = 0; i < keep.size(); ++i)
      if (solver.leaves_domain(i)) { keep[i] = 0; leaving = true; }
    solver.particles().to_frame(frame, leaving ? &keep : nullptr);
    frame.frame = k;
    frame.time = sim.time();
    const std::string file = frame_file_name(k);
    write_frame(cdir / file, frame, {.l0 = scene.l0});
    FrameRecord rec;
    rec.index = k;
    rec.time = frame.time;
    rec.file = file;
    rec.per_material.assign(man.materials.size(), 0);
    for (auto m : frame.material) rec.per_material[m]++;
    rec.total = frame.size();
    man.frames.push_back(rec);
    write_manifest(opt.out_dir, man);
    ++res.frames_written;
  };

  const auto stepping_start = std::chrono::steady_clock::now();
  sim.on_step = [&](const mps::StepStats& st) {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - stepping_start).count();
    prog.update(sim.time(), fmt::format("t={:.4f}s step {} ({:.3g} steps/s) dt={:.2e} it={}", sim.time(),
                                        sim.solver().steps(), wall > 0 ? sim.solver().steps() / wall : 0.0, st.dt,
                                        st.solve.iterations));
  };
  // "running" until the run ends ("complete", "diverged"): a cache whose run was stopped (Ctrl-C, a kill, a full
  // disk) keeps it, so `mpsfx info` can tell it from a finished one.
  man.extra["status"] = "running";
  write(0);
  // Frame files of an earlier, longer run in this folder after this run's last frame belong to no manifest any more:
  // removed when the run ends (completed or diverged), so that they do not stay beside this cache.
  auto remove_stale = [&] { return remove_frame_files_after(cdir, "frame_", ".vdb", man.frames.back().index); };
  try {
    for (int k = 1; k < nframes; ++k) {
      res.stats.merge(sim.advance_to(k / scene.fps));
      write(k);
      prog.milestone(sim.time(), fmt::format("frame {}/{} t={:.3f}s steps {}", k, nframes - 1, sim.time(),
                                             sim.solver().steps()));
    }
  } catch (const DivergenceError& e) {
    man.extra["status"] = "diverged";
    man.extra["diagnosis"] = e.what();
    write_manifest(opt.out_dir, man);
    remove_stale();
    throw;
  }
  res.stale_frames_removed = remove_stale();
  man.extra["status"] = "complete";
  man.extra["steps"] = res.stats.steps;
  man.extra["stepping_seconds"] = res.stats.wall_seconds;
  man.extra["ppe_share"] = res.stats.ppe_share();
  man.extra["removed_particles"] = sim.solver().removed_total();
  if (const auto* ws = sim.water_screen()) {
    man.extra["bubble_burst_time"] = ws->burst_time();
    man.extra["gas_escaped"] = ws->escaped();
  }
  write_manifest(opt.out_dir, man);
  prog.finish(fmt::format("{} frames, {} steps, {:.1f} s stepping", res.frames_written, res.stats.steps,
                          res.stats.wall_seconds));
  return res;
}

}  // namespace

RunResult run_to_cache(const SceneSpec& scene, const RunOptions& opt) {
  return scene.dimension == 2 ? run_dim<2>(scene, opt) : run_dim<3>(scene, opt);
}

}  // namespace mpsfx
