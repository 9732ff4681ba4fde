// mpsfx simulate SCENE.json [-o DIR] [--until SECONDS] [--threads N]: scene -> particle cache.
#include <cstdio>

#include <fmt/format.h>

#include "app/cli_common.h"
#include "app/study_common.h"
#include "sim/scene/scene.h"
#include "sim/simulation.h"
#include "sim/util/error.h"

namespace mpsfx::cli {

void add_simulate(CLI::App& app, int& exit_code) {
  struct Opts {
    std::string scene, out;
    double until = -1.0;
    int threads = 0;
    bool quiet = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* cmd = app.add_subcommand("simulate", "run the MPS simulation of a scene and write its particle cache");
  cmd->add_option("scene", o->scene, "scene file (JSON, see scenes/SCHEMA.md)")->required();
  cmd->add_option("-o,--out", o->out, "output directory (default out/<scene name>)")->check(non_empty_path());
  cmd->add_option("--until", o->until,
                  "stop at this simulated time, s (default: the scene's end time); between two frames, at the next")
      ->check(positive_number());
  add_quiet_flag(*cmd, o->quiet);
  add_threads_option(*cmd, o->threads);
  cmd->callback([o, &exit_code]() {
    const auto limit = limit_threads(o->threads);
    const SceneSpec scene = load_scene(o->scene);
    RunOptions opt;
    opt.out_dir = o->out.empty() ? default_out_dir(scene.name) : std::filesystem::path(o->out);
    const OutputDirLock lock(opt.out_dir);
    opt.until = o->until;
    opt.progress = !o->quiet;
    RunResult r;
    try {
      r = run_to_cache(scene, opt);
    } catch (const DivergenceError&) {
      plot_bubble_metrics(opt.out_dir);  // the frames before the failure
      throw;
    }
    plot_bubble_metrics(opt.out_dir);
    if (!r.note.empty()) std::fprintf(stderr, "note: %s\n", r.note.c_str());
    if (r.stale_frames_removed > 0)
      std::fprintf(stderr, "note: removed %zu frame file(s) of an earlier run from %s\n", r.stale_frames_removed,
                   (opt.out_dir / "cache").c_str());
    const auto& s = r.stats;
    std::printf("simulated %s: %zu fluid + %zu wall particles, %.4g s in %ld steps, %d frames -> %s\n",
                scene.name.c_str(), r.fluid_particles, r.wall_particles, s.sim_time, s.steps, r.frames_written,
                (opt.out_dir / "cache").c_str());
    std::printf("stepping %.2f s (%.3g particle-steps/s), PPE share %.0f%%, %.1f PPE iterations/step\n",
                s.wall_seconds, s.wall_seconds > 0 ? s.particle_steps / s.wall_seconds : 0.0,
                100.0 * s.ppe_share(), s.steps ? double(s.ppe_iterations) / s.steps : 0.0);
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
