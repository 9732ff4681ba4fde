// mpsfx movie DIR [--fps N] [--crf Q]: DIR/frames/frame_NNNN.png -> DIR/movie.mp4 (H.264, yuv420p) with ffmpeg.
// The frame rate defaults to the scene's render.movie_fps, else the cache manifest's fps (30 without a manifest).
#include <algorithm>
#include <cstdio>
#include <optional>

#include "app/cli_common.h"
#include "render/movie.h"
#include "render/render_job.h"
#include "sim/cache/cache.h"
#include "sim/util/error.h"

namespace fs = std::filesystem;

namespace mpsfx::cli {

void add_movie(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("movie", "assemble DIR/frames into DIR/movie.mp4 (H.264) with ffmpeg");
  struct Options {
    std::string dir;
    double fps = 0.0;
    int crf = 18;
    int threads = 0;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("DIR", opt->dir, "output directory holding frames/")->required()
      ->check(non_empty_path());
  cmd->add_option("--fps", opt->fps,
                  "frames per second; default: the scene's render.movie_fps, else the simulation's output rate")
      ->check(number_in(0.0, 1000.0, true));
  cmd->add_option("--crf", opt->crf, "x264 quality, 0 (lossless) .. 51; default 18")->check(CLI::Range(0, 51));
  add_threads_option(*cmd, opt->threads);
  cmd->callback([opt, &exit_code] {
    const fs::path dir = opt->dir;
    render::MovieRequest req;
    req.frames_dir = render::frames_dir(dir);
    req.output = dir / "movie.mp4";
    req.mesh_dir = dir / "mesh";
    req.cache_dir = cache_dir(dir);
    req.crf = opt->crf;
    req.threads = opt->threads;
    req.fps = opt->fps;
    const bool cached = fs::exists(cache_dir(dir) / "manifest.json");
    std::optional<Manifest> m;
    if (cached) {
      try {
        m = read_manifest(dir);
      } catch (const InputError& e) {
        if (opt->fps == 0.0) throw;  // the frame rate was to come from it
        // With --fps given the frames alone make the movie, as before the cache's range was applied.
        std::fprintf(stderr, "movie: %s: every frame image is used\n", e.what());
      }
    }
    if (m) warn_if_unfinished(*m, dir, "movie");
    if (req.fps == 0.0) {
      req.fps = 30.0;
      if (m) {
        req.fps = render::movie_fps(m->scene, m->fps > 0.0 ? m->fps : 30.0);
      } else {
        std::fprintf(stderr, "movie: no %s to take the scene's frame rate from: 30 fps (give --fps)\n",
                     (cache_dir(dir) / "manifest.json").string().c_str());
      }
    }
    // The cache's frames, as `run` assembles them: frames rendered for an earlier, longer run of the scene stay in
    // DIR/frames after a shorter one and were appended to its movie (an audit).
    // Within the cache's range the images there are used (a render of some frames makes a movie of those).
    if (m && !m->frames.empty()) {
      const int first = m->frames.front().index, last = m->frames.back().index;
      int outside = 0, lo = last + 1, hi = first - 1;
      for (const int k : render::frame_image_indices(req.frames_dir)) {  // the images make_movie would take
        if (k < first || k > last) ++outside;
        else { lo = std::min(lo, k); hi = std::max(hi, k); }
      }
      if (outside > 0) {
        req.frames = lo <= hi ? std::make_pair(lo, hi) : std::make_pair(first, last);
        std::fprintf(stderr, "movie: %d frame image(s) in %s lie outside the cache's frames %d..%d (an earlier run's): "
                     "left out\n", outside, req.frames_dir.string().c_str(), first, last);
      }
    }
    std::optional<OutputDirLock> lock;  // a DIR that does not exist is make_movie's error to report, not created here
    if (fs::is_directory(dir)) lock.emplace(dir);
    const render::MovieSummary s = render::make_movie(req);
    std::fprintf(stderr, "movie: %d frames at %g fps -> %s\n", s.frames, req.fps, req.output.string().c_str());
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
