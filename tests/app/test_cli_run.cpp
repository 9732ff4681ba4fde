// `mpsfx run` end to end on a tiny 2D dam break (3 frames, 40x30 preview images): every stage runs once, then
// each stage is skipped or redone exactly as its inputs say, judged by the mtimes of the files on disk and the
// stamps run keeps; --force redoes all; a diverging simulation stops the pipeline with exit 3 and keeps its
// frames; bad surface/render settings and a missing ffmpeg are reported before anything is simulated.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <map>
#include <random>

#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "sim/cache/cache.h"

namespace fs = std::filesystem;
using mpsfx::test::run_mpsfx;

namespace {

// Each test's own temporary directory.
struct Scratch : mpsfx::test::ScratchDir {
  Scratch() : ScratchDir("mpsfx_cli_run_") {}
};

// 60 particles, frames at t = 0, 0.04, 0.08.
nlohmann::json tiny_scene() {
  return nlohmann::json::parse(R"({
    "name": "tiny_run", "dimension": 2, "l0": 0.02, "gravity": [0, -9.81],
    "domain": {"min": [-0.1, -0.1], "max": [0.4, 0.4]},
    "time": {"end": 0.08, "fps": 25},
    "materials": {"water": {"density": 1000, "viscosity": 1e-3}},
    "fluid": [{"material": "water", "box": {"min": [0, 0], "max": [0.1, 0.12]}}],
    "walls": [{"name": "tank", "shape": "tank", "min": [0, 0], "max": [0.3, 0.3]}],
    "render": {"renderer": "gl", "camera": {"size": [40, 30]}}
  })");
}

void write_scene(const fs::path& p, const nlohmann::json& j) { std::ofstream(p) << j.dump(2); }

// mtime of every file run's stages produce or read, by path relative to the output directory.
using Times = std::map<std::string, fs::file_time_type>;
Times times(const fs::path& out) {
  Times t;
  for (const char* sub : {"cache", "mesh", "frames"})
    for (const auto& e : fs::directory_iterator(out / sub))
      if (e.path().filename().string().front() != '.') t[std::string(sub) + "/" + e.path().filename().string()] =
                                                                  e.last_write_time();
  t["movie.mp4"] = fs::last_write_time(out / "movie.mp4");
  return t;
}

// The files whose mtime differs between two snapshots.
std::vector<std::string> changed(const Times& before, const Times& after) {
  std::vector<std::string> c;
  for (const auto& [name, t] : after) {
    const auto it = before.find(name);
    if (it == before.end() || it->second != t) c.push_back(name);
  }
  return c;
}

bool has(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

void set_mtime_ahead(const fs::path& p, int seconds) {
  fs::last_write_time(p, fs::file_time_type::clock::now() + std::chrono::seconds(seconds));
}

// The same bytes written again: the file is newer than everything made before, its content unchanged.
void rewrite(const fs::path& p) {
  const std::string bytes = mpsfx::test::slurp(p);
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
}

}  // namespace

TEST(CliRun, RunsEveryStageThenOnlyWhatIsStale) {
  Scratch s;
  const fs::path scene = s.path() / "tiny.json", out = s.path() / "out";
  nlohmann::json j = tiny_scene();
  write_scene(scene, j);
  const std::string args = "run " + scene.string() + " -o " + out.string() + " --threads 2 -q";
  auto r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"cache/manifest.json", "mesh/water_0002.ply", "mesh/solid_tank_0000.ply",
                        "frames/frame_0000.png", "frames/frame_0002.png", "movie.mp4"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_EQ(count(r.err, "up to date"), 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s) with gl at 40x30")) << r.err;
  EXPECT_TRUE(has(r.out, "done in")) << r.out;
  EXPECT_FALSE(has(r.err, "elapsed")) << "-q still drew progress: " << r.err;
  const Times first = times(out);
  ASSERT_EQ(first.size(), 1u + 3 + 6 + 3 + 1);  // manifest + 3 cache frames, 6 meshes, 3 PNGs, the movie

  // Nothing changed: every stage is skipped and no file is rewritten.
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count(r.err, "up to date"), 4) << r.err;
  EXPECT_EQ(changed(first, times(out)), std::vector<std::string>{});

  // The scene file touched, not changed: the simulation is judged by content and kept.
  set_mtime_ahead(scene, 5);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count(r.err, "up to date"), 4) << r.err;

  // Only the render block changed: cache and meshes are kept, the manifest's scene refreshed, every frame and the
  // movie redone.
  j["render"]["exposure"] = 0.5;
  write_scene(scene, j);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: simulate up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: movie    3 frames")) << r.err;
  Times now = times(out);
  EXPECT_EQ(changed(first, now), (std::vector<std::string>{"cache/manifest.json", "frames/frame_0000.png",
                                                           "frames/frame_0001.png", "frames/frame_0002.png",
                                                           "movie.mp4"}));
  EXPECT_EQ(mpsfx::read_manifest(out).scene["render"]["exposure"], 0.5);

  // Only the movie's frame rate changed: the frames are kept (it times the movie, it changes no pixel).
  j["render"]["movie_fps"] = 10;
  write_scene(scene, j);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: movie    3 frames at 10 fps")) << r.err;
  EXPECT_EQ(changed(now, times(out)), (std::vector<std::string>{"cache/manifest.json", "movie.mp4"}));

  // One cache frame newer than its meshes: that frame alone is surfaced and rendered again, then the movie.
  rewrite(out / "cache" / "frame_0001.vdb");
  Times before = times(out);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  1 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   1 frame(s)")) << r.err;
  EXPECT_EQ(changed(before, times(out)),
            (std::vector<std::string>{"frames/frame_0001.png", "mesh/solid_tank_0001.ply", "mesh/water_0001.ply",
                                      "movie.mp4"}));

  // The level sets are outputs of the surface stage too: one deleted, and its frame is surfaced again.
  ASSERT_TRUE(fs::remove(out / "levelset" / "water_0000.vdb"));
  before = times(out);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  1 frame(s)")) << r.err;
  EXPECT_TRUE(fs::exists(out / "levelset" / "water_0000.vdb"));
  EXPECT_EQ(changed(before, times(out)),
            (std::vector<std::string>{"frames/frame_0000.png", "mesh/solid_tank_0000.ply", "mesh/water_0000.ply",
                                      "movie.mp4"}));

  // A PNG rewritten by someone else (here with the same bytes) is not run's own any more, even though it is
  // newer than its meshes: it is rendered again.
  rewrite(out / "frames" / "frame_0002.png");
  before = times(out);
  r = run_mpsfx(args + " --no-movie", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   1 frame(s)")) << r.err;
  EXPECT_FALSE(has(r.err, "run: movie")) << r.err;
  EXPECT_EQ(changed(before, times(out)), std::vector<std::string>{"frames/frame_0002.png"});
  // ... and the movie, now older than that frame, is made again by the next run.
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: movie    3 frames")) << r.err;

  // A renderer option is a setting too: --size redoes every frame.
  r = run_mpsfx(args + " --size 32x24", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s) with gl at 32x24")) << r.err;

  // A surface block that spells out the defaults is no change (helper-31's review: it redid the surface, render
  // and movie stages, the meshes byte for byte the same): the stamp holds the resolved settings.
  j["surface"] = {{"voxel", 0.6}, {"method", "levelset"}};
  write_scene(scene, j);
  r = run_mpsfx(args + " --size 32x24", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   up to date")) << r.err;

  // The surface block changed: every frame surfaced and rendered again, the simulation kept.
  j["surface"] = {{"voxel", 0.62}};
  write_scene(scene, j);
  before = times(out);
  r = run_mpsfx(args + " --size 32x24", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: simulate up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  3 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s)")) << r.err;
  EXPECT_EQ(changed(before, times(out)).size(), 1u + 6 + 3 + 1);  // manifest refreshed, no cache frame

  // Outputs made by other code (as after rebuilding mpsfx with a changed layer): a surface stamp recording another
  // surface/ identity redoes the surface and render stages only; a cache recording another simulator is
  // simulated again (a cache from before identities were recorded counts as other code).
  {
    const fs::path stamp = out / "mesh" / ".run_surface.json";
    nlohmann::json st = nlohmann::json::parse(std::ifstream(stamp));
    ASSERT_TRUE(st["settings"].contains("code")) << st.dump();
    st["settings"]["code"] = "0000000000000000";
    std::ofstream(stamp) << st.dump();
  }
  r = run_mpsfx(args + " --size 32x24 --no-movie", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: simulate up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  3 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s)")) << r.err;
  {
    mpsfx::Manifest m = mpsfx::read_manifest(out);
    ASSERT_TRUE(m.extra.contains("code_sim")) << m.extra.dump();
    m.extra.erase("code_sim");
    mpsfx::write_manifest(out, m);
  }
  r = run_mpsfx(args + " --size 32x24", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "the simulator changed (code unrecorded -> ")) << r.err;
  EXPECT_TRUE(mpsfx::read_manifest(out).extra.contains("code_sim"));
  EXPECT_TRUE(has(r.err, "run: surface  3 frame(s)")) << r.err;

  // --force redoes everything: every file is written again.
  before = times(out);
  r = run_mpsfx(args + " --size 32x24 --force", s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(count(r.err, "up to date"), 0) << r.err;
  EXPECT_EQ(changed(before, times(out)).size(), before.size());
}

// Outputs made from another simulation are never taken for this one's (helper-31's review, 2026-12-25):
// - the verbs one by one: after `simulate` again into a DIR, `render` refused nothing and rendered the old meshes,
//   and `movie` joined the new frames with an earlier simulation's images (exit 0). Now a mesh older than its cache
//   frame stops `render`, and an image older than its cache frame or its meshes stops `movie`, before any output;
// - `run` with another simulation's cache put in place with its old mtimes (cp -a): every stage said "up to date".
//   The surface stamp now records which simulation it surfaced.
TEST(CliRun, OutputsOfAnotherSimulationAreNeverUsed) {
  Scratch s;
  const fs::path a = s.path() / "a.json", b = s.path() / "b.json", out = s.path() / "out", other = s.path() / "other";
  nlohmann::json ja = tiny_scene(), jb = tiny_scene();
  jb["gravity"] = {0, -40};
  write_scene(a, ja);
  write_scene(b, jb);
  ASSERT_EQ(run_mpsfx("run " + a.string() + " -o " + out.string() + " -q", s.path()).status, 0);

  // Simulated again (another scene), not surfaced: render stops before writing a frame.
  ASSERT_EQ(run_mpsfx("simulate " + b.string() + " -o " + out.string() + " -q", s.path()).status, 0);
  const Times before = times(out);
  auto r = run_mpsfx("render " + out.string(), s.path());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(has(r.err, "mesh/water_0000.ply: is older than ")) << r.err;
  EXPECT_TRUE(has(r.err, "cache/frame_0000.vdb (the simulation was run again since this frame was surfaced); "
                         "run `mpsfx surface")) << r.err;
  EXPECT_EQ(changed(before, times(out)), std::vector<std::string>{});
  // movie stops too: the images are older than the new cache frames.
  r = run_mpsfx("movie " + out.string(), s.path());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(has(r.err, "frames/frame_0000.png: is older than its cache frame")) << r.err;
  // Surfaced and rendered again: both go through.
  ASSERT_EQ(run_mpsfx("surface " + out.string() + " -q", s.path()).status, 0);  // -q: every verb that shows progress
  r = run_mpsfx("movie " + out.string(), s.path());
  EXPECT_EQ(r.status, 1) << r.err;  // the images are older than the meshes now
  EXPECT_TRUE(has(r.err, "frames/frame_0000.png: is older than ")) << r.err;
  ASSERT_EQ(run_mpsfx("render " + out.string() + " -q", s.path()).status, 0);
  r = run_mpsfx("movie " + out.string(), s.path());
  EXPECT_EQ(r.status, 0) << r.err;

  // run: `other` holds scene a's outputs; scene b's cache is copied over its cache with b's mtimes, older than
  // a's meshes. Run with b then sees a complete cache of b, and must surface it again rather than keep a's meshes.
  ASSERT_EQ(run_mpsfx("run " + a.string() + " -o " + other.string() + " -q", s.path()).status, 0);
  fs::remove_all(other / "cache");
  fs::create_directories(other / "cache");
  for (const auto& e : fs::directory_iterator(out / "cache")) {
    const fs::path to = other / "cache" / e.path().filename();
    fs::copy_file(e.path(), to);
    fs::last_write_time(to, e.last_write_time() - std::chrono::hours(1));  // as cp -a of an older run
  }
  r = run_mpsfx("run " + b.string() + " -o " + other.string(), s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: simulate up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  3 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s)")) << r.err;
  // The movie is b's: equal, frame for frame, to the one the verbs made in `out`.
  for (int f = 0; f < 3; ++f) {
    const std::string png = "frames/frame_000" + std::to_string(f) + ".png";
    EXPECT_EQ(mpsfx::test::slurp(other / png), mpsfx::test::slurp(out / png)) << png;
  }
}

// A stage that stops part way keeps what it finished (helper-31's review: the stamps were written only when a
// stage ended, so a render stopped at its last frame was redone whole). Here the render stage fails at frame 2 (its
// mesh made unreadable) after a render-block change made every frame stale: frames 0 and 1 are kept, and once the
// mesh is back the next run surfaces and renders frame 2 alone.
TEST(CliRun, AStageStoppedPartWayKeepsTheFramesItFinished) {
  Scratch s;
  const fs::path scene = s.path() / "tiny.json", out = s.path() / "out";
  nlohmann::json j = tiny_scene();
  write_scene(scene, j);
  const std::string args = "run " + scene.string() + " -o " + out.string() + " -q";
  ASSERT_EQ(run_mpsfx(args, s.path()).status, 0);
  j["render"]["exposure"] = 0.5;
  write_scene(scene, j);
  const fs::path mesh = out / "mesh" / "water_0002.ply";
  const std::string bytes = mpsfx::test::slurp(mesh);
  const auto t = fs::last_write_time(mesh);
  std::ofstream(mesh, std::ios::binary | std::ios::trunc) << "ply\nformat nonsense\n";
  fs::last_write_time(mesh, t);  // as the surface stage left it: only its content is broken
  auto r = run_mpsfx(args, s.path());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(has(r.err, "water_0002.ply")) << r.err;
  std::ofstream(mesh, std::ios::binary | std::ios::trunc) << bytes;  // back, and newer: surfaced again
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: surface  1 frame(s)")) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   1 frame(s)")) << r.err;  // before: 3
}

// Keys the renderer in use does not read do not redo its frames (helper-31's review: spp or caustics with the gl
// preview redid every frame and the movie, the PNGs byte for byte the same); keys it reads still do.
TEST(CliRun, KeysTheRendererDoesNotReadRedoNothing) {
  Scratch s;
  const fs::path scene = s.path() / "tiny.json", out = s.path() / "out";
  nlohmann::json j = tiny_scene();  // the gl preview
  write_scene(scene, j);
  const std::string args = "run " + scene.string() + " -o " + out.string() + " -q";
  ASSERT_EQ(run_mpsfx(args, s.path()).status, 0);
  const Times first = times(out);
  j["render"]["spp"] = 4;
  j["render"]["caustics"] = true;
  j["render"]["seed"] = 7;
  write_scene(scene, j);
  auto r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   up to date")) << r.err;
  EXPECT_TRUE(has(r.err, "run: movie    up to date")) << r.err;
  EXPECT_EQ(changed(first, times(out)), std::vector<std::string>{"cache/manifest.json"});  // the blocks refreshed
  j["render"]["gl_samples"] = 4;  // read by the preview
  write_scene(scene, j);
  r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(has(r.err, "run: render   3 frame(s)")) << r.err;
}

// A shorter run into the same folder leaves nothing of the longer one's last frames (helper-31's review: after an
// 0.08 s run, an 0.04 s one left 30 files where 15 belonged; the movie left them out, a glob or another tool did
// not): the cache frames, meshes, level sets and images after the new cache's last frame are removed, with a note.
TEST(CliRun, AShorterRunLeavesNoFramesOfTheLongerOne) {
  Scratch s;
  const fs::path scene = s.path() / "tiny.json", out = s.path() / "out";
  nlohmann::json j = tiny_scene();  // frames at 0, 0.04, 0.08
  write_scene(scene, j);
  const std::string args = "run " + scene.string() + " -o " + out.string() + " -q";
  ASSERT_EQ(run_mpsfx(args, s.path()).status, 0);
  const std::vector<std::string> last = {"cache/frame_0002.vdb", "mesh/water_0002.ply", "mesh/solid_tank_0002.ply",
                                         "levelset/water_0002.vdb", "frames/frame_0002.png"};
  for (const auto& f : last) ASSERT_TRUE(fs::exists(out / f)) << f;
  j["time"]["end"] = 0.04;
  write_scene(scene, j);
  const auto r = run_mpsfx(args, s.path());
  ASSERT_EQ(r.status, 0) << r.err;
  for (const auto& f : last) EXPECT_FALSE(fs::exists(out / f)) << f;
  for (const char* f : {"cache/frame_0001.vdb", "mesh/water_0001.ply", "frames/frame_0001.png", "movie.mp4"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_TRUE(has(r.err, "(1 frame file(s) of an earlier run removed)")) << r.err;
  EXPECT_TRUE(has(r.err, "removed 3 mesh/level-set file(s) of frames after the cache's last, 1")) << r.err;
  EXPECT_TRUE(has(r.out + r.err, "removed 1 frame image(s) after the cache's last frame, 1")) << r.out << r.err;
  EXPECT_EQ(times(out).size(), 1u + 2 + 4 + 2 + 1);  // manifest, 2 cache frames, 4 meshes, 2 images, the movie
}

TEST(CliRun, DivergenceStopsThePipelineWithExitThreeAndKeepsTheFrames) {
  Scratch s;
  const fs::path scene = s.path() / "diverges.json", out = s.path() / "out";
  nlohmann::json j = tiny_scene();
  j["time"]["end"] = 0.4;
  j["solver"] = {{"dt_fixed", 0.04}};  // Courant number ~90: the first step diverges
  write_scene(scene, j);
  const std::string args = "run " + scene.string() + " -o " + out.string() + " -q";
  auto r = run_mpsfx(args, s.path());
  EXPECT_EQ(r.status, 3) << r.out << r.err;  // the code `mpsfx simulate` exits with on divergence
  EXPECT_TRUE(has(r.err, "mpsfx: simulation diverged: step 1")) << r.err;
  EXPECT_TRUE(has(r.err, "surface, render and movie not run")) << r.err;
  const mpsfx::Manifest m = mpsfx::read_manifest(out);
  EXPECT_EQ(m.extra["status"], "diverged");
  ASSERT_GE(m.frames.size(), 1u);
  for (const auto& rec : m.frames) EXPECT_NO_THROW(mpsfx::read_frame(mpsfx::cache_dir(out) / rec.file)) << rec.file;
  EXPECT_FALSE(fs::exists(out / "mesh"));
  EXPECT_FALSE(fs::exists(out / "frames"));
  EXPECT_FALSE(fs::exists(out / "movie.mp4"));

  // A diverged cache is never taken as up to date: the next run simulates again (and fails the same way).
  r = run_mpsfx(args, s.path());
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_TRUE(has(r.err, "the cache is incomplete: simulating again")) << r.err;
  EXPECT_FALSE(fs::exists(out / "mesh"));

  // The verbs one by one may go on with the frames kept, and say whose they are: a diverged run's.
  for (const char* verb : {"surface", "render", "movie"}) {
    r = run_mpsfx(std::string(verb) + " " + out.string(), s.path());
    EXPECT_EQ(r.status, 0) << verb << ": " << r.err;
    EXPECT_TRUE(has(r.err, std::string(verb) + ": warning: the simulation in " + (out / "cache").string() +
                               " diverged (step 1, t = ")) << r.err;
    EXPECT_TRUE(has(r.err, "); its 1 frame(s), to t = 0 s are used")) << r.err;
  }
}

TEST(CliRun, BadSettingsStopBeforeSimulating) {
  Scratch s;
  const fs::path scene = s.path() / "bad.json", out = s.path() / "out";
  // A bad scene exits 1, a bad option value 64 (a usage error).
  auto expect_refused = [&](const nlohmann::json& j, const std::string& extra, const std::string& message) {
    write_scene(scene, j);
    const auto r = run_mpsfx("run " + scene.string() + " -o " + out.string() + " -q " + extra, s.path());
    EXPECT_EQ(r.status, extra.empty() ? 1 : 64) << message;
    EXPECT_TRUE(has(r.err, message)) << r.err;
    EXPECT_FALSE(fs::exists(out / "cache")) << message;
  };
  nlohmann::json j = tiny_scene();
  j["render"]["camera"]["fov"] = 500;
  expect_refused(j, "", "bad.json: /render/camera/fov");
  j = tiny_scene();
  j["render"]["materials"] = {{"water", {{"colour", {1, 0, 0}}}}};  // misspelt key
  expect_refused(j, "", "/render/materials/water/colour");
  j = tiny_scene();
  j["surface"] = {{"method", "marching"}};
  expect_refused(j, "", "/surface/method");
  // A valid block whose level-set spheres would be too small for their voxels (found only by the surface stage,
  // after the simulation, before 2026-12-24).
  j = tiny_scene();
  j["surface"] = {{"voxel", 0.7}};
  expect_refused(j, "", "bad.json: /surface/voxel: the level-set spheres (radius 1 l0) would span 1.43 voxels");
  expect_refused(tiny_scene(), "--size 40by30", "WIDTHxHEIGHT");
  expect_refused(tiny_scene(), "--size 0x30", "--size");
  // No ffmpeg on PATH: said at once, unless the movie is not wanted.
  const std::string bin = MPSFX_BINARY;
  write_scene(scene, tiny_scene());
  const auto err = s.path() / "err.txt";
  const int raw = std::system(("env PATH=" + s.path().string() + " " + bin + " run " + scene.string() + " -o " +
                               out.string() + " -q >/dev/null 2>" + err.string())
                                  .c_str());
  EXPECT_EQ(WEXITSTATUS(raw), 1);
  EXPECT_TRUE(has(mpsfx::test::slurp(err), "ffmpeg: not found on PATH")) << mpsfx::test::slurp(err);
  EXPECT_FALSE(fs::exists(out / "cache"));
}
