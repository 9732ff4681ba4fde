// mpsfx run SCENE.json [-o DIR] [--force] [--renderer embree|gl] [--spp N] [--size WxH] [--no-movie] [-q]
//                       [--threads N]
// The whole pipeline with the scene's settings: simulate -> surface -> render -> movie. Everything the later
// stages need (the surface and render blocks, the renderer options, ffmpeg) is checked before simulating.
//
// Each stage is skipped when its outputs are newer than its inputs and were made with the current settings
// (--force redoes every stage); docs/render.md ("mpsfx run") states the rules:
//   simulate  DIR/cache: skipped when the manifest says "complete", holds every frame of the scene's time span
//             (each file present) and simulated this scene: the same JSON apart from the "surface" and "render"
//             blocks, which do not change the simulation. Judged by content, not by the scene file's mtime: a
//             scene file is often edited only in its render block, or touched without a change.
//   surface   DIR/mesh and DIR/levelset, per frame: every material's mesh and level set and every solid mesh newer
//             than that frame's cache file, made from a cache of this simulation (its stamp holds the scene's
//             simulated part and the simulator's code identity).
//   render    DIR/frames, per frame: the PNG newer than every mesh the frame shows.
//   movie     DIR/movie.mp4 newer than every frame.
// For the last three, a stamp (DIR/mesh/.run_surface.json, DIR/frames/.run_render.json, DIR/.run_movie.json)
// records the settings a stage ran with and the mtime of each file it wrote. An output is up to date only while
// its mtime is the recorded one: a file rewritten by hand or by another verb (`mpsfx render --size ...`) is
// redone, never taken for run's own. Each frame is recorded as soon as it is written: a stage that fails or is
// stopped keeps the frames it finished, and what it was writing does not match and is redone next time.
// When only the surface or render block changed, the manifest's copy of the scene is refreshed, so the later
// stages (and a later `mpsfx render DIR`) read the current blocks.
// Code: a stage's outputs also belong to the code that made them. Each layer's sources, build files and the version
// headers of the libraries it uses are hashed at build time (cmake/CodeIdentity.cmake); the cache records the simulator's (manifest "code_sim"), the surface and render stamps
// their layer's, so a rebuilt mpsfx whose sim/ changed simulates again, and one whose surface/ or render/ changed
// redoes only those stages.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli_common.h"
#include "mpsfx/code_render.h"   // generated: each layer's code identity (cmake/CodeIdentity.cmake)
#include "mpsfx/code_sim.h"
#include "mpsfx/code_surface.h"
#include "app/study_common.h"
#include "render/frame_scene.h"
#include "render/movie.h"
#include "render/render_job.h"
#include "sim/cache/cache.h"
#include "sim/scene/scene.h"
#include "sim/simulation.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/params.h"
#include "surface/settings.h"
#include "surface/solids.h"
#include "surface/surface_job.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace mpsfx::cli {
namespace {

struct RunOpts {
  std::string scene, out, renderer, size;
  int spp = 0, threads = 0;
  bool force = false, no_movie = false, quiet = false;
};

// The scene without the blocks that only later stages read: equal parts mean an equal simulation.
json simulation_part(json scene) {
  if (scene.is_object()) {
    scene.erase("surface");
    scene.erase("render");
  }
  return scene;
}

json block(const json& scene, const char* key) {
  return scene.is_object() && scene.contains(key) ? scene[key] : json::object();
}

// mtime in the file clock's ticks; nullopt when the file is missing.
std::optional<long long> mtime(const fs::path& p) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  if (ec) return std::nullopt;
  return static_cast<long long>(t.time_since_epoch().count());
}

// `out` exists and is strictly newer than `in` (a missing input counts as stale: redo).
bool newer(const fs::path& out, const fs::path& in) {
  const auto a = mtime(out), b = mtime(in);
  return a && b && *a > *b;
}

// What run made in one stage: its settings and the mtime of every file it wrote (see the header comment).
class Stamp {
public:
  static Stamp read(const fs::path& file) {
    Stamp s;
    s.file_ = file;
    std::ifstream in(file);
    if (!in) return s;
    try {
      const json j = json::parse(in);
      s.settings_ = j.at("settings");
      for (const auto& [name, t] : j.at("files").items()) s.files_[name] = t.get<long long>();
    } catch (const json::exception&) {
      s.settings_ = nullptr;  // unreadable stamp: the stage is redone
      s.files_.clear();
    }
    return s;
  }
  bool same_settings(const json& settings) const { return !settings_.is_null() && settings_ == settings; }
  // The file exists with the mtime this stamp recorded for it.
  bool is_ours(const fs::path& p) const {
    const auto it = files_.find(p.filename().string());
    const auto t = mtime(p);
    return it != files_.end() && t && *t == it->second;
  }
  void record(const fs::path& p) {
    if (const auto t = mtime(p)) files_[p.filename().string()] = *t;
  }
  // Starts over with other settings (every recorded file then belongs to the old ones).
  void reset(const json& settings) {
    settings_ = settings;
    files_.clear();
  }
  void write() const {
    fs::create_directories(file_.parent_path());  // before the stage's first output (a first run)
    json files = json::object();
    for (const auto& [name, t] : files_) files[name] = t;
    write_file_atomically(file_, json{{"settings", settings_}, {"files", files}}.dump(1) + "\n");
  }

private:
  fs::path file_;
  json settings_ = nullptr;
  std::map<std::string, long long> files_;
};

void say(const char* stage, const std::string& what) {
  std::fprintf(stderr, "run: %-8s %s\n", stage, what.c_str());
  std::fflush(stderr);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// What the later stages will need, checked before the simulation starts.
struct Plan {
  fs::path dir;
  std::vector<std::string> surfaced;  // materials the surface stage meshes (every kind but "wall")
  std::vector<std::string> solids;    // the scene's walls, meshed from their definitions
  surface::SurfaceSettings surface;   // the scene's surface block, resolved
  render::RenderRequest render;       // overrides and thread count; scene and materials filled per run
};

Plan check_before_simulating(const RunOpts& o, const SceneSpec& scene) {
  Plan p;
  p.dir = o.out.empty() ? default_out_dir(scene.name) : fs::path(o.out);
  const Params params = Params::from_json(scene.json, scene.file);
  p.surface = surface::SurfaceSettings::from_params(params.child_or_empty("surface"), scene.l0);
  if (const std::string reason = surface::levelset_resolution_problem(p.surface); !reason.empty())
    throw InputError(scene.file, "/surface/voxel", reason);
  for (const auto& s : surface::solids_from_scene(scene.json, scene.file, scene.dimension, p.surface.slab_depth))
    p.solids.push_back(s.name);
  for (const auto& m : scene.materials)
    if (m.kind != "wall") p.surfaced.push_back(m.name);

  render::RenderRequest& r = p.render;
  r.dir = p.dir;
  r.scene = scene.json;
  r.scene_label = scene.file;
  for (const auto& m : scene.materials) r.materials.push_back({m.name, m.kind});
  if (!o.renderer.empty()) r.renderer = o.renderer;
  if (o.spp > 0) r.spp = o.spp;
  if (!o.size.empty()) r.size = parse_image_size(o.size);
  r.threads = o.threads;
  r.progress = !o.quiet;
  render::make_render_config(r, p.solids);  // throws on a bad render block or option

  if (!o.no_movie) {
    const char* path = std::getenv("PATH");
    if (render::find_executable("ffmpeg", path ? path : "").empty())
      throw InputError("ffmpeg", "", fmt::format("not found on PATH ({}); install it (Debian: apt-get install "
                                                 "ffmpeg) or pass --no-movie", path ? path : ""));
  }
  return p;
}

// simulate. Returns the manifest the later stages use.
Manifest stage_simulate(const RunOpts& o, const SceneSpec& scene, const fs::path& dir) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path manifest_file = cache_dir(dir) / "manifest.json";
  if (!o.force && fs::exists(manifest_file)) {
    Manifest m = read_manifest(dir);
    const bool complete = m.extra.is_object() && m.extra.value("status", "") == "complete";
    // As many frames as run_to_cache writes for the whole time span, each file present.
    const std::size_t expected = static_cast<std::size_t>(std::floor(scene.end_time * scene.fps + 1e-9)) + 1;
    bool all_frames = m.frames.size() == expected;
    for (const auto& f : m.frames) all_frames = all_frames && fs::exists(cache_dir(dir) / f.file);
    const bool same_scene = simulation_part(m.scene) == simulation_part(scene.json);
    // Made by this simulator: the same sources of sim/ (a cache of an older build is simulated again).
    const std::string code = m.extra.is_object() ? m.extra.value("code_sim", "") : "";
    const bool same_code = code == MPSFX_CODE_SIM;
    if (complete && all_frames && same_scene && same_code) {
      if (m.scene != scene.json) {
        m.scene = scene.json;
        m.scene_file = scene.file;
        if (fs::exists(scene.file)) m.scene_hash = hash_file(scene.file);
        write_manifest(dir, m);
        say("simulate", fmt::format("up to date ({} frames in {}); surface/render blocks refreshed in the manifest",
                                    m.frames.size(), cache_dir(dir).string()));
      } else {
        say("simulate", fmt::format("up to date ({} frames in {})", m.frames.size(), cache_dir(dir).string()));
      }
      return m;
    }
    say("simulate", !same_scene ? "the scene changed: simulating again"
                    : complete && all_frames
                        ? fmt::format("the simulator changed (code {} -> {}): simulating again",
                                      code.empty() ? "unrecorded" : code, MPSFX_CODE_SIM)
                    : !complete ? "the cache is incomplete: simulating again"
                                : "cache frames are missing: simulating again");
  }
  RunOptions ro;
  ro.out_dir = dir;
  ro.progress = !o.quiet;
  try {
    const RunResult r = run_to_cache(scene, ro);
    plot_bubble_metrics(dir);
    say("simulate", fmt::format("{} frames, {} steps in {:.1f} s{}", r.frames_written, r.stats.steps,
                                seconds_since(t0),
                                r.stale_frames_removed ? fmt::format(" ({} frame file(s) of an earlier run removed)",
                                                                     r.stale_frames_removed)
                                                       : std::string()));
  } catch (const DivergenceError&) {
    // run_to_cache kept every frame written before the failure and put the diagnosis in the manifest.
    plot_bubble_metrics(dir);
    std::size_t kept = 0;
    try {
      kept = read_manifest(dir).frames.size();
    } catch (const std::exception&) {
    }
    say("simulate", fmt::format("diverged after {} frame(s), kept in {}; surface, render and movie not run", kept,
                                cache_dir(dir).string()));
    throw;
  }
  return read_manifest(dir);
}

void stage_surface(const RunOpts& o, const Plan& plan, const Manifest& m) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path& dir = plan.dir;
  // The cache the meshes were made from, too: another simulation's cache put in place with its old mtimes (cp -a,
  // rsync -a) is newer than nothing here, and its frames are not those the meshes show.
  const std::string code_sim = m.extra.is_object() ? m.extra.value("code_sim", "") : "";
  // The surface block resolved (a default spelt out is no change).
  const json settings = {{"surface", surface::to_json(plan.surface)}, {"materials", plan.surfaced},
                         {"solids", plan.solids},
                         {"code", MPSFX_CODE_SURFACE},
                         {"cache", {{"simulation", simulation_part(m.scene)}, {"code_sim", code_sim}}}};
  Stamp stamp = Stamp::read(dir / "mesh" / ".run_surface.json");
  const bool same = !o.force && stamp.same_settings(settings);
  auto outputs = [&](int frame) {
    std::vector<fs::path> files;
    for (const auto& name : plan.surfaced) {
      files.push_back(surface::mesh_path(dir, name, frame));
      files.push_back(surface::level_set_path(dir, name, frame));
    }
    for (const auto& name : plan.solids) files.push_back(surface::solid_path(dir, name, frame));
    return files;
  };
  std::vector<FrameRecord> stale;
  for (const auto& f : m.frames) {
    bool fresh = same;
    for (const auto& p : outputs(f.index))
      fresh = fresh && stamp.is_ours(p) && newer(p, cache_dir(dir) / f.file);
    if (!fresh) stale.push_back(f);
  }
  if (stale.empty()) {
    say("surface", fmt::format("up to date ({} frames in {})", m.frames.size(), (dir / "mesh").string()));
    return;
  }
  // Each frame is recorded as soon as its files are written, so a stage stopped part way (Ctrl-C, a failing
  // frame) keeps the frames it finished. Settings that changed disown every earlier output first.
  if (!same) {
    stamp.reset(settings);
    stamp.write();
  }
  surface::SurfaceJobOptions job;
  job.dir = dir;
  job.progress = !o.quiet;
  job.on_frame_written = [&](const FrameRecord& f) {
    for (const auto& p : outputs(f.index)) stamp.record(p);
    stamp.write();
  };
  const auto report = surface::run_surface_job(m, stale, job);
  say("surface", fmt::format("{} frame(s): {} meshes ({} empty), {} solids, {} triangles in {:.1f} s", stale.size(),
                             report.meshes, report.empty_meshes, report.solid_meshes, report.triangles,
                             seconds_since(t0)));
}

void stage_render(const RunOpts& o, const Plan& plan, const Manifest& m) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path& dir = plan.dir;
  render::RenderRequest req = plan.render;
  req.scene = m.scene;  // the manifest's copy, refreshed by stage_simulate
  if (!m.frames.empty()) req.last_frame = m.frames.back().index;
  req.materials.clear();
  for (const auto& mat : m.materials) req.materials.push_back({mat.name, mat.kind});
  const render::MeshDirectory meshes = render::scan_mesh_dir(dir / "mesh");
  const render::RenderConfig cfg = render::make_render_config(req, meshes);
  // The render block as the frames see it: movie_fps only times the movie (its stage's own settings hold the rate).
  json frames_block = block(m.scene, "render");
  frames_block.erase("movie_fps");
  // Keys one renderer does not read change none of its pixels (SCHEMA.md; the preview reads the camera, lights,
  // floor, materials, gl_samples and exposure): a preview is not redone for the path tracer's spp, nor a trace for
  // gl_samples. The renderer itself is the resolved one below (the block's, or --renderer).
  frames_block.erase("renderer");
  if (cfg.renderer == "gl")
    for (const char* k : {"spp", "max_depth", "russian_roulette_depth", "caustics", "max_radiance", "seed",
                          "ray_epsilon"})
      frames_block.erase(k);
  else
    frames_block.erase("gl_samples");
  json settings = {{"render", frames_block},
                   {"renderer", cfg.renderer},
                   {"size", {cfg.camera.width, cfg.camera.height}},
                   {"code", MPSFX_CODE_RENDER}};
  if (cfg.renderer == "embree") settings["spp"] = cfg.spp;  // the preview ignores it

  Stamp stamp = Stamp::read(render::frames_dir(dir) / ".run_render.json");
  const bool same = !o.force && stamp.same_settings(settings);
  // A frame's inputs: its own meshes and the static solids (a single file, shown in every frame).
  std::vector<fs::path> static_solids;
  for (const auto& [frame, files] : meshes.by_frame)
    for (const auto& mf : files)
      if (meshes.is_static(mf.name)) static_solids.push_back(mf.path);
  for (const auto& f : m.frames) {
    const fs::path png = render::frame_png(dir, f.index);
    bool fresh = same && stamp.is_ours(png);
    if (const auto it = meshes.by_frame.find(f.index); it != meshes.by_frame.end())
      for (const auto& mf : it->second) fresh = fresh && newer(png, mf.path);
    for (const auto& p : static_solids) fresh = fresh && newer(png, p);
    if (!fresh) req.frames.push_back(f.index);
  }
  if (req.frames.empty()) {
    say("render", fmt::format("up to date ({} frames in {})", m.frames.size(), render::frames_dir(dir).string()));
    return;
  }
  if (!same) {  // as in stage_surface: disowned first, then each frame recorded once written
    stamp.reset(settings);
    stamp.write();
  }
  req.on_frame_written = [&](int f) {
    stamp.record(render::frame_png(dir, f));
    stamp.write();
  };
  const auto s = render::render_sequence(req);
  say("render", fmt::format("{} frame(s) with {} at {}x{}{} in {:.1f} s", s.frames, s.renderer, cfg.camera.width,
                            cfg.camera.height, s.renderer == "embree" ? fmt::format(", {} spp", cfg.spp) : "",
                            seconds_since(t0)));
}

void stage_movie(const RunOpts& o, const Plan& plan, const Manifest& m) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path& dir = plan.dir;
  if (m.frames.empty()) throw InputError((cache_dir(dir) / "manifest.json").string(), "", "no frames to assemble");
  render::MovieRequest req;
  req.frames_dir = render::frames_dir(dir);
  req.output = dir / "movie.mp4";
  req.fps = render::movie_fps(m.scene, m.fps > 0 ? m.fps : 30.0);
  req.threads = o.threads;
  req.frames = std::make_pair(m.frames.front().index, m.frames.back().index);
  req.mesh_dir = dir / "mesh";
  req.cache_dir = cache_dir(dir);
  const json settings = {{"fps", req.fps}, {"first", req.frames->first}, {"last", req.frames->second}, {"crf", req.crf}};
  Stamp stamp = Stamp::read(dir / ".run_movie.json");
  bool fresh = !o.force && stamp.same_settings(settings) && stamp.is_ours(req.output);
  for (const auto& f : m.frames) fresh = fresh && newer(req.output, render::frame_png(dir, f.index));
  if (fresh) {
    say("movie", fmt::format("up to date ({})", req.output.string()));
    return;
  }
  const auto s = render::make_movie(req);
  stamp.reset(settings);
  stamp.record(req.output);
  stamp.write();
  say("movie", fmt::format("{} frames at {:g} fps -> {} in {:.1f} s", s.frames, req.fps, req.output.string(),
                           seconds_since(t0)));
}

}  // namespace

void add_run(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("run", "the whole pipeline: simulate -> surface -> render -> movie, each stage "
                                        "skipped when its outputs are up to date");
  auto o = std::make_shared<RunOpts>();
  cmd->add_option("scene", o->scene, "scene file (JSON, see scenes/SCHEMA.md)")->required();
  cmd->add_option("-o,--out", o->out, "output directory (default out/<scene name>)")->check(non_empty_path());
  cmd->add_flag("--force", o->force, "redo every stage");
  cmd->add_option("--renderer", o->renderer, "embree or gl; default: the scene's render.renderer")
      ->check(CLI::IsMember({"embree", "gl"}));
  cmd->add_option("--spp", o->spp, "samples per pixel of the path tracer; default: the scene's")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--size", o->size, "image size WIDTHxHEIGHT; default: the scene's camera size")
      ->check(image_size_syntax());
  cmd->add_flag("--no-movie", o->no_movie, "stop after the frames");
  add_quiet_flag(*cmd, o->quiet, "the one-line stage reports stay");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o, &exit_code] {
    const auto t0 = std::chrono::steady_clock::now();
    // llvmpipe reads its thread count when the first OpenGL context of the process is created.
    if (o->threads > 0) ::setenv("LP_NUM_THREADS", std::to_string(o->threads).c_str(), 1);
    const auto limit = limit_threads(o->threads);
    const SceneSpec scene = load_scene(o->scene);
    const Plan plan = check_before_simulating(*o, scene);
    const OutputDirLock lock(plan.dir);
    const Manifest m = stage_simulate(*o, scene, plan.dir);
    stage_surface(*o, plan, m);
    stage_render(*o, plan, m);
    if (!o->no_movie) stage_movie(*o, plan, m);
    std::printf("run %s: done in %.1f s -> %s\n", scene.name.c_str(), seconds_since(t0),
                (o->no_movie ? render::frames_dir(plan.dir) : plan.dir / "movie.mp4").c_str());
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
